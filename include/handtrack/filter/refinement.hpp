// Refinement of the estimate (beyond the paper). The weighted mean of eq. 6 averages the
// particles' errors, and with one filter iteration a frame the set stops short of the
// likelihood's optimum nearby: on rendered frames the truth out-rates the estimate
// (perf/RESULTS.md). A pattern search from the mean, on the same likelihood and with the
// tracker's rating backend, moves to that optimum. That helps only where the optimum is
// the hand, as on hands rendered from the model; on a real hand it was not (off by default).
// Each round tries every searched DOF a step up and a step down, then all the gaining steps
// at once, and moves to the better of that and the best single step; a round where no step
// gains halves the steps. No random choice: the same input gives the same result.
#pragma once
#include <optional>
#include <vector>

#include "handtrack/model/hand_state.hpp"
#include "handtrack/rating/rating_backend.hpp"

namespace handtrack {

struct RefinedEstimate {
  HandState state = HandState::Zero();
  float mix = 0.f;   // its cue mix (eq. 5's weighted sum) in the views
  int ratings = 0;   // particle ratings spent
};

// Searches from `start` for `rounds` rounds. `step` is each DOF's first step (0: not
// searched); every state tried is clamped into `limits`. `size`: the hand's size factor,
// as RatingBackend::rate takes it (none: the model's). The result never rates below start.
RefinedEstimate refineEstimate(const HandState& start, const HandState& step, int rounds,
                               const JointLimits& limits, RatingBackend& backend,
                               const std::vector<const ViewCues*>& views,
                               std::optional<double> size = std::nullopt);

}  // namespace handtrack
