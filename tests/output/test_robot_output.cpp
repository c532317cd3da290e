// Robot output (issue 5): robot-hand retargeting, One Euro smoothing, CSV and UDP sinks,
// and the overlay drawing.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <random>
#include <regex>
#include <sstream>

#include "handtrack/common/errors.hpp"
#include "handtrack/output/one_euro_filter.hpp"
#include "handtrack/output/output_sinks.hpp"
#include "handtrack/output/overlay.hpp"
#include "handtrack/output/robot_hand.hpp"
#include "handtrack/synth/workload.hpp"

using namespace handtrack;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;
const std::array<std::string, 4> kFingers = {"index", "middle", "ring", "little"};

std::string sourcePath(const std::string& rel) { return std::string(HANDTRACK_SOURCE_DIR) + "/" + rel; }

std::string readText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

RobotHand gifu() { return RobotHand::load(sourcePath("config/gifu_hand3.yml")); }

double angleOf(const RobotHand& hand, const std::vector<double>& angles, const std::string& name) {
  const std::vector<std::string> names = hand.jointNames();
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return angles[i];
  ADD_FAILURE() << "no joint " << name;
  return NAN;
}

const RobotJoint& jointOf(const RobotHand& hand, const std::string& name) {
  for (const RobotJoint& j : hand.joints())
    if (j.name == name) return j;
  throw std::runtime_error("no joint " + name);
}

HandState openHand() { return HandModel::defaultModel().openHand({0, 0, 450}); }

std::filesystem::path tempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("handtrack_robot_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace

// ---------------------------------------------------------------- RobotHand

TEST(RobotHand, GifuHasTwentyJointsInOrder) {
  const RobotHand h = gifu();
  EXPECT_EQ(h.name(), "gifu_hand3");
  std::vector<std::string> expected;
  for (const std::string f : {"thumb", "index", "middle", "ring", "little"})
    for (int j = 1; j <= 4; ++j) expected.push_back(f + "_J" + std::to_string(j));
  EXPECT_EQ(h.jointNames(), expected);
  EXPECT_EQ(h.anglesDeg(openHand()).size(), 20u);
}

TEST(RobotHand, GifuEveryRangeSaysAssumed) {
  // The README of the sample data (tests/data): no public range table, so each range must say so.
  std::istringstream in(readText(sourcePath("config/gifu_hand3.yml")));
  std::string line, comments;
  int joints = 0;
  while (std::getline(in, line)) {
    const size_t hash = line.find('#');
    if (hash != std::string::npos && line.find_first_not_of(' ') == hash) {
      comments += line;
      continue;
    }
    if (line.find("- name:") != std::string::npos) {
      ++joints;
      EXPECT_NE(comments.find("assumed"), std::string::npos) << "no 'assumed' before: " << line;
    }
    comments.clear();
  }
  EXPECT_EQ(joints, 20);
}

TEST(RobotHand, GifuOpenHandSitsAtTheOffsets) {
  const RobotHand h = gifu();
  const HandState s = openHand();
  const std::vector<double> a = h.anglesDeg(s);
  for (int f = 0; f < kNumFingers; ++f) {
    const std::string n = kFingers[static_cast<size_t>(f)];
    const double rest = kDeg * s[flexIndex(f)];  // the relaxed hand's slight flexion
    EXPECT_NEAR(angleOf(h, a, n + "_J2"), jointOf(h, n + "_J2").offsetDeg + rest, 1e-9);
    EXPECT_NEAR(angleOf(h, a, n + "_J3"), jointOf(h, n + "_J3").offsetDeg + rest, 1e-9);
    EXPECT_LT(std::fabs(angleOf(h, a, n + "_J2") - jointOf(h, n + "_J2").offsetDeg), 6.0);
    EXPECT_NEAR(angleOf(h, a, n + "_J1"), jointOf(h, n + "_J1").offsetDeg, 1e-9);
  }
}

TEST(RobotHand, GifuNinetyDegreesFlexionAndCoupling) {
  const RobotHand h = gifu();
  HandState s = openHand();
  for (int f = 0; f < kNumFingers; ++f) s[flexIndex(f)] = std::numbers::pi / 2;
  const std::vector<double> a = h.anglesDeg(s);
  for (const std::string& n : kFingers) {
    const RobotJoint& j2 = jointOf(h, n + "_J2");
    const RobotJoint& j3 = jointOf(h, n + "_J3");
    const RobotJoint& j4 = jointOf(h, n + "_J4");
    EXPECT_NEAR(angleOf(h, a, n + "_J2"), std::min(90.0 + j2.offsetDeg, j2.maxDeg), 1e-9);
    EXPECT_NEAR(angleOf(h, a, n + "_J3"), std::min(90.0 + j3.offsetDeg, j3.maxDeg), 1e-9);
    ASSERT_EQ(j4.kind, RobotJoint::Kind::kCoupled);
    EXPECT_NEAR(angleOf(h, a, n + "_J4"),
                std::clamp(j4.couplingRatio * angleOf(h, a, n + "_J3"), j4.minDeg, j4.maxDeg), 1e-9);
  }
  // Half way: J4 follows J3 by its ratio without clamping.
  s[kIndexFlex] = 40 / kDeg;
  const std::vector<double> b = h.anglesDeg(s);
  EXPECT_NEAR(angleOf(h, b, "index_J4"), jointOf(h, "index_J4").couplingRatio * 40, 1e-9);
}

TEST(RobotHand, GifuAbductionSignAndValue) {
  const RobotHand h = gifu();
  HandState s = openHand();
  s[kIndexAbd] = 0.2;    // toward the thumb
  s[kLittleAbd] = -0.15;  // away from it
  const std::vector<double> a = h.anglesDeg(s);
  EXPECT_NEAR(angleOf(h, a, "index_J1"), 0.2 * kDeg, 1e-9);
  EXPECT_GT(angleOf(h, a, "index_J1"), 0);
  EXPECT_NEAR(angleOf(h, a, "little_J1"), -0.15 * kDeg, 1e-9);
  EXPECT_NEAR(angleOf(h, a, "middle_J1"), 0, 1e-9);
  EXPECT_NEAR(angleOf(h, a, "ring_J1"), 0, 1e-9);
}

TEST(RobotHand, GifuOutOfRangeClamps) {
  const RobotHand h = gifu();
  HandState s = openHand();
  s[kMiddleFlex] = 3.0;   // 172 deg
  s[kRingFlex] = -1.0;    // strong hyperextension
  s[kIndexAbd] = 1.2;
  s[kLittleAbd] = -1.2;
  const std::vector<double> a = h.anglesDeg(s);
  EXPECT_EQ(angleOf(h, a, "middle_J2"), jointOf(h, "middle_J2").maxDeg);
  EXPECT_EQ(angleOf(h, a, "middle_J3"), jointOf(h, "middle_J3").maxDeg);
  EXPECT_EQ(angleOf(h, a, "middle_J4"), jointOf(h, "middle_J4").maxDeg);
  EXPECT_EQ(angleOf(h, a, "ring_J2"), jointOf(h, "ring_J2").minDeg);
  EXPECT_EQ(angleOf(h, a, "ring_J3"), jointOf(h, "ring_J3").minDeg);
  EXPECT_EQ(angleOf(h, a, "index_J1"), jointOf(h, "index_J1").maxDeg);
  EXPECT_EQ(angleOf(h, a, "little_J1"), jointOf(h, "little_J1").minDeg);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_GE(a[i], h.joints()[i].minDeg);
    EXPECT_LE(a[i], h.joints()[i].maxDeg);
  }
}

