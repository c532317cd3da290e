// The pixel budget (per-frame processing size), cue images at a chosen size, reading ahead,
// and the stage timings `track --timings` prints.
#include "handtrack/cues/pixel_budget.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "handtrack/cues/cue_images.hpp"
#include "handtrack/common/errors.hpp"
#include "handtrack/synth/motion.hpp"
#include "handtrack/synth/renderer.hpp"
#include "handtrack/common/stage_timings.hpp"
#include "handtrack/camera/stereo_source.hpp"
#include "handtrack/synth/synthetic_sequence.hpp"
#include "handtrack/cli/track_session.hpp"
#include "handtrack/filter/tracker_config.hpp"
#include "temp_dir.hpp"

using namespace handtrack;

namespace {

PixelBudget budgetOf(int pixels, double maxScale = 1.0) {
  PixelBudget b;
  b.handPixels = pixels;
  b.maxScale = maxScale;
  return b;
}

// The default hand in posture 1 (open) with its wrist at depthMm on the left camera's axis.
Keypoints openHandAt(const HandModel& model, double depthMm) {
  HandState s = posture(model, 1, transitionsPose());
  const double k = depthMm / s[kTz];
  for (int i : {kTx, kTy, kTz}) s[i] *= k;
  return model.keypoints(s);
}

}  // namespace

TEST(PixelBudget, StepFollowsTheSquareRootOfTheBoxArea) {
  const PixelBudget b = budgetOf(4000);
  EXPECT_EQ(budgetStep(b, 4000, 0, kBudgetSteps), kBudgetSteps);      // at the budget
  EXPECT_EQ(budgetStep(b, 16000, 0, kBudgetSteps), kBudgetSteps / 2); // 4x the pixels: half the size
  EXPECT_EQ(budgetStep(b, 9000, 0, kBudgetSteps), 10);                // 16 * sqrt(4/9) = 10.7
  EXPECT_EQ(budgetStep(b, 1000, 0, kBudgetSteps), kBudgetSteps);      // small: never above the processing size
  EXPECT_EQ(budgetStep(budgetOf(0), 1e6, 0, kBudgetSteps), kBudgetSteps);  // no budget
  EXPECT_EQ(budgetStep(b, 1e9, 0, kBudgetSteps), 4);                  // min_scale 0.25
}

TEST(PixelBudget, FinerThanTheProcessingSizeOnlyWhenAllowed) {
  const cv::Size proc(320, 240), frame(640, 480);
  EXPECT_EQ(maxBudgetStep(budgetOf(4000, 1.0), proc, frame), 16);
  EXPECT_EQ(maxBudgetStep(budgetOf(4000, 2.0), proc, frame), 32);
  EXPECT_EQ(maxBudgetStep(budgetOf(4000, 2.0), proc, cv::Size(400, 300)), 20);  // not above the frame
  EXPECT_EQ(maxBudgetStep(budgetOf(4000, 1.5), proc, frame), 24);
  EXPECT_EQ(maxBudgetStep(budgetOf(4000, 0.5), proc, frame), 8);  // a cap below the processing size
  EXPECT_EQ(budgetStep(budgetOf(4000, 0.5), 1000, 0, 8), 8);
  EXPECT_EQ(budgetStep(budgetOf(4000, 2.0), 1000, 0, 32), 32);  // 16 * sqrt(4) = 32
  EXPECT_EQ(sizeAtStep(proc, 32), frame);
}

TEST(PixelBudget, KeepsItsStepUnlessTheIdealMovesAStepAway) {
  const PixelBudget b = budgetOf(4000);
  const auto boxFor = [](double ideal) { return 4000.0 * 256.0 / (ideal * ideal); };
  EXPECT_EQ(budgetStep(b, boxFor(10.7), 10, 16), 10);
  EXPECT_EQ(budgetStep(b, boxFor(11.9), 10, 16), 10);  // within one step: no flicker
  EXPECT_EQ(budgetStep(b, boxFor(12.1), 10, 16), 12);
  EXPECT_EQ(budgetStep(b, boxFor(9.1), 10, 16), 10);
  EXPECT_EQ(budgetStep(b, boxFor(8.9), 10, 16), 8);
}

