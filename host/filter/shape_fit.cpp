// The user's hand shape, fitted while tracking (shape_fit.hpp).
#include "handtrack/filter/shape_fit.hpp"

#include <algorithm>
#include <cmath>

namespace handtrack {
namespace {

// Below this spread the gains' noise is taken to be this: a few equal gains are no proof.
constexpr double kMinGainSpread = 0.1;

}  // namespace

void ProbeGains::add(int direction, double gain) {
  const auto d = static_cast<size_t>(direction);
  ++count[d];
  sum[d] += gain;
  squares[d] += gain * gain;
}

double ProbeGains::mean(int direction) const {
  const auto d = static_cast<size_t>(direction);
  return count[d] > 0 ? sum[d] / count[d] : 0.0;
}

double ProbeGains::confidence(int direction) const {
  const auto d = static_cast<size_t>(direction);
  const int n = count[d];
  if (n < kMinProbes) return 0.0;
  const double m = mean(direction);
  const double variance = std::max(0.0, (squares[d] - n * m * m) / (n - 1));
  return m / (std::max(std::sqrt(variance), kMinGainSpread) / std::sqrt(double(n)));
}

double ProbeGains::peak() const {
  if (count[0] < kMinProbes || count[1] < kMinProbes) return 0.0;
  // The parabola through (-1, down), (0, 0), (1, up): a peak only where it curves down.
  const double up = mean(0), down = mean(1);
  const double curvature = 0.5 * (up + down), slope = 0.5 * (up - down);
  if (curvature >= 0.0) return 0.0;
  return std::clamp(-slope / (2.0 * curvature), -0.5, 0.5);
}

}  // namespace handtrack