TEST(RobotHand, GifuThumbFollowsTheThumbDofs) {
  const RobotHand h = gifu();
  // At the model's zero thumb angles the four joints hold what the fixed thumb held.
  const std::vector<double> rest = h.anglesDeg(openHand());
  EXPECT_DOUBLE_EQ(angleOf(h, rest, "thumb_J1"), 18.0);
  EXPECT_DOUBLE_EQ(angleOf(h, rest, "thumb_J2"), 36.0);
  EXPECT_DOUBLE_EQ(angleOf(h, rest, "thumb_J3"), 10.0);
  EXPECT_DOUBLE_EQ(angleOf(h, rest, "thumb_J4"), 7.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.3, 0.6);
  for (int trial = 0; trial < 20; ++trial) {
    HandState s = openHand();
    s[kThumbCmcAbd] = u(rng), s[kThumbCmcFlex] = u(rng), s[kThumbMcpFlex] = u(rng);
    const std::vector<double> a = h.anglesDeg(s);
    auto clampTo = [&](const std::string& n, double v) {
      return std::clamp(v, jointOf(h, n).minDeg, jointOf(h, n).maxDeg);
    };
    EXPECT_NEAR(angleOf(h, a, "thumb_J1"), clampTo("thumb_J1", 18 + s[kThumbCmcAbd] * kDeg), 1e-9);
    EXPECT_NEAR(angleOf(h, a, "thumb_J2"), clampTo("thumb_J2", 36 - s[kThumbCmcFlex] * kDeg), 1e-9);
    EXPECT_NEAR(angleOf(h, a, "thumb_J3"), clampTo("thumb_J3", 10 + s[kThumbMcpFlex] * kDeg), 1e-9);
    EXPECT_NEAR(angleOf(h, a, "thumb_J4"), clampTo("thumb_J4", 7 + 1.1 * s[kThumbMcpFlex] * kDeg), 1e-9);
    // The fingers and the pose move no thumb joint.
    HandState t = s;
    for (int i = kRx; i < kThumbCmcAbd; ++i) t[i] = u(rng);
    const std::vector<double> b = h.anglesDeg(t);
    for (int j = 1; j <= 4; ++j) {
      const std::string n = "thumb_J" + std::to_string(j);
      EXPECT_EQ(angleOf(h, b, n), angleOf(h, a, n)) << n;
    }
  }
}

namespace {

// lower / upper (rad) of every revolute joint in the URDF, read straight from its XML.
std::map<std::string, std::pair<double, double>> urdfLimits(const std::string& path) {
  const std::string xml = readText(path);
  std::map<std::string, std::pair<double, double>> out;
  const std::regex joint(R"re(<joint name="([^"]+)" type="revolute">([\s\S]*?)</joint>)re");
  const std::regex lower(R"re(lower="([-0-9.eE]+)")re"), upper(R"re(upper="([-0-9.eE]+)")re");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), joint); it != std::sregex_iterator(); ++it) {
    const std::string body = (*it)[2];
    std::smatch lo, hi;
    if (std::regex_search(body, lo, lower) && std::regex_search(body, hi, upper))
      out[(*it)[1]] = {std::stod(lo[1]), std::stod(hi[1])};
  }
  return out;
}

}  // namespace

