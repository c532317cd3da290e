// End-to-end tracking: accuracy on synthetic and real frames, loss and recovery,
// determinism, and what `handtrack track` does with bad input.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include "handtrack/output/robot_hand.hpp"
#include <set>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include <array>
#include <cmath>
#include <random>
#include <cstdlib>
#include <iostream>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "handtrack/cues/cue_images.hpp"
#include "handtrack/eval/evaluation.hpp"
#include "handtrack/synth/motion.hpp"
#include "handtrack/rating/parallel_backend.hpp"
#include "handtrack/cues/pixel_budget.hpp"
#include "handtrack/camera/sequence_io.hpp"
#include "handtrack/filter/size_check.hpp"
#include "handtrack/filter/stereo_depth_check.hpp"
#include "handtrack/synth/synthetic_sequence.hpp"
#include "handtrack/cues/stereo_matching.hpp"
#include "handtrack/filter/tracker.hpp"
#include "cli_run.hpp"

using namespace handtrack;
namespace fs = std::filesystem;

namespace {

// Cue images of rendered frames, ready for the tracker: at the processing size, and at the
// search scale that `handtrack track` gives the tracker while it looks for the hand.
struct Clip {
  std::vector<FrameRecord> truth;
  std::vector<std::array<ViewCues, 2>> cues;
  std::vector<std::array<ViewCues, 2>> searchCues;
};

// Frames whose index lies in [absentFirst, absentLast) are rendered without the hand, their
// truth valid: false.
// forearm: a bare forearm joined to the wrist (synth --forearm), not in the truth.
Clip renderClip(const HandModel& model, const std::vector<MotionFrame>& motion, size_t first,
                size_t count, const RenderOptions& ro, size_t absentFirst = 0, size_t absentLast = 0,
                bool forearm = false) {
  const StereoCamera cam = defaultSyntheticCamera();
  const Renderer renderer(cam, ro);
  const TrackerConfig config = defaultTrackerConfig();
  CueExtractor ex[2] = {CueExtractor(cam, kLeft, config.cues), CueExtractor(cam, kRight, config.cues)};
  Clip c;
  for (size_t i = first; i < first + count; ++i) {
    const Segments segs = model.segments(motion[i].state);
    const cv::Size search = sizeAtStep(config.cues.processing, searchStep(config.cues.budget));
    std::array<ViewCues, 2> v, w;
    const bool absent = i >= absentFirst && i < absentLast;
    for (int k = 0; k < 2; ++k) {
      const int n = static_cast<int>(i);
      std::vector<Segment> extra;
      if (forearm) extra.push_back(forearmSegment(model.keypoints(motion[i].state), Forearm{}, 1.0, n));
      const cv::Mat frame = (absent ? renderer.renderWithoutHand(k, n) : renderer.render(segs, k, n, extra)).colour;
      ex[k].extract(frame, w[static_cast<size_t>(k)], search);
      ex[k].extract(frame, v[static_cast<size_t>(k)]);
    }
    c.cues.push_back(v);
    c.searchCues.push_back(w);
    FrameRecord t;
    t.frame = static_cast<int>(i - first);
    t.state = motion[i].state;
    t.keypoints = model.keypoints(motion[i].state);
    t.phase = motion[i].phase;
    t.fromPosture = motion[i].fromPosture;
    t.toPosture = motion[i].toPosture;
    t.valid = !absent;
    c.truth.push_back(t);
  }
  return c;
}

// Frame i of the clip, given to the tracker at the size `handtrack track` would give it: the
// search scale while it looks for the hand, the processing size while it tracks.
TrackResult trackFrame(Tracker& tracker, const Clip& clip, size_t i) {
  const auto& cues = tracker.tracking() ? clip.cues[i] : clip.searchCues[i];
  return tracker.track(cues[0], cues[1]);
}

// reasons, if given, gets each frame's TrackResult::reason; rater, if given, rates.
std::vector<FrameRecord> track(const HandModel& model, const TrackerConfig& config, const Clip& clip,
                               std::vector<std::string>* reasons = nullptr, RatingBackend* rater = nullptr,
                               std::vector<FrameQuality>* qualities = nullptr) {
  ParallelCpuBackend backend(model, config.rating);
  Tracker tracker(model, config, rater ? *rater : backend);
  std::vector<FrameRecord> out;
  for (size_t i = 0; i < clip.cues.size(); ++i) {
    const TrackResult r = trackFrame(tracker, clip, i);
    if (reasons) reasons->push_back(r.reason);
    if (qualities) qualities->push_back(r.quality);
    FrameRecord e;
    e.frame = static_cast<int>(i);
    e.state = r.estimate;
    e.keypoints = tracker.model().keypoints(r.estimate, tracker.handSize());
    e.valid = r.valid;
    e.extra["size"] = tracker.handSize();
    e.extra["finger_length"] = tracker.handShape().fingerLength;
    e.extra["palm_width"] = tracker.handShape().palmWidth;
    e.extra["palm_length"] = tracker.handShape().palmLength;
    e.extra["thumb_length"] = tracker.handShape().thumbLength;
    e.extra["size_settled"] = tracker.handSizeSettled();
    e.extra["shape_settled"] = tracker.handShapeSettled();
    out.push_back(e);
  }
  return out;
}

// The first frame of `transitions` on the plain background with sensor noise (skin-coloured
// clutter next to the hand would shift the skin's centroid: up to 12 mm of depth gap at the
// true pose on the clutter frames).
Clip firstNoisyFrame(const HandModel& model) {
  RenderOptions ro;
  ro.noiseSigma = 3;
  return renderClip(model, makeMotion("transitions", model, 300, 1), 0, 1, ro);
}

TrackerConfig smallConfig(int particles) {
  TrackerConfig c = defaultTrackerConfig();
  c.filter.particles = particles;
  return c;
}

using handtrack::testing::readFile;

fs::path tempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("handtrack_tracking_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Runs the program; returns its exit status, with stderr in `err`.
int run(const std::string& args, std::string& err, const fs::path& dir) {
  const handtrack::testing::CliRun r = handtrack::testing::runCli(args, dir.string());
  err = r.err;
  return r.exitCode;
}

// A config that makes the program's own runs quick: few particles, short initialisation. The
// size check is off: 60 particles fit too roughly for its thresholds (a frame of the UDP
// test was withheld under the sanitizers' build), and what these tests check is the
// program's handling of its input and output.
fs::path quickConfig(const fs::path& dir) {
  const fs::path p = dir / "quick.yml";
  std::ofstream(p) << "%YAML:1.0\n---\nfilter:\n  particles: 60\n  iterations_per_frame: 1\ninit:\n"
                      "  iterations: 2\n  size_check_frames: 0\nsize:\n  auto_fit_frames: 0\n";
  return p;
}

}  // namespace

// The paper's experiment, shortened: the initial hold and the first three posture changes
// (open -> fist -> open -> pointing) with the default 3000 particles (with 800, the result
// hung on the luck of one seed: across seeds the held theta_MCP MSE ranged 0.01-0.05 rad^2).
// Measured at the time of writing (the default config: one iteration a frame, every second
// row, motion prediction and hand jumps): keypoint error 4.0 mm, wrist 1.9 mm, held theta_MCP
// MSE 0.0058 rad^2, 0 frames to converge (3.3 mm, 1.2 mm and 0.0035 with two iterations and
// every row); since the motion moves the thumb and the tracker tracks it, 7.4 mm, wrist
// 6.1 mm, 0.0155 rad^2, 0 frames. The bounds leave some room but fail when tracking degrades.
TEST(Tracking, ShortTransitionsSequenceStaysAccurate) {
  const HandModel model = HandModel::defaultModel();
  const auto motion = makeMotion("transitions", model, 300, 1);
  RenderOptions ro;
  ro.seed = 1;
  const Clip clip = renderClip(model, motion, 0, 56, ro);
  const auto est = track(model, defaultTrackerConfig(), clip);
  const EvalReport r = evaluate(clip.truth, est, EvalOptions{});
  std::cout << "short transitions: keypoints " << r.keypoints.all.mean << " mm, wrist "
            << r.wristMm.mean << " mm, held theta_MCP MSE " << r.holdMcpMseMean << " rad^2, converge "
            << r.table.averageFrames << " frames\n";
  EXPECT_EQ(r.invalidFrames, 0);
  EXPECT_LT(r.keypoints.all.mean, 9.0);
  EXPECT_LT(r.wristMm.mean, 7.5);
  EXPECT_LT(r.holdMcpMseMean, 0.02);
  EXPECT_LT(r.table.averageFrames, 4.65);  // the paper's Table I average
}

// A hand 15 % smaller and one 15 % larger than the model, the model not told: with the fit
// (size.fit, frozen after 30 valid frames here) the tracker finds the size and tracks the
// hand about as well as one of the model's size; without it the error is several times
// larger. Measured at the time of writing (the first 40 frames of `transitions`: the open
// hand held, then closing): fitted 0.839 and 1.162, keypoints over frames 20-39 4.0 and
// 7.0 mm with the fit, 21.0 and 26.7 mm without (every frame counted: the depth and size
// checks withhold most of them).
TEST(Tracking, FitsTheSizeOfASmallerAndALargerHand) {
  const HandModel model = HandModel::defaultModel();
  const auto motion = makeMotion("transitions", model, 300, 1);
  RenderOptions ro;
  ro.seed = 1;
  for (const double truth : {0.85, 1.15}) {
    const Clip clip = renderClip(model.withScale(truth), motion, 0, 40, ro);
    TrackerConfig c = defaultTrackerConfig();
    c.size.fit = true;
    c.size.settleFrames = 30;
    const auto fitted = track(model, c, clip);
    c.size.fit = false;
    c.init.maxDepthGapMm = 0;  // every frame of the unfitted run counts, valid or not
    c.init.sizeCheck.frames = 0;
    const auto fixed = track(model, c, clip);
    const std::vector<FrameRecord> truthTail(clip.truth.begin() + 20, clip.truth.end());
    const double withFit = evaluate(truthTail, {fitted.begin() + 20, fitted.end()}, EvalOptions{}).keypoints.all.mean;
    const double without = evaluate(truthTail, {fixed.begin() + 20, fixed.end()}, EvalOptions{}).keypoints.all.mean;
    const double size = fitted.back().extra["size"].get<double>();
    std::printf("hand %.2f of the model: fitted %.3f (settled %d); keypoints %.2f mm with the fit, %.2f without\n",
                truth, size, fitted.back().extra["size_settled"].get<bool>() ? 1 : 0, withFit, without);
    EXPECT_TRUE(fitted.back().extra["size_settled"].get<bool>());
    EXPECT_NEAR(size, truth, 0.03 * truth);
    EXPECT_LT(withFit, 8.0);
    EXPECT_LT(withFit, 0.5 * without);
    EXPECT_EQ(fixed.back().extra["size"].get<double>(), 1.0);
  }
}

// The real frame of tests/data/stb_b1counting_frame0 (a left hand before a skin-coloured
// floral background, the subject's face the largest skin blob in view), repeated 30 times,
// from automatic initialisation. Its truth is keypoints only; keypoint 0 is STB's palm centre,
// so fingers (5-20) are compared.
TEST(Tracking, RealStbFrameFromAutomaticInitialisation) {
  const std::string dir = std::string(HANDTRACK_TEST_DATA_DIR) + "/stb_b1counting_frame0";
  const StereoCamera cam = StereoCamera::load(dir + "/calib.yml");
  const HandModel model = HandModel::defaultModel().withSide(HandSide::kLeft);
  TrackerConfig config = smallConfig(1500);
  std::array<ViewCues, 2> cues;
  for (int v = 0; v < 2; ++v)
    CueExtractor(cam, v, config.cues).extract(cv::imread(framePath(dir, v, 0)), cues[static_cast<size_t>(v)]);
  const auto truth = readJsonLines(dir + "/truth.jsonl");
  ASSERT_EQ(truth.size(), 1u);
  ParallelCpuBackend backend(model, config.rating);
  Tracker tracker(model, config, backend);
  TrackResult r;
  for (int i = 0; i < 30; ++i) r = tracker.track(cues[0], cues[1]);
  ASSERT_TRUE(r.valid);
  const Keypoints k = model.keypoints(r.estimate);
  double sum = 0;
  for (int i = 5; i < kNumKeypoints; ++i) sum += (k[static_cast<size_t>(i)] - truth[0].keypoints[static_cast<size_t>(i)]).norm();
  std::cout << "STB frame: mean error over keypoints 5-20 " << sum / 16 << " mm\n";
  EXPECT_LT(sum / 16, 20.0) << "mean error over keypoints 5-20, mm";
}

// The depth cue on the real frame: the paper's cues put the fingers 12-15 mm too near the
// cameras there (a tilted palm with fingers bent back draws nearly the outline of the true,
// flat one), the skin's stereo depth does not. Frames 20-39 of the frame repeated, keypoints
// 5-20, with the cue and without (rating.weight_depth: 0); at the time of writing 6.7 and
// 9.3 mm.
TEST(Tracking, TheDepthCueBringsTheRealFrameCloser) {
  const std::string dir = std::string(HANDTRACK_TEST_DATA_DIR) + "/stb_b1counting_frame0";
  const StereoCamera cam = StereoCamera::load(dir + "/calib.yml");
  const HandModel model = HandModel::defaultModel().withSide(HandSide::kLeft);
  const auto truth = readJsonLines(dir + "/truth.jsonl");
  ASSERT_EQ(truth.size(), 1u);
  const auto errorOver = [&](float weightDepth) {
    TrackerConfig config = defaultTrackerConfig();
    config.rating.weightDepth = weightDepth;
    CueExtractor ex[2] = {CueExtractor(cam, kLeft, config.cues), CueExtractor(cam, kRight, config.cues)};
    const cv::Mat frames[2] = {cv::imread(framePath(dir, kLeft, 0)), cv::imread(framePath(dir, kRight, 0))};
    ParallelCpuBackend backend(model, config.rating);
    Tracker tracker(model, config, backend);
    StereoMatcher matcher(config.cues.stereo);
    double sum = 0;
    int depthFrames = 0;
    for (int i = 0; i < 40; ++i) {
      ViewCues v[2];
      // As `handtrack track` gives them: at the search scale while the hand is found.
      const cv::Size size = tracker.tracking() ? config.cues.processing
                                               : sizeAtStep(config.cues.processing, searchStep(config.cues.budget));
      for (int k = 0; k < 2; ++k) ex[k].extract(frames[k], v[k], size);
      if (const auto window = tracker.depthWindow(v[0].view)) {
        matcher.match(ex[0].undistorted(), ex[1].undistorted(), v[0], v[1], *window);
        ++depthFrames;
      }
      const TrackResult r = tracker.track(v[0], v[1]);
      if (i < 20) continue;
      EXPECT_TRUE(r.valid) << "frame " << i;
      const Keypoints k = model.keypoints(r.estimate);
      for (size_t j = 5; j < kNumKeypoints; ++j) sum += (k[j] - truth[0].keypoints[j]).norm() / 16.0 / 20.0;
    }
    EXPECT_EQ(depthFrames, weightDepth > 0 ? 39 : 0) << "the depth is matched on every tracked frame";
    return sum;
  };
  const double with = errorOver(defaultTrackerConfig().rating.weightDepth), without = errorOver(0.f);
  std::cout << "STB frame, keypoints 5-20: " << with << " mm with the depth cue, " << without << " without\n";
  EXPECT_LT(with, 8.5);
  EXPECT_LT(with, without - 1.0);
}

// The hand leaves the view (cue images with no skin) and comes back: the frames without it
// are marked invalid, and the tracker finds the hand again by itself. At the time of writing
// the last frame's keypoint error was 4.1 mm (8 annealing iterations: 17.5 mm, 16: 4.3 mm).
TEST(Tracking, LosesAndFindsTheHandAgain) {
  const HandModel model = HandModel::defaultModel();
  const auto motion = makeMotion("transitions", model, 300, 1);
  RenderOptions ro;
  ro.seed = 2;
  Clip clip = renderClip(model, motion, 0, 24, ro);
  for (size_t i = 8; i < 16; ++i)
    for (auto* views : {&clip.cues[i], &clip.searchCues[i]})
      for (ViewCues& v : *views) {
        v.skin.setTo(0);
        v.edge.setTo(0);
        v.skinPixels = 0;
      }
  // The default 3000 particles: the short annealing (10 iterations at the search scale)
  // needs them; with 500 the re-found hand stayed 50 mm off.
  std::vector<std::string> reasons;
  const auto est = track(model, smallConfig(3000), clip, &reasons);
  EXPECT_TRUE(est[7].valid);
  EXPECT_EQ(reasons[7], "");
  // Every blank frame is invalid, from the first: a poor fit at once, then the loss, then
  // no hand to be found.
  for (size_t i = 8; i < 16; ++i) EXPECT_FALSE(est[i].valid) << "blank frame " << i << " called valid";
  EXPECT_EQ(reasons[8].rfind("poor fit: best cue mix", 0), 0u) << reasons[8];
  EXPECT_NE(std::find_if(reasons.begin() + 8, reasons.begin() + 16,
                         [](const std::string& s) { return s.rfind("hand lost:", 0) == 0; }),
            reasons.begin() + 16);
  EXPECT_EQ(reasons[15], "no hand found in both views");
  ASSERT_TRUE(est.back().valid) << "the hand must be found again";
  const Keypoints& t = clip.truth.back().keypoints;
  double sum = 0;
  for (int k = 0; k < kNumKeypoints; ++k) sum += (est.back().keypoints[static_cast<size_t>(k)] - t[static_cast<size_t>(k)]).norm();
  EXPECT_LT(sum / kNumKeypoints, 10.0);
}

// The hand leaves the view for 30 frames while a face-sized skin-coloured blob stays in it
// (synth --distractor), then comes back. The tracker may fit the face once it has lost the
// hand, but the fit's outline meets no image edges (edge cue about 0.03; 0.10 and more on
// hands), so it is called invalid at once and the face is passed over afterwards. At the
// time of writing: 1 of the 30 frames valid (the frame the face was fitted on), the hand
// found again on its first frame back, 6.5 mm mean keypoint error; before the edge check 25
// of the 30 were valid (the face fitted again every five frames).
TEST(Tracking, HandAwayWithAFaceInViewIsNotCalledValid) {
  const HandModel model = HandModel::defaultModel();
  // The thumb held at rest in the images (the motion of a fixed-thumb model), tracked as
  // usual: this test is about the face and the hand's absence; the moving thumb makes this
  // cluttered sequence harder for a fixed and a tracked thumb alike (perf/RESULTS.md).
  const auto motion = makeMotion("transitions", model.withThumbTracked(false), 300, 4);
  RenderOptions ro;
  ro.seed = 4;
  ro.background = Background::kClutter;
  ro.noiseSigma = 3;
  ro.distractor = Distractor{};
  const Clip clip = renderClip(model, motion, 0, 64, ro, 20, 50);
  std::vector<std::string> reasons;
  const auto est = track(model, defaultTrackerConfig(), clip, &reasons);
  const EvalReport r = evaluate(clip.truth, est, EvalOptions{});
  std::printf("face in view, hand away 30 frames: %d valid; found again after %d frames; %.2f mm\n",
              r.validity.absentValid, r.validity.refindFrames.empty() ? -2 : r.validity.refindFrames[0],
              r.keypoints.all.mean);
  for (size_t i = 5; i < 20; ++i) EXPECT_TRUE(est[i].valid) << "frame " << i << ": " << reasons[i];
  EXPECT_EQ(r.validity.absent, 30);
  EXPECT_LE(r.validity.absentValid, 1);
  ASSERT_EQ(r.validity.refindFrames.size(), 1u);
  EXPECT_GE(r.validity.refindFrames[0], 0) << "the hand was not found again";
  EXPECT_LE(r.validity.refindFrames[0], 5);
  EXPECT_NE(std::find_if(reasons.begin() + 20, reasons.begin() + 50,
                         [](const std::string& s) { return s.find("init.min_edge") != std::string::npos; }),
            reasons.begin() + 50)
      << "the face was never fitted: the test no longer tests the edge check";
  EXPECT_EQ(r.validity.wrongValid, 0);
  EXPECT_LT(r.keypoints.all.mean, 10.0);
}

// The stereo depth check on a rendered frame: the true pose stands where its skin is; the
// same pose 40 mm farther (or nearer) matches each view nearly as well in outline but not
// in disparity, and the gap says by how much.
TEST(StereoDepthCheck, TheTruePoseHasNoGapAShiftedOneItsShift) {
  const HandModel model = HandModel::defaultModel();
  const Clip clip = firstNoisyFrame(model);
  const auto& cues = clip.cues[0];
  const HandState truth = clip.truth[0].state;
  const auto at = stereoDepthGap(model.segments(truth), cues[0], cues[1]);
  ASSERT_TRUE(at.has_value());
  std::printf("gap at the truth %.1f mm\n", at->gapMm());
  EXPECT_LT(std::fabs(at->gapMm()), 6.0);
  for (const double dz : {40.0, -40.0}) {
    HandState s = truth;
    s[kTz] += dz;
    const auto g = stereoDepthGap(model.segments(s), cues[0], cues[1]);
    ASSERT_TRUE(g.has_value());
    std::printf("model moved %+.0f mm: gap %.1f mm\n", dz, g->gapMm());
    EXPECT_LT(g->gapMm() * dz, 0.0) << "the skin is on the other side";
    EXPECT_GT(std::fabs(g->gapMm()), 25.0);
  }
  // No skin at all: nothing measured.
  std::array<ViewCues, 2> blank = cues;
  for (ViewCues& v : blank) v.skin = cv::Mat1b(v.skin.size(), uchar(0));
  EXPECT_FALSE(stereoDepthGap(model.segments(truth), blank[0], blank[1]).has_value());
}

// A hand 15 % smaller than the model, the size not fitted: the model stands too far away to
// match each view, the two views' disparity says so, and those frames are invalid with the
// depth gap as the reason, without the hand being called lost. With the check off (0) every
// frame says valid, as before it. At the time of writing: all 20 of frames 5-24 withheld,
// and all 20 over 25 mm without the check.
TEST(Tracking, AHandOfAnotherSizeIsWithheldByTheStereoDepthCheck) {
  const HandModel model = HandModel::defaultModel();
  const auto motion = makeMotion("transitions", model, 300, 1);
  RenderOptions ro;
  ro.seed = 1;
  const Clip clip = renderClip(model.withScale(0.85), motion, 0, 25, ro);
  std::vector<std::string> reasons;
  TrackerConfig c = defaultTrackerConfig();
  c.size.autoFitFrames = 0;  // the checks alone, not the fit they start
  c.shape.fit = false;       // nor the shape fit, which waits for frames called valid
  const auto checked = track(model, c, clip, &reasons);
  int withheld = 0;
  for (size_t i = 5; i < reasons.size(); ++i) withheld += reasons[i].rfind("stereo depth:", 0) == 0;
  for (const std::string& r : reasons) EXPECT_EQ(r.rfind("hand lost", 0), std::string::npos) << r;
  c.init.maxDepthGapMm = 0;
  c.init.sizeCheck.frames = 0;
  const auto unchecked = track(model, c, clip);
  int wrongValid = 0;
  for (size_t i = 5; i < unchecked.size(); ++i) {
    EXPECT_TRUE(unchecked[i].valid) << i;
    double sum = 0;
    for (int k = 0; k < kNumKeypoints; ++k)
      sum += (unchecked[i].keypoints[static_cast<size_t>(k)] - clip.truth[i].keypoints[static_cast<size_t>(k)]).norm();
    wrongValid += sum / kNumKeypoints > 25.0;
  }
  std::printf("hand 0.85 of the model: %d of frames 5-24 withheld by the depth check; %d over 25 mm without it\n",
              withheld, wrongValid);
  EXPECT_GE(withheld, 8);
  // The filter is not changed by the check: the same estimates either way.
  for (size_t i = 0; i < checked.size(); ++i) EXPECT_EQ(checked[i].state, unchecked[i].state) << i;
}

// The size check's rule on hand-made samples: both signs together, over the median of the
// recent frames, and neither alone.
TEST(SizeCheck, BothSignsTogetherOverTheRecentFrames) {
  const SizeCheckParams p;  // 3 frames, 0.87 on skin, 5 mm behind; 0.25 beyond, 8 mm in front
  const auto why = [&](std::vector<SizeSample> v) -> std::optional<std::string> {
    const auto m = sizeMismatch(v, p);
    if (!m) return std::nullopt;
    return m->reason;
  };
  const SizeSample fine{0.94, 0.03, -1.0};
  EXPECT_FALSE(why({fine, fine, fine}));
  EXPECT_FALSE(why({}));
  const SizeSample larger{0.82, 0.05, -11.0};
  ASSERT_TRUE(why({larger}));
  EXPECT_EQ(why({larger})->rfind("model larger than the hand: 82.0 % of it on skin", 0), 0u) << *why({larger});
  EXPECT_FALSE(why({SizeSample{0.82, 0.05, -3.0}})) << "off the skin but at its depth: a ragged mask";
  EXPECT_FALSE(why({SizeSample{0.93, 0.05, -15.0}})) << "behind the skin but on it";
  const SizeSample smaller{0.97, 0.45, 14.0};
  ASSERT_TRUE(why({smaller}));
  EXPECT_TRUE(sizeMismatch({larger}, p)->modelLarger);
  EXPECT_FALSE(sizeMismatch({smaller}, p)->modelLarger);
  EXPECT_EQ(why({smaller})->rfind("model smaller than the hand", 0), 0u) << *why({smaller});
  EXPECT_FALSE(why({SizeSample{0.97, 0.45, 3.0}})) << "skin beyond, at its depth: a finger in motion";
  EXPECT_FALSE(why({SizeSample{0.97, 0.1, 15.0}}));
  // The median of the last three: one odd frame among fine ones is not a size; two are.
  EXPECT_FALSE(why({fine, fine, fine, larger, fine}));
  EXPECT_TRUE(why({fine, fine, larger, fine, larger}));
  EXPECT_FALSE(why({larger, larger, fine, fine, fine})) << "only the last three count";
  SizeCheckParams off = p;
  off.frames = 0;
  EXPECT_FALSE(sizeMismatch({larger, larger, larger}, off));
}

// Where the depth cue held the model at the skin's stereo depth, the gap says nothing of the
// size and the outline alone does, where the model's image is large enough (SizeCheckParams::held*).
// The depth-held samples of a model 15 % too large lie 0.73-0.79 on skin, of one 15 % too
// small 0.28-0.82 beyond; at the right size at least 0.88 and at most 0.31, on a small image
// up to 0.5 (perf/RESULTS.md).
TEST(SizeCheck, TheOutlineAloneWhereTheDepthCueHeldTheModel) {
  const SizeCheckParams p;
  const SizeSample fine{0.93, 0.08, -4.0, true, 3000}, larger{0.76, 0.03, 1.0, true, 3000},
      smaller{0.97, 0.5, -6.0, true, 3000};
  EXPECT_FALSE(sizeMismatch({fine, fine, fine}, p));
  SizeSample tiny = smaller;
  tiny.modelPixels = 900;
  EXPECT_FALSE(sizeMismatch({tiny, tiny, tiny}, p)) << "too small an image to tell";
  ASSERT_TRUE(sizeMismatch({larger, larger, larger}, p));
  EXPECT_TRUE(sizeMismatch({larger, larger, larger}, p)->modelLarger);
  EXPECT_NE(sizeMismatch({larger}, p)->reason.find("at the skin's stereo depth"), std::string::npos);
  ASSERT_TRUE(sizeMismatch({smaller, smaller}, p));
  EXPECT_FALSE(sizeMismatch({smaller, smaller}, p)->modelLarger);
  // The same outlines without the depth cue need the gap's sign too.
  SizeSample l = larger, m = smaller;
  l.depthHeld = m.depthHeld = false;
  EXPECT_FALSE(sizeMismatch({l, l, l}, p));
  EXPECT_FALSE(sizeMismatch({m, m, m}, p));
  // Most of the recent frames decide which rule: one depth-held among three is not.
  EXPECT_FALSE(sizeMismatch({l, larger, l}, p));
  EXPECT_TRUE(sizeMismatch({larger, l, larger}, p));
  EXPECT_FALSE(sizeMismatch({fine, larger, fine}, p));
}

// The evidence on a rendered frame: the true pose rated with the model of the hand's size,
// 15 % larger and 15 % smaller. Larger: less of it on skin; smaller: the skin goes on past
// its outline. Measured at the time of writing: on skin 0.97 / 0.72 / 1.00, skin beyond 0.01
// / -0.00 / 1.00.
TEST(SizeCheck, OutlineEvidenceOfALargerAndASmallerModel) {
  const HandModel model = HandModel::defaultModel();
  const Clip clip = firstNoisyFrame(model);
  const HandState truth = clip.truth[0].state;
  const ReferenceBackend rater(model, defaultTrackerConfig().rating);
  ZBuffer zbuf;
  const auto evidence = [&](double size) {
    std::vector<CueSums> at, grown;
    for (const ViewCues& v : clip.cues[0]) {
      at.push_back(rater.rateView(model.segments(truth, size), v, zbuf));
      grown.push_back(rater.rateView(model.segments(truth, size * kShellGrowth), v, zbuf));
    }
    return sizeSample(at, grown, 0.0);
  };
  const SizeSample right = evidence(1.0), larger = evidence(1.15), smaller = evidence(0.85);
  std::printf("on skin %.2f / %.2f / %.2f, skin beyond %.2f / %.2f / %.2f (right size / 15 %% larger / smaller)\n",
              right.onSkin, larger.onSkin, smaller.onSkin, right.skinBeyond, larger.skinBeyond,
              smaller.skinBeyond);
  const SizeCheckParams p;
  EXPECT_GT(right.onSkin, p.minOnSkin);
  EXPECT_LT(right.skinBeyond, p.maxSkinBeyond);
  EXPECT_LT(larger.onSkin, p.minOnSkin);
  EXPECT_GT(smaller.skinBeyond, p.maxSkinBeyond);
}

// Hands 15 % smaller (the sweep in clutter) and larger (transitions) than the model, the
// size not fitted, tracked from the first frame for 25 frames: frames whose keypoints are
// over 25 mm off say valid with the depth check alone, hardly any with the size check too,
// which withholds most frames and says why. Measured at the time of writing: 0 of 11 and 1
// of 2 such frames valid with it; it withheld all 25 and 19 frames.
TEST(Tracking, AModelOfAnotherSizeIsNotCalledValid) {
  const HandModel model = HandModel::defaultModel();
  struct Case {
    double scale;
    const char* motion;
    Background background;
    double noise;
    uint64_t seed;
  };
  int totalWrong = 0, totalWrongUnchecked = 0;
  for (const Case k : {Case{0.85, "sweep", Background::kClutter, 3.0, 7}, Case{1.15, "transitions", Background::kPlain, 0.0, 1}}) {
    const double scale = k.scale;
    RenderOptions ro;
    ro.background = k.background;
    ro.noiseSigma = k.noise;
    ro.seed = k.seed;
    const Clip clip = renderClip(model.withScale(scale), makeMotion(k.motion, model, 300, k.seed), 0, 25, ro);
    TrackerConfig c = defaultTrackerConfig();
    c.size.autoFitFrames = 0;  // the check alone, not the fit it starts
    c.shape.fit = false;       // nor the shape fit, which waits for frames called valid
    std::vector<std::string> reasons;
    const auto checked = track(model, c, clip, &reasons);
    c.init.sizeCheck.frames = 0;
    const auto unchecked = track(model, c, clip);
    int wrongValid = 0, wrongValidUnchecked = 0, bySize = 0;
    for (size_t i = 0; i < checked.size(); ++i) {
      double sum = 0;
      for (int kp = 0; kp < kNumKeypoints; ++kp)
        sum += (checked[i].keypoints[static_cast<size_t>(kp)] - clip.truth[i].keypoints[static_cast<size_t>(kp)]).norm();
      const bool wrong = sum / kNumKeypoints > 25.0;
      wrongValid += wrong && checked[i].valid;
      wrongValidUnchecked += wrong && unchecked[i].valid;
      bySize += reasons[i].rfind(scale < 1 ? "model larger" : "model smaller", 0) == 0;
      EXPECT_EQ(checked[i].state, unchecked[i].state) << "the check changes no estimate";
    }
    std::printf("hand %.2f of the model: %d frames over 25 mm called valid with the size check, %d without; %d withheld by it\n",
                scale, wrongValid, wrongValidUnchecked, bySize);
    EXPECT_GT(bySize, 10);
    totalWrong += wrongValid;
    totalWrongUnchecked += wrongValidUnchecked;
  }
  EXPECT_LE(totalWrong, 1);
  EXPECT_GE(totalWrongUnchecked, 5);
}

// Rates with the C++ backend and shows every call to seen(), after rating it: the test
// doubles below keep what they need of it.
class WatchedCpuBackend : public RatingBackend {
 public:
  WatchedCpuBackend(const HandModel& model, const RatingParams& p) : inner_(model, p) {}
  void rate(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
            std::vector<ParticleRating>& out, const std::vector<double>& sizes = {}) override {
    inner_.rate(particles, views, out, sizes);
    seen(particles, nullptr, out, sizes);
  }
  void ratePairs(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
                 const std::vector<uint32_t>& pairs, std::vector<ParticleRating>& out,
                 const std::vector<double>& sizes = {}) override {
    inner_.ratePairs(particles, views, pairs, out, sizes);
    seen(particles, &pairs, out, sizes);
  }
  void setModel(const HandModel& model) override { inner_.setModel(model); }