TEST(PixelBudget, SizesAreSixteenthsOfTheProcessingSize) {
  EXPECT_EQ(sizeAtStep(cv::Size(320, 240), 16), cv::Size(320, 240));
  EXPECT_EQ(sizeAtStep(cv::Size(320, 240), 8), cv::Size(160, 120));
  EXPECT_EQ(sizeAtStep(cv::Size(320, 240), 12), cv::Size(240, 180));
  EXPECT_EQ(sizeAtStep(cv::Size(320, 240), 5), cv::Size(100, 75));
}

TEST(PixelBudget, BoxShrinksWithTheSquareOfTheDistance) {
  const HandModel model = HandModel::defaultModel();
  const StereoCamera cam = defaultSyntheticCamera();
  const cv::Size proc(320, 240);
  const double near = handBoxPixels(cam, openHandAt(model, 300), proc);
  const double far = handBoxPixels(cam, openHandAt(model, 600), proc);
  // About 4: the fixed pad lowers it, perspective (the hand's own depth, seen closer from
  // the right camera 90 mm aside) raises it; 4.6 at the time of writing.
  EXPECT_GT(near / far, 3.5);
  EXPECT_LT(near / far, 5.0);
  // At twice the processing size the box has about four times the pixels.
  EXPECT_NEAR(handBoxPixels(cam, openHandAt(model, 450), cv::Size(640, 480)) /
                  handBoxPixels(cam, openHandAt(model, 450), proc), 4.0, 0.3);
  // An open hand at 450 mm (the synthetic sequences' distance) covers about 100 x 130 px.
  const double mid = handBoxPixels(cam, openHandAt(model, 450), proc);
  EXPECT_GT(mid, 8000);
  EXPECT_LT(mid, 20000);
}

TEST(PixelBudget, CueImagesAtAChosenSizeEqualAnExtractorMadeForIt) {
  const HandModel model = HandModel::defaultModel();
  const StereoCamera cam = defaultSyntheticCamera();
  RenderOptions ro;
  ro.background = Background::kClutter;
  ro.noiseSigma = 3;
  const Renderer renderer(cam, ro);
  const cv::Mat frame = renderer.render(model.segments(posture(model, 2, transitionsPose())), kRight, 0).colour;
  CueParams small = defaultTrackerConfig().cues;
  small.processing = cv::Size(200, 150);
  CueExtractor fixed(cam, kRight, small);
  CueExtractor chosen(cam, kRight, defaultTrackerConfig().cues);
  ViewCues a, b, c;
  fixed.extract(frame, a);
  chosen.extract(frame, c);  // another size first: buffers and view must follow the change
  chosen.extract(frame, b, cv::Size(200, 150));
  ASSERT_EQ(b.skin.size(), cv::Size(200, 150));
  EXPECT_EQ(cv::countNonZero(a.skin != b.skin), 0);
  EXPECT_EQ(cv::countNonZero(a.edge != b.edge), 0);
  EXPECT_EQ(a.skinPixels, b.skinPixels);
  EXPECT_EQ(a.view.fx, b.view.fx);
  EXPECT_EQ(a.view.cx, b.view.cx);
  EXPECT_EQ(b.view.width, 200);
  EXPECT_NE(b.sequence, c.sequence);
  EXPECT_THROW(chosen.extract(frame, b, cv::Size(641, 480)), Error);
  EXPECT_THROW(chosen.extract(frame, b, cv::Size(0, 0)), Error);
}

TEST(PixelBudget, UndistortionIsSkippedOnlyWithoutDistortion) {
  // With distortion the maps move pixels; without, the frame is used as it is. Both give the
  // same cue images as before this shortcut on a lens with no distortion: the remap by
  // identity maps is exact.
  const StereoCamera plain = defaultSyntheticCamera();
  CameraIntrinsics lens = plain.intrinsics(kLeft);
  lens.distortion = (cv::Mat_<double>(1, 5) << -0.2, 0.05, 0, 0, 0);
  const StereoCamera distorted =
      StereoCamera::fromParts(plain.imageSize(), lens, plain.intrinsics(kRight), plain.R(), plain.T());
  const HandModel model = HandModel::defaultModel();
  const Renderer renderer(plain, RenderOptions{});
  const cv::Mat frame = renderer.render(model.segments(posture(model, 1, transitionsPose())), kLeft, 0).colour;
  const CueParams p = defaultTrackerConfig().cues;
  ViewCues a, b;
  CueExtractor(plain, kLeft, p).extract(frame, a);
  CueExtractor(distorted, kLeft, p).extract(frame, b);
  EXPECT_GT(cv::countNonZero(a.skin != b.skin), 100);

  cv::Mat map1, map2, remapped;
  plain.undistortMaps(kLeft, plain.imageSize(), map1, map2);
  cv::remap(frame, remapped, map1, map2, cv::INTER_LINEAR);
  EXPECT_EQ(cv::norm(remapped, frame, cv::NORM_INF), 0.0);
}

