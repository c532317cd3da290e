#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "handtrack/common/errors.hpp"
#include "handtrack/model/hand_model.hpp"

using namespace handtrack;

namespace {

HandState straight(const HandModel& m) {
  HandState s = m.openHand({0, 0, 500});
  for (int f = 0; f < kNumFingers; ++f) s[flexIndex(f)] = 0, s[abdIndex(f)] = 0;
  return s;
}

double chainLength(const Keypoints& k, int first) {
  return (k[first + 1] - k[first]).norm() + (k[first + 2] - k[first + 1]).norm() +
         (k[first + 3] - k[first + 2]).norm();
}

std::string defaultYaml() {
  std::ifstream in(std::string(HANDTRACK_SOURCE_DIR) + "/config/hand_default.yml");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string errorOf(const std::string& yaml) {
  try {
    HandModel::fromYaml(yaml, "bad_hand.yml");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

}  // namespace

TEST(HandModel, DefaultIsAnAverageAdultHand) {
  const HandModel m = HandModel::defaultModel();
  const Keypoints k = m.keypoints(straight(m));
  EXPECT_NEAR(chainLength(k, 9), 93.0, 1e-9);  // middle finger MCP to tip
  // Palm width at the knuckles: index to little MCP plus their palm-cone radii.
  const auto& g = m.geometry();
  const double width = (g.fingers[0].mcp - g.fingers[3].mcp).norm() + g.fingers[0].palmRadii[1] +
                       g.fingers[3].palmRadii[1];
  EXPECT_NEAR(width, 84.0, 3.0);
  EXPECT_EQ(m.side(), HandSide::kRight);
}

TEST(HandModel, KnownStateGivesKnownKeypoints) {
  const HandModel m = HandModel::defaultModel();
  HandState s = straight(m);
  s.head<3>() = Eigen::Vector3d(10, 20, 400);
  const Keypoints k = m.keypoints(s);
  EXPECT_TRUE(k[0].isApprox(Eigen::Vector3d(10, 20, 400)));
  // Straight middle finger along -y from its MCP at (10, -91, 0) in the hand frame.
  EXPECT_NEAR((k[12] - Eigen::Vector3d(20, 20 - 91 - 93, 400)).norm(), 0.0, 1e-9);
  // 90 degrees of flexion turns the proximal phalanx toward the palm side (-z, the camera).
  s[kMiddleFlex] = std::numbers::pi / 2;
  const Keypoints f = m.keypoints(s);
  EXPECT_NEAR((f[10] - (f[9] + Eigen::Vector3d(0, 0, -45))).norm(), 0.0, 1e-9);
}

TEST(HandModel, DipFollowsTwoThirdsOfPip) {
  const HandModel m = HandModel::defaultModel();
  HandState s = straight(m);
  const double theta = 0.6;
  s[kRingFlex] = theta;
  const Keypoints k = m.keypoints(s);
  auto angle = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::acos(a.normalized().dot(b.normalized()));
  };
  const Keypoints k0 = m.keypoints(straight(m));
  const Eigen::Vector3d base = k0[14] - k0[13];  // the straight finger's direction
  EXPECT_NEAR(angle(base, k[14] - k[13]), theta, 1e-9);              // MCP
  EXPECT_NEAR(angle(k[14] - k[13], k[15] - k[14]), theta, 1e-9);       // PIP = MCP
  EXPECT_NEAR(angle(k[15] - k[14], k[16] - k[15]), 2 * theta / 3, 1e-9);  // DIP = 2/3 PIP
}

TEST(HandModel, AbductionMovesTowardTheThumbOnBothSides) {
  for (HandSide side : {HandSide::kRight, HandSide::kLeft}) {
    const HandModel m = HandModel::defaultModel().withSide(side);
    HandState s = straight(m);
    const double tipX = m.keypoints(s)[8].x();
    const double thumbX = m.keypoints(s)[4].x();
    s[kIndexAbd] = 0.2;
    const double moved = m.keypoints(s)[8].x() - tipX;
    EXPECT_GT(moved * (thumbX - s[kTx]), 0.0) << "abduction should move toward the thumb";
  }
}

TEST(HandModel, LeftHandMirrorsTheRightHand) {
  const HandModel right = HandModel::defaultModel();
  const HandModel left = right.withSide(HandSide::kLeft);
  HandState s = right.openHand({5, 10, 450});
  s[kIndexFlex] = 0.7;
  s[kLittleAbd] = -0.2;
  const Keypoints r = right.keypoints(s), l = left.keypoints(s);
  for (int i = 0; i < kNumKeypoints; ++i) {
    EXPECT_NEAR(l[i].x() - 5, -(r[i].x() - 5), 1e-9);
    EXPECT_NEAR(l[i].y(), r[i].y(), 1e-9);
    EXPECT_NEAR(l[i].z(), r[i].z(), 1e-9);
  }
  // Right hand palm toward the camera: thumb on the image's right (+x); left hand: left.
  EXPECT_GT(r[4].x(), r[20].x());
  EXPECT_LT(l[4].x(), l[20].x());
}

TEST(HandModel, ScaleMultipliesEverySize) {
  const HandModel m = HandModel::defaultModel();
  const HandModel big = m.withScale(1.1);
  const HandState s = m.openHand({0, 0, 500});
  const Keypoints a = m.keypoints(s), b = big.keypoints(s);
  for (int i = 0; i < kNumKeypoints; ++i)
    EXPECT_NEAR((b[i] - b[0]).norm(), 1.1 * (a[i] - a[0]).norm(), 1e-9);
  const Segments sa = m.segments(s), sb = big.segments(s);
  for (size_t i = 0; i < sa.size(); ++i) EXPECT_NEAR(sb[i].ra, 1.1 * sa[i].ra, 1e-12);
  EXPECT_THROW(m.withScale(0.0), Error);
  EXPECT_THROW(m.withScale(-1.0), Error);
}

// The size factor of the tracker's fit is the scale, applied about the wrist.
TEST(HandModel, SizeFactorIsTheScaleAboutTheWrist) {
  const HandModel m = HandModel::defaultModel();
  HandState s = m.openHand({10, -20, 480});
  s[kRx] = 0.3;
  s[flexIndex(1)] = 0.6;
  const Keypoints a = m.keypoints(s, 0.9), b = m.withScale(0.9).keypoints(s);
  for (int i = 0; i < kNumKeypoints; ++i) EXPECT_EQ(a[i], b[i]) << "keypoint " << i;
  EXPECT_EQ(a[0], m.keypoints(s)[0]);  // the wrist stays where it is
  const Segments sa = m.segments(s, 1.2), sb = m.withScale(1.2).segments(s);
  for (size_t i = 0; i < sa.size(); ++i) {
    EXPECT_EQ(sa[i].a, sb[i].a);
    EXPECT_EQ(sa[i].rb, sb[i].rb);
  }
}

// A hand's proportions: the fingers' phalanges, the knuckles and the thumb's base spread
// about the middle finger's line, the palm's length from the wrist and the thumb's bones, each
// by its own factor; radii and the wrist stay; factors are the file's, not compounded.
TEST(HandModel, ShapeScalesFingersPalmAndThumbEachByItsOwnFactor) {
  const HandModel m = HandModel::defaultModel();
  const HandModel s = m.withShape({0.9, 1.1, 1.05, 0.95});
  const HandGeometry& a = m.geometry();
  const HandGeometry& b = s.geometry();
  EXPECT_EQ(b.shape.fingerLength, 0.9);
  EXPECT_EQ(b.shape.palmWidth, 1.1);
  const double mid = a.fingers[1].mcp.x();
  for (int f = 0; f < kNumFingers; ++f) {
    const FingerGeometry& fa = a.fingers[static_cast<size_t>(f)];
    const FingerGeometry& fb = b.fingers[static_cast<size_t>(f)];
    for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(fb.lengths[k], 0.9 * fa.lengths[k]) << f << " " << k;
    EXPECT_DOUBLE_EQ(fb.mcp.x() - mid, 1.1 * (fa.mcp.x() - mid)) << f;
    EXPECT_DOUBLE_EQ(fb.mcp.y(), 1.05 * fa.mcp.y()) << f;  // the palm's length, from the wrist
    EXPECT_DOUBLE_EQ(fb.palmBase.y(), 1.05 * fa.palmBase.y()) << f;
    EXPECT_EQ(fb.radii, fa.radii) << f;
  }
  const auto& ta = a.thumb.points;
  const auto& tb = b.thumb.points;
  EXPECT_DOUBLE_EQ(tb[0].x() - mid, 1.1 * (ta[0].x() - mid));
  EXPECT_DOUBLE_EQ(tb[0].y(), 1.05 * ta[0].y());
  for (size_t j = 1; j < 4; ++j)  // the thumb's own factor, not the fingers'
    EXPECT_NEAR((tb[j] - tb[j - 1]).norm(), 0.95 * (ta[j] - ta[j - 1]).norm(), 1e-9) << j;
  const HandState open = m.openHand({0, 0, 500});
  EXPECT_EQ(s.keypoints(open)[0], m.keypoints(open)[0]);  // the wrist
  // Relative to the file: a second call sets the factors, it does not multiply them.
  const HandModel again = s.withShape({});
  const Keypoints k0 = m.keypoints(open), k1 = again.keypoints(open);
  for (int i = 0; i < kNumKeypoints; ++i) EXPECT_NEAR((k0[i] - k1[i]).norm(), 0.0, 1e-9) << i;
  EXPECT_THROW(m.withShape({0.0, 1.0, 1.0, 1.0}), Error);
  EXPECT_THROW(m.withShape({1.0, -1.0, 1.0, 1.0}), Error);
  // Written and read back: the same geometry, the factors recorded (not applied again).
  HandGeometry g = s.geometry();
  g.shapeFitted = true;
  const HandModel back = HandModel::fromYaml(HandModel(g).toYaml(), "<test>");
  EXPECT_TRUE(back.geometry().shapeFitted);
  EXPECT_EQ(back.geometry().shape, (HandShape{0.9, 1.1, 1.05, 0.95}));
  const Keypoints k2 = s.keypoints(open), k3 = back.keypoints(open);
  for (int i = 0; i < kNumKeypoints; ++i) EXPECT_NEAR((k2[i] - k3[i]).norm(), 0.0, 1e-9) << i;
  EXPECT_FALSE(m.geometry().shapeFitted);
}

// --save-hand writes toYaml: read back, it is the same hand, its fitted size marked.
TEST(HandModel, YamlTextReadsBackToTheSameHand) {
  HandGeometry g = HandModel::defaultModel().withScale(0.873).withSide(HandSide::kLeft).geometry();
  g.sizeFitted = true;
  g.fingers[2].lengths[1] = 26.25;
  const HandModel m(g);
  const HandModel back = HandModel::fromYaml(m.toYaml(), "<test>");
  EXPECT_TRUE(back.geometry().sizeFitted);
  EXPECT_EQ(back.side(), HandSide::kLeft);
  EXPECT_EQ(back.geometry().scale, 0.873);
  HandState s = m.openHand({0, 0, 500});
  s[flexIndex(2)] = 0.9;
  s[abdIndex(3)] = -0.1;
  const Segments a = m.segments(s), b = back.segments(s);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].a, b[i].a) << "segment " << i;
    EXPECT_EQ(a[i].b, b[i].b) << "segment " << i;
    EXPECT_EQ(a[i].ra, b[i].ra) << "segment " << i;
  }
  for (int k = 0; k < kStateDim; ++k) {
    EXPECT_EQ(m.limits().lo[k], back.limits().lo[k]);
    EXPECT_EQ(m.limits().hi[k], back.limits().hi[k]);
  }
  EXPECT_FALSE(HandModel::defaultModel().geometry().sizeFitted);
}