 protected:
  // pairs: null for a call that rated every particle in every view.
  virtual void seen(const std::vector<HandState>& particles, const std::vector<uint32_t>* pairs,
                    const std::vector<ParticleRating>& out, const std::vector<double>& sizes) = 0;

 private:
  ParallelCpuBackend inner_;
};

// Keeps the smallest and largest size factor of the particles it was given (none: the size
// was not fitted).
class SizeRange : public WatchedCpuBackend {
 public:
  using WatchedCpuBackend::WatchedCpuBackend;
  std::string name() const override { return "size range"; }
  double lo = 1e9, hi = -1e9;

 private:
  void seen(const std::vector<HandState>&, const std::vector<uint32_t>*, const std::vector<ParticleRating>&,
            const std::vector<double>& sizes) override {
    for (const double v : sizes) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
};

struct AutoFitRun {
  int began = -1;  // the frame whose reason says the fit begins; -1: never
  double size = 1.0;
  double lo = 1e9, hi = -1e9;  // the particles' smallest and largest size factor
  bool settled = false;
  int tailInvalid = 0;
  double tailMm = 0;
};

AutoFitRun autoFitClip(double scale, bool forearm) {
  const HandModel model = HandModel::defaultModel();
  RenderOptions ro;
  ro.background = Background::kClutter;
  ro.noiseSigma = 3.0;
  ro.seed = 7;
  const Clip clip =
      renderClip(model.withScale(scale), makeMotion("sweep", model, 300, 7), 0, 50, ro, 0, 0, forearm);
  TrackerConfig c = defaultTrackerConfig();
  c.size.settleFrames = 30;
  std::vector<std::string> reasons;
  SizeRange range(model, c.rating);
  const auto est = track(model, c, clip, &reasons, &range);
  AutoFitRun run;
  run.lo = range.lo;
  run.hi = range.hi;
  for (size_t i = 0; i < reasons.size() && run.began < 0; ++i)
    if (reasons[i].find("fitting the hand's size from the next frame") != std::string::npos)
      run.began = static_cast<int>(i);
  run.size = est.back().extra["size"].get<double>();
  run.settled = est.back().extra["size_settled"].get<bool>();
  const std::vector<FrameRecord> truthTail(clip.truth.begin() + 40, clip.truth.end());
  const EvalReport tail = evaluate(truthTail, {est.begin() + 40, est.end()}, EvalOptions{});
  run.tailInvalid = tail.invalidFrames;
  run.tailMm = tail.keypoints.all.mean;
  std::printf("hand %.2f%s: auto fit began after frame %d, size %.3f (settled %d; particles %.3f-%.3f), frames 40-49: %d invalid, %.2f mm\n",
              scale, forearm ? " with a bare forearm" : "", run.began, run.size, run.settled ? 1 : 0,
              run.lo, run.hi, run.tailInvalid, run.tailMm);
  return run;
}

// A hand 15 % smaller or larger than the model, nothing told to the tracker, the defaults:
// the depth and size checks withhold the first frames, and after size.auto_fit_frames of
// them the hand is found again with the size fit on (below the model's size or above it);
// the fit settles near the hand's size and the frames after it are valid and accurate.
// Measured at the time of writing (fit frozen after 30 frames here, 60 by default): 0.85
// began after frame 4, settled at 0.828, frames 40-49 valid at 6.3 mm; 1.15 began after
// frame 5, settled at 1.177, frames 40-49 valid at 7.8 mm (particles 1.000-1.350; with the
// sizes spread about the model's instead of drawn evenly above it, 1.142 and 6.2 mm here,
// but the 150-frame transitions at 1.15 8.45 mm against 7.00, perf/RESULTS.md).

TEST(Tracking, AModelOfAnotherSizeIsFittedOfItself) {
  for (const double scale : {0.85, 1.15}) {
    const AutoFitRun run = autoFitClip(scale, false);
    ASSERT_GE(run.began, 0) << "the auto fit never began for a hand of " << scale;
    EXPECT_LE(run.began, 10) << scale;
    EXPECT_TRUE(run.settled) << scale;
    EXPECT_NEAR(run.size, scale, 0.04 * scale);
    EXPECT_LE(run.tailInvalid, 1) << scale;
    EXPECT_LT(run.tailMm, 12.0) << scale;
    // On the side of the model's size the checks saw, every particle.
    if (scale < 1.0) EXPECT_LE(run.hi, 1.0);
    else EXPECT_GE(run.lo, 1.0);
  }
}

// Where the size check began a fit to grow the model, the sizes are drawn evenly above its
// size (a spread about it put half of them at the bound); one to shrink it, or a fit asked
// for (--fit-hand), spreads them about the size.
TEST(Tracking, AFitThatGrowsTheModelDrawsSizesEvenlyAboveIt) {
  const SizeParams p = defaultTrackerConfig().size;  // lo 0.75, hi 1.35, spread 0.08
  const auto stats = [](const std::vector<double>& v, double above) {
    double sum = 0, sq = 0, lo = 1e9, hi = -1e9;
    int over = 0;
    for (double x : v) sum += x, sq += x * x, lo = std::min(lo, x), hi = std::max(hi, x), over += x > above;
    const double n = static_cast<double>(v.size()), mean = sum / n;
    return std::array<double, 5>{mean, std::sqrt(sq / n - mean * mean), lo, hi, over / n};
  };
  std::mt19937_64 rng(1);
  const std::vector<double> larger = initialSizes(3000, 1.0, 1.0, p.hi, p, rng);  // the model smaller
  ASSERT_EQ(larger.size(), 3000u);
  EXPECT_EQ(larger[0], 1.0);
  const auto l = stats(larger, 1.25);
  EXPECT_NEAR(l[0], 0.5 * (1.0 + p.hi), 0.01);
  EXPECT_GE(l[2], 1.0);
  EXPECT_LE(l[3], p.hi);
  EXPECT_NEAR(l[4], (p.hi - 1.25) / (p.hi - 1.0), 0.03) << "a hand 25 % larger is as likely as any";
  const auto s = stats(initialSizes(3000, 1.0, p.lo, 1.0, p, rng), 0.95);  // the model larger
  EXPECT_GE(s[2], p.lo);
  EXPECT_LE(s[3], 1.0);
  EXPECT_NEAR(s[4], 0.73, 0.03) << "spread 0.08 below the size, half of it at the bound";
  const auto both = stats(initialSizes(3000, 1.0, p.lo, p.hi, p, rng), 1.25);  // --fit-hand
  EXPECT_NEAR(both[0], 1.0, 0.01);
  EXPECT_NEAR(both[1], p.initialSpread, 0.01);
  EXPECT_LT(both[4], 0.01);
  std::mt19937_64 again(1);
  EXPECT_EQ(initialSizes(3000, 1.0, 1.0, p.hi, p, again), larger) << "seeded";
}

// A bare forearm past the wrist looks like a hand larger than the model: where one is seen,
// a model smaller than the hand is withheld, not grown (a fit let grow there follows the
// arm). The same hand as above, whose fit begins without the forearm.
TEST(Tracking, ABareForearmStartsNoFitThatGrowsTheModel) {
  const AutoFitRun run = autoFitClip(1.15, true);
  EXPECT_LT(run.began, 0) << "a fit began, grown to " << run.size;
  EXPECT_EQ(run.size, 1.0);
  EXPECT_EQ(run.tailInvalid, 10) << "a model smaller than the hand is withheld";
}

struct ShapeFitRun {
  HandShape shape;
  double tailMm = 0;  // keypoint error over frames 60-99
};

ShapeFitRun shapeFitClip(const HandModel& hand, bool fit) {
  const HandModel model = HandModel::defaultModel();
  RenderOptions ro;
  ro.background = Background::kClutter;
  ro.noiseSigma = 3.0;
  ro.seed = 5;
  const Clip clip = renderClip(hand, makeMotion("transitions", model, 300, 5), 0, 100, ro);
  TrackerConfig c = defaultTrackerConfig();
  c.shape.fit = fit;
  c.shape.frames = 60;
  const auto est = track(model, c, clip);
  ShapeFitRun run;
  const nlohmann::json& h = est.back().extra;
  run.shape = {h["finger_length"].get<double>(), h["palm_width"].get<double>(), h["palm_length"].get<double>(),
               h["thumb_length"].get<double>()};
  const std::vector<FrameRecord> truthTail(clip.truth.begin() + 60, clip.truth.end());
  run.tailMm = evaluate(truthTail, {est.begin() + 60, est.end()}, EvalOptions{}).keypoints.all.mean;
  std::printf("shape fit %s: fingers %.3f, palm width %.3f, palm length %.3f, thumb %.3f; frames 60-99 %.2f mm\n",
              fit ? "on" : "off", run.shape.fingerLength, run.shape.palmWidth, run.shape.palmLength,
              run.shape.thumbLength, run.tailMm);
  return run;
}

// A hand with fingers 10 % longer and a palm 10 % narrower than the model's, nothing told
// to the tracker: the shape fit (the default; over 60 frames), each probed shape posed by its
// own search, lengthens the model's fingers and narrows its palm, leaves the palm's length and
// the thumb near the hand's, and tracks the hand better than the model's proportions do; a
// hand of the model's own proportions stays within two steps of them. Measured at the time
// of writing: fingers 1.030, palm width 0.941, palm length 1.000, thumb 1.000, frames 60-99
// at 8.5 mm against 8.8 mm without the fit (the 150-frame sweep in perf/RESULTS.md shows
// more); the model's own hand 1.005 / 0.997 / 1.003 / 0.953 at 6.2 mm.
TEST(Tracking, TheHandsProportionsAreFittedOfThemselves) {
  const HandModel model = HandModel::defaultModel();
  const HandModel other = model.withShape({1.1, 0.9, 1.0, 1.0});
  const ShapeFitRun fitted = shapeFitClip(other, true);
  const ShapeFitRun unfitted = shapeFitClip(other, false);
  EXPECT_GT(fitted.shape.fingerLength, 1.02);
  EXPECT_LT(fitted.shape.palmWidth, 0.98);
  EXPECT_NEAR(fitted.shape.palmLength, 1.0, 0.065);
  EXPECT_NEAR(fitted.shape.thumbLength, 1.0, 0.065);
  EXPECT_LT(fitted.tailMm, unfitted.tailMm);
  EXPECT_EQ(unfitted.shape, HandShape{});
  const ShapeFitRun same = shapeFitClip(model, true);
  EXPECT_NEAR(same.shape.fingerLength, 1.0, 0.065);
  EXPECT_NEAR(same.shape.palmWidth, 1.0, 0.065);
  EXPECT_NEAR(same.shape.palmLength, 1.0, 0.065);
  EXPECT_NEAR(same.shape.thumbLength, 1.0, 0.065);
}

// A hand found again after a long loss (over kShapeRefitAfterLostFrames without a valid
// estimate) may be another person's: the shape the fit settled is fitted again, from where it
// was; after a short loss it is kept. The fit runs over 6 frames here, so it settles within
// each stretch of the hand in view.
TEST(Tracking, TheShapeIsFittedAgainAfterALongLossNotAfterAShortOne) {
  const HandModel model = HandModel::defaultModel();
  RenderOptions ro;
  ro.seed = 5;
  const auto motion = makeMotion("transitions", model, 300, 5);
  TrackerConfig c = defaultTrackerConfig();
  c.shape.frames = 6;
  const auto settledAt = [&](size_t absentFrames) {
    const size_t back = 30 + absentFrames;
    const Clip clip = renderClip(model, motion, 0, back + 30, ro, 30, back);
    const auto est = track(model, c, clip);
    int firstValidBack = -1;
    for (size_t i = back; i < est.size() && firstValidBack < 0; ++i)
      if (est[i].valid) firstValidBack = static_cast<int>(i);
    std::printf("hand away %zu frames: shape settled at frame 29 %d, found again valid at %d, settled then %d, "
                "at the end %d\n", absentFrames, est[29].extra["shape_settled"].get<bool>(), firstValidBack,
                firstValidBack >= 0 && est[firstValidBack].extra["shape_settled"].get<bool>(),
                est.back().extra["shape_settled"].get<bool>());
    EXPECT_TRUE(est[29].extra["shape_settled"].get<bool>()) << "the fit did not settle before the loss";
    EXPECT_GE(firstValidBack, 0) << "the hand was not found again";
    return std::make_pair(firstValidBack >= 0 && est[firstValidBack].extra["shape_settled"].get<bool>(),
                          est.back().extra["shape_settled"].get<bool>());
  };
  const auto longLoss = settledAt(kShapeRefitAfterLostFrames + 10);
  EXPECT_FALSE(longLoss.first) << "the shape was kept after a long loss";
  EXPECT_TRUE(longLoss.second) << "the refit did not settle";
  const auto shortLoss = settledAt(20);
  EXPECT_TRUE(shortLoss.first) << "the shape was fitted again after a short loss";
}

// A hand whose fingers the model does not match (10 % shorter, shape fit off) is lost when it
// closes to a fist (the outline then meets too few edges); it must be looked for again where
// it was, not refused like a face, and a pair of skin-coloured background blobs found
// instead, whose fit never explains anything, must be refused so the hand is found again.
// Measured at the time of writing (filter seed 2): lost at frame 12, found again at frame
// 13, and 24 of frames 13-39 valid; before, the hand was refused, a background pair at
// 1.48 m was found and lost every five frames, and none of them was valid.
TEST(Tracking, ALostHandIsFoundAgainWhereItWas) {
  const HandModel model = HandModel::defaultModel();
  RenderOptions ro;
  ro.background = Background::kClutter;
  ro.noiseSigma = 3.0;
  ro.seed = 5;
  const Clip clip = renderClip(model.withShape({0.9, 1.0, 1.0, 0.9}), makeMotion("transitions", model, 300, 5), 0, 40, ro);
  TrackerConfig c = defaultTrackerConfig();
  c.shape.fit = false;
  c.filter.seed = 2;
  std::vector<std::string> reasons;
  const auto est = track(model, c, clip, &reasons);
  int lost = -1, validAfter = 0;
  for (size_t i = 0; i < est.size(); ++i) {
    if (lost < 0 && reasons[i].rfind("hand lost", 0) == 0) lost = static_cast<int>(i);
    else if (lost >= 0 && est[i].valid) ++validAfter;
  }
  std::printf("lost at frame %d, %d of the %d frames after it valid\n", lost, validAfter,
              static_cast<int>(est.size()) - lost - 1);
  ASSERT_GE(lost, 0) << "the clip no longer loses the hand: the test needs another";
  EXPECT_GE(validAfter, 10);
}

TEST(Tracking, SameSeedSameEstimatesOtherSeedOther) {
  const HandModel model = HandModel::defaultModel();
  const auto motion = makeMotion("sweep", model, 300, 1);
  RenderOptions ro;
  const Clip clip = renderClip(model, motion, 0, 4, ro);
  TrackerConfig c = smallConfig(200);
  c.init.iterations = 5;
  const auto a = track(model, c, clip), b = track(model, c, clip);
  c.filter.seed = 2;
  const auto other = track(model, c, clip);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].state, b[i].state) << i;
  EXPECT_NE(a.back().state, other.back().state);
}

