#include "handtrack/filter/partitioned_resampler.hpp"

#include <algorithm>
#include <cmath>

namespace handtrack {

std::vector<size_t> systematicResample(const std::vector<double>& weights, size_t count,
                                       std::mt19937_64& rng) {
  std::vector<size_t> out;
  out.reserve(count);
  if (weights.empty() || count == 0) return out;
  std::uniform_real_distribution<double> u(0.0, 1.0 / static_cast<double>(count));
  double target = u(rng), cumulative = weights[0];
  size_t i = 0;
  for (size_t k = 0; k < count; ++k) {
    while (cumulative < target && i + 1 < weights.size()) cumulative += weights[++i];
    out.push_back(i);
    target += 1.0 / static_cast<double>(count);
  }
  return out;
}

ResampledSet PartitionedResampler::resample(const ParticleSet& rated, const HandState& mean,
                                            std::mt19937_64& rng) const {
  const size_t n = rated.size();
  ResampledSet out;
  out.set.states.reserve(n);
  out.set.weights.assign(n, n ? 1.0 / static_cast<double>(n) : 0.0);
  const bool sized = !rated.sizes.empty();
  if (mode_ == ResamplingMode::kFactored) {
    for (size_t i : systematicResample(rated.weights, n, rng)) {
      out.set.states.push_back(rated.states[i]);
      if (sized) out.set.sizes.push_back(rated.sizes[i]);
    }
    out.explore.assign(n, Explore::kAll);
    return out;
  }
  const size_t nPose = static_cast<size_t>(std::lround(poseFraction_ * static_cast<double>(n)));
  // Set 1: pose (and size) drawn by weight, fingers at the mean.
  for (size_t i : systematicResample(rated.weights, nPose, rng)) {
    HandState s = mean;
    s.head<kIndexFlex>() = rated.states[i].head<kIndexFlex>();
    out.set.states.push_back(s);
    if (sized) out.set.sizes.push_back(rated.sizes[i]);
  }
  // Set 2: fingers and thumb drawn by weight, pose (and size) at the mean.
  const double meanSize = weightedMeanSize(rated);
  const size_t nFingers = n - nPose;
  std::vector<size_t> drawn = systematicResample(rated.weights, nFingers, rng);
  // The last perFingerShare of them: every other finger (and the thumb) from a draw of its
  // own, shuffled so that the draws pair at random (and the first draw shuffled too, so that
  // both parts are drawn by weight from every rated particle, not from one end of the set).
  const size_t nOwn = static_cast<size_t>(std::lround(perFingerShare_ * static_cast<double>(nFingers)));
  if (nOwn > 0) std::shuffle(drawn.begin(), drawn.end(), rng);
  const int chains = nOwn > 0 ? kNumFingers + 1 : 1;
  std::vector<std::vector<size_t>> own(static_cast<size_t>(chains - 1));
  for (auto& o : own) {
    o = systematicResample(rated.weights, nOwn, rng);
    std::shuffle(o.begin(), o.end(), rng);
  }
  const size_t firstOwn = nFingers - nOwn;
  for (size_t k = 0; k < drawn.size(); ++k) {
    HandState s = rated.states[drawn[k]];
    s.head<kIndexFlex>() = mean.head<kIndexFlex>();
    for (int c = 1; c < chains && k >= firstOwn; ++c) {
      const HandState& from = rated.states[own[static_cast<size_t>(c - 1)][k - firstOwn]];
      if (c < kNumFingers) s.segment<2>(flexIndex(c)) = from.segment<2>(flexIndex(c));
      else s.tail<kNumThumbDof>() = from.tail<kNumThumbDof>();
    }
    out.set.states.push_back(s);
    if (sized) out.set.sizes.push_back(meanSize);
  }
  out.explore.assign(nPose, Explore::kPose);
  out.explore.resize(n, Explore::kHand);
  return out;
}

}  // namespace handtrack
