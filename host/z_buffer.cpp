#include "handtrack/z_buffer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace handtrack {
namespace {

// Segments whose ends come closer than this to the camera plane are not drawn.
constexpr double kMinDepthMm = 1.0;

cv::Rect outlineBounds(const RoundCone2D& c) {
  const float x0 = std::min(c.ax - c.ra, c.bx - c.rb), x1 = std::max(c.ax + c.ra, c.bx + c.rb);
  const float y0 = std::min(c.ay - c.ra, c.by - c.rb), y1 = std::max(c.ay + c.ra, c.by + c.rb);
  const int ix0 = static_cast<int>(std::floor(x0)), iy0 = static_cast<int>(std::floor(y0));
  return {ix0, iy0, static_cast<int>(std::ceil(x1)) - ix0 + 1,
          static_cast<int>(std::ceil(y1)) - iy0 + 1};
}

}  // namespace

ProjectedSegments projectSegments(const Segments& segs, const PinholeView& view) {
  ProjectedSegments out;
  for (size_t i = 0; i < segs.size(); ++i) {
    const Segment& s = segs[i];
    const Eigen::Vector3d a = view.R * s.a + view.t;
    const Eigen::Vector3d b = view.R * s.b + view.t;
    ProjectedSegment& p = out[i];
    p.inFront = a.z() > kMinDepthMm && b.z() > kMinDepthMm;
    if (!p.inFront) continue;
    // A sphere of radius r at depth z projects, to first order, to a circle of f*r/z.
    const double f = 0.5 * (view.fx + view.fy);
    p.shape = makeRoundCone2D(static_cast<float>(view.fx * a.x() / a.z() + view.cx),
                              static_cast<float>(view.fy * a.y() / a.z() + view.cy),
                              static_cast<float>(f * s.ra / a.z()),
                              static_cast<float>(view.fx * b.x() / b.z() + view.cx),
                              static_cast<float>(view.fy * b.y() / b.z() + view.cy),
                              static_cast<float>(f * s.rb / b.z()));
    p.za = static_cast<float>(a.z());
    p.zb = static_cast<float>(b.z());
    p.ra = static_cast<float>(s.ra);
    p.rb = static_cast<float>(s.rb);
  }
  return out;
}

void rasterise(const ProjectedSegments& segs, int width, int height, const ZBufferParams& p,
               ZBuffer& out) {
  const cv::Rect image(0, 0, width, height);
  cv::Rect roi;
  for (const ProjectedSegment& s : segs)
    if (s.inFront) roi |= outlineBounds(s.shape);
  roi &= image;
  out.roi = roi;
  out.label.create(std::max(roi.height, 1), std::max(roi.width, 1));
  out.segment.create(out.label.size());
  out.depth.create(out.label.size());
  out.segment.setTo(kNoSegment);
  out.depth.setTo(std::numeric_limits<float>::infinity());
  if (roi.empty()) {
    out.label.setTo(kNothing);
    return;
  }

  // Depth pass: every segment over its own bounding box, keeping the nearest surface.
  for (size_t i = 0; i < segs.size(); ++i) {
    const ProjectedSegment& s = segs[i];
    if (!s.inFront) continue;
    const RoundCone2D& c = s.shape;
    const float reach = std::max(c.ra, c.rb);
    const cv::Rect box = outlineBounds(c) & roi;
    for (int y = box.y; y < box.y + box.height; ++y) {
      float* depthRow = out.depth.ptr<float>(y - roi.y);
      uint8_t* segRow = out.segment.ptr<uint8_t>(y - roi.y);
      const float fy = static_cast<float>(y) - c.ay;
      for (int x = box.x; x < box.x + box.width; ++x) {
        // Pixel centres sit at integer coordinates (OpenCV convention). Pixels farther from
        // the axis line than the larger radius are outside: skip them before any sqrt.
        const float fx = static_cast<float>(x) - c.ax;
        if (!c.degenerate && std::fabs(fx * c.ey - fy * c.ex) > reach) continue;
        float t = 0.f;
        const float d = roundConeDistance2D(c, static_cast<float>(x), static_cast<float>(y), t);
        if (d > 0.f) continue;
        // Axis depth minus the bulge of the surface toward the camera at this pixel.
        const float rPix = c.ra + t * (c.rb - c.ra);
        const float rMm = s.ra + t * (s.rb - s.ra);
        const float inside = rPix > 0.f ? std::min(-d / rPix, 1.f) : 0.f;
        const float z = s.za + t * (s.zb - s.za) - rMm * std::sqrt(inside * (2.f - inside));
        if (z < depthRow[x - roi.x]) {
          depthRow[x - roi.x] = z;
          segRow[x - roi.x] = static_cast<uint8_t>(i);
        }
      }
    }
  }

  // Label pass: covered pixels are area, or edge on a silhouette or occluding contour.
  // Neighbours outside the image do not make an edge (the hand just leaves the view);
  // neighbours outside roi but inside the image are uncovered, so they do.
  const int w = roi.width, h = roi.height;
  auto differs = [&](int nx, int ny, float z) {
    if (nx + roi.x < 0 || ny + roi.y < 0 || nx + roi.x >= width || ny + roi.y >= height) return false;
    if (nx < 0 || ny < 0 || nx >= w || ny >= h) return true;
    return std::fabs(out.depth(ny, nx) - z) > p.edgeDepthGapMm;  // also true for +inf
  };
  for (int y = 0; y < h; ++y) {
    uint8_t* labelRow = out.label.ptr<uint8_t>(y);
    const uint8_t* segRow = out.segment.ptr<uint8_t>(y);
    const float* depthRow = out.depth.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      if (segRow[x] == kNoSegment) {
        labelRow[x] = kNothing;
        continue;
      }
      const float z = depthRow[x];
      const bool edge = differs(x - 1, y, z) || differs(x + 1, y, z) || differs(x, y - 1, z) ||
                        differs(x, y + 1, z);
      labelRow[x] = edge ? kEdge : kArea;
    }
  }
}

}  // namespace handtrack