// The wrist cut is made where a forearm goes on past the wrist, and only there: with the
// forearm run asked for out of reach, tracking is what it is without the cut.
TEST(Tracking, WristCutOnlyWhereAForearmGoesOn) {
  const HandModel model = HandModel::defaultModel();
  const auto motion = makeMotion("transitions", model, 300, 1);
  const Clip arm = renderClip(model, motion, 0, 6, RenderOptions{}, 0, 0, true);
  TrackerConfig c = smallConfig(300);
  c.init.iterations = 5;
  ASSERT_GT(c.wristCut.marginMm, 0) << "the cut is on by default";
  const auto cut = track(model, c, arm);
  TrackerConfig off = c, unreachable = c;
  off.wristCut.marginMm = 0;
  unreachable.wristCut.minForearmMm = 5000;
  const auto plain = track(model, off, arm), held = track(model, unreachable, arm);
  bool differs = false;
  for (size_t i = 0; i < plain.size(); ++i) {
    EXPECT_EQ(held[i].state, plain[i].state) << i;
    differs |= cut[i].state != plain[i].state;
  }
  EXPECT_TRUE(differs) << "the forearm should have been cut";
}

// Factored resampling (IV.E's comparison) still tracks, if less precisely: on the paper's
// model (the thumb fixed, in the images and the tracker).
TEST(Tracking, FactoredResamplingTracks) {
  const HandModel model = HandModel::defaultModel().withThumbTracked(false);
  const auto motion = makeMotion("transitions", model, 300, 1);
  const Clip clip = renderClip(model, motion, 0, 12, RenderOptions{});
  TrackerConfig c = defaultTrackerConfig();
  c.filter.resampling = ResamplingMode::kFactored;
  const EvalReport r = evaluate(clip.truth, track(model, c, clip), EvalOptions{});
  std::printf("factored: %.2f mm\n", r.keypoints.all.mean);
  EXPECT_LT(r.keypoints.all.mean, 15.0);
}

