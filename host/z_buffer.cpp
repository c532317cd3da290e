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
  out.label.setTo(kNothing);
  out.segment.setTo(kNoSegment);
  out.depth.setTo(std::numeric_limits<float>::infinity());
  if (roi.empty()) return;

  // Depth pass: every segment over its own bounding box, keeping the nearest surface.
  for (size_t i = 0; i < segs.size(); ++i) {
    const ProjectedSegment& s = segs[i];
    if (!s.inFront) continue;
    const cv::Rect box = outlineBounds(s.shape) & roi;
    for (int y = box.y; y < box.y + box.height; ++y) {
      for (int x = box.x; x < box.x + box.width; ++x) {
        float t = 0.f;
        // Pixel centres sit at integer coordinates (OpenCV convention).
        const float d = roundConeDistance2D(s.shape, static_cast<float>(x), static_cast<float>(y), t);
        if (d > 0.f) continue;
        // Axis depth minus the bulge of the surface toward the camera at this pixel.
        const float rPix = s.shape.ra + t * (s.shape.rb - s.shape.ra);
        const float rMm = s.ra + t * (s.rb - s.ra);
        const float inside = rPix > 0.f ? std::fmin(-d / rPix, 1.f) : 0.f;
        const float bulge = rMm * std::sqrt(inside * (2.f - inside));
        const float z = s.za + t * (s.zb - s.za) - bulge;
        float& zb = out.depth(y - roi.y, x - roi.x);
        if (z < zb) {
          zb = z;
          out.segment(y - roi.y, x - roi.x) = static_cast<uint8_t>(i);
        }
      }
    }
  }

  // Label pass: covered pixels are area, or edge on a silhouette or occluding contour.
  const int w = roi.width, h = roi.height;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (out.segment(y, x) == kNoSegment) continue;
      const float z = out.depth(y, x);
      bool edge = false;
      const int nx[4] = {x - 1, x + 1, x, x};
      const int ny[4] = {y, y, y - 1, y + 1};
      for (int k = 0; k < 4 && !edge; ++k) {
        const int gx = nx[k] + roi.x, gy = ny[k] + roi.y;
        if (gx < 0 || gy < 0 || gx >= width || gy >= height) continue;  // image border: no edge
        if (nx[k] < 0 || ny[k] < 0 || nx[k] >= w || ny[k] >= h) { edge = true; continue; }
        const float zn = out.depth(ny[k], nx[k]);
        edge = std::fabs(zn - z) > p.edgeDepthGapMm;  // also true when zn is +inf
      }
      out.label(y, x) = edge ? kEdge : kArea;
    }
  }
}

}  // namespace handtrack