TEST(PixelBudget, ConfigKeyIsReadAndChecked) {
  const TrackerConfig d = defaultTrackerConfig();
  EXPECT_EQ(d.cues.budget.handPixels, 9000);
  EXPECT_EQ(d.cues.budget.searchScale, 0.5);  // no key: a hand being found is seen at half size
  const TrackerConfig c = parseTrackerConfig("%YAML:1.0\n---\ncues:\n  hand_pixel_budget: 5000\n", "test.yml", d);
  EXPECT_EQ(c.cues.budget.handPixels, 5000);
  EXPECT_EQ(c.cues.budget.minScale, d.cues.budget.minScale);
  try {
    parseTrackerConfig("%YAML:1.0\n---\ncues:\n  hand_pixel_budget: -1\n", "bad.yml", d);
    ADD_FAILURE() << "accepted a negative budget";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yml"), std::string::npos) << e.what();
  }
}

// ---- reading ahead ----

namespace {

// Frames 0..n-1; frame `skip` unreadable; read() throws at frame `fail` (-1: never).
class ScriptedSource final : public StereoSource {
 public:
  ScriptedSource(int n, int skip, int fail) : n_(n), skip_(skip), fail_(fail) {}
  ReadStatus read(StereoFrame& out) override {
    if (next_ == fail_) throw Error("scripted: camera gone at frame " + std::to_string(next_));
    if (next_ >= n_) return ReadStatus::kEnd;
    out.index = next_++;
    out.left = cv::Mat(4, 4, CV_8UC3, cv::Scalar(out.index));
    out.right = out.left.clone();
    return out.index == skip_ ? ReadStatus::kSkipped : ReadStatus::kFrame;
  }
  std::string describe() const override { return "scripted"; }
  int frameCount() const override { return n_; }
  std::string problem() const override {
    return next_ - 1 == skip_ ? "camera 7 (right) delivered no frame" : "";
  }

 private:
  int n_, skip_, fail_, next_ = 0;
};

// Two frames, then a read that does not return for `stallMs` (an unplugged camera's driver).
class StallingSource final : public StereoSource {
 public:
  explicit StallingSource(int stallMs) : stallMs_(stallMs) {}
  ReadStatus read(StereoFrame& out) override {
    if (next_ == 2) std::this_thread::sleep_for(std::chrono::milliseconds(stallMs_));
    out.index = next_++;
    out.left = cv::Mat(4, 4, CV_8UC3, cv::Scalar(1));
    out.right = out.left.clone();
    return ReadStatus::kFrame;
  }
  std::string describe() const override { return "cameras 3 and 4"; }

 private:
  int stallMs_, next_ = 0;
};

}  // namespace

TEST(ReadAhead, DeliversFramesSkipsAndTheEndInOrder) {
  auto src = readAhead(std::make_unique<ScriptedSource>(5, 2, -1));
  EXPECT_EQ(src->frameCount(), 5);
  EXPECT_EQ(src->describe(), "scripted");
  StereoFrame f;
  for (int i = 0; i < 5; ++i) {
    const ReadStatus s = src->read(f);
    EXPECT_EQ(s, i == 2 ? ReadStatus::kSkipped : ReadStatus::kFrame);
    EXPECT_EQ(f.index, i);
    EXPECT_EQ(f.left.at<cv::Vec3b>(0, 0)[0], i);
  }
  EXPECT_EQ(src->read(f), ReadStatus::kEnd);
  EXPECT_EQ(src->read(f), ReadStatus::kEnd);
}

TEST(ReadAhead, AnErrorArrivesAfterTheFramesBeforeIt) {
  auto src = readAhead(std::make_unique<ScriptedSource>(10, -1, 3));
  StereoFrame f;
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(src->read(f), ReadStatus::kFrame);
    EXPECT_EQ(f.index, i);
  }
  try {
    src->read(f);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 3"), std::string::npos) << e.what();
  }
}