// 1500 particles, one iteration a frame: the motion-model tests' tracker.
TrackerConfig oneIterationConfig() {
  TrackerConfig c = smallConfig(1500);
  c.filter.iterationsPerFrame = 1;
  return c;
}

// Mean keypoint error of tracking `clip` over its frames from `first` on.
double errorAfter(const HandModel& model, const TrackerConfig& c, const Clip& clip, size_t first) {
  const auto est = track(model, c, clip);
  const std::vector<FrameRecord> truth(clip.truth.begin() + static_cast<long>(first), clip.truth.end());
  const std::vector<FrameRecord> tail(est.begin() + static_cast<long>(first), est.end());
  return evaluate(truth, tail, EvalOptions{}).keypoints.all.mean;
}

// A hand in steady motion (sliding sideways 4 mm a frame while the fingers close at 0.08 rad a
// frame), tracked with one iteration a frame: the particles moved by the last frame's motion
// follow it; without them the estimate trails. Measured at the time of writing: keypoints
// 9.4 mm with the prediction, 21.0 mm without.
TEST(Tracking, PredictionFollowsSteadyMotion) {
  const HandModel model = HandModel::defaultModel();
  const HandState start = posture(model, 1, transitionsPose());
  std::vector<MotionFrame> motion;
  for (int i = 0; i < 20; ++i) {
    HandState s = start;
    s[kTx] += 4.0 * i;
    for (int f = 0; f < kNumFingers; ++f) s[flexIndex(f)] += 0.08 * i;
    motion.push_back({model.limits().clamp(s), "change", 1, 2});
  }
  const Clip clip = renderClip(model, motion, 0, motion.size(), RenderOptions{});
  TrackerConfig c = oneIterationConfig();
  c.filter.velocityFraction = 0.5;
  const double with = errorAfter(model, c, clip, 5);
  c.filter.velocityFraction = 0.0;
  const double without = errorAfter(model, c, clip, 5);
  std::printf("steady motion: keypoints %.2f mm with prediction, %.2f mm without\n", with, without);
  EXPECT_LT(with, 0.8 * without);
}

