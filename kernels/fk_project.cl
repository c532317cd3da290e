// Forward kinematics, cone projection and the collision cue, one work-item per
// (particle, view). Double precision, and the same operations in the same order as the C++
// reference (HandModel::segments, projectSegments, makeRoundCone2D), so that the float
// outlines handed to the rasteriser are the reference's to the last bit.
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#pragma OPENCL FP_CONTRACT OFF

#define NUM_SEGMENTS 19
#define SEG_FLOATS 16   // ax ay ra bx by rb ex ey len sinA cosA degenerate za zb mra mrb
#define MIN_DEPTH 1.0
#define PARTICLE_DOUBLES 18  // the 17 DOF of the state, then the hand's size factor
#define S_THUMB 14           // thumb_cmc_abd, thumb_cmc_flex, thumb_mcp_flex

// Hand geometry (see host/rating/opencl_backend.cpp, packGeometry):
//  [0] scale, [1] mirror (-1 left hand, +1 right)
//  [2 + 8f]  palm cone f: base xyz, mcp xyz, r0, r1            (f = 0..3)
//  [34 + 3i] thumb point i xyz (i = 0..3), [46 + i] thumb radius i
//  [50 + 11f] finger f: mcp xyz, splay, L0 L1 L2, r0 r1 r2 r3
//  [94] thumb axes (hand frame, unit): CMC abduction xyz, CMC flexion xyz, MCP flexion xyz;
//  [103] the IP joint's ratio to the MCP, [104] 1 if the thumb is tracked (its collisions
//  then count), 0 if fixed
#define G_PALM 2
#define G_THUMB_TRACKED 104
#define G_THUMB_AXES 94
#define G_THUMB_IP 103
#define G_THUMB 34
#define G_THUMB_R 46
#define G_FINGER 50
#define G_FINGER_STRIDE 11

// View: fx fy cx cy, R (row-major 9), t (3)
typedef struct { double a[3]; double b[3]; double ra; double rb; } Seg;

static void rotationMatrix(const double rv0, const double rv1, const double rv2, double mirror,
                           double R[9]) {
  const double angle = sqrt(rv0 * rv0 + rv1 * rv1 + rv2 * rv2);
  if (angle > 1e-12) {
    const double x = rv0 / angle, y = rv1 / angle, z = rv2 / angle;
    double c;
    const double s = sincos(angle, &c);
    const double sx = s * x, sy = s * y, sz = s * z;
    const double cx = (1.0 - c) * x, cy = (1.0 - c) * y, cz = (1.0 - c) * z;
    double tmp;
    tmp = cx * y; R[1] = tmp - sz; R[3] = tmp + sz;
    tmp = cx * z; R[2] = tmp + sy; R[6] = tmp - sy;
    tmp = cy * z; R[5] = tmp - sx; R[7] = tmp + sx;
    R[0] = cx * x + c; R[4] = cy * y + c; R[8] = cz * z + c;
  } else {
    for (int i = 0; i < 9; ++i) R[i] = (i % 4 == 0) ? 1.0 : 0.0;
  }
  // A left hand is the mirror image: R * diag(mirror, 1, 1).
  R[0] *= mirror; R[3] *= mirror; R[6] *= mirror;
}

static void toCamera(const double R[9], const double t[3], double k, const double* pt,
                     double out[3]) {
  const double v0 = k * pt[0], v1 = k * pt[1], v2 = k * pt[2];
  for (int i = 0; i < 3; ++i) out[i] = R[3 * i] * v0 + R[3 * i + 1] * v1 + R[3 * i + 2] * v2 + t[i];
}

// v turned about the unit axis a by the angle of sine sn and cosine c (Rodrigues), as
// rotateAbout in hand_model.cpp.
static void rotateAbout(__constant double* a, double sn, double c, double v[3]) {
  const double d = a[0] * v[0] + a[1] * v[1] + a[2] * v[2];
  const double x[3] = {a[1] * v[2] - a[2] * v[1], a[2] * v[0] - a[0] * v[2],
                       a[0] * v[1] - a[1] * v[0]};
  for (int i = 0; i < 3; ++i) v[i] = v[i] * c + x[i] * sn + a[i] * (d * (1.0 - c));
}

