// The palm detector (palm_detector.hpp) and the hand found with it, on the real webcam clip
// of tests/data/real_webcam_pair: a converging pair, the arm entering from the top of one
// view and the side of the other, with MediaPipe-stereo's keypoints as the reference.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "handtrack/cli/live_tracker.hpp"
#include "handtrack/cli/track_session.hpp"
#include "handtrack/common/errors.hpp"
#include "handtrack/cues/cue_images.hpp"
#include "handtrack/cues/hand_detector.hpp"
#include "handtrack/filter/tracker.hpp"
#include "handtrack/rating/parallel_backend.hpp"
#include "handtrack/synth/motion.hpp"
#include "handtrack/synth/renderer.hpp"
#include "handtrack/synth/synthetic_sequence.hpp"
#include "handtrack/camera/sequence_io.hpp"  // after hand_model.hpp (-Wshadow: kLeft, kRight)
#include "temp_dir.hpp"

namespace handtrack {
namespace {

const std::string kClip = std::string(HANDTRACK_TEST_DATA_DIR) + "/real_webcam_pair";

// Frame `index` of one of the clip's videos.
cv::Mat clipFrame(const std::string& side, int index) {
  cv::VideoCapture video(kClip + "/" + side + ".mp4");
  cv::Mat frame;
  for (int i = 0; i <= index; ++i) video.read(frame);
  return frame;
}

// MediaPipe-stereo's keypoints of a frame (mm, left camera), empty where it found no hand.
std::vector<Eigen::Vector3d> reference(int frame) {
  std::ifstream in(kClip + "/mediapipe_stereo.jsonl");
  std::string line;
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    if (j["frame"] != frame) continue;
    std::vector<Eigen::Vector3d> k;
    if (j["valid"])
      for (const auto& p : j["keypoints_mm"]) k.emplace_back(p[0], p[1], p[2]);
    return k;
  }
  return {};
}

PalmDetector detector() { return PalmDetector(defaultPalmModelPath()); }

// The clip's first `frames` frames tracked as `handtrack track` does (default config, the cpu
// backend), one output line each.
std::vector<FrameRecord> trackClip(int frames) {
  handtrack::testing::TempDir dir("handtrack_palm_clip");
  TrackOptions o;
  o.backend = "cpu";
  o.progress = false;
  o.maxFrames = frames;
  o.outPath = dir.path("out.jsonl");
  auto src = openVideoPair(kClip + "/left.mp4", kClip + "/right.mp4");
  runTracking(*src, StereoCamera::load(kClip + "/calib.yml"), HandModel::defaultModel(), defaultTrackerConfig(), o);
  return readJsonLines(o.outPath);
}


TEST(PalmDetector, FindsThePalmInBothViewsAndNoneWhereTheHandIsOutOfView) {
  ASSERT_FALSE(defaultPalmModelPath().empty()) << "models/palm_detection/palm_detection_full.onnx";
  PalmDetector d = detector();
  // Frame 60: the hand points at the desk, seen from above (left) and from the side (right).
  for (const char* side : {"left", "right"}) {
    const auto palms = d.detect(clipFrame(side, 60));
    ASSERT_FALSE(palms.empty()) << side;
    EXPECT_GT(palms[0].score, 0.9f) << side;
    EXPECT_GT(palms[0].box.width, 60) << side;  // a palm about 120 px across in 720
    EXPECT_LT(palms[0].box.width, 200) << side;
  }
  // Frame 0: the hand is out of the left view; its bare upper arm is no palm.
  EXPECT_TRUE(d.detect(clipFrame("left", 0)).empty());
}

// The network's 5x5 depthwise convolutions run on handtrack's layer by default
// (depthwise_convolution.hpp): all 28 of them, OpenCV's own where it is switched off (the
// oracle), and the palms found are the same, up to float summation order, on frames of the
// clip with the hand in view (scores, boxes and keypoints) and where it is out of view.
TEST(PalmDetector, ItsOwnDepthwiseConvolutionFindsWhatOpenCvsDoes) {
  PalmDetectorParams builtIn;
  builtIn.fastDepthwise = false;
  PalmDetector fast(defaultPalmModelPath());
  PalmDetector oracle(defaultPalmModelPath(), builtIn);
  EXPECT_EQ(fast.fastDepthwiseLayers(), 28);
  EXPECT_EQ(oracle.fastDepthwiseLayers(), 0);
  // Made again after a fast one: the scope left OpenCV's registry as it was.
  EXPECT_EQ(PalmDetector(defaultPalmModelPath(), builtIn).fastDepthwiseLayers(), 0);
  int palms = 0;
  for (const int frame : {0, 60, 120})
    for (const char* side : {"left", "right"}) {
      const cv::Mat image = clipFrame(side, frame);
      const auto a = fast.detect(image), b = oracle.detect(image);
      ASSERT_EQ(a.size(), b.size()) << side << " frame " << frame;
      for (size_t i = 0; i < a.size(); ++i) {
        EXPECT_NEAR(a[i].score, b[i].score, 1e-4) << side << " frame " << frame;
        EXPECT_NEAR(a[i].box.x, b[i].box.x, 0.05);
        EXPECT_NEAR(a[i].box.y, b[i].box.y, 0.05);
        EXPECT_NEAR(a[i].box.width, b[i].box.width, 0.05);
        EXPECT_NEAR(a[i].box.height, b[i].box.height, 0.05);
        for (int k = 0; k < kPalmKeypoints; ++k) EXPECT_LT((a[i].keypoints[k] - b[i].keypoints[k]).norm(), 0.05);
        ++palms;
      }
    }
  EXPECT_GE(palms, 4);
}

TEST(PalmDetector, AMissingOrBrokenModelFileIsNamed) {
  try {
    PalmDetector d("/no/such/palm.onnx");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/no/such/palm.onnx"), std::string::npos) << e.what();
  }
  handtrack::testing::TempDir dir("handtrack_palm");
  const std::string broken = dir.path("broken.onnx");
  std::ofstream(broken) << "not a network";
  try {
    PalmDetector d(broken);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(broken), std::string::npos) << e.what();
  }
}

