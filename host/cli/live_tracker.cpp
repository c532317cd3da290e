#include "handtrack/cli/live_tracker.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "handtrack/common/errors.hpp"
#include "handtrack/cues/pixel_budget.hpp"
#include "handtrack/cues/skin_model.hpp"
#include "handtrack/output/overlay.hpp"
#include "handtrack/rating/parallel_backend.hpp"
#include "handtrack/rating/warm_start_backend.hpp"
#include "handtrack_embedded.hpp"
#ifdef HANDTRACK_HAVE_MPI
#include "handtrack/rating/mpi_rating.hpp"
#endif

namespace handtrack {
namespace {

cv::Rect parseRect(const std::string& text) {
  cv::Rect r;
  char c1 = 0, c2 = 0, c3 = 0;
  std::istringstream in(text);
  if (!(in >> r.x >> c1 >> r.y >> c2 >> r.width >> c3 >> r.height) || c1 != ',' || c2 != ',' ||
      c3 != ',' || r.width <= 0 || r.height <= 0)
    throw Error("--skin-sample: expected X,Y,W,H with positive W and H, got '" + text + "'");
  return r;
}

// A measurement that may be missing (NaN): null in JSON.
nlohmann::json orNull(double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); }

nlohmann::json qualityJson(const FrameQuality& q) {
  return {{"ess", q.ess},           {"best_pi", q.bestPi},     {"mean_pi", q.meanPi},
          {"best_mix", q.bestMix},  {"area", q.bestArea},      {"edge", q.bestEdge},
          {"depth_gap_mm", orNull(q.depthGapMm)},  {"collision", q.bestCollision},
          {"on_skin", orNull(q.onSkin)},           {"skin_beyond", orNull(q.skinBeyond)}};
}

nlohmann::json jointsJson(const std::vector<std::string>& names, const std::vector<double>& deg) {
  nlohmann::json j = nlohmann::json::object();
  for (size_t i = 0; i < names.size(); ++i) j[names[i]] = deg[i];
  return j;
}

// The palm detector a run finds hands with, or none: "none", or no shipped model (said once).
std::unique_ptr<PalmDetector> makePalmDetector(const std::string& option) {
  if (option == "none") return nullptr;
  const std::string path = option.empty() ? defaultPalmModelPath() : option;
  if (path.empty()) {
    std::fprintf(stderr, "handtrack: warning: no palm detector model found (models/palm_detection/); "
                         "finding the hand on skin blobs alone\n");
    return nullptr;
  }
  return std::make_unique<PalmDetector>(path);
}

// Each view's palms in its raw frame.
StereoPalms rawPalms(PalmDetector& detector, const cv::Mat& left, const cv::Mat& right) {
  return {detector.detect(left), detector.detect(right)};
}

// Raw palms in each view's processing pixels.
StereoPalms undistortPalms(const StereoPalms& raw, const StereoCamera& camera, const ViewCues (&views)[2]) {
  StereoPalms palms;
  for (int v = 0; v < 2; ++v)
    for (const PalmObservation& p : raw[v]) palms[v].push_back(undistortPalm(p, camera, v, views[v].view));
  return palms;
}

// Valid frames in a row before an estimate teaches the skin model: the first frames of a
// track are still converging (up to 15 mm off on the synthetic sequences), and their
// silhouettes overlap the background.
constexpr int kSkinSettledFrames = 3;
// A detected palm teaches a view only where its mask covers less than this share of the
// palm: where the box finds the palm it is left to a settled track to teach, from the whole
// hand rather than the palm's middle (a palm-only sample loses the fingers' shading).
constexpr double kPalmSkinCovered = 0.5;

using CueExtractors = std::unique_ptr<CueExtractor>[2];

// A palm found in both views whose skin a view's mask misses (a white balance, a light or a
// skin the model does not know) teaches that view its colour (the network does not go by
// colour), and the view's masks are made again with it.
void teachSkinFromPalms(Tracker& tracker, const StereoPalms& palms, double rate, CueExtractors& cues,
                        ViewCues (&views)[2]) {
  const std::optional<HandDetection> d = tracker.pairPalms(views[0], views[1], palms);
  if (!d) return;
  const PalmObservation* seen[2] = {&d->leftPalm, &d->rightPalm};
  for (int v = 0; v < 2; ++v) {
    const SkinSample sample = palmSample(*seen[v], views[v].skin.size());
    const int palmPixels = cv::countNonZero(sample.skin);
    if (cv::countNonZero(sample.skin & views[v].skin) >= kPalmSkinCovered * palmPixels) continue;
    cues[v]->learnSkin(sample, rate);
    cues[v]->remask(views[v]);
  }
}

// A well-fitted estimate teaches each camera the colour under its silhouette, of the pixels
// its mask already called skin: it sharpens the model and cannot widen it onto the
// background the estimate overlaps.
void teachSkinFromEstimate(const Tracker& tracker, const HandState& estimate, double rate,
                           CueExtractors& cues, const ViewCues (&views)[2]) {
  const Segments segs = tracker.model().segments(estimate, tracker.handSize());
  for (int v = 0; v < 2; ++v) {
    SkinSample sample = silhouetteSample(handSilhouette(segs, views[v].view), std::max(2, views[v].view.width / 80));
    sample.skin &= views[v].skin;
    cues[v]->learnSkin(sample, rate);
  }
}

// Under mpirun with several ranks, rank 0 rates through all of them (mpi_rating.hpp).
std::unique_ptr<RatingBackend> distributed(std::unique_ptr<RatingBackend> local, double timeoutS) {
#ifdef HANDTRACK_HAVE_MPI
  if (mpiSize() > 1) return std::make_unique<MpiRatingBackend>(std::move(local), timeoutS);
#else
  static_cast<void>(timeoutS);
#endif
  return local;
}

RobotHand embeddedGifu() {
  return RobotHand::fromYaml(std::string(embedded::gifu_hand3_yml), "<embedded gifu_hand3.yml>");
}

}  // namespace