TEST(HandModel, GlobalRotationIsRigid) {
  const HandModel m = HandModel::defaultModel();
  HandState s = m.openHand({0, 0, 500});
  const Keypoints a = m.keypoints(s);
  s[kRx] = 0.3, s[kRy] = -0.5, s[kRz] = 1.0;
  const Keypoints b = m.keypoints(s);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(Eigen::Vector3d(0.3, -0.5, 1.0).norm(),
                                              Eigen::Vector3d(0.3, -0.5, 1.0).normalized())
                                .toRotationMatrix();
  for (int i = 0; i < kNumKeypoints; ++i)
    EXPECT_NEAR((b[i] - (R * (a[i] - a[0]) + a[0])).norm(), 0.0, 1e-9);
}

TEST(HandModel, SegmentsFollowKeypoints) {
  const HandModel m = HandModel::defaultModel();
  HandState s = m.openHand({0, 30, 480});
  s[kMiddleFlex] = 1.0;
  const Keypoints k = m.keypoints(s);
  const Segments seg = m.segments(s);
  for (int f = 0; f < kNumFingers; ++f)
    for (int j = 0; j < 3; ++j) {
      const Segment& g = seg[fingerSegment(f, j)];
      EXPECT_NEAR((g.a - k[5 + 4 * f + j]).norm(), 0, 1e-9);
      EXPECT_NEAR((g.b - k[6 + 4 * f + j]).norm(), 0, 1e-9);
      EXPECT_EQ(g.part, fingerPart(f));
    }
  for (int j = 0; j < 3; ++j) EXPECT_NEAR((seg[4 + j].a - k[1 + j]).norm(), 0, 1e-9);
}