// The `count` vectors from v turned about a by `angle`, as rotateAll in hand_model.cpp.
static void rotateAll(__constant double* a, double angle, double (*v)[3], int count) {
  double c;
  const double sn = sincos(angle, &c);
  for (int j = 0; j < count; ++j) rotateAbout(a, sn, c, v[j]);
}

// Hand-frame thumb points (unscaled), as HandModel::thumbPoints.
static void thumbPoints(__global const double* s, __constant double* g, double p[4][3]) {
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 3; ++i) p[j][i] = g[G_THUMB + 3 * j + i];
  const double abd = s[S_THUMB], flex = s[S_THUMB + 1], mcp = s[S_THUMB + 2];
  if (abd == 0.0 && flex == 0.0 && mcp == 0.0) return;
  double v[3][3];
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) v[j][i] = p[j + 1][i] - p[j][i];
  if (mcp != 0.0) {
    rotateAll(g + G_THUMB_AXES + 6, mcp, v + 1, 1);
    rotateAll(g + G_THUMB_AXES + 6, (1.0 + g[G_THUMB_IP]) * mcp, v + 2, 1);  // MCP and IP bends
  }
  if (abd != 0.0) rotateAll(g + G_THUMB_AXES, abd, v, 3);
  if (flex != 0.0) rotateAll(g + G_THUMB_AXES + 3, flex, v, 3);
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) p[j + 1][i] = p[j][i] + v[j][i];
}

// s: a particle, PARTICLE_DOUBLES doubles (the state, then its size factor).
static void handSegments(__global const double* s, __constant double* g, Seg segs[NUM_SEGMENTS]) {
  double R[9];
  rotationMatrix(s[3], s[4], s[5], g[1], R);
  const double t[3] = {s[0], s[1], s[2]};
  const double k = g[0] * s[PARTICLE_DOUBLES - 1];
  for (int f = 0; f < 4; ++f) {
    __constant double* p = g + G_PALM + 8 * f;
    double base[3] = {p[0], p[1], p[2]}, mcp[3] = {p[3], p[4], p[5]};
    toCamera(R, t, k, base, segs[f].a);
    toCamera(R, t, k, mcp, segs[f].b);
    segs[f].ra = k * p[6];
    segs[f].rb = k * p[7];
  }
  double th[4][3];
  thumbPoints(s, g, th);
  for (int i = 0; i < 3; ++i) {
    toCamera(R, t, k, th[i], segs[4 + i].a);
    toCamera(R, t, k, th[i + 1], segs[4 + i].b);
    segs[4 + i].ra = k * g[G_THUMB_R + i];
    segs[4 + i].rb = k * g[G_THUMB_R + i + 1];
  }
  for (int f = 0; f < 4; ++f) {
    __constant double* q = g + G_FINGER + G_FINGER_STRIDE * f;
    const double psi = q[3] + s[7 + 2 * f];
    const double theta = s[6 + 2 * f];
    double cp;
    const double sp = sincos(psi, &cp);
    const double d[3] = {sp, -cp, 0.0};
    const double bend[3] = {theta, 2.0 * theta, theta * 8.0 / 3.0};
    double p[4][3];
    p[0][0] = q[0]; p[0][1] = q[1]; p[0][2] = q[2];
    for (int j = 0; j < 3; ++j) {
      double c;
      const double sn = sincos(bend[j], &c);
      const double palmward[3] = {0.0, 0.0, -1.0};
      for (int i = 0; i < 3; ++i) p[j + 1][i] = p[j][i] + q[4 + j] * (c * d[i] + sn * palmward[i]);
    }
    for (int j = 0; j < 3; ++j) {
      Seg* sg = &segs[7 + 3 * f + j];
      toCamera(R, t, k, p[j], sg->a);
      toCamera(R, t, k, p[j + 1], sg->b);
      sg->ra = k * q[7 + j];
      sg->rb = k * q[8 + j];
    }
  }
}