void checkStereoFrame(const cv::Mat& left, const cv::Mat& right, int index, const StereoCamera& camera) {
  if (left.size() != right.size())
    throw Error("frame " + std::to_string(index) + ": left image is " + std::to_string(left.cols) + "x" +
                std::to_string(left.rows) + " but right image is " + std::to_string(right.cols) + "x" +
                std::to_string(right.rows));
  if (left.size() != camera.imageSize())
    throw Error("frame " + std::to_string(index) + ": images are " + std::to_string(left.cols) + "x" +
                std::to_string(left.rows) + " but the calibration is for " +
                std::to_string(camera.imageSize().width) + "x" + std::to_string(camera.imageSize().height));
  if (left.type() != CV_8UC3 || right.type() != CV_8UC3)
    throw Error("frame " + std::to_string(index) + ": images must be 8-bit, 3-channel BGR");
}

std::unique_ptr<RatingBackend> makeBackend(const std::string& name, const HandModel& model,
                                           const RatingParams& params, const OpenClOptions& opencl) {
  if (name == "cpu") return std::make_unique<ParallelCpuBackend>(model, params);
  if (name == "reference") return std::make_unique<ReferenceBackend>(model, params);
  if (name == "opencl") return std::make_unique<OpenClBackend>(model, params, opencl);
  if (name == "auto") {
    // The device is set up while the C++ rows rate the first frames (the same sums).
    return std::make_unique<WarmStartBackend>(
        model, params, [model, params, opencl] { return std::make_unique<OpenClBackend>(model, params, opencl); },
        [](const std::string& why) {
          std::fprintf(stderr, "handtrack: --backend auto: OpenCL not usable (%s); rating on the CPU instead\n",
                       why.c_str());
        });
  }
  throw Error("--backend: unknown backend '" + name + "' (known: cpu, reference, opencl, auto)");
}

LiveTracker::LiveTracker(const StereoCamera& camera, const HandModel& handFile, TrackerConfig config,
                         const LiveTrackerOptions& options)
    : camera_(camera),
      model_(withHandParams(handFile, config.hand)),
      config_(std::move(config)),
      options_(options),
      opencl_(options.opencl),
      gifu_(embeddedGifu()),
      robot_(options.robotFile.empty() ? gifu_ : RobotHand::load(options.robotFile)),
      otherRobot_(!options.robotFile.empty()) {
  maxStep_ = maxBudgetStep(config_.cues.budget, config_.cues.processing, camera_.imageSize());
  if (opencl_.maxImageWidth == 0) opencl_.maxImageWidth = sizeAtStep(config_.cues.processing, maxStep_).width;
  // A named backend is made here, so that one that cannot be used stops the run before its
  // first frame. `auto` is made at the first frame: its device then starts on a thread of
  // its own while the C++ rows rate (WarmStartBackend); started sooner, the device's loading
  // of LLVM holds the dynamic loader's lock while the first frame is decoded and its cue
  // images made (each library call's first binding waits for it).
  if (options_.backend != "auto")
    backend_ = distributed(makeBackend(options_.backend, model_, config_.rating, opencl_), options_.mpiTimeoutS);
  if (config_.output.smoothing)
    smoother_ = std::make_unique<OneEuroVectorFilter>(
        OneEuroParams{config_.output.minCutoffHz, config_.output.beta, config_.output.dCutoffHz});
  palmDetector_ = makePalmDetector(options_.palmModel);
  matcher_ = std::make_unique<StereoMatcher>(config_.cues.stereo);
}

