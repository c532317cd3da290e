// The configuration vector s_n of the paper (IV.B) in the fixed order of DESIGN.md: its 14
// DOF, then the three thumb DOF this project adds (held at their rest values when the thumb
// is fixed, as in the paper's model; the output then names only the first 14).
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string_view>

namespace handtrack {

inline constexpr int kStateDim = 17;
inline constexpr int kPaperStateDim = 14;  // the paper's model: the thumb fixed
inline constexpr int kNumFingers = 4;  // index, middle, ring, little (the thumb apart)
inline constexpr int kNumKeypoints = 21;

// Indices into the state vector. Units: mm for t*, rad for the rest.
enum StateIndex : int {
  kTx = 0, kTy, kTz,  // wrist position in the left camera frame
  kRx, kRy, kRz,      // hand orientation, rotation vector
  kIndexFlex, kIndexAbd, kMiddleFlex, kMiddleAbd,
  kRingFlex, kRingAbd, kLittleFlex, kLittleAbd,
  // Thumb: CMC palmar abduction (away from the palm), CMC flexion (across the palm, toward
  // the little finger), MCP flexion (the IP joint follows it by the hand file's ratio).
  kThumbCmcAbd, kThumbCmcFlex, kThumbMcpFlex,
};
inline constexpr int kNumThumbDof = 3;

using HandState = Eigen::Matrix<double, kStateDim, 1>;
using Keypoints = std::array<Eigen::Vector3d, kNumKeypoints>;

// All 21 at the origin. `Keypoints k{}` is not: Eigen's vectors are left uninitialised by
// their default constructor, value-initialisation included.
inline Keypoints zeroKeypoints() {
  Keypoints k;
  k.fill(Eigen::Vector3d::Zero());
  return k;
}

// Flexion / abduction index of finger f (0 = index ... 3 = little).
constexpr int flexIndex(int finger) { return kIndexFlex + 2 * finger; }
constexpr int abdIndex(int finger) { return kIndexAbd + 2 * finger; }

// The hand's orientation (its rotation vector rx, ry, rz) as a rotation, and set from one.
Eigen::Quaterniond handRotation(const HandState& s);
void setHandRotation(HandState& s, const Eigen::Quaterniond& q);

// "tx", "ty", ..., "little_abd": the JSON keys of the state object.
std::string_view stateName(int i);
std::optional<int> stateIndexOf(std::string_view name);

// Per-DOF lower and upper bounds; the filter clamps every prediction into them.
struct JointLimits {
  HandState lo;
  HandState hi;
  HandState clamp(const HandState& s) const { return s.cwiseMax(lo).cwiseMin(hi); }
};

}  // namespace handtrack