TEST(RobotHand, AllegroLimitsAreTheUrdfs) {
  const RobotHand h = RobotHand::load(sourcePath("config/allegro_hand.yml"));
  const auto urdf =
      urdfLimits(std::string(HANDTRACK_TEST_DATA_DIR) + "/robot_hands/allegro/allegro_hand_right.urdf");
  ASSERT_EQ(urdf.size(), 16u);
  ASSERT_EQ(h.joints().size(), 16u);
  for (const RobotJoint& j : h.joints()) {
    ASSERT_TRUE(urdf.count(j.name)) << j.name << " is not a URDF joint";
    EXPECT_NEAR(j.minDeg, urdf.at(j.name).first * kDeg, 0.006) << j.name;
    EXPECT_NEAR(j.maxDeg, urdf.at(j.name).second * kDeg, 0.006) << j.name;
  }
  // Two spelled out (joint_summary.txt): joint_1.0 [-11.2, 92.2], joint_12.0 [15.1, 80.0].
  EXPECT_NEAR(jointOf(h, "joint_1.0").minDeg, -11.2, 0.05);
  EXPECT_NEAR(jointOf(h, "joint_1.0").maxDeg, 92.2, 0.06);
  EXPECT_NEAR(jointOf(h, "joint_12.0").minDeg, 15.1, 0.05);
  EXPECT_NEAR(jointOf(h, "joint_12.0").maxDeg, 80.0, 0.05);
}

TEST(RobotHand, AllegroMapsThreeFingersAndTheThumb) {
  const RobotHand h = RobotHand::load(sourcePath("config/allegro_hand.yml"));
  HandState s = openHand();
  s[kIndexFlex] = 0.9, s[kMiddleFlex] = 0.5, s[kRingFlex] = 0.3, s[kRingAbd] = 0.1;
  s[kLittleFlex] = 1.4;  // no little finger on the Allegro: must change nothing
  const std::vector<double> a = h.anglesDeg(s);
  EXPECT_NEAR(angleOf(h, a, "joint_1.0"), 0.9 * kDeg, 1e-9);
  EXPECT_NEAR(angleOf(h, a, "joint_2.0"), 0.9 * kDeg, 1e-9);
  EXPECT_NEAR(angleOf(h, a, "joint_3.0"), 0.9 * kDeg * 2 / 3, 1e-4);  // DIP = 2/3 PIP
  EXPECT_NEAR(angleOf(h, a, "joint_5.0"), 0.5 * kDeg, 1e-9);
  EXPECT_NEAR(angleOf(h, a, "joint_9.0"), 0.3 * kDeg, 1e-9);
  EXPECT_NEAR(angleOf(h, a, "joint_8.0"), 0.1 * kDeg, 1e-9);
  HandState t = s;
  t[kLittleFlex] = -0.2, t[kLittleAbd] = 0.3;
  EXPECT_EQ(h.anglesDeg(t), a);
  // The thumb joints follow the thumb DOF (mapping assumed, see the file).
  EXPECT_NEAR(angleOf(h, a, "joint_12.0"), 36.0, 1e-9);
  HandState th = s;
  th[kThumbCmcFlex] = 0.3, th[kThumbCmcAbd] = 0.2, th[kThumbMcpFlex] = 0.5;
  const std::vector<double> b = h.anglesDeg(th);
  EXPECT_NEAR(angleOf(h, b, "joint_12.0"), 36.0 - 0.3 * kDeg, 1e-9);
  EXPECT_NEAR(angleOf(h, b, "joint_13.0"), 18.0 + 0.2 * kDeg, 1e-9);
  EXPECT_NEAR(angleOf(h, b, "joint_14.0"), 10.0 + 0.5 * kDeg, 1e-9);
  EXPECT_NEAR(angleOf(h, b, "joint_15.0"), 7.0 + 1.1 * 0.5 * kDeg, 1e-9);
}