// The whole hand closing to a fist within two frames, tracked with one iteration a frame:
// particles that redraw all four flexions together catch up within a frame or two, where
// one-finger jumps and diffusion take several. Measured at the time of writing: keypoints
// over the frames after the closing 3.5 mm with hand jumps, 6.5 mm without.
TEST(Tracking, HandJumpsCatchASuddenFist) {
  const HandModel model = HandModel::defaultModel();
  const HandState open = posture(model, 1, transitionsPose()), fist = posture(model, 2, transitionsPose());
  std::vector<MotionFrame> motion;
  for (int i = 0; i < 14; ++i) {
    const double w = i < 4 ? 0.0 : i == 4 ? 0.5 : 1.0;
    motion.push_back({open + w * (fist - open), i < 4 ? "hold" : "change", 1, 2});
  }
  const Clip clip = renderClip(model, motion, 0, motion.size(), RenderOptions{});
  TrackerConfig c = oneIterationConfig();
  c.filter.handJumpFraction = 0.1;
  const double with = errorAfter(model, c, clip, 4);
  c.filter.handJumpFraction = 0.0;
  const double without = errorAfter(model, c, clip, 4);
  std::printf("sudden fist: keypoints %.2f mm with hand jumps, %.2f mm without\n", with, without);
  EXPECT_LT(with, 0.8 * without);
}

// While a size is fitted, a frame whose best fit falls behind the recent frames' gets a
// second iteration: the frame
// a held hand jumps 25 mm sideways does, the held frames mostly do not; asked for a drop no
// frame can show (the cue mix lies in [0, 1]), tracking is exactly one iteration a frame's.
TEST(Tracking, ExtraIterationWhereAFrameFallsBehind) {
  const HandModel model = HandModel::defaultModel();
  const HandState open = posture(model, 1, transitionsPose());
  std::vector<MotionFrame> motion;
  for (int i = 0; i < 12; ++i) {
    HandState s = open;
    if (i >= 8) s[kTx] += 25.0;
    motion.push_back({s, "hold", 1, 1});
  }
  const Clip clip = renderClip(model, motion, 0, motion.size(), RenderOptions{});
  // While a size is fitted (never frozen here), a frame that falls behind gets a second
  // iteration.
  TrackerConfig c = oneIterationConfig();
  c.size.fit = true;
  c.size.settleFrames = 0;
  c.size.fittingExtraIterationDrop = 0.01;
  ParallelCpuBackend backend(model, c.rating);
  Tracker tracker(model, c, backend);
  std::vector<int> extraAt;
  for (size_t i = 0; i < clip.cues.size(); ++i) {
    const int before = tracker.timings().extraIterations;
    trackFrame(tracker, clip, i);
    if (tracker.timings().extraIterations > before) extraAt.push_back(static_cast<int>(i));
  }
  std::string at;
  for (const int i : extraAt) at += " " + std::to_string(i);
  std::printf("extra iterations on frames%s\n", at.c_str());
  const auto jump = std::count(extraAt.begin(), extraAt.end(), 8);
  const auto held = std::count_if(extraAt.begin(), extraAt.end(), [](int i) { return i < 8; });
  EXPECT_EQ(jump, 1) << "the jump should fall behind";
  EXPECT_LE(held, 2) << "a held hand should mostly not";
  TrackerConfig never = c, off = c;
  never.size.fittingExtraIterationDrop = 1.0;
  off.size.fittingExtraIterationDrop = 0.0;
  const auto a = track(model, never, clip), b = track(model, off, clip);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].state, b[i].state) << i;
}



// Keeps a copy of every batch it was given.
class RecordingBackend : public WatchedCpuBackend {
 public:
  using WatchedCpuBackend::WatchedCpuBackend;
  std::string name() const override { return "recording"; }
  std::vector<std::vector<HandState>> batches;

