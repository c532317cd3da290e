// Retargeting the 14-DOF estimate onto a robot hand (the paper drives a Gifu Hand III).
// A robot hand is described in YAML (cv::FileStorage), so another hand needs a file, not
// code. Each joint either follows one finger DOF of the state, is held constant (the thumb,
// which our model keeps fixed), or is mechanically coupled to an earlier joint:
//
//   name: gifu_hand3
//   joints:
//     - { name: index_J2, source: index_flex, gain: 1., offset_deg: 0., min_deg: -10., max_deg: 90. }
//     - { name: index_J4, coupled_to: index_J3, coupling_ratio: 1., min_deg: 0., max_deg: 90. }
//     - { name: thumb_J1, source: thumb_fixed, offset_deg: 20., min_deg: 0., max_deg: 90. }
//
// Joint value in degrees: clamp(gain * deg(state[source]) + offset_deg, min_deg, max_deg);
// a coupled joint: clamp(coupling_ratio * (value of coupled_to), min_deg, max_deg).
#pragma once
#include <string>
#include <vector>

#include "handtrack/model/hand_state.hpp"

namespace handtrack {

struct RobotJoint {
  enum class Kind { kState, kFixed, kCoupled };
  std::string name;
  Kind kind = Kind::kState;
  int source = -1;          // state index (kState only)
  double gain = 1.0;        // kState only
  double offsetDeg = 0.0;   // kState and kFixed
  double minDeg = 0.0, maxDeg = 0.0;
  int coupledTo = -1;       // index of an earlier joint (kCoupled only)
  double couplingRatio = 1.0;
};

class RobotHand {
 public:
  // Reads a robot-hand YAML file; throws handtrack::Error naming the file and key.
  static RobotHand load(const std::string& path);
  // Parses YAML text; `source` names it in error messages.
  static RobotHand fromYaml(const std::string& text, const std::string& source);

  const std::string& name() const { return name_; }
  const std::vector<RobotJoint>& joints() const { return joints_; }
  std::vector<std::string> jointNames() const;

  // Joint angles in degrees, in the order of jointNames().
  std::vector<double> anglesDeg(const HandState& s) const;

 private:
  static RobotHand parse(const std::string& text, const std::string& source);
  std::string name_;
  std::vector<RobotJoint> joints_;
};

}  // namespace handtrack