TEST(HandModel, LimitsComeFromTheFileAndClamp) {
  const HandModel m = HandModel::defaultModel();
  const JointLimits& l = m.limits();
  EXPECT_DOUBLE_EQ(l.lo[kIndexFlex], -0.25);
  EXPECT_DOUBLE_EQ(l.hi[kIndexFlex], 1.45);
  EXPECT_DOUBLE_EQ(l.lo[kTz], 150);
  HandState s = m.openHand({0, 0, 100});
  s[kMiddleFlex] = 3.0;
  s[kLittleAbd] = -1.0;
  const HandState c = l.clamp(s);
  EXPECT_DOUBLE_EQ(c[kMiddleFlex], 1.45);
  EXPECT_DOUBLE_EQ(c[kLittleAbd], -0.35);
  EXPECT_DOUBLE_EQ(c[kTz], 150);
}

TEST(HandModel, EmbeddedDefaultEqualsTheShippedFile) {
  const HandModel file = HandModel::fromYaml(defaultYaml(), "hand_default.yml");
  const HandModel emb = HandModel::defaultModel();
  const HandState s = emb.openHand({0, 0, 500});
  for (int i = 0; i < kNumKeypoints; ++i)
    EXPECT_EQ(file.keypoints(s)[i], emb.keypoints(s)[i]);
}

