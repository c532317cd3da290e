// A pattern search on the likelihood from a state (beyond the paper): the shape fit poses
// each probed hand shape with it (shape_fit.hpp). As a refinement of the reported estimate
// it was 0.04-0.55 mm better on renders of the model and 2.2 mm worse on the real STB frame,
// whose hand is not the model, and left the code (perf/history/).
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