// Closest points between segments p0-p1 and q0-q1 (as collision.cpp).
static void closestParams(const double* p0, const double* p1, const double* q0, const double* q1,
                          double* s, double* t) {
  double d1[3], d2[3], r[3];
  for (int i = 0; i < 3; ++i) { d1[i] = p1[i] - p0[i]; d2[i] = q1[i] - q0[i]; r[i] = p0[i] - q0[i]; }
  const double a = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2];
  const double e = d2[0] * d2[0] + d2[1] * d2[1] + d2[2] * d2[2];
  const double f = d2[0] * r[0] + d2[1] * r[1] + d2[2] * r[2];
  const double c = d1[0] * r[0] + d1[1] * r[1] + d1[2] * r[2];
  const double b = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2];
  const double denom = a * e - b * b;
  *s = denom > 1e-12 ? clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
  *t = e > 1e-12 ? (b * *s + f) / e : 0.0;
  if (*t < 0.0) {
    *t = 0.0;
    *s = a > 1e-12 ? clamp(-c / a, 0.0, 1.0) : 0.0;
  } else if (*t > 1.0) {
    *t = 1.0;
    *s = a > 1e-12 ? clamp((b - c) / a, 0.0, 1.0) : 0.0;
  }
}

static double segmentPenetration(const Seg* u, const Seg* v, double tolerance) {
  double s, t;
  closestParams(u->a, u->b, v->a, v->b, &s, &t);
  double d2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double x = (u->a[k] + s * (u->b[k] - u->a[k])) - (v->a[k] + t * (v->b[k] - v->a[k]));
    d2 += x * x;
  }
  const double reach = u->ra + s * (u->rb - u->ra) + v->ra + t * (v->rb - v->ra);
  return fmax(0.0, reach - sqrt(d2) - tolerance);
}

static void reachBall(const Seg* u, double mid[3], double* halfLen, double* radius) {
  double d2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    mid[k] = 0.5 * (u->a[k] + u->b[k]);
    d2 += (u->b[k] - u->a[k]) * (u->b[k] - u->a[k]);
  }
  *halfLen = 0.5 * sqrt(d2);
  *radius = fmax(u->ra, u->rb);
}

// Adds the tracked thumb's terms to *total: its proximal and distal phalanx against the palm
// cones and every finger segment, in collision.cpp's order (one sum, term by term, as there),
// the pairs whose balls stay apart skipped (they add 0).
static void addThumbPenetration(const Seg segs[NUM_SEGMENTS], double tolerance, double* total) {
  for (int i = 5; i < 7; ++i) {
    double mu[3], hu, ru;
    reachBall(&segs[i], mu, &hu, &ru);
    for (int j = 0; j < NUM_SEGMENTS; ++j) {
      if (j >= 4 && j < 7) continue;  // the thumb itself
      double mv[3], hv, rv;
      reachBall(&segs[j], mv, &hv, &rv);
      const double bound = hu + hv + ru + rv - tolerance + 1e-3;
      const double mx = mu[0] - mv[0], my = mu[1] - mv[1], mz = mu[2] - mv[2];
      if (!(bound > 0.0 && mx * mx + my * my + mz * mz <= bound * bound)) continue;
      *total += segmentPenetration(&segs[i], &segs[j], tolerance);
    }
  }
}

// A ball around each finger segment's midpoint holding the segment and its widest radius:
// pairs whose balls stay apart by more than the tolerance and a margin far above rounding
// add exactly zero, and are skipped (as collision.cpp does).
static float collisionCue(const Seg segs[NUM_SEGMENTS], double tolerance, double scale,
                          int withThumb) {
  double mid[12][3], halfLen[12], radius[12];
  for (int i = 0; i < 12; ++i) reachBall(&segs[7 + i], mid[i], &halfLen[i], &radius[i]);
  double total = 0.0;
  for (int f = 0; f < 4; ++f)
    for (int g = f + 1; g < 4; ++g)
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          const int p = 3 * f + i, q = 3 * g + j;
          const double bound = halfLen[p] + halfLen[q] + radius[p] + radius[q] - tolerance + 1e-3;
          const double mx = mid[p][0] - mid[q][0], my = mid[p][1] - mid[q][1], mz = mid[p][2] - mid[q][2];
          if (!(bound > 0.0 && mx * mx + my * my + mz * mz <= bound * bound)) continue;
          total += segmentPenetration(&segs[7 + p], &segs[7 + q], tolerance);
        }
  if (withThumb) addThumbPenetration(segs, tolerance, &total);
  return (float)fmax(0.0, 1.0 - total / scale);
}