namespace {

std::string robotError(const std::string& joints) {
  try {
    RobotHand::fromYaml("%YAML:1.0\n---\nname: test\njoints:\n" + joints, "bad_robot.yml");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

const std::string kGoodJ2 =
    "  - name: a_J2\n    source: index_flex\n    gain: 1.\n    offset_deg: 0.\n"
    "    min_deg: -10.\n    max_deg: 90.\n";

}  // namespace

TEST(RobotHand, GoodMinimalFileLoads) {
  const RobotHand h = RobotHand::fromYaml(
      "%YAML:1.0\n---\nname: test\njoints:\n" + kGoodJ2 +
          "  - name: a_J3\n    coupled_to: a_J2\n    coupling_ratio: 0.5\n    min_deg: 0.\n"
          "    max_deg: 40.\n",
      "good.yml");
  HandState s = openHand();
  s[kIndexFlex] = 1.0;
  const std::vector<double> a = h.anglesDeg(s);
  EXPECT_NEAR(a[0], kDeg, 1e-9);
  EXPECT_NEAR(a[1], 0.5 * kDeg, 1e-9);
}

TEST(RobotHand, BadFilesNameFileAndKey) {
  struct Case {
    std::string joints, key;
  };
  const std::vector<Case> cases = {
      {"  - name: x\n    source: index_flx\n    min_deg: 0.\n    max_deg: 1.\n", "joints.x.source"},
      {"  - name: x\n    source: tx\n    min_deg: 0.\n    max_deg: 1.\n", "joints.x.source"},
      {"  - name: x\n    source: index_flex\n    min_deg: 5.\n    max_deg: 5.\n", "joints.x.min_deg"},
      {"  - name: x\n    source: index_flex\n    min_deg: 9.\n    max_deg: 5.\n", "joints.x.min_deg"},
      {kGoodJ2 + "  - name: y\n    coupled_to: nope\n    coupling_ratio: 1.\n    min_deg: 0.\n"
                 "    max_deg: 1.\n",
       "joints.y.coupled_to"},
      {"  - name: y\n    coupled_to: a_J2\n    coupling_ratio: 1.\n    min_deg: 0.\n"
       "    max_deg: 1.\n" + kGoodJ2,
       "joints.y.coupled_to"},  // coupled to a later joint
      {kGoodJ2 + "  - name: y\n    coupled_to: a_J2\n    min_deg: 0.\n    max_deg: 1.\n",
       "joints.y.coupling_ratio"},
      {kGoodJ2 + kGoodJ2, "joints.a_J2.name"},
      {"  - name: x\n    source: index_flex\n    max_deg: 5.\n", "joints.x.min_deg"},
      {"  - name: x\n    source: index_flex\n    min_deg: 0.\n", "joints.x.max_deg"},
      {"  - source: index_flex\n    min_deg: 0.\n    max_deg: 1.\n", "joints[0].name"},
      {"  - name: x\n    min_deg: 0.\n    max_deg: 1.\n", "joints.x.source"},
      {"  - name: x\n    source: index_flex\n    gian: 2.\n    min_deg: 0.\n    max_deg: 1.\n",
       "joints.x.gian"},
      {"  - name: x\n    source: index_flex\n    gain: fast\n    min_deg: 0.\n    max_deg: 1.\n",
       "joints.x.gain"},
  };
  for (const Case& c : cases) {
    const std::string msg = robotError(c.joints);
    EXPECT_NE(msg.find("bad_robot.yml"), std::string::npos) << c.joints << " -> " << msg;
    EXPECT_NE(msg.find("'" + c.key + "'"), std::string::npos) << c.joints << " -> " << msg;
  }
  auto whole = [](const std::string& text) {
    try {
      RobotHand::fromYaml(text, "bad_robot.yml");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(whole("%YAML:1.0\n---\njoints:\n" + kGoodJ2).find("'name'"), std::string::npos);
  EXPECT_NE(whole("%YAML:1.0\n---\nname: t\n").find("'joints'"), std::string::npos);
  EXPECT_NE(whole("%YAML:1.0\n---\nname: t\njoints: []\n").find("'joints'"), std::string::npos);
  EXPECT_NE(whole("{{{ not yaml").find("bad_robot.yml"), std::string::npos);
  try {
    RobotHand::load("/nonexistent/robot.yml");
    FAIL() << "no error for a missing file";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/robot.yml"), std::string::npos);
  }
}

// ---------------------------------------------------------------- OneEuro

TEST(OneEuro, ConstantInputStaysConstant) {
  OneEuroFilter f({1.0, 0.5, 1.0});
  for (int i = 0; i < 300; ++i) EXPECT_DOUBLE_EQ(f.filter(3.7, i / 30.0), 3.7);
}

TEST(OneEuro, FirstSamplePassesAndResetForgets) {
  OneEuroFilter f({1.0, 0.0, 1.0});
  EXPECT_EQ(f.filter(5.0, 0.0), 5.0);
  const double y = f.filter(10.0, 1 / 30.0);
  EXPECT_GT(y, 5.0);
  EXPECT_LT(y, 10.0);
  EXPECT_EQ(f.filter(99.0, 1 / 30.0), y);  // the timestamp did not advance
  f.reset();
  EXPECT_EQ(f.filter(-2.0, 5.0), -2.0);
}

namespace {

// Samples after a 0 -> 100 step at 30 Hz until the output is within 5 of the target.
int samplesToSettle(const OneEuroParams& p) {
  OneEuroFilter f(p);
  for (int i = 0; i < 30; ++i) f.filter(0.0, i / 30.0);
  for (int i = 30; i < 330; ++i)
    if (f.filter(100.0, i / 30.0) >= 95.0) return i - 30;
  return 300;
}

}  // namespace

TEST(OneEuro, StepFollowedFasterWithBeta) {
  const int slow = samplesToSettle({1.0, 0.0, 1.0});
  const int fast = samplesToSettle({1.0, 0.05, 1.0});
  EXPECT_GT(slow, 10);  // 1 Hz alone is sluggish: tau = 0.16 s
  EXPECT_LT(fast, slow / 2) << "slow " << slow << " fast " << fast;
}

TEST(OneEuro, JitterVarianceReduced) {
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (const double beta : {0.0, 0.01}) {
    OneEuroFilter f({1.0, beta, 1.0});
    double inSum = 0, inSq = 0, outSum = 0, outSq = 0;
    int n = 0;
    for (int i = 0; i < 3000; ++i) {
      const double x = 20.0 + noise(rng);
      const double y = f.filter(x, i / 30.0);
      if (i < 60) continue;  // let the filter settle
      inSum += x, inSq += x * x, outSum += y, outSq += y * y, ++n;
    }
    const double inVar = inSq / n - (inSum / n) * (inSum / n);
    const double outVar = outSq / n - (outSum / n) * (outSum / n);
    EXPECT_LT(outVar, 0.3 * inVar) << "beta " << beta;
    EXPECT_NEAR(outSum / n, 20.0, 0.1);
  }
}

TEST(OneEuro, VectorVersionFiltersEachChannelAlone) {
  const OneEuroParams p{1.5, 0.02, 1.0};
  OneEuroVectorFilter v(p);
  OneEuroFilter a(p), b(p);
  for (int i = 0; i < 50; ++i) {
    const double t = i / 30.0, xa = std::sin(t * 3), xb = 40.0 * (i > 20);
    const std::vector<double> y = v.filter({xa, xb}, t);
    ASSERT_EQ(y.size(), 2u);
    EXPECT_EQ(y[0], a.filter(xa, t));
    EXPECT_EQ(y[1], b.filter(xb, t));
  }
  EXPECT_THROW(v.filter({1.0, 2.0, 3.0}, 10.0), std::invalid_argument);
  v.reset();
  EXPECT_EQ(v.filter({1.0, 2.0, 3.0}, 11.0), (std::vector<double>{1.0, 2.0, 3.0}));
}

TEST(OneEuro, BadParametersAreErrors) {
  EXPECT_THROW(OneEuroFilter({0.0, 0.0, 1.0}), Error);
  EXPECT_THROW(OneEuroFilter({1.0, -0.1, 1.0}), Error);
  EXPECT_THROW(OneEuroFilter({1.0, 0.0, 0.0}), Error);
  EXPECT_THROW(OneEuroVectorFilter({-1.0, 0.0, 1.0}), Error);
}

// ---------------------------------------------------------------- OutputSinks

namespace {

FrameOutput frameFor(const RobotHand& robot, const HandModel& model, int i, bool valid) {
  FrameOutput f;
  f.frame = i;
  f.timeMs = i * 1000.0 / 30.0;
  f.valid = valid;
  f.state = model.openHand({10.0 * i, 0, 450});
  f.state[kIndexFlex] = 0.05 * i;
  f.state[kMiddleAbd] = 0.01 * i - 0.1;
  f.keypoints = model.keypoints(f.state);
  f.robotName = robot.name();
  f.jointNames = robot.jointNames();
  f.jointDeg = robot.anglesDeg(f.state);
  return f;
}

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

}  // namespace

TEST(OutputSinks, CsvHeaderAndRows) {
  const RobotHand robot = gifu();
  const HandModel model = HandModel::defaultModel();
  const std::string path = (tempDir("csv") / "out.csv").string();
  {
    CsvSink sink(path, robot.jointNames());
    for (int i = 0; i < 7; ++i) {
      FrameOutput f = frameFor(robot, model, i, i != 3);
      if (i == 5) f.jointDeg.clear();  // no robot angles: empty cells
      sink.write(f);
    }
  }
  std::istringstream in(readText(path));
  std::string line;
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) rows.push_back(splitCsv(line));
  ASSERT_EQ(rows.size(), 8u);  // header + 7 frames
  const std::vector<std::string>& h = rows[0];
  ASSERT_EQ(h.size(), 3u + 17u + 63u + 20u);
  EXPECT_EQ(h[0], "frame");
  EXPECT_EQ(h[1], "time_ms");
  EXPECT_EQ(h[2], "valid");
  for (int i = 0; i < kStateDim; ++i) EXPECT_EQ(h[3 + static_cast<size_t>(i)], stateName(i));
  EXPECT_EQ(h[19], "thumb_mcp_flex");
  EXPECT_EQ(h[20], "kp0_x");
  EXPECT_EQ(h[22], "kp0_z");
  EXPECT_EQ(h[82], "kp20_z");
  EXPECT_EQ(h[83], "thumb_J1");
  EXPECT_EQ(h[102], "little_J4");
  for (size_t r = 1; r < rows.size(); ++r) {
    ASSERT_EQ(rows[r].size(), h.size()) << "row " << r;
    EXPECT_EQ(std::stoi(rows[r][0]), static_cast<int>(r - 1));
    EXPECT_EQ(rows[r][2], r - 1 == 3 ? "0" : "1");
  }
  const FrameOutput f2 = frameFor(robot, model, 2, true);
  EXPECT_NEAR(std::stod(rows[3][3]), f2.state[kTx], 1e-6);
  EXPECT_NEAR(std::stod(rows[3][82]), f2.keypoints[20].z(), 1e-6);
  EXPECT_NEAR(std::stod(rows[3][86]), f2.jointDeg[3], 1e-6);
  EXPECT_EQ(rows[6][83], "");
  // With the thumb fixed (the paper's model), the paper's 14 state columns.
  const std::string path14 = (tempDir("csv14") / "out.csv").string();
  {
    CsvSink sink(path14, robot.jointNames(), handtrack::kPaperStateDim);
    sink.write(frameFor(robot, model, 0, true));
  }
  std::istringstream in14(readText(path14));
  std::getline(in14, line);
  const std::vector<std::string> h14 = splitCsv(line);
  ASSERT_EQ(h14.size(), 3u + 14u + 63u + 20u);
  EXPECT_EQ(h14[16], "little_abd");
  EXPECT_EQ(h14[17], "kp0_x");
  std::getline(in14, line);
  EXPECT_EQ(splitCsv(line).size(), h14.size());
  EXPECT_THROW(CsvSink("/nonexistent_dir/out.csv"), Error);
}

TEST(OutputSinks, UdpTargetParsing) {
  const UdpTarget a = parseUdpTarget("127.0.0.1:9000");
  EXPECT_EQ(a.ipv4, "127.0.0.1");
  EXPECT_EQ(a.port, 9000);
  const UdpTarget b = parseUdpTarget("localhost:5005");
  EXPECT_EQ(b.ipv4, "127.0.0.1");
  EXPECT_EQ(b.port, 5005);
  for (const std::string bad : {"", "9000", "robot.local:9000", "127.0.0.1:", "127.0.0.1:0",
                                "127.0.0.1:70000", "127.0.0.1:90a", ":9000", "127.0.0:9000",
                                "127.0.0.1:-5"}) {
    try {
      parseUdpTarget(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("--udp"), std::string::npos) << e.what();
    }
  }
}

namespace {

// A receiver on 127.0.0.1 with an ephemeral port; closes itself.
struct Receiver {
  int fd = -1;
  int port = 0;
  Receiver() {
    fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = 0;
    inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) return;
    socklen_t len = sizeof addr;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    port = ntohs(addr.sin_port);
    timeval tv{2, 0};  // a lost datagram fails the test instead of hanging it
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~Receiver() { ::close(fd); }
  Receiver(const Receiver&) = delete;
  Receiver& operator=(const Receiver&) = delete;
  std::optional<std::string> receive() const {
    std::vector<char> buf(65536);
    const ssize_t n = ::recv(fd, buf.data(), buf.size(), 0);
    if (n < 0) return std::nullopt;
    return std::string(buf.data(), static_cast<size_t>(n));
  }
};

}  // namespace

// Nobody listening (a port that was just free again), or a receiver that never reads: the
// sink neither throws nor waits, so tracking goes on; the receiver that does not read holds
// at most its queue.
TEST(OutputSinks, UdpToAnAbsentOrStalledReceiverNeverStopsTheSink) {
  const RobotHand robot = gifu();
  const HandModel model = HandModel::defaultModel();
  int absentPort = 0;
  {
    Receiver gone;
    absentPort = gone.port;
  }
  Receiver stalled;  // bound, never read
  ASSERT_GT(absentPort, 0);
  ASSERT_GT(stalled.port, 0);
  for (const int port : {absentPort, stalled.port}) {
    UdpSink sink("127.0.0.1", port);
    for (int i = 0; i < 5000; ++i) EXPECT_NO_THROW(sink.write(frameFor(robot, model, i, true))) << "frame " << i;
  }
  // The stalled receiver got the first datagrams, whole.
  const std::optional<std::string> first = stalled.receive();
  ASSERT_TRUE(first);
  EXPECT_EQ(nlohmann::ordered_json::parse(*first).at("frame").get<int>(), 0);
}

TEST(OutputSinks, UdpSendsEveryFrameAndHoldsTheLastValidCommand) {
  const RobotHand robot = gifu();
  const HandModel model = HandModel::defaultModel();
  Receiver rx;
  ASSERT_GT(rx.port, 0);
  UdpSink sink("127.0.0.1", rx.port);
  // 0-1 invalid before any valid frame, 2-9 valid, 10-13 lost (with a different, wrong
  // estimate and angles that must not be sent), 14 "valid" but not finite, 15-19 valid.
  std::vector<FrameOutput> frames;
  for (int i = 0; i < 20; ++i) {
    const bool valid = !(i < 2 || (i >= 10 && i <= 13));
    FrameOutput f = frameFor(robot, model, i, valid);
    if (!valid) {
      f.state[kIndexFlex] = 0, f.state[kMiddleFlex] = 0;
      f.jointDeg.assign(f.jointDeg.size(), 0.0);  // the "slam it open" command
    }
    if (i == 14) f.jointDeg[5] = NAN;
    frames.push_back(f);
    sink.write(f);
  }
  std::vector<double> last;
  for (int i = 0; i < 20; ++i) {
    const std::optional<std::string> msg = rx.receive();
    ASSERT_TRUE(msg) << "datagram " << i << " not received";
    const nlohmann::ordered_json j = nlohmann::ordered_json::parse(*msg);  // throws if not JSON
    EXPECT_EQ(j.at("frame").get<int>(), i);
    EXPECT_NEAR(j.at("time_ms").get<double>(), frames[static_cast<size_t>(i)].timeMs, 1e-9);
    EXPECT_EQ(j.at("robot").get<std::string>(), "gifu_hand3");
    const bool sentValid = frames[static_cast<size_t>(i)].valid && i != 14;
    EXPECT_EQ(j.at("valid").get<bool>(), sentValid) << "frame " << i;
    if (i < 2) {
      EXPECT_TRUE(j.at("joints").is_null()) << *msg;
      continue;
    }
    const auto& joints = j.at("joints");
    ASSERT_TRUE(joints.is_object());
    std::vector<std::string> names;
    std::vector<double> values;
    for (const auto& [k, v] : joints.items()) names.push_back(k), values.push_back(v.get<double>());
    EXPECT_EQ(names, robot.jointNames());
    if (sentValid) {
      EXPECT_EQ(values, frames[static_cast<size_t>(i)].jointDeg) << "frame " << i;
      last = values;
    } else {
      EXPECT_EQ(values, last) << "frame " << i << " is not the last valid command";
    }
  }
  EXPECT_EQ(last, frames[19].jointDeg);
  EXPECT_NE(frames[13].jointDeg, frames[9].jointDeg);  // the test would notice a leak
}

// ---------------------------------------------------------------- Overlay

namespace {

double pointSegmentDistance(const cv::Point2d& p, const cv::Point2d& a, const cv::Point2d& b) {
  const cv::Point2d d = b - a;
  const double l2 = d.dot(d);
  const double t = l2 > 0 ? std::clamp((p - a).dot(d) / l2, 0.0, 1.0) : 0.0;
  return cv::norm(p - (a + t * d));
}

cv::Mat1b changedPixels(const cv::Mat& before, const cv::Mat& after) {
  cv::Mat diff;
  cv::absdiff(before, after, diff);
  cv::Mat1b grey;
  cv::cvtColor(diff, grey, cv::COLOR_BGR2GRAY);
  return grey > 0;
}

// Distance from p to the nearest changed pixel (inf when there is none).
double nearestChanged(const cv::Mat1b& changed, const cv::Point2d& p) {
  double best = INFINITY;
  for (int y = 0; y < changed.rows; ++y)
    for (int x = 0; x < changed.cols; ++x)
      if (changed(y, x)) best = std::min(best, std::hypot(x - p.x, y - p.y));
  return best;
}

struct Axis {
  cv::Point2d a, b;
  double ra = 0, rb = 0;  // pixels
};

std::vector<Axis> pinholeAxes(const Segments& segs, const PinholeView& v) {
  std::vector<Axis> out;
  const double f = 0.5 * (v.fx + v.fy);
  auto px = [&](const Eigen::Vector3d& w) {
    const Eigen::Vector3d c = v.R * w + v.t;
    return std::make_pair(cv::Point2d(v.fx * c.x() / c.z() + v.cx, v.fy * c.y() / c.z() + v.cy), c.z());
  };
  for (const Segment& s : segs) {
    const auto [a, za] = px(s.a);
    const auto [b, zb] = px(s.b);
    out.push_back({a, b, f * s.ra / za, f * s.rb / zb});
  }
  return out;
}

}  // namespace

TEST(Overlay, FullResolutionOutlineLiesOnTheTruth) {
  WorkloadSpec spec;
  spec.particles = 1;
  const Workload w = makeWorkload(spec);
  const cv::Mat before = w.frames[kLeft];
  cv::Mat after = before.clone();
  drawHandOverlay(after, w.model, w.truth, w.camera, kLeft);
  const cv::Mat1b changed = changedPixels(before, after);
  ASSERT_GT(cv::countNonZero(changed), 200);

  // The synthetic camera has no distortion, so the full-resolution pinhole is the truth.
  const std::vector<Axis> axes = pinholeAxes(w.model.segments(w.truth), w.camera.pinholeView(kLeft, w.camera.imageSize()));
  const Keypoints kp = w.model.keypoints(w.truth);
  std::vector<Eigen::Vector3d> kpv(kp.begin(), kp.end());
  const std::vector<cv::Point2d> kpx = w.camera.project(kLeft, kpv);
  for (const int tip : {4, 8, 12, 16, 20})
    EXPECT_LE(nearestChanged(changed, kpx[static_cast<size_t>(tip)]), 3.0) << "keypoint " << tip;

  double maxR = 0;
  for (const Axis& a : axes) maxR = std::max({maxR, a.ra, a.rb});
  int far = 0;
  for (int y = 0; y < changed.rows; ++y)
    for (int x = 0; x < changed.cols; ++x) {
      if (!changed(y, x)) continue;
      double d = INFINITY;
      for (const Axis& a : axes) d = std::min(d, pointSegmentDistance({1.0 * x, 1.0 * y}, a.a, a.b));
      far += d > maxR + 3.0;
    }
  EXPECT_EQ(far, 0);
}

TEST(Overlay, ProcessingViewOutlineAtTheProjectedRadius) {
  WorkloadSpec spec;
  spec.particles = 1;
  const Workload w = makeWorkload(spec);
  const cv::Size proc(320, 240);
  cv::Mat before;
  cv::resize(w.frames[kRight], before, proc, 0, 0, cv::INTER_AREA);
  const PinholeView view = w.camera.pinholeView(kRight, proc);
  OverlayStyle style;
  style.keypointRadius = 0;  // outlines only: each must sit one radius off its axis
  style.antialias = false;
  cv::Mat after = before.clone();
  drawHandOverlay(after, w.model, w.truth, view, style);
  const cv::Mat1b changed = changedPixels(before, after);
  int checked = 0;
  for (const Axis& a : pinholeAxes(w.model.segments(w.truth), view)) {
    const cv::Point2d d = a.b - a.a;
    const double len = cv::norm(d);
    if (len < 2 * std::max(a.ra, a.rb)) continue;  // short, foreshortened: no clear side line
    const cv::Point2d n(-d.y / len, d.x / len);
    const cv::Point2d mid = 0.5 * (a.a + a.b);
    const double r = 0.5 * (a.ra + a.rb);
    for (const double side : {-1.0, 1.0}) {
      EXPECT_LE(nearestChanged(changed, mid + side * r * n), 1.5);
      ++checked;
    }
    // Nothing drawn on the axis itself half way (outlines, not filled shapes), unless
    // another segment's outline crosses there.
  }
  EXPECT_GE(checked, 20);
}

TEST(Overlay, FullResolutionUsesTheLensDistortion) {
  CameraIntrinsics in;
  in.K = cv::Matx33d(525, 0, 320, 0, 525, 240, 0, 0, 1);
  in.distortion = (cv::Mat_<double>(1, 5) << -0.35, 0.12, 0, 0, 0);
  const StereoCamera cam =
      StereoCamera::fromParts({640, 480}, in, in, cv::Matx33d::eye(), cv::Vec3d(-90, 0, 0));
  const HandModel model = HandModel::defaultModel();
  HandState s = model.openHand({170, 120, 380});  // off centre, where distortion is strong
  const Keypoints kp = model.keypoints(s);
  std::vector<Eigen::Vector3d> kpv(kp.begin(), kp.end());
  OverlayStyle style;
  style.outlines = false;
  style.antialias = false;
  for (const int view : {kLeft, kRight}) {
    cv::Mat img(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
    drawHandOverlay(img, model, s, cam, view, style);
    const cv::Mat1b changed = changedPixels(cv::Mat(480, 640, CV_8UC3, cv::Scalar(0, 0, 0)), img);
    const std::vector<cv::Point2d> distorted = cam.project(view, kpv);
    const PinholeView pin = cam.pinholeView(view, {640, 480});
    int differing = 0, hitUndistorted = 0;
    for (size_t k = 0; k < kpv.size(); ++k) {
      EXPECT_LE(nearestChanged(changed, distorted[k]), 1.0) << "view " << view << " kp " << k;
      const Eigen::Vector3d c = pin.R * kpv[k] + pin.t;
      const cv::Point2d p(pin.fx * c.x() / c.z() + pin.cx, pin.fy * c.y() / c.z() + pin.cy);
      if (cv::norm(p - distorted[k]) > 8) {
        ++differing;
        // Keypoints lie close together, so a neighbour's dot may cover this spot by chance.
        hitUndistorted += nearestChanged(changed, p) <= 1.0;
      }
    }
    EXPECT_GE(differing, 5) << "the test's distortion is too weak to tell";
    EXPECT_LT(hitUndistorted, differing / 3) << "dots drawn at the undistorted places";
  }
}

TEST(Overlay, ColoursDifferPerPart) {
  for (int a = 0; a < 6; ++a)
    for (int b = a + 1; b < 6; ++b) EXPECT_NE(partColour(a), partColour(b));
  const auto outline = roundConeOutline({10, 10}, 5, {40, 10}, 3);
  for (const cv::Point2d& p : outline) {
    // Every outline point lies on the hull boundary: distance ~0 to the 2D round cone.
    float t = 0;
    const RoundCone2D c = makeRoundCone2D(10, 10, 5, 40, 10, 3);
    EXPECT_NEAR(roundConeDistance2D(c, static_cast<float>(p.x), static_cast<float>(p.y), t), 0.0, 1e-3);
  }
}

TEST(Overlay, SideBySideJoinsAndConverts) {
  const cv::Mat l(240, 320, CV_8UC3, cv::Scalar(1, 2, 3));
  const cv::Mat r(480, 640, CV_8UC1, cv::Scalar(9));
  const cv::Mat s = sideBySide(l, r);
  EXPECT_EQ(s.size(), cv::Size(640, 240));
  EXPECT_EQ(s.type(), CV_8UC3);
  EXPECT_EQ(s.at<cv::Vec3b>(10, 10), cv::Vec3b(1, 2, 3));
  EXPECT_EQ(s.at<cv::Vec3b>(10, 400), cv::Vec3b(9, 9, 9));
}

TEST(Overlay, WriterPngFolder) {
  const auto dir = tempDir("png") / "frames";
  OverlayWriter wr(dir.string(), 30);
  EXPECT_FALSE(wr.isVideo());
  for (int i = 0; i < 3; ++i) wr.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(i * 40, 0, 0)));
  EXPECT_EQ(wr.framesWritten(), 3);
  for (const char* n : {"000000.png", "000001.png", "000002.png"}) {
    const cv::Mat m = cv::imread((dir / n).string());
    ASSERT_FALSE(m.empty()) << n;
    EXPECT_EQ(m.size(), cv::Size(64, 48));
  }
  EXPECT_THROW(wr.write(cv::Mat(10, 10, CV_8UC3)), Error);
}

TEST(Overlay, WriterAviVideo) {
  const std::string path = (tempDir("avi") / "overlay.avi").string();
  {
    OverlayWriter wr(path, 30, {64, 48});
    EXPECT_TRUE(wr.isVideo());
    for (int i = 0; i < 5; ++i) wr.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(0, i * 50, 0)));
  }
  cv::VideoCapture cap(path);
  ASSERT_TRUE(cap.isOpened());
  int n = 0;
  cv::Mat m;
  while (cap.read(m)) {
    EXPECT_EQ(m.size(), cv::Size(64, 48));
    ++n;
  }
  EXPECT_EQ(n, 5);
}