TEST(ReadAhead, SaysWhichCameraMadeAFrameUnreadable) {
  auto src = readAhead(std::make_unique<ScriptedSource>(4, 1, -1));
  StereoFrame f;
  ASSERT_EQ(src->read(f), ReadStatus::kFrame);
  EXPECT_EQ(src->problem(), "");
  ASSERT_EQ(src->read(f), ReadStatus::kSkipped);
  EXPECT_EQ(src->problem(), "camera 7 (right) delivered no frame");
  ASSERT_EQ(src->read(f), ReadStatus::kFrame);
  EXPECT_EQ(src->problem(), "");
}

// The bound is what is tested, not speed: a stall of 20 s against a wait of 0.3 s.
TEST(ReadAhead, AStalledCameraStopsAfterTheBoundedWaitWithoutHanging) {
  using Clock = std::chrono::steady_clock;
  auto src = readAhead(std::make_unique<StallingSource>(20000), 300);
  StereoFrame f;
  ASSERT_EQ(src->read(f), ReadStatus::kFrame);
  ASSERT_EQ(src->read(f), ReadStatus::kFrame);
  const Clock::time_point t0 = Clock::now();
  try {
    src->read(f);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cameras 3 and 4: no frame within 0.3 s"), std::string::npos)
        << e.what();
  }
  src.reset();  // must not wait for the stuck read
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 10.0);
}

TEST(ReadAhead, FilesAreNeverTimedOut) {
  auto src = readAhead(std::make_unique<StallingSource>(600));
  StereoFrame f;
  for (int i = 0; i < 3; ++i) ASSERT_EQ(src->read(f), ReadStatus::kFrame);
  EXPECT_EQ(f.index, 2);
}

// ---- a whole run with the budget, and its timings ----

TEST(PixelBudget, TrackingRunChoosesSmallerImagesAndReportsWhereTimeWent) {
  handtrack::testing::TempDir dir("handtrack_budget");
  SynthOptions so;
  so.outDir = dir.path("seq");
  so.frames = 8;
  so.seed = 1;
  writeSyntheticSequence(so, HandModel::defaultModel(), defaultSyntheticCamera());
  TrackerConfig c = defaultTrackerConfig();
  c.filter.particles = 300;
  c.init.iterations = 3;
  // Off: 300 particles fit the hand roughly, skin left past the outline, which the size
  // check reads as a smaller hand and finds it again at the search scale (a pixel count this
  // test does not mean to count).
  c.init.sizeCheck.frames = 0;
  TrackOptions o;
  o.backend = "cpu";
  o.progress = false;
  const auto runWith = [&](int budget, const std::string& name) {
    c.cues.budget.handPixels = budget;
    o.outPath = dir.path(name);
    auto src = openSequenceDir(so.outDir);
    return runTracking(*src, StereoCamera::load(so.outDir + "/calib.yml"), HandModel::defaultModel(), c, o);
  };
  const TrackSummary full = runWith(0, "full.jsonl");
  const TrackSummary small = runWith(3000, "small.jsonl");
  ASSERT_EQ(full.frames, 8);
  ASSERT_EQ(small.frames, 8);
  // Without a budget every tracked frame is 320 x 240; with one they are smaller. The first
  // frame, where the hand is found, is seen at the search scale (half) in both.
  EXPECT_DOUBLE_EQ(full.timings.processingPixels, 160.0 * 120.0 + 7 * 320.0 * 240.0);
  EXPECT_LT(small.timings.processingPixels / 8, 0.6 * 320.0 * 240.0);
  EXPECT_GE(small.firstValidMs, 0);
  const StageTimings& t = small.timings;
  EXPECT_EQ(t.frames, 8);
  EXPECT_EQ(t.initialisations, 1);
  EXPECT_EQ(t.iterations, 3 + 7);
  EXPECT_GT(t.rateMs, 0);
  EXPECT_GT(t.cuesMs, 0);
  EXPECT_GT(t.readMs, 0);
  EXPECT_GE(t.initialiseMs, t.detectMs);
  const std::string table = formatStageTimings(t, small.seconds);
  for (const char* stage : {"read (decode)", "cue images", "rating", "resampling", "initialising"})
    EXPECT_NE(table.find(stage), std::string::npos) << stage;
}
