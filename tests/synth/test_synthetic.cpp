// `handtrack synth` (paper V.B): the real program renders a sequence, and its files are
// checked against the model, the camera and the motion scripts.
#include <gtest/gtest.h>

#include "cli_run.hpp"
#include "temp_dir.hpp"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "handtrack/model/hand_model.hpp"
#include "handtrack/synth/motion.hpp"
#include "handtrack/camera/sequence_io.hpp"
#include "handtrack/camera/stereo_camera.hpp"
#include "handtrack/synth/synthetic_sequence.hpp"
#include "handtrack/synth/renderer.hpp"
#include <opencv2/imgproc.hpp>

using namespace handtrack;
namespace fs = std::filesystem;

namespace {

using TempDir = handtrack::testing::TempDir;

using handtrack::testing::CliRun;
using handtrack::testing::readFile;
using handtrack::testing::runCli;

std::string framePng(const std::string& dir, int view, int frame) { return framePath(dir, view, frame); }
std::string depthPng(const std::string& dir, int view, int frame) {
  return (fs::path(dir) / "depth" / fs::path(framePath("", view, frame))).string();
}

int countPngs(const std::string& dir) {
  int n = 0;
  if (!fs::is_directory(dir)) return -1;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().extension() == ".png";
  return n;
}

// The global pose (first six DOF) with the fingers of posture `number`.
HandState postureAt(const HandModel& m, int number, const HandState& like) {
  HandState pose = HandState::Zero();
  pose.head<6>() = like.head<6>();
  return posture(m, number, pose);
}

}  // namespace