 private:
  void seen(const std::vector<HandState>& particles, const std::vector<uint32_t>*,
            const std::vector<ParticleRating>&, const std::vector<double>&) override {
    batches.push_back(particles);
  }
};

// Keeps every pair list the tracker asks to be rated, with what came back.
class PairRecorder : public WatchedCpuBackend {
 public:
  using WatchedCpuBackend::WatchedCpuBackend;
  std::string name() const override { return "pair recorder"; }
  std::vector<std::pair<std::vector<uint32_t>, std::vector<ParticleRating>>> calls;

 private:
  void seen(const std::vector<HandState>&, const std::vector<uint32_t>* pairs,
            const std::vector<ParticleRating>& out, const std::vector<double>&) override {
    if (pairs) calls.push_back({*pairs, out});
  }
};

// The second-view cascade: each iteration rates every particle in one view (left and right
// taking turns), then the quarter best by that view alone in the other, and no other pair.
TEST(Tracking, SecondViewCascadeRatesTheBestByTheFirstViewInTheOther) {
  const HandModel model = HandModel::defaultModel();
  const auto motion = makeMotion("transitions", model, 300, 1);
  const Clip clip = renderClip(model, motion, 0, 3, RenderOptions{});
  TrackerConfig c = smallConfig(400);
  c.init.iterations = 3;
  c.filter.secondViewShare = 0.25;
  c.init.secondViewShare = 0.25;
  PairRecorder backend(model, c.rating);
  Tracker tracker(model, c, backend);
  for (size_t i = 0; i < clip.cues.size(); ++i) trackFrame(tracker, clip, i);
  ASSERT_EQ(backend.calls.size(), 2u * 5u);  // 3 initialising iterations, then one a frame
  for (size_t it = 0; it < 5; ++it) {
    const auto& [all, rated] = backend.calls[2 * it];
    const auto& [best, unused] = backend.calls[2 * it + 1];
    ASSERT_EQ(all.size(), 400u);
    const uint32_t first = all[0] % 2;
    if (it > 0) {
      EXPECT_NE(first, backend.calls[2 * it - 2].first[0] % 2) << "iteration " << it;
    }
    ASSERT_EQ(best.size(), 100u);
    std::vector<char> chosen(400, 0);
    for (uint32_t j = 0; j < 400; ++j) EXPECT_EQ(all[j], 2 * j + first);
    for (const uint32_t p : best) {
      EXPECT_EQ(p % 2, 1 - first);
      chosen[p / 2] = 1;
    }
    // Each chosen particle rates at least as well by the first view alone as any other (the
    // hand is found on frame 0, whose search-size cues the initialising iterations rate).
    const ViewCues& view = it < 3 ? clip.searchCues[0][first] : clip.cues[it - 2][first];
    float worstChosen = 1.f, bestOther = 0.f;
    for (size_t n = 0; n < 400; ++n) {
      ParticleRating r;
      r.views = {rated[n].views[first]};
      r.collision = rated[n].collision;
      combineRating({&view}, c.rating, r);
      if (chosen[n]) worstChosen = std::min(worstChosen, r.mix);
      else bestOther = std::max(bestOther, r.mix);
    }
    EXPECT_GE(worstChosen, bestOther) << "iteration " << it;
    EXPECT_GT(bestOther, 0.f) << "iteration " << it;
  }
}

// With every finger-searching particle jumping, each of them has its four flexions at one
// share of their ranges, while the pose-searching ones keep the mean fingers; without
// jumps, no finger-searching particle has one share.
TEST(Tracking, HandJumpsSetAllFourFlexionsToOneShare) {
  const HandModel model = HandModel::defaultModel();
  const auto motion = makeMotion("transitions", model, 300, 1);
  const Clip clip = renderClip(model, motion, 0, 3, RenderOptions{});
  const JointLimits& lim = model.limits();
  for (const double fraction : {1.0, 0.0}) {
    TrackerConfig c = smallConfig(200);
    c.init.iterations = 2;
    c.filter.iterationsPerFrame = 1;
    c.filter.fingerJumpFraction = 0.0;
    c.filter.handJumpFraction = fraction;
    c.filter.velocityFraction = 0.0;
    RecordingBackend backend(model, c.rating);
    Tracker tracker(model, c, backend);
    // Frame 0 initialises (resampling whole states); frame 1's resampling is partitioned, so
    // frame 2 rates 100 particles searching the pose, then 100 searching the fingers.
    for (int f = 0; f < 3; ++f) tracker.track(clip.cues[static_cast<size_t>(f)][0], clip.cues[static_cast<size_t>(f)][1]);
    const std::vector<HandState>& last = backend.batches.back();
    ASSERT_EQ(last.size(), 200u);
    int oneShare = 0, poseMoved = 0;
    for (size_t i = 0; i < 100; ++i)
      for (int f = 0; f < kNumFingers; ++f) poseMoved += last[i][flexIndex(f)] != last[0][flexIndex(f)];
    for (size_t i = 100; i < last.size(); ++i) {
      auto share = [&](int f) {
        const int k = flexIndex(f);
        return (last[i][k] - lim.lo[k]) / (lim.hi[k] - lim.lo[k]);
      };
      bool same = true;
      for (int f = 1; f < kNumFingers; ++f) same = same && std::abs(share(f) - share(0)) < 1e-9;
      oneShare += same;
    }
    EXPECT_EQ(oneShare, fraction > 0 ? 100 : 0) << "hand jump fraction " << fraction;
    EXPECT_EQ(poseMoved, 0) << "hand jump fraction " << fraction;
  }
}

// FilterParams::thumbJumpFraction: once perFingerAfterFitted frames have been fitted
// well since the hand was found, that share of the finger-searching particles redraw their
// thumb over its whole range; before, and without it, every thumb stays within the diffusion
// of one rated the iteration before.
TEST(Tracking, ThumbJumpRedrawsThatShareOfThumbsOverTheirRange) {
  const HandModel model = HandModel::defaultModel();
  const auto motion = makeMotion("transitions", model, 300, 1);
  const Clip clip = renderClip(model, motion, 0, 3, RenderOptions{});
  struct Case {
    double share;
    int afterFitted;
  };
  for (const Case k : {Case{0.0, 0}, Case{0.5, 0}, Case{0.5, 10}}) {
    TrackerConfig c = smallConfig(200);
    c.init.iterations = 2;
    c.filter.velocityFraction = 0.0;
    c.filter.thumbJumpFraction = k.share;
    c.filter.perFingerAfterFitted = k.afterFitted;
    c.filter.secondViewShare = 1.0;  // one rating a frame: batches are frames
    RecordingBackend backend(model, c.rating);
    Tracker tracker(model, c, backend);
    for (size_t f = 0; f < 3; ++f) tracker.track(clip.cues[f][0], clip.cues[f][1]);
    const std::vector<HandState>& before = backend.batches[backend.batches.size() - 2];
    const std::vector<HandState>& last = backend.batches.back();
    ASSERT_EQ(last.size(), 200u);
    // Sigmas from the nearest thumb of the batch before, in the DOF where it is farthest.
    auto sigmasAway = [&](const HandState& s) {
      double nearest = 1e9;
      for (const HandState& b : before) {
        double far = 0;
        for (int d = kThumbCmcAbd; d <= kThumbMcpFlex; ++d)
          far = std::max(far, std::abs(s[d] - b[d]) / c.filter.sigma[d]);
        nearest = std::min(nearest, far);
      }
      return nearest;
    };
    int jumped = 0;  // of the 100 searching the fingers and thumb (the second half)
    for (size_t i = 100; i < last.size(); ++i) jumped += sigmasAway(last[i]) > 5.0;
    std::printf("thumb jump %.1f, after %d frames fitted: %d of 100 thumbs over 5 sigmas from any before\n",
                k.share, k.afterFitted, jumped);
    if (k.share == 0.0 || k.afterFitted > 2) {
      EXPECT_EQ(jumped, 0);
    } else {
      EXPECT_GT(jumped, 8);
      EXPECT_LT(jumped, 50);
    }
  }
}

namespace {

// Per-finger draws held back until frame `last`: the estimates are the paper's draw's up to
// the frame after it (its resampling shows in the next frame's estimate), and differ later.
void expectPapersDrawUntil(const std::vector<FrameRecord>& joint, const std::vector<FrameRecord>& drawn,
                           size_t last) {
  ASSERT_EQ(drawn.size(), joint.size());
  for (size_t f = 0; f <= last + 1 && f < joint.size(); ++f)
    EXPECT_EQ(drawn[f].state, joint[f].state) << "frame " << f;
  bool differs = false;
  for (size_t f = last + 2; f < joint.size(); ++f) differs = differs || drawn[f].state != joint[f].state;
  EXPECT_TRUE(differs) << "per-finger draws never started";
}

}  // namespace

// Per-finger draws (FilterParams::perFingerDraws) wait while a size is being fitted: until it
// settles the estimates are those of the paper's draw, after that they are not.
TEST(Tracking, PerFingerDrawsWaitWhileASizeIsFitted) {
  const HandModel model = HandModel::defaultModel();
  const auto motion = makeMotion("transitions", model, 300, 1);
  const Clip clip = renderClip(model, motion, 0, 16, RenderOptions{});
  auto run = [&](double share) {
    TrackerConfig c = smallConfig(500);
    c.init.iterations = 2;
    c.init.sizeCheck.frames = 0;  // 500 particles fit too roughly for the size check
    c.size.fit = true;
    c.size.settleFrames = 6;
    c.filter.perFingerDraws = share;
    c.filter.perFingerAfterFitted = 0;  // the size alone holds them back here
    return track(model, c, clip);
  };
  const auto joint = run(0.0), drawn = run(0.5);
  ASSERT_EQ(joint.size(), 16u);
  size_t settled = joint.size();
  for (size_t f = 0; f < joint.size() && settled == joint.size(); ++f)
    if (joint[f].extra.at("size_settled").get<bool>()) settled = f;
  ASSERT_LT(settled, 12u) << "the size did not settle";
  // The frame it settles on still resamples as the paper does.
  expectPapersDrawUntil(joint, drawn, settled);
}

// Per-finger draws wait until the track has been fitted well (no poor fit) for
// FilterParams::perFingerAfterFitted frames in a row: a pose still settling after the hand is
// found is drawn whole, as the paper's. Until then the estimates are the paper's draw's.
TEST(Tracking, PerFingerDrawsWaitForATrackFittedWell) {
  const HandModel model = HandModel::defaultModel();
  const auto motion = makeMotion("transitions", model, 300, 1);
  const Clip clip = renderClip(model, motion, 0, 16, RenderOptions{});
  constexpr int kAfter = 6;
  TrackerConfig c = smallConfig(500);
  c.init.iterations = 2;
  c.init.sizeCheck.frames = 0;  // 500 particles fit too roughly for the size check
  auto run = [&](double share, int after, std::vector<FrameQuality>* qualities = nullptr) {
    TrackerConfig k = c;
    k.filter.perFingerDraws = share;
    k.filter.perFingerAfterFitted = after;
    return track(model, k, clip, nullptr, nullptr, qualities);
  };
  std::vector<FrameQuality> quality;
  const auto joint = run(0.0, kAfter, &quality), drawn = run(0.5, kAfter), atOnce = run(0.5, 0);
  ASSERT_EQ(joint.size(), 16u);
  ASSERT_EQ(quality.size(), 16u);
  // The frame on which the run of frames fitted well (by the tracker's own judgement of the
  // frame's quality, not its reason's wording) reaches kAfter.
  size_t due = joint.size(), poor = 0;
  for (size_t f = 0, inRow = 0; f < joint.size() && due == joint.size(); ++f) {
    const bool fitted = fittedWell(quality[f], c.init);
    poor += fitted ? 0 : 1;
    inRow = fitted ? inRow + 1 : 0;
    if (inRow == static_cast<size_t>(kAfter)) due = f;
  }
  std::printf("per-finger wait: %zu poorly fitted frames before frame %zu, the sixth fitted well in a row\n",
              poor, due);
  ASSERT_LT(due, 12u) << "the track was not fitted well for " << kAfter << " frames in a row";
  // That frame still resamples as the paper does; the next draws per finger.
  expectPapersDrawUntil(joint, drawn, due);
  // Without the wait they start on the first tracked frame.
  EXPECT_NE(atOnce[2].state, joint[2].state);
}

