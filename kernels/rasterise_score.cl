// The per-camera z-buffer of every (particle, view) and its cue sums. One work-group rates
// one (particle, view) at a time and loops over them (persistent groups), so its z-buffer
// scratch in global memory is reused. Pixels are split across the group's work-items.
// Float operations match host/z_buffer.cpp and include/handtrack/round_cone.hpp exactly,
// so the integer sums equal the reference's.
#pragma OPENCL FP_CONTRACT OFF

#define NUM_SEGMENTS 19
#define SEG_FLOATS 16
#define NO_SEGMENT 255

#ifndef WG_SIZE
#define WG_SIZE 64
#endif

typedef struct { int x0, y0, x1, y1; } Box;  // half-open

static Box outlineBounds(__global const float* o) {
  const float ax = o[0], ay = o[1], ra = o[2], bx = o[3], by = o[4], rb = o[5];
  const float x0 = fmin(ax - ra, bx - rb), x1 = fmax(ax + ra, bx + rb);
  const float y0 = fmin(ay - ra, by - rb), y1 = fmax(ay + ra, by + rb);
  Box b;
  b.x0 = (int)floor(x0);
  b.y0 = (int)floor(y0);
  b.x1 = (int)ceil(x1) + 1;
  b.y1 = (int)ceil(y1) + 1;
  return b;
}

static bool boxEmpty(Box b) { return b.x1 <= b.x0 || b.y1 <= b.y0; }

static Box boxUnion(Box a, Box b) {
  if (boxEmpty(a)) return b;
  if (boxEmpty(b)) return a;
  Box u = {min(a.x0, b.x0), min(a.y0, b.y0), max(a.x1, b.x1), max(a.y1, b.y1)};
  return u;
}

static Box boxIntersect(Box a, Box b) {
  Box r = {max(a.x0, b.x0), max(a.y0, b.y0), min(a.x1, b.x1), min(a.y1, b.y1)};
  if (boxEmpty(r)) { r.x0 = r.y0 = r.x1 = r.y1 = 0; }
  return r;
}

static float clamp01(float v) {
  const float lo = v < 0.f ? 0.f : v;  // std::max(v, 0) then std::min(., 1)
  return 1.f < lo ? 1.f : lo;
}

// roundConeDistance2D of include/handtrack/round_cone.hpp.
static float coneDistance(__global const float* o, float x, float y, float* t) {
  const float qx = x - o[0], qy = y - o[1];
  if (o[11] > 0.f) {
    *t = 0.f;
    return sqrt(qx * qx + qy * qy) - o[2];
  }
  const float ex = o[6], ey = o[7], len = o[8], sinA = o[9], cosA = o[10];
  const float u = qx * ex + qy * ey;
  const float v = fabs(qx * ey - qy * ex);
  *t = clamp01(u / len);
  const float side = u * cosA - v * sinA;
  if (side < 0.f) return sqrt(u * u + v * v) - o[2];
  if (side > len * cosA) {
    const float w = u - len;
    return sqrt(w * w + v * v) - o[5];
  }
  return u * sinA + v * cosA - o[2];
}

// Depth test of segment o at pixel (x, y) against the z-buffer entry (the reference's
// depth pass, one segment at a time).
static void drawPixel(__global const float* o, int i, int x, int y, __global float* depth,
                      __global uchar* seg) {
  const float fy = (float)y - o[1];
  const float fx = (float)x - o[0];
  const float reach = fmax(o[2], o[5]);
  if (!(o[11] > 0.f) && fabs(fx * o[7] - fy * o[6]) > reach) return;
  float t = 0.f;
  const float d = coneDistance(o, (float)x, (float)y, &t);
  if (d > 0.f) return;
  const float rPix = o[2] + t * (o[5] - o[2]);
  const float rMm = o[14] + t * (o[15] - o[14]);
  const float ratio = -d / rPix;
  const float inside = rPix > 0.f ? (1.f < ratio ? 1.f : ratio) : 0.f;
  const float z = o[12] + t * (o[13] - o[12]) - rMm * sqrt(inside * (2.f - inside));
  if (z < *depth) {
    *depth = z;
    *seg = (uchar)i;
  }
}

