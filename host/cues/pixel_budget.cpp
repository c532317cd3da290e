#include "handtrack/cues/pixel_budget.hpp"

#include <algorithm>
#include <cmath>

namespace handtrack {
namespace {

// Keypoints lie on the segments' axes: the box grows by this share of its sides (plus a
// fixed few pixels) so that it holds the fingers' width as well.
constexpr double kBoxPadShare = 0.15;
constexpr double kBoxPadPx = 4.0;

}  // namespace

int maxBudgetStep(const PixelBudget& b, cv::Size processing, cv::Size frame) {
  int k = std::max(1, static_cast<int>(std::floor(b.maxScale * kBudgetSteps + 1e-9)));
  while (k > 1) {
    const cv::Size s = sizeAtStep(processing, k);
    if (s.width <= frame.width && s.height <= frame.height) break;
    --k;
  }
  return k;
}

int budgetStep(const PixelBudget& b, double boxPixels, int previousStep, int maxStep) {
  if (b.handPixels <= 0) return kBudgetSteps;
  const int hi = std::max(1, maxStep);
  const int lo = std::clamp(static_cast<int>(std::ceil(b.minScale * kBudgetSteps - 1e-9)), 1, hi);
  if (!(boxPixels > 0)) return hi;
  // Pixels grow with the square of the scale.
  const double ideal = kBudgetSteps * std::sqrt(b.handPixels / boxPixels);
  if (previousStep > 0 && std::abs(ideal - (previousStep + 0.5)) < 1.5)
    return std::clamp(previousStep, lo, hi);
  return std::clamp(static_cast<int>(std::floor(ideal)), lo, hi);
}

int searchStep(const PixelBudget& b) {
  return std::clamp(static_cast<int>(std::lround(b.searchScale * kBudgetSteps)), 1, kBudgetSteps);
}

cv::Size sizeAtStep(cv::Size processing, int step) {
  step = std::max(step, 1);
  return {std::max(1, (processing.width * step + kBudgetSteps / 2) / kBudgetSteps),
          std::max(1, (processing.height * step + kBudgetSteps / 2) / kBudgetSteps)};
}

double handBoxPixels(const StereoCamera& camera, const Keypoints& keypoints, cv::Size processing) {
  const std::vector<Eigen::Vector3d> points(keypoints.begin(), keypoints.end());
  const cv::Size full = camera.imageSize();
  const double sx = static_cast<double>(processing.width) / full.width;
  const double sy = static_cast<double>(processing.height) / full.height;
  double most = 0;
  for (int view : {kLeft, kRight}) {
    const std::vector<cv::Point2d> p = camera.project(view, points);
    double x0 = 1e18, x1 = -1e18, y0 = 1e18, y1 = -1e18;
    for (const cv::Point2d& q : p) {
      x0 = std::min(x0, q.x), x1 = std::max(x1, q.x);
      y0 = std::min(y0, q.y), y1 = std::max(y1, q.y);
    }
    const double w = (x1 - x0) * sx, h = (y1 - y0) * sy;
    most = std::max(most, (w * (1 + 2 * kBoxPadShare) + 2 * kBoxPadPx) *
                              (h * (1 + 2 * kBoxPadShare) + 2 * kBoxPadPx));
  }
  return most;
}

}  // namespace handtrack