// One test for the whole 300-frame sequence, so that it is rendered once however the tests
// are run (ctest runs each test in its own process).
TEST(Synthetic, TransitionsSequenceOnDisk) {
  TempDir tmp;
  const std::string dir = tmp.path("seq");
  const auto t0 = std::chrono::steady_clock::now();
  const CliRun run =
      runCli("synth --out '" + dir + "' --frames 300 --motion transitions --seed 1 --depth", tmp);
  ASSERT_EQ(run.exitCode, 0) << run.err;
  std::cout << "[          ] synth of 300 frames took "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
            << " s\n";
  EXPECT_NE(run.err.find("wrote 300 stereo frames"), std::string::npos) << run.err;

  const HandModel model = HandModel::defaultModel();
  constexpr int kFrames = 300;

  {
    SCOPED_TRACE("files");
    EXPECT_EQ(countPngs(dir + "/left"), kFrames);
    EXPECT_EQ(countPngs(dir + "/right"), kFrames);
    EXPECT_EQ(countPngs(dir + "/depth/left"), kFrames);
    EXPECT_EQ(countPngs(dir + "/depth/right"), kFrames);
    EXPECT_EQ(countSequenceFrames(dir), kFrames);
    for (int f = 0; f < kFrames; ++f) {
      for (int v = 0; v < 2; ++v) {
        const cv::Mat img = cv::imread(framePng(dir, v, f), cv::IMREAD_UNCHANGED);
        ASSERT_FALSE(img.empty()) << framePng(dir, v, f);
        ASSERT_EQ(img.type(), CV_8UC3) << framePng(dir, v, f);
        ASSERT_EQ(img.size(), cv::Size(640, 480)) << framePng(dir, v, f);
      }
    }
  }

  StereoCamera cam;
  {
    SCOPED_TRACE("calibration");
    ASSERT_NO_THROW(cam = StereoCamera::load(dir + "/calib.yml"));
    const StereoCamera expect = defaultSyntheticCamera();
    EXPECT_EQ(cam.imageSize(), cv::Size(640, 480));
    for (int v = 0; v < 2; ++v)
      for (int i = 0; i < 9; ++i)
        EXPECT_DOUBLE_EQ(cam.intrinsics(v).K.val[i], expect.intrinsics(v).K.val[i]) << v << i;
    EXPECT_NEAR(cv::norm(cam.T() - cv::Vec3d(-90, 0, 0)), 0.0, 1e-9);
    EXPECT_NEAR(cv::norm(cam.R(), cv::Matx33d::eye()), 0.0, 1e-9);
  }

  std::vector<FrameRecord> truth;
  {
    SCOPED_TRACE("truth.jsonl");
    ASSERT_NO_THROW(truth = readJsonLines(dir + "/truth.jsonl"));
    ASSERT_EQ(truth.size(), size_t(kFrames));
    const std::vector<MotionFrame> motion = makeMotion("transitions", model, kFrames, 1);
    for (int f = 0; f < kFrames; ++f) {
      const FrameRecord& r = truth[size_t(f)];
      EXPECT_EQ(r.frame, f);
      EXPECT_NEAR(r.timeMs, f * 1000.0 / 30.0, 1e-6);
      EXPECT_TRUE(r.valid);
      EXPECT_LT((r.state - motion[size_t(f)].state).cwiseAbs().maxCoeff(), 1e-9) << f;
      EXPECT_EQ(r.phase, motion[size_t(f)].phase) << f;
      const Keypoints k = model.keypoints(r.state);
      for (int j = 0; j < kNumKeypoints; ++j)
        ASSERT_LT((r.keypoints[size_t(j)] - k[size_t(j)]).norm(), 1e-9) << "frame " << f << " kp " << j;
      EXPECT_EQ(r.extra.value("hand_side", ""), "right") << f;
    }
  }

  {
    SCOPED_TRACE("keypoints project onto the rendered hand");
    int checked = 0;
    for (int f = 0; f < kFrames; f += 10) {
      const FrameRecord& r = truth[size_t(f)];
      const std::vector<Eigen::Vector3d> world(r.keypoints.begin(), r.keypoints.end());
      for (int v = 0; v < 2; ++v) {
        const cv::Mat depth = cv::imread(depthPng(dir, v, f), cv::IMREAD_UNCHANGED);
        ASSERT_EQ(depth.type(), CV_16UC1) << depthPng(dir, v, f);
        ASSERT_EQ(depth.size(), cv::Size(640, 480));
        const int handPixels = cv::countNonZero(depth);
        EXPECT_GT(handPixels, 3000) << "frame " << f << " view " << v;
        EXPECT_LT(handPixels, 60000) << "frame " << f << " view " << v;
        const std::vector<cv::Point2d> px = cam.project(v, world);
        for (int j = 0; j < kNumKeypoints; ++j) {
          // Each keypoint lies inside the model, so the ray through it meets the hand's
          // surface in front of it: a hand pixel no farther than the keypoint.
          const cv::Vec3d X(world[size_t(j)].x(), world[size_t(j)].y(), world[size_t(j)].z());
          const double kz = v == kLeft ? X[2] : (cam.R() * X + cam.T())[2];
          const int x = int(std::lround(px[size_t(j)].x)), y = int(std::lround(px[size_t(j)].y));
          bool hand = false, inFront = false;
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const int xx = x + dx, yy = y + dy;
              if (xx < 0 || yy < 0 || xx >= depth.cols || yy >= depth.rows) continue;
              const uint16_t d = depth.at<uint16_t>(yy, xx);
              if (d == 0) continue;
              hand = true;
              inFront = inFront || d <= kz + 1.0;
            }
          EXPECT_TRUE(hand) << "frame " << f << " view " << v << " keypoint " << j << " at "
                            << px[size_t(j)];
          EXPECT_TRUE(inFront) << "frame " << f << " view " << v << " keypoint " << j;
          ++checked;
        }
      }
    }
    EXPECT_EQ(checked, 30 * 2 * kNumKeypoints);
  }

  {
    SCOPED_TRACE("transitions phases");
    std::map<std::pair<int, int>, std::set<std::string>> phases;
    for (const FrameRecord& r : truth) phases[{r.fromPosture, r.toPosture}].insert(r.phase);
    int pairs = 0;
    for (int a = 1; a <= kNumPostures; ++a)
      for (int b = 1; b <= kNumPostures; ++b) {
        if (a == b) continue;
        ++pairs;
        const std::set<std::string> both = {"change", "hold"};
        EXPECT_EQ(phases[std::make_pair(a, b)], both) << a << "->" << b;
      }
    EXPECT_EQ(pairs, 20);
    // The first frames hold posture 1, before any change.
    EXPECT_EQ(truth[0].phase, "hold");
    EXPECT_EQ(truth[0].toPosture, 1);
    // Each hold shows its target posture; changes run from one posture to the next, each
    // starting where the last ended, without jumps.
    int lastTo = 1;
    for (size_t f = 0; f < truth.size(); ++f) {
      const FrameRecord& r = truth[f];
      ASSERT_TRUE(r.phase == "hold" || r.phase == "change") << f << " " << r.phase;
      if (r.phase == "hold") {
        EXPECT_LT((r.state - postureAt(model, r.toPosture, r.state)).cwiseAbs().maxCoeff(), 1e-9)
            << f;
      }
      if (f > 0 && (r.fromPosture != truth[f - 1].fromPosture ||
                    r.toPosture != truth[f - 1].toPosture)) {
        EXPECT_EQ(r.fromPosture, lastTo) << f;
        EXPECT_EQ(r.phase, "change") << f;
        lastTo = r.toPosture;
      }
      if (f > 0) {
        EXPECT_LT((r.state - truth[f - 1].state).cwiseAbs().maxCoeff(), 0.6) << f;
        // The global pose stays put in `transitions`.
        EXPECT_LT((r.state.head<6>() - truth[0].state.head<6>()).cwiseAbs().maxCoeff(), 1e-9);
      }
    }
  }
}

