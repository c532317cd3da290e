// Motion scripts for synthetic sequences: the state of the hand in every frame.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "handtrack/model/hand_model.hpp"

namespace handtrack {

struct MotionFrame {
  HandState state;
  std::string phase;  // "hold" / "change" for `transitions`, empty otherwise
  int fromPosture = 0, toPosture = 0;
};

// The five postures of the `transitions` motion (1-based as in the paper's Table I):
// 1 open hand, 2 fist, 3 pointing index, 4 V sign, 5 half-closed hand.
inline constexpr int kNumPostures = 5;
// Where the hand stands during `transitions`: upright, 45 cm away, turned a little so that
// flexion is seen partly from the side.
HandState transitionsPose();
HandState posture(const HandModel& model, int number, const HandState& globalPose);

// `transitions`: the paper's experiment (V.A). An initial hold of posture 1, then every
// ordered pair of postures once (an Eulerian circuit of the complete graph on five postures,
// so each change starts where the last ended), each a smooth change followed by a hold.
// `sweep`: all DOF (the thumb's too, unless fixed) moving smoothly over most of their ranges, with slow global rotation
// and translation (wrist 380-560 mm away).
std::vector<MotionFrame> makeMotion(const std::string& name, const HandModel& model, int frames,
                                    uint64_t seed);

// The names makeMotion accepts.
std::vector<std::string> motionNames();

}  // namespace handtrack