struct ClipFrame {
  ViewCues views[2];
  StereoPalms palms;
};

ClipFrame cuesOf(int frame, PalmDetector& d, const StereoCamera& camera) {
  ClipFrame f;
  const CueParams params = defaultTrackerConfig().cues;
  const char* sides[2] = {"left", "right"};
  for (int v = 0; v < 2; ++v) {
    const cv::Mat image = clipFrame(sides[v], frame);
    CueExtractor(camera, v, params).extract(image, f.views[v]);
    for (const PalmObservation& p : d.detect(image))
      f.palms[v].push_back(undistortPalm(p, camera, v, f.views[v].view));
  }
  return f;
}

TEST(PalmDetector, TwoViewsPalmsTriangulateToTheHandAndStartItsPose) {
  const StereoCamera camera = StereoCamera::load(kClip + "/calib.yml");
  PalmDetector d = detector();
  const ClipFrame f = cuesOf(60, d, camera);
  const HandModel model = HandModel::defaultModel();
  DetectorParams p;
  const auto found = detectPalm(f.views[0].view, f.palms[0], f.views[1].view, f.palms[1], p, model);
  ASSERT_TRUE(found);
  ASSERT_TRUE(found->palmPoints);
  const auto ref = reference(60);
  ASSERT_EQ(ref.size(), 21u);
  // The detector's wrist and middle knuckle against MediaPipe-stereo's landmarks (which its
  // landmark model refines from the same kind of detection): within a palm's thickness.
  EXPECT_LT(((*found->palmPoints)[kPalmWrist] - ref[0]).norm(), 30.0);
  EXPECT_LT(((*found->palmPoints)[kPalmMiddleMcp] - ref[9]).norm(), 30.0);
  // The start: the open hand laid on those points, its wrist and knuckles near MediaPipe's.
  const Keypoints k = model.keypoints(initialState(model, *found, 10.0));
  for (const int i : {0, 5, 9, 17}) EXPECT_LT((k[i] - ref[i]).norm(), 35.0) << "keypoint " << i;
  // Two palms that are not one (the right view's moved along its rows by a palm) pair to none.
  std::vector<PalmObservation> moved = f.palms[1];
  for (PalmObservation& o : moved) {
    for (auto& q : o.keypoints) q.y() += o.box.height;
    o.box.y += o.box.height;
  }
  EXPECT_FALSE(detectPalm(f.views[0].view, f.palms[0], f.views[1].view, moved, p, model));
}