TEST(Synthetic, SameSeedSameImagesOtherSeedOtherImages) {
  TempDir tmp;
  const std::string opts = " --frames 3 --background clutter --noise 2 --motion sweep";
  for (const auto& [name, seed] : {std::pair{"a", 5}, std::pair{"b", 5}, std::pair{"c", 6}}) {
    const CliRun r = runCli("synth --out '" + tmp.path(name) + "' --seed " +
                                         std::to_string(seed) + opts,
                                     tmp);
    ASSERT_EQ(r.exitCode, 0) << r.err;
  }
  int differ = 0;
  for (int f = 0; f < 3; ++f) {
    for (int v = 0; v < 2; ++v) {
      const std::string a = readFile(framePng(tmp.path("a"), v, f));
      const std::string b = readFile(framePng(tmp.path("b"), v, f));
      const std::string c = readFile(framePng(tmp.path("c"), v, f));
      ASSERT_GT(a.size(), 10000u) << framePng(tmp.path("a"), v, f);
      EXPECT_TRUE(a == b) << "frame " << f << " view " << v << " differs for the same seed";
      differ += a != c;
      // Different images, not just different bytes.
      const cv::Mat ia = cv::imread(framePng(tmp.path("a"), v, f));
      const cv::Mat ic = cv::imread(framePng(tmp.path("c"), v, f));
      ASSERT_EQ(ia.size(), ic.size());
      EXPECT_GT(cv::norm(ia, ic, cv::NORM_L1) / double(ia.total()), 5.0);
    }
  }
  EXPECT_EQ(differ, 6);
  EXPECT_TRUE(readFile(tmp.path("a") + "/truth.jsonl") == readFile(tmp.path("b") + "/truth.jsonl"));
  EXPECT_TRUE(readFile(tmp.path("a") + "/truth.jsonl") != readFile(tmp.path("c") + "/truth.jsonl"));
  EXPECT_TRUE(readFile(tmp.path("a") + "/calib.yml") == readFile(tmp.path("b") + "/calib.yml"));
}

