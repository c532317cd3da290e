// The One Euro filter (Casiez, Roussel, Vogel, CHI 2012): a first-order low-pass whose
// cutoff rises with the signal's speed, so a still hand is smoothed hard (little jitter on
// the robot) while a moving one is followed with little lag.
//
//   cutoff = min_cutoff + beta * |filtered derivative|
//   alpha(fc, dt) = 1 / (1 + tau / dt),  tau = 1 / (2 pi fc)
//   x_hat = x_hat_prev + alpha * (x - x_hat_prev)
// The derivative is itself low-passed at the fixed d_cutoff before it sets the cutoff.
#pragma once
#include <optional>
#include <vector>

namespace handtrack {

struct OneEuroParams {
  double minCutoffHz = 1.0;  // smoothing of a still signal: lower = less jitter, more lag
  double beta = 0.0;         // speed coefficient: higher = less lag when moving
  double dCutoffHz = 1.0;    // cutoff of the derivative estimate
};

// Throws handtrack::Error when a cutoff is not positive or beta is negative.
void validate(const OneEuroParams& p);

class OneEuroFilter {
 public:
  explicit OneEuroFilter(const OneEuroParams& p = {});
  // t in seconds. The first sample (and the first after reset()) passes unchanged. A
  // timestamp that does not advance carries no rate information: the previous output is
  // returned and the sample is ignored.
  double filter(double x, double t);
  void reset();
  const OneEuroParams& params() const { return p_; }

 private:
  struct Previous {
    double x = 0, dx = 0, t = 0;
  };
  OneEuroParams p_;
  std::optional<Previous> prev_;
};

// One independent filter per channel (e.g. per robot joint or state value), all sampled at
// the same timestamps. The channel count is fixed by the first call after construction or
// reset(); a later call with another count throws std::invalid_argument.
class OneEuroVectorFilter {
 public:
  explicit OneEuroVectorFilter(const OneEuroParams& p = {});
  std::vector<double> filter(const std::vector<double>& x, double t);
  void reset();

 private:
  OneEuroParams p_;
  std::vector<OneEuroFilter> channels_;
};

}  // namespace handtrack
