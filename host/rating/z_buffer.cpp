#include "handtrack/rating/z_buffer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "handtrack/common/errors.hpp"

#include "z_buffer_rows.hpp"

namespace handtrack {
namespace {

// Segments whose ends come closer than this to the camera plane are not drawn.
constexpr double kMinDepthMm = 1.0;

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

uint32_t surfaceDepthResidual(const ProjectedSegment& s, int x, int y, float measured, float capMm,
                              int height) {
  const rows::HtShape h = rows::shapeOf(s, height);
  return rows::ht_depth_residual(&h, x, y, measured, capMm);
}

int rowShift(const ZBufferParams& p) {
  switch (p.rowStep) {
    case 1: return 0;
    case 2: return 1;
    case 4: return 2;
    default:
      throw Error("rating row step " + std::to_string(p.rowStep) + " is not 1, 2 or 4");
  }
}

void rasterise(const ProjectedSegments& segs, int width, int height, const ZBufferParams& p,
               ZBuffer& out) {
  rows::HtShape shapes[kNumSegments];
  for (int i = 0; i < kNumSegments; ++i) shapes[i] = rows::shapeOf(segs[i], height);
  int order[kNumSegments];
  const int n = rows::ht_draw_order(shapes, order);
  unsigned int mask[kNumSegments];
  rows::ht_edge_masks(shapes, p.edgeDepthGapMm, mask);

  // roi: the bounding box of every drawn pixel.
  int x0 = width, y0 = height, x1 = -1, y1 = -1;
  for (int k = 0; k < n; ++k) {
    const rows::HtShape& s = shapes[order[k]];
    for (int y = s.y0; y <= s.y1; ++y) {
      int l = 0, r = 0;
      if (!rows::ht_row_span(&s, y, width, &l, &r)) continue;
      x0 = std::min(x0, l); x1 = std::max(x1, r);
      y0 = std::min(y0, y); y1 = std::max(y1, y);
    }
  }
  const cv::Rect roi = x1 < 0 ? cv::Rect() : cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
  out.roi = roi;
  out.label.create(std::max(roi.height, 1), std::max(roi.width, 1));
  out.segment.create(out.label.size());
  out.depth.create(out.label.size());
  out.label.setTo(kNothing);
  out.segment.setTo(kNoSegment);
  out.depth.setTo(std::numeric_limits<float>::infinity());
  if (roi.empty()) return;

  // Painter's pass: far to near, every pixel of a segment's span overwritten.
  for (int k = 0; k < n; ++k) {
    const int i = order[k];
    const rows::HtShape& s = shapes[i];
    for (int y = s.y0; y <= s.y1; ++y) {
      int l = 0, r = 0;
      if (!rows::ht_row_span(&s, y, width, &l, &r)) continue;
      for (int x = l; x <= r; ++x) {
        out.segment(y - roi.y, x - roi.x) = static_cast<uint8_t>(i);
        out.depth(y - roi.y, x - roi.x) = s.zc;
      }
    }
  }

  // Label pass: a drawn pixel is an edge where a neighbour inside the image is undrawn
  // (outside roi counts as undrawn) or belongs to a segment that makes a contour with it.
  auto owner = [&](int gx, int gy) -> int {
    if (!roi.contains({gx, gy})) return kNoSegment;
    return out.segment(gy - roi.y, gx - roi.x);
  };
  const int step = 1 << rowShift(p);
  for (int y = 0; y < roi.height; ++y) {
    if ((y + roi.y) % step != 0) continue;  // not a lattice row: not rated
    for (int x = 0; x < roi.width; ++x) {
      const int c = out.segment(y, x);
      if (c == kNoSegment) continue;
      const int gx = x + roi.x, gy = y + roi.y;
      bool edge = false;
      const int nx[4] = {gx - 1, gx + 1, gx, gx}, ny[4] = {gy, gy, gy - step, gy + step};
      for (int k = 0; k < 4; ++k) {
        if (nx[k] < 0 || ny[k] < 0 || nx[k] >= width || ny[k] >= height) continue;
        edge = edge || rows::ht_edge_between(mask, c, owner(nx[k], ny[k]));
      }
      out.label(y, x) = edge ? kEdge : kArea;
    }
  }
}

}  // namespace handtrack