TEST(Synthetic, SweepMovesEveryDof) {
  const HandModel model = HandModel::defaultModel();
  const std::vector<MotionFrame> sweep = makeMotion("sweep", model, 300, 1);
  ASSERT_EQ(sweep.size(), 300u);
  HandState lo = sweep[0].state, hi = sweep[0].state, maxStep = HandState::Zero();
  for (size_t f = 0; f < sweep.size(); ++f) {
    const HandState& s = sweep[f].state;
    lo = lo.cwiseMin(s);
    hi = hi.cwiseMax(s);
    if (f > 0) maxStep = maxStep.cwiseMax((s - sweep[f - 1].state).cwiseAbs());
    EXPECT_EQ(model.limits().clamp(s), s) << f;
    EXPECT_TRUE(sweep[f].phase.empty());
  }
  const JointLimits& lim = model.limits();
  for (int i = 0; i < kStateDim; ++i) {
    const double range = hi[i] - lo[i];
    double need = 0;
    if (i < 3) need = 60;                     // mm
    else if (i < 6) need = 0.4;               // rad, global rotation
    else need = 0.6 * (lim.hi[i] - lim.lo[i]);  // most of each finger joint's range
    EXPECT_GT(range, need) << stateName(i) << ": " << lo[i] << " .. " << hi[i];
    // Smooth: no DOF jumps between frames.
    EXPECT_LT(maxStep[i], i < 3 ? 5.0 : 0.1) << stateName(i);
  }
  // The wrist stays 380-560 mm from the camera.
  EXPECT_GE(lo[kTz], 380 - 1e-9);
  EXPECT_LE(hi[kTz], 560 + 1e-9);

  // The program writes exactly this motion.
  TempDir tmp;
  const CliRun r =
      runCli("synth --out '" + tmp.path("s") + "' --frames 6 --motion sweep --seed 1", tmp);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::vector<FrameRecord> truth = readJsonLines(tmp.path("s") + "/truth.jsonl");
  ASSERT_EQ(truth.size(), 6u);
  for (size_t f = 0; f < truth.size(); ++f) {
    EXPECT_LT((truth[f].state - sweep[f].state).cwiseAbs().maxCoeff(), 1e-9) << f;
    EXPECT_TRUE(truth[f].phase.empty()) << f;
  }
  EXPECT_FALSE(fs::exists(tmp.path("s") + "/depth"));  // only with --depth
  // Another seed, another sweep.
  const std::vector<MotionFrame> other = makeMotion("sweep", model, 300, 2);
  EXPECT_GT((other[100].state - sweep[100].state).cwiseAbs().maxCoeff(), 0.05);
}

TEST(Synthetic, BadOptionsFailNamingTheOption) {
  TempDir tmp;
  struct Case {
    std::string args, mustName;
  };
  const std::vector<Case> cases = {
      {"--motion nope", "--motion"},
      {"--frames 0", "--frames"},
      {"--frames -5", "--frames"},
      {"--background x", "--background"},
      {"--noise -1", "--noise"},
      {"--hand /nonexistent.yml", "/nonexistent.yml"},
      {"--absent 5", "--absent"},
      {"--absent 9-3", "--absent"},
      {"--absent a-b", "--absent"},
      {"--absent -4", "--absent"},
      {"--white-balance 1,1", "--white-balance"},
      {"--white-balance 1,0,1", "--white-balance"},
      {"--skin-value 2", "--skin-value"},
      {"--skin-objects -1", "--skin-objects"},
  };
  for (const Case& c : cases) {
    const std::string out = tmp.path("bad");
    const CliRun r = runCli("synth --out '" + out + "' " + c.args, tmp);
    EXPECT_NE(r.exitCode, 0) << c.args;
    EXPECT_NE(r.err.find(c.mustName), std::string::npos)
        << c.args << ": stderr does not name " << c.mustName << ":\n" << r.err;
    // The bad value itself is quoted where there is one.
    if (c.args == "--motion nope") {
      EXPECT_NE(r.err.find("nope"), std::string::npos) << r.err;
    }
    if (c.args == "--background x") {
      EXPECT_NE(r.err.find("'x'"), std::string::npos) << r.err;
    }
    // Nothing is rendered.
    EXPECT_FALSE(fs::exists(out + "/truth.jsonl")) << c.args;
    std::error_code ec;
    fs::remove_all(out, ec);
  }
  // Without --out.
  const CliRun r = runCli("synth --frames 2", tmp);
  EXPECT_NE(r.exitCode, 0);
  EXPECT_NE(r.err.find("--out"), std::string::npos) << r.err;
}