TEST(HandModel, BadFilesNameTheFileAndKey) {
  const std::string y = defaultYaml();
  EXPECT_NE(errorOf(replaced(y, "side: right", "side: up")).find("bad_hand.yml: key 'side'"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(y, "scale: 1.0", "scale: 0.0")).find("key 'scale'"), std::string::npos);
  // Inverted limits are rejected.
  EXPECT_NE(errorOf(replaced(y, "flex_limits: [-0.25, 1.45]", "flex_limits: [1.45, -0.25]"))
                .find("key 'fingers.index.flex_limits'"),
            std::string::npos);
  // Non-positive sizes are rejected.
  EXPECT_NE(errorOf(replaced(y, "lengths: [45., 28., 20.]", "lengths: [45., -28., 20.]"))
                .find("key 'fingers.middle.lengths'"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(y, "radii: [8.2, 7.4, 6.6, 5.9]", "radii: [8.2, 7.4, 0, 5.9]"))
                .find("key 'fingers.little.radii'"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(y, "lengths: [42., 25., 18.]", "lengths: [42., 25.]"))
                .find("key 'fingers.index.lengths'"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(y, "rest_flex: 0.08\n    flex_limits: [-0.25, 1.45]\n    abd_limits: [-0.3, 0.3]\n  - name: ring",
                             "flex_limits: [-0.25, 1.45]\n    abd_limits: [-0.3, 0.3]\n  - name: ring"))
                .find("key 'fingers.middle.rest_flex': missing"),
            std::string::npos);
  EXPECT_NE(errorOf("this: [is not: a hand").find("bad_hand.yml"), std::string::npos);
  EXPECT_NE(errorOf(replaced(y, "translation_lo: [-400., -400., 150.]", "translation_lo: [-400., -400., 2000.]"))
                .find("translation_lo"),
            std::string::npos);
  // The fitted shape's record (written by --save-hand).
  EXPECT_NE(errorOf(replaced(y, "scale: 1.0", "scale: 1.0\nshape: {finger_length: -0.9, palm_width: 1.0}"))
                .find("key 'shape.finger_length'"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(y, "scale: 1.0", "scale: 1.0\nshape: {finger_length: 0.9}"))
                .find("key 'shape.palm_width'"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(y, "scale: 1.0", "scale: 1.0\nshape: {finger_length: 0.9, palm_width: 1.0, thumb_length: 0}"))
                .find("key 'shape.thumb_length'"),
            std::string::npos);
  // A record of two factors (before the palm's length and the thumb had their own): the
  // finger factor was the thumb's too.
  const HandModel two = HandModel::fromYaml(
      replaced(y, "scale: 1.0", "scale: 1.0\nshape: {finger_length: 0.9, palm_width: 1.1}"), "<two>");
  EXPECT_EQ(two.geometry().shape, (HandShape{0.9, 1.1, 1.0, 0.9}));
}