LiveTracker::~LiveTracker() { waitForPrepared(); }

void LiveTracker::setNextFrame(const cv::Mat& left, const cv::Mat& right, int index) {
  next_.left = left;
  next_.right = right;
  next_.index = index;
}

void LiveTracker::waitForPrepared() {
  if (preparing_.valid()) preparing_.get();
}

void LiveTracker::prepareNext(cv::Size processing, bool lookForPalms) {
  prepared_ = Prepared{};
  prepared_.index = next_.index;
  prepared_.data[0] = next_.left.data;
  prepared_.data[1] = next_.right.data;
  prepared_.size = processing;
  // The frame's images go to the thread (the caller names the frame after next before the
  // thread is waited for), and next_ is empty again.
  preparing_ = std::async(std::launch::async, [this, left = std::move(next_.left), right = std::move(next_.right),
                                               processing, lookForPalms] {
    LapClock clock;
    // A frame the extractor refuses is left to that frame's own track(), which says why.
    try {
      cues_[0]->prepare(left, processing);
      cues_[1]->prepare(right, processing);
      prepared_.cues = true;
      if (lookForPalms) prepared_.palms = rawPalms(*palmDetector_, left, right);
    } catch (const std::exception&) {
    }
    prepared_.ms = clock.lap();
  });
}

