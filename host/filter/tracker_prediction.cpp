// The tracker's prediction (the particle filter's diffusion, paper II.C, and beyond it): each
// particle diffused over what its set explores, the tracked thumb drawn toward rest, the jumps
// of a finger, the thumb or the whole hand, and the last frame's motion carried on.
#include <random>

#include "handtrack/filter/tracker.hpp"

namespace handtrack {
namespace {

// DOF k at share q in [0, 1] of its range.
double atShare(const JointLimits& lim, int k, double q) { return lim.lo[k] + q * (lim.hi[k] - lim.lo[k]); }

// The thumb's DOF moved toward its rest angles, keeping `keep` of their way from them (0: at
// rest).
void thumbTowardRest(HandState& s, const std::array<double, kNumThumbDof>& rest, double keep) {
  for (int d = 0; d < kNumThumbDof; ++d) {
    const double r = rest[static_cast<size_t>(d)];
    s[kThumbCmcAbd + d] = r + keep * (s[kThumbCmcAbd + d] - r);
  }
}

}  // namespace

// One particle's prediction: the tracked thumb drawn back toward rest, diffusion of what its
// set explores, then the jumps of a finger (or the thumb) or of the whole hand.
void Tracker::predictParticle(size_t i, const HandState& sigma) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const JointLimits& lim = model_.limits();
  HandState& s = set_.states[i];
  const Explore what = explore_[i];
  if (model_.tracksThumb() && !thumbHeld_ && what != Explore::kPose) {
    // The thumb drifts back toward rest unless the images hold it away: in front of the palm
    // it changes the silhouette little, and a free random walk there ends up explaining the
    // fingers' pixels.
    thumbTowardRest(s, model_.geometry().thumb.rest, 1.0 - config_.filter.thumbReturn);
  }
  diffuse(s, sigma, what, lim, rng_);
  if (what == Explore::kPose) return;
  // A share whose thumb is redrawn anywhere in its range, all three DOF at once: a thumb that
  // swings across the palm in a few frames (CMC flexion) is otherwise followed by bending its
  // MCP instead, a pose that fits nearly as well and that diffusion alone does not leave.
  if (model_.tracksThumb() && !thumbHeld_ && thumbJumps_ && config_.filter.thumbJumpFraction > 0 &&
      what == Explore::kHand && u(rng_) < config_.filter.thumbJumpFraction)
    for (int d = kThumbCmcAbd; d < kThumbCmcAbd + kNumThumbDof; ++d) s[d] = atShare(lim, d, u(rng_));
  const double jump = u(rng_);
  // Searching all DOF (while a hand is found), the tracked thumb is a fifth chain.
  const bool withThumb = what == Explore::kAll && model_.tracksThumb() && !thumbHeld_;
  const int chains = kNumFingers + (withThumb ? 1 : 0);
  if (jump < config_.filter.fingerJumpFraction) {
    // One finger's flexion (or the thumb's MCP) anywhere in its range.
    const int k = static_cast<int>(u(rng_) * chains) % chains;
    const int f = k < kNumFingers ? flexIndex(k) : kThumbMcpFlex;
    s[f] = atShare(lim, f, u(rng_));
  } else if (jump < config_.filter.fingerJumpFraction + config_.filter.handJumpFraction) {
    // All four fingers (and the thumb's MCP) to one share of their ranges: a hand closing or
    // opening at once.
    const double q = u(rng_);
    for (int f = 0; f < kNumFingers; ++f) s[flexIndex(f)] = atShare(lim, flexIndex(f), q);
    if (withThumb) s[kThumbMcpFlex] = atShare(lim, kThumbMcpFlex, q);
  }
}

void Tracker::predict() {
  if (!hasMotion_ || config_.filter.velocityFraction <= 0.0) return;
  const HandState motion = lastEstimate_ - previousEstimate_;
  // Every k-th particle, so that the share holds in each part of the set whatever its order.
  const double share = config_.filter.velocityFraction;
  double due = 0.0;
  for (size_t i = 0; i < set_.size(); ++i) {
    due += share;
    if (due < 1.0) continue;
    due -= 1.0;
    set_.states[i] = model_.limits().clamp(set_.states[i] + motion);
  }
}

}  // namespace handtrack