// `--absent A-B`: those frames show the scene without the hand (no skin where the hand was,
// the background unchanged) and their truth says valid: false; `--distractor` adds a
// face-sized skin-coloured ellipsoid, seen in both views at its depth's disparity, that
// stays in view with or without the hand.
TEST(Synthetic, AbsentFramesAndTheDistractor) {
  TempDir tmp;
  const std::string dir = tmp.path("seq");
  const CliRun r = runCli("synth --out '" + dir + "' --frames 6 --absent 2-3 --distractor", tmp);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto truth = readJsonLines(dir + "/truth.jsonl");
  ASSERT_EQ(truth.size(), 6u);
  for (int i = 0; i < 6; ++i)
    EXPECT_EQ(truth[static_cast<size_t>(i)].valid, i < 2 || i > 3) << "frame " << i;
  const StereoCamera cam = StereoCamera::load(dir + "/calib.yml");
  const Distractor face;
  for (int v = 0; v < 2; ++v) {
    const cv::Mat3b with = cv::imread(framePng(dir, v, 1)), without = cv::imread(framePng(dir, v, 2));
    // The palm's place differs between a frame with the hand and one without ...
    const cv::Point2d palm = cam.project(v, {0.5 * (truth[1].keypoints[0] + truth[1].keypoints[9])})[0];
    EXPECT_GT(cv::norm(with(cv::Point(palm)), without(cv::Point(palm))), 30.0) << "view " << v;
    // ... and without the hand that place shows what frame 3 (also absent) shows there.
    const cv::Mat3b alsoWithout = cv::imread(framePng(dir, v, 3));
    EXPECT_EQ(without(cv::Point(palm)), alsoWithout(cv::Point(palm))) << "view " << v;
    // The distractor's centre is skin-coloured (red over blue) in every frame, and the place
    // where it is in the other view is not.
    const cv::Point2d c = cam.project(v, {face.centre})[0];
    const cv::Point2d o = cam.project(1 - v, {face.centre})[0];
    for (const cv::Mat3b* img : {&with, &without}) {
      const cv::Vec3b px = (*img)(cv::Point(c));
      EXPECT_GT(px[2], px[0] + 20) << "view " << v << ": distractor not skin-coloured at " << c;
    }
    EXPECT_GT(std::abs(c.x - o.x), 40.0) << "no disparity between the views";
  }
  // Without --distractor the same place shows the background.
  const std::string plain = tmp.path("plain");
  ASSERT_EQ(runCli("synth --out '" + plain + "' --frames 1", tmp).exitCode, 0);
  const cv::Point2d c = cam.project(kLeft, {face.centre})[0];
  EXPECT_NE(cv::imread(framePng(plain, kLeft, 0)).at<cv::Vec3b>(cv::Point(c)),
            cv::imread(framePng(dir, kLeft, 0)).at<cv::Vec3b>(cv::Point(c)));
}