TEST(HandModel, MissingFileIsNamed) {
  try {
    HandModel::load("/nonexistent/hand.yml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/hand.yml"), std::string::npos);
  }
}

// The thumb's three DOF (DESIGN.md): at zero angles the chain is the file's points exactly;
// each DOF turns it the documented way, keeps its bone lengths, and a fixed thumb is held at
// rest by its limits and names 14 DOF.
TEST(HandModel, ThumbDofTurnTheChainTheDocumentedWay) {
  const HandModel m = HandModel::defaultModel();
  ASSERT_TRUE(m.tracksThumb());
  EXPECT_EQ(m.stateDim(), kStateDim);
  HandState s = HandState::Zero();
  s[kTz] = 500;  // hand frame = camera frame, shifted by the wrist
  const Eigen::Vector3d wrist(0, 0, 500);
  const Keypoints rest = m.keypoints(s);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(rest[1 + i], m.geometry().thumb.points[i] + wrist) << i;
  const auto tipAfter = [&](int dof, double angle) {
    HandState t = s;
    t[dof] = angle;
    const Keypoints k = m.keypoints(t);
    EXPECT_NEAR(chainLength(k, 1), chainLength(rest, 1), 1e-9) << stateName(dof);
    EXPECT_EQ(k[1], rest[1]) << "the CMC joint does not move";
    for (int j = 5; j < kNumKeypoints; ++j) EXPECT_EQ(k[j], rest[j]) << "the fingers do not move";
    return Eigen::Vector3d(k[4] - rest[4]);
  };
  EXPECT_LT(tipAfter(kThumbCmcAbd, 0.5).z(), -15.0);   // off the palm, palmward
  EXPECT_LT(tipAfter(kThumbCmcFlex, 0.5).x(), -15.0);  // across the palm
  const Eigen::Vector3d bend = tipAfter(kThumbMcpFlex, 0.8);
  EXPECT_LT(bend.x(), -30.0);  // curls toward the fingers
  HandState mcpOnly = s;
  mcpOnly[kThumbMcpFlex] = 0.8;
  EXPECT_EQ(m.keypoints(mcpOnly)[2], rest[2]) << "MCP flexion leaves the MCP joint in place";
  // The IP follows the MCP by ip_ratio: about the flexion axis the proximal phalanx turns by
  // the angle, the distal one by (1 + ratio) times it.
  const Keypoints k = m.keypoints(mcpOnly);
  const Eigen::Vector3d axis = m.thumbAxes().mcpFlex;
  const double ip = (1.0 + m.geometry().thumb.ipRatio) * 0.8;
  EXPECT_LT(((k[3] - k[2]) - Eigen::AngleAxisd(0.8, axis) * (rest[3] - rest[2])).norm(), 1e-9);
  EXPECT_LT(((k[4] - k[3]) - Eigen::AngleAxisd(ip, axis) * (rest[4] - rest[3])).norm(), 1e-9);

  // Fixed: held at rest, 14 DOF written, the limits meeting there.
  const HandModel fixed = m.withThumbTracked(false);
  EXPECT_FALSE(fixed.tracksThumb());
  EXPECT_EQ(fixed.stateDim(), kPaperStateDim);
  HandState wild = s;
  wild[kThumbCmcAbd] = 0.4, wild[kThumbCmcFlex] = -0.3, wild[kThumbMcpFlex] = 1.0;
  const HandState held = fixed.limits().clamp(wild);
  for (int d = kThumbCmcAbd; d < kStateDim; ++d) EXPECT_EQ(held[d], m.geometry().thumb.rest[d - kThumbCmcAbd]);
  EXPECT_EQ(fixed.keypoints(held)[4], rest[4]);
  EXPECT_EQ(fixed.openHand({0, 0, 500}).tail<kNumThumbDof>(), HandState::Zero().tail<kNumThumbDof>());
}