// A moving thumb (the sweep moves all 17 DOF) is tracked: its tip about as well as the index
// tip, and the Gifu thumb joints, driven by the thumb DOF, follow the truth's.
TEST(Tracking, AMovingThumbIsTrackedAndDrivesTheGifuThumb) {
  const HandModel model = HandModel::defaultModel();
  const auto motion = makeMotion("sweep", model, 300, 7);
  RenderOptions ro;
  ro.seed = 7;
  const Clip clip = renderClip(model, motion, 0, 90, ro);
  const auto est = track(model, defaultTrackerConfig(), clip);
  const RobotHand gifu = RobotHand::load(std::string(HANDTRACK_SOURCE_DIR) + "/config/gifu_hand3.yml");
  double thumbTip = 0, indexTip = 0, jointErr[4] = {0, 0, 0, 0}, lo[4], hi[4];
  for (int j = 0; j < 4; ++j) lo[j] = 1e9, hi[j] = -1e9;
  int n = 0;
  for (size_t i = 10; i < est.size(); ++i) {  // after the first estimate has settled
    if (!est[i].valid) continue;
    thumbTip += (est[i].keypoints[4] - clip.truth[i].keypoints[4]).norm();
    indexTip += (est[i].keypoints[8] - clip.truth[i].keypoints[8]).norm();
    const std::vector<double> a = gifu.anglesDeg(est[i].state), b = gifu.anglesDeg(clip.truth[i].state);
    for (int j = 0; j < 4; ++j) {  // thumb_J1..J4 come first
      jointErr[j] += std::abs(a[static_cast<size_t>(j)] - b[static_cast<size_t>(j)]);
      lo[j] = std::min(lo[j], b[static_cast<size_t>(j)]), hi[j] = std::max(hi[j], b[static_cast<size_t>(j)]);
    }
    ++n;
  }
  ASSERT_GT(n, 60);
  std::printf("moving thumb: thumb tip %.1f mm, index tip %.1f mm; Gifu thumb J1-J4 mean error %.1f %.1f %.1f %.1f deg"
              " (truth ranges %.0f %.0f %.0f %.0f deg)\n",
              thumbTip / n, indexTip / n, jointErr[0] / n, jointErr[1] / n, jointErr[2] / n, jointErr[3] / n,
              hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], hi[3] - lo[3]);
  EXPECT_LT(thumbTip, 1.5 * indexTip);
  for (int j = 0; j < 4; ++j) {
    EXPECT_GT(hi[j] - lo[j], 20.0) << "thumb_J" << j + 1 << ": the truth hardly moves it";
    EXPECT_LT(jointErr[j] / n, 0.35 * (hi[j] - lo[j])) << "thumb_J" << j + 1;
  }
}

// Two cameras turned 60 degrees toward the hand, as two webcams on a desk are: the hand is
// found and followed (the depth cue is off for such a pair, and said so once). The hand's
// shape is given (--hand-shape): the rig is tested here, and on this 40-frame clip one step
// of the shape fit changes the run (in the clang build the thumb went to 1.03 and the mean
// from 10.9 to 12.7 mm; GCC's build moves nothing, 10.0 mm).
TEST(Tracking, AConvergingPairIsTracked) {
  const fs::path dir = tempDir("converging_pair");
  std::string err;
  const std::string seq = (dir / "seq").string(), est = (dir / "est.jsonl").string();
  ASSERT_EQ(run("synth --out " + seq + " --frames 40 --seed 1 --converge 60", err, dir), 0) << err;
  ASSERT_EQ(run("track --sequence " + seq + " --out " + est + " --backend cpu --hand-shape 1,1,1,1 --no-progress", err, dir),
            0)
      << err;
  EXPECT_NE(err.find("turned 60 degrees"), std::string::npos) << err;
  const std::vector<FrameRecord> truth = readJsonLines(seq + "/truth.jsonl"), e = readJsonLines(est);
  ASSERT_EQ(e.size(), truth.size());
  double sum = 0;
  int valid = 0;
  for (size_t f = 0; f < e.size(); ++f) {
    if (!e[f].valid) continue;
    ++valid;
    for (int j = 0; j < kNumKeypoints; ++j) sum += (e[f].keypoints[size_t(j)] - truth[f].keypoints[size_t(j)]).norm() / kNumKeypoints;
  }
  EXPECT_GE(valid, 36);
  EXPECT_LT(sum / std::max(valid, 1), 11.0) << "mm, mean keypoint error over the valid frames";
}

// ---- the program on bad input ----

class TrackCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tempDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    seq_ = dir_ / "seq";
    std::string err;
    ASSERT_EQ(run("synth --out " + seq_.string() + " --frames 10 --seed 3", err, dir_), 0) << err;
    config_ = quickConfig(dir_);
  }
  int track(const std::string& extra, std::string& err) {
    return run("track --sequence " + seq_.string() + " --out " + out().string() + " --config " +
                   config_.string() + " --no-progress " + extra,
               err, dir_);
  }
  fs::path out() const { return dir_ / "estimate.jsonl"; }
  void corrupt(int view, int frame) {
    std::ofstream(framePath(seq_.string(), view, frame), std::ios::trunc) << "not a png";
  }

  fs::path dir_, seq_, config_;
};

TEST_F(TrackCommand, WritesOneValidLinePerFrame) {
  std::string err;
  ASSERT_EQ(track("", err), 0) << err;
  const auto est = readJsonLines(out().string());  // throws if any line is not valid
  ASSERT_EQ(est.size(), 10u);
  EXPECT_EQ(est[9].frame, 9);
  EXPECT_TRUE(est[9].extra.contains("quality"));
  EXPECT_NE(err.find("frames/s"), std::string::npos);
  EXPECT_NE(err.find("p95"), std::string::npos);
  // A frame called invalid says why; a valid one has no reason.
  for (const FrameRecord& r : est) EXPECT_EQ(r.extra.contains("invalid_reason"), !r.valid) << "frame " << r.frame;
}

// The state names 17 DOF with the thumb tracked (the default), the paper's 14 with it fixed
// by --thumb or the config's hand.thumb; --thumb wins over the config.
TEST_F(TrackCommand, ThumbFixedWritesThePapersFourteenDof) {
  std::string err;
  const auto stateKeys = [&](const std::string& extra) {
    EXPECT_EQ(track(extra, err), 0) << err;
    std::ifstream in(out());
    std::string line;
    std::set<size_t> sizes;
    while (std::getline(in, line)) sizes.insert(nlohmann::json::parse(line)["state"].size());
    return sizes;
  };
  EXPECT_EQ(stateKeys(""), std::set<size_t>{17});
  EXPECT_EQ(stateKeys("--thumb fixed"), std::set<size_t>{14});
  const fs::path fixedCfg = dir_ / "fixed.yml";
  std::ofstream(fixedCfg) << "%YAML:1.0\n---\nhand:\n  thumb: fixed\nfilter:\n  particles: 60\ninit:\n  iterations: 2\n";
  config_ = fixedCfg;
  EXPECT_EQ(stateKeys(""), std::set<size_t>{14});
  EXPECT_EQ(stateKeys("--thumb tracked"), std::set<size_t>{17});
  EXPECT_NE(track("--thumb loose", err), 0);
}

// Blank frames (the hand gone from both views) are written invalid, each with its reason.
TEST_F(TrackCommand, FramesWithoutTheHandSayWhyTheyAreInvalid) {
  const cv::Mat blank(480, 640, CV_8UC3, cv::Scalar(40, 40, 40));
  for (int f = 6; f < 10; ++f)
    for (const int v : {kLeft, kRight}) ASSERT_TRUE(cv::imwrite(framePath(seq_.string(), v, f), blank));
  std::string err;
  ASSERT_EQ(track("", err), 0) << err;
  const auto est = readJsonLines(out().string());
  ASSERT_EQ(est.size(), 10u);
  for (int f = 6; f < 10; ++f) {
    EXPECT_FALSE(est[static_cast<size_t>(f)].valid) << "frame " << f;
    ASSERT_TRUE(est[static_cast<size_t>(f)].extra.contains("invalid_reason")) << "frame " << f;
    EXPECT_FALSE(est[static_cast<size_t>(f)].extra["invalid_reason"].get<std::string>().empty());
  }
}

TEST_F(TrackCommand, UnreadableFrameIsSkippedWithAWarning) {
  corrupt(kRight, 4);
  std::string err;
  ASSERT_EQ(track("", err), 0) << err;
  EXPECT_NE(err.find("frame 4"), std::string::npos) << err;
  EXPECT_NE(err.find("1 unreadable"), std::string::npos) << err;
  const auto est = readJsonLines(out().string());
  ASSERT_EQ(est.size(), 9u);
  for (const FrameRecord& r : est) EXPECT_NE(r.frame, 4);
}

TEST_F(TrackCommand, ManyUnreadableFramesInARowAreFatalAndKeepTheOutput) {
  for (int f = 3; f < 9; ++f) corrupt(kLeft, f);
  std::string err;
  EXPECT_NE(track("", err), 0);
  EXPECT_NE(err.find("unreadable frames in a row"), std::string::npos) << err;
  const auto est = readJsonLines(out().string());  // what was written stays valid
  EXPECT_EQ(est.size(), 3u);
}

TEST_F(TrackCommand, LeftRightSizeMismatchStops) {
  cv::imwrite(framePath(seq_.string(), kRight, 2), cv::Mat3b(240, 320, cv::Vec3b(0, 0, 0)));
  std::string err;
  EXPECT_NE(track("", err), 0);
  EXPECT_NE(err.find("frame 2: left image is 640x480 but right image is 320x240"), std::string::npos) << err;
  EXPECT_EQ(readJsonLines(out().string()).size(), 2u);
}

TEST_F(TrackCommand, ImagesNotMatchingTheCalibrationStop) {
  CameraIntrinsics in;
  in.K = cv::Matx33d(400, 0, 399.5, 0, 400, 299.5, 0, 0, 1);
  const fs::path calib = dir_ / "other.yml";
  StereoCamera::fromParts({800, 600}, in, in, cv::Matx33d::eye(), cv::Vec3d(-90, 0, 0)).save(calib.string());
  std::string err;
  EXPECT_NE(track("--calib " + calib.string(), err), 0);
  EXPECT_NE(err.find("images are 640x480 but the calibration is for 800x600"), std::string::npos) << err;
}

