// The 3D hand model of the paper (IV.B, Fig. 2): a right (or mirrored left) hand made only of
// truncated cones: the paper's 14 DOF and three of the thumb (hand_state.hpp), the thumb held
// at rest when it is fixed as in the paper. Geometry, rest angles and joint limits come from
// a YAML file.
//
// Hand frame (right hand): origin at the wrist, fingers along -y, thumb toward +x, palm
// facing -z. With a zero rotation vector the hand frame is the camera frame, so the default
// hand stands upright with its palm toward the camera. A left hand is the mirror image
// (x -> -x) of the right one; positive abduction always moves a finger toward the thumb and
// positive flexion always curls it toward the palm.
#pragma once
#include <Eigen/Core>
#include <array>
#include <string>

#include "handtrack/model/hand_state.hpp"

namespace handtrack {

enum class HandSide { kRight, kLeft };

// Which body a segment belongs to: 0 palm, 1 thumb, 2..5 index..little.
inline constexpr int kPartPalm = 0;
inline constexpr int kPartThumb = 1;
constexpr int fingerPart(int finger) { return 2 + finger; }

// One truncated cone in the camera frame: axis a -> b, radius ra at a, rb at b (mm).
struct Segment {
  Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::Zero();
  double ra = 0, rb = 0;
  int part = 0;
};

// 4 palm cones (wrist to each finger's MCP), 3 thumb, 3 per finger.
inline constexpr int kNumPalmSegments = 4;  // the first four of Segments
inline constexpr int kNumSegments = kNumPalmSegments + 3 + 3 * kNumFingers;
using Segments = std::array<Segment, kNumSegments>;
// Index of finger f's segment k (0 proximal, 1 middle, 2 distal) in Segments.
constexpr int fingerSegment(int finger, int k) { return 7 + 3 * finger + k; }

struct FingerGeometry {
  Eigen::Vector3d mcp = Eigen::Vector3d::Zero();             // MCP joint, hand frame, mm
  Eigen::Vector3d palmBase = Eigen::Vector3d::Zero();        // start of its palm cone
  std::array<double, 2> palmRadii{};                         // palm cone radius at base, MCP
  double splay = 0;                     // rad: straight finger's angle in the palm plane
  std::array<double, 3> lengths{};      // proximal, middle, distal phalanx, mm
  std::array<double, 4> radii{};        // at MCP, PIP, DIP, tip, mm
  double flexLo = 0, flexHi = 0, abdLo = 0, abdHi = 0;  // joint limits, rad
  double restFlex = 0;                  // flexion of the relaxed open hand
};

// The thumb: a chain CMC -> MCP -> IP -> tip whose posture at zero thumb angles is `points`.
// CMC abduction turns the whole chain about the palm-plane axis perpendicular to the
// metacarpal (the tip leaves the palm, -z); CMC flexion turns it about the palm's normal (the
// tip crosses toward the little finger, -x); MCP flexion bends the two phalanges toward
// `flexToward`, and the IP joint bends ipRatio times as far.
struct ThumbGeometry {
  std::array<Eigen::Vector3d, 4> points{};  // CMC, MCP, IP, tip in the hand frame
  std::array<double, 4> radii{};
  bool tracked = true;  // false: held at `rest`, the paper's fixed thumb (14 DOF)
  std::array<double, kNumThumbDof> rest{};  // cmc_abd, cmc_flex, mcp_flex of the relaxed thumb
  std::array<double, kNumThumbDof> lo{-0.35, -0.5, -0.2}, hi{0.7, 0.8, 1.1};  // rad
  double ipRatio = 1.1;
  Eigen::Vector3d flexToward{-1.0, 0.0, 0.3};  // hand frame, any length
};

// Unit rotation axes of the thumb's joints in the hand frame, derived from ThumbGeometry.
struct ThumbAxes {
  Eigen::Vector3d cmcAbd = Eigen::Vector3d::Zero(), cmcFlex = Eigen::Vector3d::Zero(),
                  mcpFlex = Eigen::Vector3d::Zero();
};

// A hand's proportions as factors of a hand file's (HandModel::withShape): people's fingers,
// thumbs and palms differ by about 10 % against each other, beyond the overall size.
struct HandShape {
  double fingerLength = 1.0;  // every phalanx of the four fingers
  double palmWidth = 1.0;     // the knuckles, palm cones and thumb base across the palm
  double palmLength = 1.0;    // the knuckles and thumb base along it, from the wrist
  double thumbLength = 1.0;   // the thumb's metacarpal and phalanges
  bool operator==(const HandShape&) const = default;
};

struct HandGeometry {
  std::array<FingerGeometry, kNumFingers> fingers{};
  ThumbGeometry thumb;
  HandSide side = HandSide::kRight;
  double scale = 1.0;                       // applied to every length, radius and point
  // The scale was fitted to the user's hand by `track --save-hand`: tracking with this model
  // keeps it instead of fitting again (YAML key size_fitted).
  bool sizeFitted = false;
  // The shape fitted to the user's hand (HandModel::withShape), as factors of the file's it
  // was fitted from. They are already in the lengths and points above (a record, YAML
  // `shape:`); shapeFitted: tracking with this model keeps the shape instead of fitting it.
  HandShape shape;
  bool shapeFitted = false;
  Eigen::Vector3d translationLo{-400, -400, 150}, translationHi{400, 400, 1500};
  double rotationLimit = 3.14159;           // per rotation-vector component, rad
};

class HandModel {
 public:
  // The embedded average adult right hand.
  static HandModel defaultModel();
  // Parses YAML text; `source` names it in error messages. Throws handtrack::Error.
  static HandModel fromYaml(const std::string& text, const std::string& source);
  static HandModel load(const std::string& path);
  // The model as YAML text that fromYaml reads back to the same geometry.
  std::string toYaml() const;
  explicit HandModel(const HandGeometry& g);  // validates