// Same float operations as makeRoundCone2D and outlineBounds.
static void makeOutline(float ax, float ay, float ra, float bx, float by, float rb,
                        float za, float zb, float mra, float mrb, __global float* o) {
  const float dx = bx - ax, dy = by - ay;
  const float len = sqrt(dx * dx + dy * dy);
  float ex = 1.f, ey = 0.f, sinA = 0.f, cosA = 1.f, deg = 0.f;
  if (len <= fabs(ra - rb) + 1e-4f) {
    deg = 1.f;
    if (rb > ra) { ax = bx; ay = by; ra = rb; }
  } else {
    ex = dx / len;
    ey = dy / len;
    sinA = (ra - rb) / len;
    cosA = sqrt(1.f - sinA * sinA);
  }
  o[0] = ax; o[1] = ay; o[2] = ra; o[3] = bx; o[4] = by; o[5] = rb;
  o[6] = ex; o[7] = ey; o[8] = len; o[9] = sinA; o[10] = cosA; o[11] = deg;
  o[12] = za; o[13] = zb; o[14] = mra; o[15] = mrb;
}

// particles: N x PARTICLE_DOUBLES doubles; views: V x 16 doubles; out: (N x V) x 19 x SEG_FLOATS floats,
// with degenerate = -1 marking a segment not in front of the camera; collision: N floats.
// One work-item per particle: its kinematics serve every view.
__kernel void fk_project(__global const double* particles, __constant double* geometry,
                         __constant double* views, const int numParticles, const int numViews,
                         const double collisionTol, const double collisionScale,
                         __global float* outlines, __global float* collision) {
  const int n = get_global_id(0);
  if (n >= numParticles) return;
  Seg segs[NUM_SEGMENTS];
  handSegments(particles + PARTICLE_DOUBLES * n, geometry, segs);
  collision[n] = collisionCue(segs, collisionTol, collisionScale, geometry[G_THUMB_TRACKED] != 0.0);
  for (int v = 0; v < numViews; ++v) {
    __constant double* w = views + 16 * v;
    const double fx = w[0], fy = w[1], cx = w[2], cy = w[3];
    const double f = 0.5 * (fx + fy);
    const int pv = n * numViews + v;
    for (int i = 0; i < NUM_SEGMENTS; ++i) {
      __global float* o = outlines + ((size_t)pv * NUM_SEGMENTS + i) * SEG_FLOATS;
      double a[3], b[3];
      for (int r = 0; r < 3; ++r) {
        a[r] = w[4 + 3 * r] * segs[i].a[0] + w[5 + 3 * r] * segs[i].a[1] + w[6 + 3 * r] * segs[i].a[2] + w[13 + r];
        b[r] = w[4 + 3 * r] * segs[i].b[0] + w[5 + 3 * r] * segs[i].b[1] + w[6 + 3 * r] * segs[i].b[2] + w[13 + r];
      }
      if (!(a[2] > MIN_DEPTH && b[2] > MIN_DEPTH)) {
        o[11] = -1.f;  // not in front of the camera: not drawn
        continue;
      }
      makeOutline((float)(fx * a[0] / a[2] + cx), (float)(fy * a[1] / a[2] + cy), (float)(f * segs[i].ra / a[2]),
                  (float)(fx * b[0] / b[2] + cx), (float)(fy * b[1] / b[2] + cy), (float)(f * segs[i].rb / b[2]),
                  (float)a[2], (float)b[2], (float)segs[i].ra, (float)segs[i].rb, o);
    }
  }
}