TrackedFrame LiveTracker::track(const cv::Mat& left, const cv::Mat& right, int index, double timeMs) {
  checkStereoFrame(left, right, index, camera_);
  LapClock clock;
  if (!cues_[0]) {
    // The skin colour model may be learnt from the first frame.
    if (!options_.skinSample.empty()) config_.cues.skin = learnSkinThresholds(left, parseRect(options_.skinSample));
    for (int v = 0; v < 2; ++v) cues_[v] = std::make_unique<CueExtractor>(camera_, v, config_.cues);
  }
  clock.lap();
  // The pixel budget: a hand being tracked sets the size from its last box; a hand being
  // searched for is seen at the search scale.
  const PixelBudget& budget = config_.cues.budget;
  budgetStep_ = tracker_ && tracker_->tracking()
      ? budgetStep(budget,
                   handBoxPixels(camera_, tracker_->model().keypoints(tracker_->estimate(), tracker_->handSize()),
                                 config_.cues.processing),
                   budgetStep_, maxStep_)
      : searchStep(budget);
  const cv::Size processing = sizeAtStep(config_.cues.processing, budgetStep_);
  waitForPrepared();
  times_.aheadMs += prepared_.ms;
  prepared_.ms = 0;
  const bool ready = prepared_.index == index && prepared_.data[0] == left.data &&
                     prepared_.data[1] == right.data && prepared_.cues;
  if (ready && prepared_.size == processing) {
    cues_[0]->extractPrepared(views_[0]);
    cues_[1]->extractPrepared(views_[1]);
  } else {
    cues_[0]->extract(left, views_[0], processing);
    cues_[1]->extract(right, views_[1], processing);
  }
  // The depth cue's stereo depth, about a tracked hand only: a hand being found is searched
  // for with the paper's cues.
  views_[0].depth.release();
  if (matching_ && tracker_) {
    const std::optional<DepthWindow> window = tracker_->depthWindow(views_[0].view);
    try {
      if (window) matcher_->match(cues_[0]->undistorted(), cues_[1]->undistorted(), views_[0], views_[1], *window);
    } catch (const Error& e) {
      std::fprintf(stderr, "\nhandtrack: warning: %s; tracking without the depth cue\n", e.what());
      matching_ = false;
      views_[0].depth.release();
    }
  }
  times_.processingPixels += static_cast<double>(processing.area());
  times_.cuesMs += clock.lap();
  if (!tracker_) {
    if (!backend_)
      backend_ = distributed(makeBackend(options_.backend, model_, config_.rating, opencl_), options_.mpiTimeoutS);
    tracker_ = std::make_unique<Tracker>(model_, config_, *backend_);
  }
  // The palm detector looks for a hand while none is tracked, and checks a tracked one
  // every init.palm_check_frames.
  std::optional<StereoPalms> palms;
  const int check = config_.init.palmCheckFrames;
  const auto palmsDue = [&](int frame) {
    return palmDetector_ && (!tracker_->tracking() || (check > 0 && frame % check == 0));
  };
  double palmMs = 0;
  if (palmsDue(frames_)) {
    const bool looked = ready && prepared_.palms;
    palms = undistortPalms(looked ? *prepared_.palms : rawPalms(*palmDetector_, left, right), camera_, views_);
    palmMs = clock.lap();
    times_.detectMs += palmMs;
  }
  prepared_ = Prepared{};
  const double rate = config_.cues.skinLearnRate;
  if (palms && !tracker_->tracking() && rate > 0) {
    teachSkinFromPalms(*tracker_, *palms, rate, cues_, views_);
    times_.cuesMs += clock.lap();
  }
  // The next frame's model-free work while this one is rated: the palm detector where the
  // next frame's check is due or no hand is tracked now (the likely case; a guess that
  // misses costs only the time).
  if (!next_.left.empty()) prepareNext(processing, palmsDue(frames_ + 1));
  TrackedFrame out;
  const TrackResult& r = out.result = tracker_->track(views_[0], views_[1], palms ? &*palms : nullptr);
  if (r.initialised) times_.initialiseMs += palmMs;  // the search that found it
  clock.lap();
  validRun_ = r.valid ? validRun_ + 1 : 0;
  if (validRun_ >= kSkinSettledFrames && rate > 0) {
    teachSkinFromEstimate(*tracker_, r.estimate, rate, cues_, views_);
    times_.cuesMs += clock.lap();
  }
  // Robot commands come from valid estimates only; while the hand is lost the last valid
  // command is held.
  if (r.valid) {
    last_ = r.estimate;
    lastSize_ = tracker_->handSize();
    robotDeg_ = robot_.anglesDeg(last_);
    if (smoother_) robotDeg_ = smoother_->filter(robotDeg_, index / options_.fps);
    gifuDeg_ = otherRobot_ ? gifu_.anglesDeg(last_) : robotDeg_;
  } else if (smoother_) {
    smoother_->reset();  // a re-found hand must not be blended with the lost one
  }
  lastValid_ = r.valid;

  FrameRecord& rec = out.record;
  rec.frame = index;
  rec.timeMs = timeMs;
  rec.state = last_;
  rec.stateDim = model_.stateDim();
  rec.keypoints = tracker_->model().keypoints(last_, lastSize_);
  rec.valid = r.valid;
  rec.extra["quality"] = qualityJson(r.quality);
  // The hand's fitted size as it stands (what --save-hand writes), also on a withheld frame.
  rec.extra["hand"] = {{"scale", model_.geometry().scale * tracker_->handSize()},
                       {"size_settled", tracker_->handSizeSettled()},
                       {"finger_length", tracker_->handShape().fingerLength},
                       {"palm_width", tracker_->handShape().palmWidth},
                       {"palm_length", tracker_->handShape().palmLength},
                       {"thumb_length", tracker_->handShape().thumbLength},
                       {"shape_settled", tracker_->handShapeSettled()}};
  if (!gifuDeg_.empty()) rec.extra["gifu_deg"] = jointsJson(gifu_.jointNames(), gifuDeg_);
  if (otherRobot_ && !robotDeg_.empty()) {
    rec.extra["robot"] = robot_.name();
    rec.extra["robot_deg"] = jointsJson(robot_.jointNames(), robotDeg_);
  }
  if (r.initialised) rec.extra["initialised"] = true;
  if (!r.valid) rec.extra["invalid_reason"] = r.reason;
  out.robotDeg = robotDeg_;
  ++frames_;
  times_.outputMs += clock.lap();  // the robot's joints and the record
  return out;
}

void LiveTracker::drawOverlay(cv::Mat& left, cv::Mat& right) const {
  if (!tracker_ || !(tracker_->tracking() || lastValid_)) return;
  const HandModel shown = tracker_->model().withScale(model_.geometry().scale * lastSize_);
  drawHandOverlay(left, shown, last_, camera_, kLeft);
  drawHandOverlay(right, shown, last_, camera_, kRight);
}

StageTimings LiveTracker::timings() const {
  StageTimings t = times_;
  if (tracker_) t += tracker_->timings();  // the filter's stages, timed inside it
  t.frames = frames_;
  return t;
}

}  // namespace handtrack