// The palms of frame f moved by `shift` (mm, left camera), as the detector would see a palm
// there.
StereoPalms shiftedPalms(const ClipFrame& f, const HandModel& model, const Eigen::Vector3d& shift) {
  DetectorParams p;
  const auto at = detectPalm(f.views[0].view, f.palms[0], f.views[1].view, f.palms[1], p, model);
  EXPECT_TRUE(at);
  StereoPalms away = f.palms;
  if (!at) return away;
  for (int v = 0; v < 2; ++v) {
    const PinholeView& view = f.views[v].view;
    PalmObservation& o = away[v].front();
    const auto project = [&](const Eigen::Vector3d& X) { return projectPoint(view, X); };
    for (int k = 0; k < kPosePalmPoints; ++k) o.keypoints[k] = project((*at->palmPoints)[k] + shift);
    const Eigen::Vector2d move = project(at->palmCentre + shift) - project(at->palmCentre);
    o.box.x += move.x();
    o.box.y += move.y();
  }
  return away;
}

// A palm check that sees the palm away from the estimate: the track goes to it where the
// palm explains the images better (the estimate slid off the hand), and stays where it does
// not (a false palm: on renders of cone hands the detector's rough palm took a track that
// fitted well, valid 115 mm off).
TEST(PalmDetector, APalmAwayFromTheEstimateTakesTheTrackOnlyWhereItExplainsTheImagesBetter) {
  const StereoCamera camera = StereoCamera::load(kClip + "/calib.yml");
  PalmDetector d = detector();
  TrackerConfig c = defaultTrackerConfig();
  c.filter.particles = 600;
  const HandModel model = HandModel::defaultModel();
  const ClipFrame f = cuesOf(60, d, camera);
  const auto ref = reference(60);
  ASSERT_FALSE(ref.empty());
  // 130 mm along y, across both cameras' axes, so that its box leaves the estimate in both
  // views (along x, nearly the right camera's axis, the right view's box hardly moves).
  const StereoPalms away = shiftedPalms(f, model, Eigen::Vector3d(0, 130, 0));
  const auto wristError = [&](const Tracker& t) {
    return (t.model().keypoints(t.estimate())[0] - ref[0]).norm();
  };
  {
    ParallelCpuBackend backend(model, c.rating);
    Tracker tracker(model, c, backend);
    ASSERT_TRUE(tracker.track(f.views[0], f.views[1], &f.palms).initialised);
    EXPECT_LT(wristError(tracker), 40.0);
    // The same frame again, its palms where they are: the track stays.
    EXPECT_FALSE(tracker.track(f.views[0], f.views[1], &f.palms).initialised);
    // A palm seen where the hand is not: the track stays on the hand.
    const TrackResult r = tracker.track(f.views[0], f.views[1], &away);
    EXPECT_FALSE(r.initialised);
    EXPECT_LT(wristError(tracker), 40.0);
  }
  {
    // Started where the hand is not (as an estimate slid up the arm), then the palm seen
    // where it is: found again there.
    ParallelCpuBackend backend(model, c.rating);
    Tracker tracker(model, c, backend);
    ASSERT_TRUE(tracker.track(f.views[0], f.views[1], &away).initialised);
    const double before = wristError(tracker);
    EXPECT_GT(before, 80.0);
    const TrackResult r = tracker.track(f.views[0], f.views[1], &f.palms);
    EXPECT_TRUE(r.initialised);
    EXPECT_LT(wristError(tracker), 40.0) << "from " << before << " mm";
  }
}

