#include "handtrack/cues/wrist_cut.hpp"

#include <algorithm>
#include <cmath>

#include "handtrack/rating/z_buffer.hpp"

namespace handtrack {

std::optional<WristLine> wristLine(const PinholeView& view, const Segments& segs,
                                   const WristCutParams& p) {
  if (!(p.marginMm > 0)) return std::nullopt;
  const ProjectedSegments ps = projectSegments(segs, view);
  Eigen::Vector2d base(0, 0), knuckles(0, 0);
  Eigen::Vector3d base3(0, 0, 0), knuckles3(0, 0, 0);
  for (int i = 0; i < kNumPalmSegments; ++i) {
    const ProjectedSegment& s = ps[static_cast<size_t>(i)];
    if (!s.inFront) return std::nullopt;
    base += Eigen::Vector2d(s.shape.ax, s.shape.ay) / kNumPalmSegments;
    knuckles += Eigen::Vector2d(s.shape.bx, s.shape.by) / kNumPalmSegments;
    base3 += segs[static_cast<size_t>(i)].a / kNumPalmSegments;
    knuckles3 += segs[static_cast<size_t>(i)].b / kNumPalmSegments;
  }
  // The palm's image length against the length it would have seen square-on at its depth.
  const Eigen::Vector2d axis = base - knuckles;  // toward the forearm
  const double depth = (view.R * base3 + view.t).z();
  const double squareOn = view.fx * (base3 - knuckles3).norm() / depth;
  if (!(axis.norm() >= p.minForeshortening * squareOn) || !(axis.norm() > 0)) return std::nullopt;
  const Eigen::Vector2d n = axis.normalized();
  // The line just past the farthest point of the palm cones' wrist-end circles.
  double reach = -1e30;
  for (int i = 0; i < kNumPalmSegments; ++i) {
    const RoundCone2D& c = ps[static_cast<size_t>(i)].shape;
    reach = std::max(reach, (Eigen::Vector2d(c.ax, c.ay) - base).dot(n) + c.ra);
  }
  const Eigen::Vector2d at = base + n * (reach + view.fx * p.marginMm / depth);
  return WristLine{at.x(), at.y(), n.x(), n.y(), view.fx / depth, view.fx * p.neutralMm / depth};
}

double skinRunBeyondMm(const ViewCues& v, const WristLine& line, double halfWidthMm) {
  if (!(line.pxPerMm > 0)) return 0.0;
  constexpr int kSamples = 4;  // either side of the centre
  const Eigen::Vector2d n(line.nx, line.ny), across(-line.ny, line.nx);
  const double half = halfWidthMm * line.pxPerMm, stepPx = 1.0;
  Eigen::Vector2d centre(line.x, line.y);
  double run = 0.0;
  for (;;) {
    centre += n * stepPx;
    int skin = 0, inside = 0;
    double offset = 0.0;
    for (int j = -kSamples; j <= kSamples; ++j) {
      const double o = half * j / kSamples;
      const Eigen::Vector2d q = centre + across * o;
      const int x = static_cast<int>(std::lround(q.x())), y = static_cast<int>(std::lround(q.y()));
      if (x < 0 || y < 0 || x >= v.skin.cols || y >= v.skin.rows) continue;
      ++inside;
      if (v.skin(y, x)) {
        ++skin;
        offset += o;
      }
    }
    if (inside <= kSamples || 2 * skin < 2 * kSamples + 1) break;  // off the image, or no arm
    centre += across * (offset / skin);
    run += stepPx;
  }
  return run / line.pxPerMm;
}

namespace {

// Calls f(x, y, d) for the pixels of `v` whose signed distance d from the line (pixels,
// positive toward the forearm) exceeds `from`.
template <typename F>
void forEachPast(const cv::Mat& v, const WristLine& line, double from, F f) {
  const int w = v.cols, h = v.rows;
  for (int y = 0; y < h; ++y) {
    // Along a row the signed distance is linear in x: find where it passes `from`.
    const double base = (y - line.y) * line.ny - line.x * line.nx;  // at x = 0
    int lo = 0, hi = w;  // pixels [lo, hi) are past it
    if (line.nx > 1e-12) lo = std::clamp(static_cast<int>(std::floor((from - base) / line.nx)) + 1, 0, w);
    else if (line.nx < -1e-12) hi = std::clamp(static_cast<int>(std::ceil((from - base) / line.nx)), 0, w);
    else if (base <= from) continue;
    for (int x = lo; x < hi; ++x) {
      const double d = base + x * line.nx;
      if (d > from) f(x, y, d);  // rounding at the line's ends
    }
  }
}

}  // namespace

ViewCues cutAtWrist(const ViewCues& in, const WristLine& line) {
  ViewCues out = in;
  out.skin = in.skin.clone();
  out.edge = in.edge.clone();
  forEachPast(out.skin, line, 0.0, [&](int x, int y, double) {
    out.skin(y, x) = 0;
    out.edge(y, x) = 0;
  });
  out.skinPixels = cv::countNonZero(out.skin);
  return out;
}

ViewCues thinNeutralBand(const ViewCues& cut, const WristLine& line) {
  ViewCues out = cut;
  out.skin = cut.skin.clone();
  // Every other pixel of each row, so the band is half skin on whatever rows are rated.
  forEachPast(out.skin, line, -line.neutralPx, [&](int x, int y, double d) {
    if (d <= 0 && ((x + y) & 1)) out.skin(y, x) = 0;
  });
  out.skinPixels = cv::countNonZero(out.skin);
  return out;
}

}  // namespace handtrack