TEST(Overlay, WriterErrorsNameTheFile) {
  auto message = [](const std::string& path, cv::Size size) {
    try {
      OverlayWriter wr(path, 30, size);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("/nonexistent_dir/x.avi", {64, 48}).find("/nonexistent_dir/x.avi"), std::string::npos);
  EXPECT_NE(message("/nonexistent_dir/x.mp4", {64, 48}).find("/nonexistent_dir/x.mp4"), std::string::npos);
  EXPECT_NE(message("clip.mkv", {}).find("clip.mkv"), std::string::npos);
  const auto file = tempDir("errs") / "plainfile";
  std::ofstream(file) << "x";
  EXPECT_NE(message((file / "frames").string(), {}).find("plainfile"), std::string::npos);
}

TEST(Overlay, LiveWindowWithoutDisplaySaysSoOnce) {
  EXPECT_FALSE(displayAvailable(nullptr, nullptr));
  EXPECT_FALSE(displayAvailable("", ""));
  EXPECT_TRUE(displayAvailable(":0", nullptr));
  EXPECT_TRUE(displayAvailable(nullptr, "wayland-0"));
  std::ostringstream log;
  LiveWindow win("handtrack", log, false);
  EXPECT_FALSE(win.active());
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(win.show(cv::Mat(10, 10, CV_8UC3)));
  const std::string text = log.str();
  EXPECT_NE(text.find("no display"), std::string::npos);
  EXPECT_EQ(text.find("no display"), text.rfind("no display"));
}