// The palm detector's view of a rendered hand, made from its true keypoints (the network
// rarely fires on cones): wrist, knuckles and thumb base projected, the box about them.
StereoPalms palmsOf(const HandModel& model, const HandState& s, const ViewCues (&views)[2]) {
  const Keypoints k = model.keypoints(s);
  const int index[kPalmKeypoints] = {0, 5, 9, 13, 17, 1, 2};
  StereoPalms palms;
  for (int v = 0; v < 2; ++v) {
    PalmObservation o;
    o.score = 0.9f;
    cv::Rect2d box;
    for (int i = 0; i < kPalmKeypoints; ++i) {
      // On the skin, where the detector sees it: the tracker's palm depth nearer the camera.
      const Eigen::Vector3d& X = k[index[i]];
      o.keypoints[i] = projectPoint(views[v].view, X - 10.0 * X.normalized());
      const cv::Rect2d at(o.keypoints[i].x(), o.keypoints[i].y(), 0, 0);
      box = i == 0 ? at : (box | at);
    }
    const double grow = 0.25 * std::max(box.width, box.height);
    o.box = cv::Rect2d(box.x - grow, box.y - grow, box.width + 2 * grow, box.height + 2 * grow);
    palms[v].push_back(o);
  }
  return palms;
}

// A palm check that finds the palm a little way from an estimate that lags the hand (not so
// far that the hand is found afresh): the palm's pose, proposed to a share of the particles,
// brings the estimate onto the hand sooner than the filter's diffusion does.
TEST(PalmDetector, APalmNearALaggingEstimatePullsItOntoTheHand) {
  const HandModel model = HandModel::defaultModel();
  const StereoCamera camera = defaultSyntheticCamera();
  const Renderer renderer(camera, RenderOptions{});
  TrackerConfig c = defaultTrackerConfig();
  c.filter.particles = 3000;
  const auto cues = [&](const HandState& s, ViewCues (&views)[2]) {
    for (int v = 0; v < 2; ++v)
      CueExtractor(camera, v, c.cues).extract(renderer.render(model.segments(s), v, 0).colour, views[v]);
  };
  const HandState a = posture(model, 1, transitionsPose());
  HandState b = a;
  b[kTx] += 22;  // the hand moved 22 mm across the view in one frame
  ViewCues atA[2], atB[2];
  cues(a, atA);
  cues(b, atB);
  const StereoPalms palms = palmsOf(model, b, atB);
  double wristError[2] = {0, 0};
  for (int withPalm = 0; withPalm < 2; ++withPalm) {
    ParallelCpuBackend backend(model, c.rating);
    Tracker tracker(model, c, backend);
    ASSERT_TRUE(tracker.track(atA[0], atA[1]).initialised);
    for (int i = 0; i < 3; ++i) tracker.track(atA[0], atA[1]);
    const TrackResult r = tracker.track(atB[0], atB[1], withPalm ? &palms : nullptr);
    EXPECT_FALSE(r.initialised) << "near the estimate: not found afresh";
    wristError[withPalm] = (model.keypoints(r.estimate)[0] - model.keypoints(b)[0]).norm();
  }
  EXPECT_LT(wristError[1], 0.7 * wristError[0]) << wristError[1] << " mm with the palm, " << wristError[0] << " without";
  EXPECT_LT(wristError[1], 12.0);
}

TEST(PalmDetector, RealClipFrameWithTheHandOutOfOneViewIsNotValid) {
  // The clip's first frames: the hand rests on the keyboard, seen by the right camera only;
  // the left sees the bare upper arm (before the palm detector, frame 0 was called valid with
  // the model on that arm). On frames 10-11 it comes in past the left view's edge, a third of
  // it in view, where MediaPipe finds no hand; the filter's estimate there is on it, but the
  // left view cannot confirm it. Frame 12 on: in both views.
  const std::vector<FrameRecord> out = trackClip(12);
  EXPECT_EQ(out.size(), 12u);
  int outOfView = 0;
  for (const FrameRecord& r : out) {
    if (!reference(r.frame).empty()) continue;
    EXPECT_FALSE(r.valid) << "frame " << r.frame;
    if (r.extra.value("invalid_reason", "").find("out of the left view") != std::string::npos) ++outOfView;
  }
  EXPECT_GE(outOfView, 1) << "frames 10-11: the estimate is there, the left view sees too little of it";
}

