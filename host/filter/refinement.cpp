#include "handtrack/filter/refinement.hpp"

namespace handtrack {
namespace {

// Rates `states` at one size; returns their cue mixes.
std::vector<float> mixesOf(const std::vector<HandState>& states, RatingBackend& backend,
                           const std::vector<const ViewCues*>& views, std::optional<double> size,
                           int& ratings) {
  std::vector<ParticleRating> out;
  backend.rate(states, views, out, size ? std::vector<double>(states.size(), *size) : std::vector<double>{});
  ratings += static_cast<int>(states.size());
  std::vector<float> mixes;
  mixes.reserve(out.size());
  for (const ParticleRating& r : out) mixes.push_back(r.mix);
  return mixes;
}

}  // namespace

RefinedEstimate refineEstimate(const HandState& start, const HandState& step, int rounds,
                               const JointLimits& limits, RatingBackend& backend,
                               const std::vector<const ViewCues*>& views, std::optional<double> size) {
  RefinedEstimate best;
  best.state = limits.clamp(start);
  best.mix = mixesOf({best.state}, backend, views, size, best.ratings)[0];
  HandState h = step;
  for (int round = 0; round < rounds; ++round) {
    // Every searched DOF a step up and a step down (where the limits leave room).
    std::vector<HandState> tried;
    std::vector<int> dofOf;
    for (int d = 0; d < kStateDim; ++d) {
      if (h[d] <= 0) continue;
      for (const double sign : {1.0, -1.0}) {
        HandState y = best.state;
        y[d] = std::clamp(y[d] + sign * h[d], limits.lo[d], limits.hi[d]);
        if (y[d] == best.state[d]) continue;
        tried.push_back(y);
        dofOf.push_back(d);
      }
    }
    if (tried.empty()) break;
    const std::vector<float> mixes = mixesOf(tried, backend, views, size, best.ratings);
    // Each DOF's gaining step, and the best single one (ties: the first tried).
    HandState together = best.state;
    std::vector<float> gain(kStateDim, 0.f);
    size_t single = 0;
    for (size_t j = 0; j < tried.size(); ++j) {
      const auto d = static_cast<size_t>(dofOf[j]);
      if (mixes[j] - best.mix > gain[d]) {
        gain[d] = mixes[j] - best.mix;
        together[dofOf[j]] = tried[j][dofOf[j]];
      }
      if (mixes[j] > mixes[single]) single = j;
    }
    if (mixes[single] <= best.mix) {
      h *= 0.5;  // the optimum is nearer than a step
      continue;
    }
    // The gaining steps of different DOF mostly add up; where they interfere (a finger and
    // the hand's turn explaining the same pixels) the best single one is kept.
    const float togetherMix = mixesOf({together}, backend, views, size, best.ratings)[0];
    if (togetherMix > mixes[single]) {
      best.state = together;
      best.mix = togetherMix;
    } else {
      best.state = tried[single];
      best.mix = mixes[single];
    }
  }
  return best;
}

}  // namespace handtrack
