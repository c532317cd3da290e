#include "handtrack/output/one_euro_filter.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "handtrack/common/errors.hpp"

namespace handtrack {
namespace {

// Smoothing factor of an exponential low-pass with cutoff fc sampled after dt seconds.
double alpha(double cutoffHz, double dt) {
  const double tau = 1.0 / (2.0 * std::numbers::pi * cutoffHz);
  return 1.0 / (1.0 + tau / dt);
}

double lowPass(double prev, double x, double a) { return prev + a * (x - prev); }

}  // namespace

void validate(const OneEuroParams& p) {
  if (!(p.minCutoffHz > 0) || !std::isfinite(p.minCutoffHz))
    throw Error("one euro filter: min_cutoff must be a positive frequency in Hz (got " +
                std::to_string(p.minCutoffHz) + ")");
  if (!(p.beta >= 0) || !std::isfinite(p.beta))
    throw Error("one euro filter: beta must be zero or positive (got " +
                std::to_string(p.beta) + ")");
  if (!(p.dCutoffHz > 0) || !std::isfinite(p.dCutoffHz))
    throw Error("one euro filter: d_cutoff must be a positive frequency in Hz (got " +
                std::to_string(p.dCutoffHz) + ")");
}

OneEuroFilter::OneEuroFilter(const OneEuroParams& p) : p_(p) { validate(p_); }

void OneEuroFilter::reset() { prev_.reset(); }

double OneEuroFilter::filter(double x, double t) {
  if (!prev_) {
    prev_ = Previous{x, 0.0, t};
    return x;
  }
  const double dt = t - prev_->t;
  if (!(dt > 0)) return prev_->x;
  // The speed is measured against the previous *filtered* value, then smoothed itself,
  // so jitter does not open the cutoff.
  const double dx = lowPass(prev_->dx, (x - prev_->x) / dt, alpha(p_.dCutoffHz, dt));
  const double cutoff = p_.minCutoffHz + p_.beta * std::fabs(dx);
  const double y = lowPass(prev_->x, x, alpha(cutoff, dt));
  prev_ = Previous{y, dx, t};
  return y;
}

OneEuroVectorFilter::OneEuroVectorFilter(const OneEuroParams& p) : p_(p) { validate(p_); }

void OneEuroVectorFilter::reset() { channels_.clear(); }

std::vector<double> OneEuroVectorFilter::filter(const std::vector<double>& x, double t) {
  if (channels_.empty()) channels_.assign(x.size(), OneEuroFilter(p_));
  if (x.size() != channels_.size())
    throw std::invalid_argument("OneEuroVectorFilter: " + std::to_string(x.size()) +
                                " channels given, " + std::to_string(channels_.size()) +
                                " expected");
  std::vector<double> y(x.size());
  for (size_t i = 0; i < x.size(); ++i) y[i] = channels_[i].filter(x[i], t);
  return y;
}

}  // namespace handtrack