TEST(HandModel, ThumbKeysReadWriteAndDefault) {
  const std::string y = defaultYaml();
  // mode fixed, and back through toYaml.
  const HandModel fixed = HandModel::fromYaml(replaced(y, "mode: tracked", "mode: fixed"), "h.yml");
  EXPECT_FALSE(fixed.tracksThumb());
  const HandModel back = HandModel::fromYaml(fixed.toYaml(), "back.yml");
  EXPECT_FALSE(back.tracksThumb());
  EXPECT_EQ(back.geometry().thumb.ipRatio, fixed.geometry().thumb.ipRatio);
  EXPECT_EQ(back.geometry().thumb.flexToward, fixed.geometry().thumb.flexToward);
  for (int d = kThumbCmcAbd; d < kStateDim; ++d) {
    EXPECT_EQ(back.limits().lo[d], fixed.limits().lo[d]);
    EXPECT_EQ(back.limits().hi[d], fixed.limits().hi[d]);
  }
  // A hand file written before the thumb moved (no joint keys) loads, tracked, with the
  // embedded joints.
  std::string old = y;
  for (const char* key : {"  mode: tracked\n", "  rest: [0., 0., 0.]\n", "  cmc_abd_limits: [-0.35, 0.7]\n",
                          "  cmc_flex_limits: [-0.5, 0.8]\n", "  mcp_flex_limits: [-0.2, 1.1]\n",
                          "  ip_ratio: 1.1\n", "  flex_toward: [-1., 0., 0.3]\n"})
    old = replaced(old, key, "");
  ASSERT_EQ(old.find("  ip_ratio:"), std::string::npos);
  const HandModel before = HandModel::fromYaml(old, "old.yml");
  EXPECT_TRUE(before.tracksThumb());
  EXPECT_EQ(before.limits().hi[kThumbMcpFlex], HandModel::defaultModel().limits().hi[kThumbMcpFlex]);
  // Bad thumb keys are named.
  EXPECT_NE(errorOf(replaced(y, "mode: tracked", "mode: wobbly")).find("key 'thumb.mode'"), std::string::npos);
  EXPECT_NE(errorOf(replaced(y, "mcp_flex_limits: [-0.2, 1.1]", "mcp_flex_limits: [1.1, -0.2]"))
                .find("key 'thumb.mcp_flex_limits'"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(y, "rest: [0., 0., 0.]", "rest: [0., 2., 0.]")).find("key 'thumb.rest'"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(y, "ip_ratio: 1.1", "ip_ratio: -1")).find("key 'thumb.ip_ratio'"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(y, "flex_toward: [-1., 0., 0.3]", "flex_toward: [0., 0., 0.]"))
                .find("key 'thumb.flex_toward'"),
            std::string::npos);
}