// `--roll 180` turns the whole motion about the left camera's axis, so the bare forearm comes
// in from the top instead of the bottom; `--converge 60` turns the right camera 60 degrees
// toward a point 450 mm ahead, where both see the hand; a convergence out of range is refused.
TEST(Synthetic, RollAndConvergingRig) {
  TempDir tmp;
  const auto synth = [&](const std::string& name, const std::string& args) {
    const CliRun r = runCli("synth --out '" + tmp.path(name) + "' --frames 1 --depth " + args, tmp);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return tmp.path(name);
  };
  const std::string upright = synth("upright", "--forearm"), rolled = synth("rolled", "--forearm --roll 180");
  const FrameRecord a = readJsonLines(upright + "/truth.jsonl").at(0), b = readJsonLines(rolled + "/truth.jsonl").at(0);
  for (int j = 0; j < kNumKeypoints; ++j) {
    const Eigen::Vector3d& p = a.keypoints[size_t(j)];
    EXPECT_LT((b.keypoints[size_t(j)] - Eigen::Vector3d(-p.x(), -p.y(), p.z())).norm(), 1e-6) << j;
  }
  const auto edgeRow = [](const std::string& dir, int row) {
    const cv::Mat depth = cv::imread(depthPng(dir, kLeft, 0), cv::IMREAD_UNCHANGED);
    return cv::countNonZero(depth.row(row < 0 ? depth.rows - 1 : row));
  };
  EXPECT_GT(edgeRow(upright, -1), 10) << "the forearm leaves by the bottom";
  EXPECT_EQ(edgeRow(upright, 0), 0);
  EXPECT_GT(edgeRow(rolled, 0), 10) << "turned, by the top";
  EXPECT_EQ(edgeRow(rolled, -1), 0);

  const std::string converging = synth("converging", "--converge 60");
  const StereoCamera cam = StereoCamera::load(converging + "/calib.yml");
  // The right camera's axis in the left camera's frame: 60 degrees from the left's.
  const cv::Vec3d axis = cam.R().t() * cv::Vec3d(0, 0, 1);
  EXPECT_NEAR(std::acos(axis[2]) * 180.0 / 3.14159265358979, 60.0, 1e-6);
  for (int v = 0; v < 2; ++v)
    EXPECT_GT(cv::countNonZero(cv::imread(depthPng(converging, v, 0), cv::IMREAD_UNCHANGED)), 2000) << "view " << v;
  const CliRun bad = runCli("synth --out '" + tmp.path("bad") + "' --frames 1 --converge 130", tmp);
  EXPECT_NE(bad.exitCode, 0);
  EXPECT_NE(bad.err.find("--converge"), std::string::npos) << bad.err;
}

// The colour options: `--white-balance` scales the channels of the whole image, `--skin-value`
// sets the skin's brightest channel, `--skin-objects` adds skin-hued panels to the background
// and leaves the hand's pixels as they were.
TEST(Synthetic, ColourOptions) {
  const HandModel model = HandModel::defaultModel();
  const StereoCamera camera = defaultSyntheticCamera();
  const Segments segs = model.segments(posture(model, 1, transitionsPose()));
  const auto frame = [&](const RenderOptions& ro) { return Renderer(camera, ro).render(segs, kLeft, 0); };
  const RenderedView plain = frame(RenderOptions{});
  const cv::Mat1b hand = plain.depth < 1e6f;
  ASSERT_GT(cv::countNonZero(hand), 1000);

  RenderOptions cold;
  cold.whiteBalance = cv::Vec3f(1.25f, 1.f, 0.75f);
  const cv::Scalar a = cv::mean(plain.colour, hand), b = cv::mean(frame(cold).colour, hand);
  EXPECT_NEAR(b[0], 1.25 * a[0], 2.0);
  EXPECT_NEAR(b[1], a[1], 0.5);
  EXPECT_NEAR(b[2], 0.75 * a[2], 2.0);

  RenderOptions dark;
  dark.skinValue = 0.35;
  const Renderer darkRenderer(camera, dark);
  const cv::Vec3f tone = darkRenderer.skinTone();
  EXPECT_NEAR(std::max({tone[0], tone[1], tone[2]}), 0.35, 1e-5);

  RenderOptions panels;
  panels.skinObjects = 10;
  const RenderedView withPanels = frame(panels);
  cv::Mat diff;
  cv::absdiff(withPanels.colour, plain.colour, diff);
  cv::Mat1b changed;
  cv::cvtColor(diff, changed, cv::COLOR_BGR2GRAY);
  changed = changed > 0;
  EXPECT_EQ(cv::countNonZero(changed & hand), 0) << "the hand is drawn over the panels";
  EXPECT_GT(cv::countNonZero(changed), 5000) << "the panels cover part of the background";
  // Their hue lies in the skin box's (9..20 in OpenCV's half degrees).
  cv::Mat hsv;
  cv::cvtColor(withPanels.colour, hsv, cv::COLOR_BGR2HSV);
  std::vector<cv::Mat> ch;
  cv::split(hsv, ch);
  const double hue = cv::mean(ch[0], changed)[0];
  EXPECT_GE(hue, 8.0);
  EXPECT_LE(hue, 21.0);
}