// outlines: (pv) x 19 x SEG_FLOATS; skin/edge: numViews images of width x height;
// scratchDepth/scratchSeg: one width x height buffer per work-group; sums: pv x 4 uints
// (area pixels, skin hits, edge pixels, edge energy).
__kernel __attribute__((reqd_work_group_size(WG_SIZE, 1, 1)))
void rasterise_score(__global const float* outlines, __global const uchar* skin,
                     __global const uchar* edge, const int width, const int height,
                     const int numViews, const int numPV, const float edgeGap,
                     __global float* scratchDepth, __global uchar* scratchSeg,
                     __global uint* sums) {
  const int lid = get_local_id(0);
  const int group = get_group_id(0);
  __global float* depth = scratchDepth + (size_t)group * width * height;
  __global uchar* segment = scratchSeg + (size_t)group * width * height;
  __local uint total[4];
  Box boxes[NUM_SEGMENTS];
  const Box image = {0, 0, width, height};

  for (int pv = group; pv < numPV; pv += get_num_groups(0)) {
    __global const float* o = outlines + (size_t)pv * NUM_SEGMENTS * SEG_FLOATS;
    Box roi = {0, 0, 0, 0};
    for (int i = 0; i < NUM_SEGMENTS; ++i)
      if (o[i * SEG_FLOATS + 11] >= 0.f) roi = boxUnion(roi, outlineBounds(o + i * SEG_FLOATS));
    roi = boxIntersect(roi, image);
    for (int i = 0; i < NUM_SEGMENTS; ++i) {
      const Box empty = {0, 0, 0, 0};
      boxes[i] = o[i * SEG_FLOATS + 11] >= 0.f ? boxIntersect(outlineBounds(o + i * SEG_FLOATS), roi) : empty;
    }
    const int w = roi.x1 - roi.x0, h = roi.y1 - roi.y0;
    if (lid < 4) total[lid] = 0;

    for (int idx = lid; idx < w * h; idx += WG_SIZE) {
      depth[idx] = INFINITY;
      segment[idx] = NO_SEGMENT;
    }
    barrier(CLK_GLOBAL_MEM_FENCE);
    // Depth pass, segment by segment in the reference's order; within a segment every
    // pixel of its box belongs to one work-item, and a barrier separates the segments.
    for (int i = 0; i < NUM_SEGMENTS; ++i) {
      const Box b = boxes[i];
      const int bw = b.x1 - b.x0, bh = b.y1 - b.y0;
      // Rows are dealt out to the work-items; each walks its rows left to right (no
      // division per pixel, and on a CPU one row stays in cache).
      if (bw > 0 && bh > 0) {
        for (int y = b.y0 + lid; y < b.y1; y += WG_SIZE) {
          const int rowAt = (y - roi.y0) * w - roi.x0;
          for (int x = b.x0; x < b.x1; ++x)
            drawPixel(o + i * SEG_FLOATS, i, x, y, depth + rowAt + x, segment + rowAt + x);
        }
      }
      barrier(CLK_GLOBAL_MEM_FENCE);
    }

    // Label and score pass: silhouette and occluding-contour pixels are edges.
    const int view = pv % numViews;
    __global const uchar* skinV = skin + (size_t)view * width * height;
    __global const uchar* edgeV = edge + (size_t)view * width * height;
    uint area = 0, hits = 0, edges = 0, energy = 0;
    for (int ly = lid; ly < h; ly += WG_SIZE)
    for (int lx = 0; lx < w; ++lx) {
      const int idx = ly * w + lx;
      if (segment[idx] == NO_SEGMENT) continue;
      const float z = depth[idx];
      bool isEdge = false;
      const int nx[4] = {lx - 1, lx + 1, lx, lx};
      const int ny[4] = {ly, ly, ly - 1, ly + 1};
      for (int k = 0; k < 4 && !isEdge; ++k) {
        const int gx = nx[k] + roi.x0, gy = ny[k] + roi.y0;
        if (gx < 0 || gy < 0 || gx >= width || gy >= height) continue;
        if (nx[k] < 0 || ny[k] < 0 || nx[k] >= w || ny[k] >= h) { isEdge = true; continue; }
        isEdge = fabs(depth[ny[k] * w + nx[k]] - z) > edgeGap;
      }
      const int g = (ly + roi.y0) * width + lx + roi.x0;
      ++area;
      hits += skinV[g] ? 1u : 0u;
      if (isEdge) {
        const uint e = edgeV[g];
        ++edges;
        energy += e * e;
      }
    }
    atomic_add(&total[0], area);
    atomic_add(&total[1], hits);
    atomic_add(&total[2], edges);
    atomic_add(&total[3], energy);
    barrier(CLK_GLOBAL_MEM_FENCE | CLK_LOCAL_MEM_FENCE);
    if (lid < 4) sums[(size_t)pv * 4 + lid] = total[lid];
    barrier(CLK_GLOBAL_MEM_FENCE | CLK_LOCAL_MEM_FENCE);
  }
}