TEST_F(TrackCommand, MissingOrBadCalibrationIsNamed) {
  std::string err;
  EXPECT_NE(track("--calib " + (dir_ / "none.yml").string(), err), 0);
  EXPECT_NE(err.find("none.yml"), std::string::npos) << err;
  std::ofstream(dir_ / "bad.yml") << "%YAML:1.0\n---\nimage_width: 640\n";
  EXPECT_NE(track("--calib " + (dir_ / "bad.yml").string(), err), 0);
  EXPECT_NE(err.find("bad.yml"), std::string::npos) << err;
  EXPECT_NE(err.find("image_height"), std::string::npos) << err;
}

TEST_F(TrackCommand, BadConfigIsNamed) {
  std::ofstream(dir_ / "typo.yml") << "%YAML:1.0\n---\nfilter:\n  particle: 10\n";
  std::string err;
  EXPECT_NE(run("track --sequence " + seq_.string() + " --out " + out().string() + " --config " +
                    (dir_ / "typo.yml").string(),
                err, dir_),
            0);
  EXPECT_NE(err.find("typo.yml: key 'filter.particle': unknown key"), std::string::npos) << err;
}

// The robot stream end to end: every tracked frame reaches a receiver on loopback as one
// JSON datagram naming the Gifu joints; the CSV and overlay outputs are written alongside.
TEST_F(TrackCommand, StreamsEveryFrameToARobotOverUdp) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;  // any free port
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  socklen_t len = sizeof(addr);
  ASSERT_EQ(getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len), 0);
  const int port = ntohs(addr.sin_port);
  std::string err;
  const fs::path csv = dir_ / "out.csv", overlay = dir_ / "overlay";
  ASSERT_EQ(track("--udp 127.0.0.1:" + std::to_string(port) + " --csv " + csv.string() +
                      " --overlay " + overlay.string(),
                  err),
            0)
      << err;
  std::vector<nlohmann::json> got;
  char buf[65536];
  for (;;) {
    const ssize_t n = recv(fd, buf, sizeof(buf), MSG_DONTWAIT);
    if (n <= 0) break;
    got.push_back(nlohmann::json::parse(std::string(buf, static_cast<size_t>(n))));
  }
  close(fd);
  ASSERT_EQ(got.size(), 10u);
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i]["frame"].get<int>(), static_cast<int>(i));
    EXPECT_EQ(got[i]["robot"], "gifu_hand3");
    if (got[i]["valid"].get<bool>()) {
      EXPECT_EQ(got[i]["joints"].size(), 20u);
      EXPECT_TRUE(got[i]["joints"].contains("little_J4"));
    }
  }
  EXPECT_TRUE(got.back()["valid"].get<bool>());
  const auto est = readJsonLines(out().string());
  EXPECT_TRUE(est.back().extra.contains("gifu_deg"));
  std::ifstream in(csv);
  int lines = 0;
  for (std::string line; std::getline(in, line);) ++lines;
  EXPECT_EQ(lines, 11);  // header and one row a frame
  EXPECT_TRUE(fs::exists(overlay / "000009.png"));
  EXPECT_EQ(std::distance(fs::directory_iterator(overlay), fs::directory_iterator{}), 10);
}

// Without any OpenCL platform (the ICD loader pointed at an empty vendor folder): the opencl
// backend stops with a plain message and a non-zero exit, and auto says that it rates on
// the CPU instead rather than falling back silently.
// Lines of a JSON Lines file that parse, and whether every line did.
std::pair<int, bool> parsedLines(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  int n = 0;
  bool all = true;
  while (std::getline(in, line)) {
    ++n;
    all = all && nlohmann::json::accept(line);
  }
  return {n, all};
}

// Ctrl-C (SIGINT) or SIGTERM in the middle of a run: it stops at a frame boundary, writes
// the overlay video's trailer (the video then reads back with one frame a line), prints the
// usual summary, and exits 0; every line written is whole JSON.
TEST_F(TrackCommand, SigintAndSigtermStopAtAFrameKeepingEveryOutput) {
  std::string err;
  const fs::path longer = dir_ / "longer";
  ASSERT_EQ(run("synth --out " + longer.string() + " --frames 60 --seed 4", err, dir_), 0) << err;
  for (const int sig : {SIGINT, SIGTERM}) {
    SCOPED_TRACE(sig == SIGINT ? "SIGINT" : "SIGTERM");
    const fs::path out = dir_ / "stopped.jsonl", video = dir_ / "stopped.avi", errFile = dir_ / "stopped.txt";
    fs::remove(out);
    std::vector<std::string> args = {HANDTRACK_BINARY, "track", "--sequence", longer.string(), "--out",
                                     out.string(), "--overlay", video.string(), "--no-progress",
                                     "--particles", "1500"};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 2, errFile.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_t pid = 0;
    ASSERT_EQ(posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ), 0);
    posix_spawn_file_actions_destroy(&actions);
    // Once a few frames are out, ask it to stop.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (parsedLines(out).first < 3 && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    kill(pid, sig);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    err = readFile(errFile.string());
    ASSERT_TRUE(WIFEXITED(status)) << err;
    EXPECT_EQ(WEXITSTATUS(status), 0) << err;
    EXPECT_NE(err.find(std::string("stopped by ") + (sig == SIGINT ? "SIGINT" : "SIGTERM")), std::string::npos) << err;
    EXPECT_NE(err.find("frames/s"), std::string::npos) << err;
    const auto [lines, whole] = parsedLines(out);
    EXPECT_TRUE(whole);
    EXPECT_GE(lines, 3);
    EXPECT_LT(lines, 60) << "it ran to the end: the stop was not tested";
    cv::VideoCapture cap(video.string());
    ASSERT_TRUE(cap.isOpened()) << video;
    int frames = 0;
    for (cv::Mat f; cap.read(f);) ++frames;
    EXPECT_EQ(frames, lines);
  }
}

// An output that cannot be written is refused before the first frame is tracked, naming
// the file: a path under a regular file cannot be made, even by root.
TEST_F(TrackCommand, UnwritableOutputsAreRefusedBeforeTheFirstFrame) {
  const fs::path blocker = dir_ / "a_file";
  std::ofstream(blocker) << "not a folder";
  const std::string bad = (blocker / "x").string();
  for (const std::string opt : {"--out", "--csv", "--overlay"}) {
    SCOPED_TRACE(opt);
    const std::string path = bad + (opt == "--out" ? ".jsonl" : opt == "--csv" ? ".csv" : ".avi");
    std::string err;
    fs::remove(out());
    const int rc = opt == "--out" ? run("track --sequence " + seq_.string() + " --out " + path +
                                            " --config " + config_.string() + " --no-progress",
                                        err, dir_)
                                  : track(opt + " " + path, err);
    EXPECT_NE(rc, 0) << err;
    EXPECT_NE(err.find(path), std::string::npos) << err;
    EXPECT_EQ(err.find("frames/s"), std::string::npos) << "it tracked: " << err;
    EXPECT_EQ(parsedLines(out()).first, 0);
  }
}

// Every line says the hand's scale; --save-hand fits the hand and writes it, and --hand then
// uses it as it is (no fit); --hand-scale fixes the size too, --hand-shape the proportions.
TEST_F(TrackCommand, SavesTheFittedHandForTheNextRun) {
  const fs::path cfg = dir_ / "settle.yml";
  // No auto fit: with 60 particles a rough fit trips the size check now and then (a fit to
  // 0.81-0.86 in the clang build); what is checked here is what the flags ask for.
  std::ofstream(cfg) << "%YAML:1.0\n---\nfilter:\n  particles: 60\ninit:\n  iterations: 2\nsize:\n  settle_frames: 4\n"
                        "  auto_fit_frames: 0\n";
  config_ = cfg;
  const fs::path saved = dir_ / "my_hand.yml";
  std::string err;
  ASSERT_EQ(track("", err), 0) << err;  // no fit unless asked for
  for (const FrameRecord& r : readJsonLines(out().string())) {
    EXPECT_EQ(r.extra["hand"]["scale"].get<double>(), 1.0);
    EXPECT_FALSE(r.extra["hand"]["size_settled"].get<bool>());
  }
  ASSERT_EQ(track("--save-hand " + saved.string(), err), 0) << err;
  EXPECT_NE(err.find(saved.string()), std::string::npos) << err;
  auto est = readJsonLines(out().string());
  ASSERT_EQ(est.size(), 10u);
  ASSERT_TRUE(est.back().extra.contains("hand"));
  const double fitted = est.back().extra["hand"]["scale"].get<double>();
  EXPECT_TRUE(est.back().extra["hand"]["size_settled"].get<bool>());
  const HandModel hand = HandModel::load(saved.string());
  EXPECT_TRUE(hand.geometry().sizeFitted);
  EXPECT_DOUBLE_EQ(hand.geometry().scale, fitted);

  ASSERT_EQ(track("--hand " + saved.string(), err), 0) << err;
  est = readJsonLines(out().string());
  for (const FrameRecord& r : est) EXPECT_DOUBLE_EQ(r.extra["hand"]["scale"].get<double>(), fitted);
  ASSERT_EQ(track("--fit-hand --hand-scale 0.9", err), 0) << err;
  est = readJsonLines(out().string());
  for (const FrameRecord& r : est) EXPECT_DOUBLE_EQ(r.extra["hand"]["scale"].get<double>(), 0.9);
  // --hand-shape sets the proportions and keeps them: every line says them, settled.
  ASSERT_EQ(track("--hand-shape 1.1,0.9,1.05,0.95", err), 0) << err;
  for (const FrameRecord& r : readJsonLines(out().string())) {
    const nlohmann::json& h = r.extra["hand"];
    EXPECT_EQ(h["finger_length"].get<double>(), 1.1);
    EXPECT_EQ(h["palm_width"].get<double>(), 0.9);
    EXPECT_EQ(h["palm_length"].get<double>(), 1.05);
    EXPECT_EQ(h["thumb_length"].get<double>(), 0.95);
    EXPECT_TRUE(h["shape_settled"].get<bool>());
  }
  EXPECT_NE(track("--hand-shape 1.1,0.9,1", err), 0);
  EXPECT_NE(err.find("--hand-shape"), std::string::npos) << err;
  // A file that cannot be written is refused before tracking.
  EXPECT_NE(track("--save-hand " + (dir_ / "no" / "such" / "dir.yml").string(), err), 0);
  EXPECT_NE(err.find("--save-hand"), std::string::npos) << err;
}

TEST_F(TrackCommand, NoOpenClPlatformIsSaidPlainly) {
  const fs::path empty = dir_ / "no-icd";
  fs::create_directories(empty);
  const std::string env = "OCL_ICD_VENDORS=" + empty.string() + " ";
  std::string err;
  EXPECT_EQ(run("devices", err, dir_), 0) << "with the real loader there is a device: " << err;
  const std::string base = std::string(HANDTRACK_BINARY) + " track --sequence " + seq_.string() +
                           " --out " + out().string() + " --config " + config_.string() +
                           " --no-progress --max-frames 2 ";
  const std::string errFile = (dir_ / "err.txt").string();
  int rc = std::system((env + base + "--backend opencl 2> " + errFile).c_str());
  EXPECT_NE(WEXITSTATUS(rc), 0);
  EXPECT_NE(readFile(errFile).find("no OpenCL platform found"), std::string::npos) << readFile(errFile);
  rc = std::system((env + base + "--backend auto 2> " + errFile).c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 0) << readFile(errFile);
  EXPECT_NE(readFile(errFile).find("rating on the CPU instead"), std::string::npos) << readFile(errFile);
}