  HandModel withSide(HandSide side) const;
  HandModel withScale(double scale) const;
  // The thumb tracked (17 DOF) or fixed at its rest angles (the paper's 14).
  HandModel withThumbTracked(bool tracked) const;
  // The hand with other proportions, each factor relative to the file the geometry's records
  // start from: the fingers' phalanges, the palm's width (knuckles and palm cones spread about
  // the middle finger's line, the thumb's base moved with the palm's edge), its length (the
  // knuckles and the thumb's base along the wrist's line) and the thumb's bones. Radii and
  // the wrist stay. Throws handtrack::Error unless every factor is positive.
  HandModel withShape(const HandShape& shape) const;

  const HandGeometry& geometry() const { return g_; }
  HandSide side() const { return g_.side; }
  const JointLimits& limits() const { return limits_; }
  const ThumbAxes& thumbAxes() const { return thumbAxes_; }
  bool tracksThumb() const { return g_.thumb.tracked; }
  // The DOF a tracker estimates and writes: 17, or 14 with the thumb fixed.
  int stateDim() const { return g_.thumb.tracked ? kStateDim : kPaperStateDim; }

  // Forward kinematics: the state's segments and keypoints in the camera frame (mm).
  // `size` multiplies the geometry's scale, about the wrist: the fitted size of the user's
  // hand (the tracker's per-particle size factor).
  Segments segments(const HandState& s, double size = 1.0) const;
  Keypoints keypoints(const HandState& s, double size = 1.0) const;

  // The relaxed open hand, palm toward the camera, wrist at `wrist`.
  HandState openHand(const Eigen::Vector3d& wrist) const;

 private:
  void fingerPoints(const HandState& s, int f, std::array<Eigen::Vector3d, 4>& p) const;
  void thumbPoints(const HandState& s, std::array<Eigen::Vector3d, 4>& p) const;
  // Hand frame -> camera frame: mirror for a left hand, then the global rotation.
  Eigen::Matrix3d orientation(const HandState& s) const;

  HandGeometry g_;
  JointLimits limits_;
  ThumbAxes thumbAxes_;
};

}  // namespace handtrack