// Frames 20-44 of the clip: the hand points at the desk, its bare forearm running to the
// top of the left view and the side of the right. The forearm is wider than the pointing
// finger, so a model that gave the arm's skin between its wrist and the cut no neutral band
// crept up the arm, up to 44-74 mm from MediaPipe-stereo's hand (wrist_cut.hpp).
TEST(PalmDetector, RealClipPointingHandIsNotFollowedUpTheArm) {
  int compared = 0;
  double worst = 0;
  for (const FrameRecord& r : trackClip(45)) {
    const auto ref = reference(r.frame);
    if (r.frame < 20 || !r.valid || ref.empty()) continue;
    double sum = 0;
    for (size_t k = 0; k < ref.size(); ++k) sum += (r.keypoints[k] - ref[k]).norm();
    worst = std::max(worst, sum / double(ref.size()));
    ++compared;
  }
  EXPECT_GE(compared, 18) << "valid on most of frames 20-44";
  // 30 mm on this machine kind's cpu backend, 38 with the palm detector's own depthwise
  // convolution (its float sums' order changes the path); 32-41 over filter seeds 1-3 on
  // the opencl backend; 44-74 without the band.
  EXPECT_LT(worst, 43.0) << "mm from MediaPipe-stereo's keypoints, on average over the 21, at worst";
}

// The next frame made ready on a thread while this one is rated (what `handtrack track`
// does for a file) changes no record: the clip's search with the palm detector (frames 0-9),
// the hand found, a palm check (frame 10, 20) and a track, each record the same as without.
// A next frame that is not the one then tracked, or cannot be used, is made again or refused
// at its own frame.
TEST(PalmDetector, TheNextFrameMadeReadyWhileThisOneIsRatedChangesNoRecord) {
  const StereoCamera camera = StereoCamera::load(kClip + "/calib.yml");
  TrackerConfig c = defaultTrackerConfig();
  c.filter.particles = 600;
  LiveTrackerOptions lo;
  lo.backend = "cpu";
  cv::VideoCapture left(kClip + "/left.mp4"), right(kClip + "/right.mp4");
  std::vector<std::array<cv::Mat, 2>> frames(24);
  for (auto& f : frames) ASSERT_TRUE(left.read(f[0]) && right.read(f[1]));
  LiveTracker plain(camera, HandModel::defaultModel(), c, lo), ahead(camera, HandModel::defaultModel(), c, lo);
  int valid = 0;
  for (int i = 0; i < static_cast<int>(frames.size()); ++i) {
    const auto& f = frames[static_cast<size_t>(i)];
    const TrackedFrame a = plain.track(f[0], f[1], i, 0.0);
    if (i + 1 < static_cast<int>(frames.size())) {
      // Frame 14 is announced as frame 14 and then not tracked as such: frame 15 comes as 14.
      const int n = i + 1 == 14 ? i + 2 : i + 1;
      ahead.setNextFrame(frames[static_cast<size_t>(n)][0], frames[static_cast<size_t>(n)][1], i + 1);
    }
    const TrackedFrame b = ahead.track(f[0], f[1], i, 0.0);
    valid += a.record.valid ? 1 : 0;
    EXPECT_EQ(toJson(a.record).dump(), toJson(b.record).dump()) << "frame " << i;
  }
  EXPECT_GE(valid, 5) << "the clip's start no longer tracks the hand: the test needs other frames";
  // A next frame the tracker cannot use is left to its own track(), which names it.
  ahead.setNextFrame(cv::Mat3b(cv::Size(64, 48)), frames[0][1], 24);
  ahead.track(frames[0][0], frames[0][1], 23, 0.0);
  EXPECT_THROW(ahead.track(cv::Mat3b(cv::Size(64, 48)), frames[0][1], 24, 0.0), Error);
}

}  // namespace
}  // namespace handtrack
