#include "handtrack/cli/track_session.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <unistd.h>

#include "handtrack/cues/cue_images.hpp"
#include "handtrack/cues/palm_detector.hpp"
#include "handtrack/common/errors.hpp"
#include "handtrack/output/one_euro_filter.hpp"
#include "handtrack/output/output_sinks.hpp"
#include "handtrack/output/overlay.hpp"
#include "handtrack/output/robot_hand.hpp"
#include "handtrack_embedded.hpp"
#include "handtrack/rating/parallel_backend.hpp"
#ifdef HANDTRACK_HAVE_MPI
#include "handtrack/rating/mpi_rating.hpp"
#endif
#include "handtrack/cues/pixel_budget.hpp"
#include "handtrack/camera/sequence_io.hpp"
#include "handtrack/filter/tracker.hpp"
#include "handtrack/rating/warm_start_backend.hpp"

namespace handtrack {
namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

cv::Rect parseRect(const std::string& text) {
  cv::Rect r;
  char c1 = 0, c2 = 0, c3 = 0;
  std::istringstream in(text);
  if (!(in >> r.x >> c1 >> r.y >> c2 >> r.width >> c3 >> r.height) || c1 != ',' || c2 != ',' ||
      c3 != ',' || r.width <= 0 || r.height <= 0)
    throw Error("--skin-sample: expected X,Y,W,H with positive W and H, got '" + text + "'");
  return r;
}

void checkFrame(const StereoFrame& f, const StereoCamera& camera) {
  if (f.left.size() != f.right.size())
    throw Error("frame " + std::to_string(f.index) + ": left image is " +
                std::to_string(f.left.cols) + "x" + std::to_string(f.left.rows) +
                " but right image is " + std::to_string(f.right.cols) + "x" +
                std::to_string(f.right.rows));
  if (f.left.size() != camera.imageSize())
    throw Error("frame " + std::to_string(f.index) + ": images are " + std::to_string(f.left.cols) +
                "x" + std::to_string(f.left.rows) + " but the calibration is for " +
                std::to_string(camera.imageSize().width) + "x" +
                std::to_string(camera.imageSize().height));
}

// A measurement that may be missing (NaN): null in JSON.
nlohmann::json orNull(double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); }

nlohmann::json qualityJson(const FrameQuality& q) {
  return {{"ess", q.ess},           {"best_pi", q.bestPi},     {"mean_pi", q.meanPi},
          {"best_mix", q.bestMix},  {"area", q.bestArea},      {"edge", q.bestEdge},
          {"depth_gap_mm", orNull(q.depthGapMm)},  {"collision", q.bestCollision},
          {"on_skin", orNull(q.onSkin)},           {"skin_beyond", orNull(q.skinBeyond)}};
}

// A terminal gets one line updated in place; a log file a line every 30 frames.
void printProgress(int done, int total, double fps, bool tty) {
  if (!tty && done % 30 != 0 && done != total) return;
  if (!tty) std::fputc('\n', stderr);
  if (total > 0) {
    const double eta = fps > 0 ? (total - done) / fps : 0;
    std::fprintf(stderr, "\rframe %d/%d  %.1f fps  ETA %dm%02ds ", done, total, fps,
                 static_cast<int>(eta) / 60, static_cast<int>(eta) % 60);
  } else {
    std::fprintf(stderr, "\rframe %d  %.1f fps ", done, fps);
  }
}

nlohmann::json jointsJson(const std::vector<std::string>& names, const std::vector<double>& deg) {
  nlohmann::json j = nlohmann::json::object();
  for (size_t i = 0; i < names.size(); ++i) j[names[i]] = deg[i];
  return j;
}

// Everything a frame's estimate is written to besides the JSON Lines file.
struct Outputs {
  RobotHand gifu, robot;
  bool otherRobot = false;
  std::vector<std::unique_ptr<OutputSink>> sinks;
  std::unique_ptr<OneEuroVectorFilter> smoother;
  std::unique_ptr<OverlayWriter> overlay;
  std::unique_ptr<LiveWindow> window;
  std::unique_ptr<SequenceRecorder> recorder;
};

// viewSize: each camera's image size; the overlay (both views side by side) is opened at
// twice its width, so an unwritable overlay is refused before the first frame.
Outputs makeOutputs(const TrackOptions& o, const TrackerConfig& c, const StereoCamera& camera,
                    int stateDim) {
  const cv::Size viewSize = camera.imageSize();
  const RobotHand gifu =
      RobotHand::fromYaml(std::string(embedded::gifu_hand3_yml), "<embedded gifu_hand3.yml>");
  Outputs out{gifu, gifu, false, {}, nullptr, nullptr, nullptr, nullptr};
  if (!o.robotFile.empty()) {
    out.robot = RobotHand::load(o.robotFile);
    out.otherRobot = true;
  }
  if (!o.csvPath.empty()) out.sinks.push_back(std::make_unique<CsvSink>(o.csvPath, out.robot.jointNames(), stateDim));
  if (!o.udpTarget.empty()) out.sinks.push_back(std::make_unique<UdpSink>(parseUdpTarget(o.udpTarget)));
  if (c.output.smoothing)
    out.smoother = std::make_unique<OneEuroVectorFilter>(
        OneEuroParams{c.output.minCutoffHz, c.output.beta, c.output.dCutoffHz});
  if (!o.overlayPath.empty())
    out.overlay = std::make_unique<OverlayWriter>(o.overlayPath, o.fps, cv::Size(2 * viewSize.width, viewSize.height));
  if (o.show) out.window = std::make_unique<LiveWindow>("handtrack");
  // Made now, so a folder that already holds a sequence is refused before the first frame.
  if (!o.recordDir.empty()) out.recorder = std::make_unique<SequenceRecorder>(o.recordDir, &camera);
  return out;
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

// Each view's palms, found in its raw frame, in that view's processing pixels.
StereoPalms findPalms(PalmDetector& detector, const StereoFrame& f, const StereoCamera& camera,
                      const ViewCues (&views)[2]) {
  StereoPalms palms;
  const cv::Mat* frames[2] = {&f.left, &f.right};
  for (int v = 0; v < 2; ++v)
    for (const PalmObservation& p : detector.detect(*frames[v]))
      palms[v].push_back(undistortPalm(p, camera, v, views[v].view));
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

}  // namespace

double TrackSummary::latencyPercentile(double p) const {
  if (latencyMs.empty()) return 0;
  std::vector<double> v = latencyMs;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p / 100.0 * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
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

namespace {

// Under mpirun with several ranks, rank 0 rates through all of them (mpi_rating.hpp).
std::unique_ptr<RatingBackend> distributed(std::unique_ptr<RatingBackend> local, double timeoutS) {
#ifdef HANDTRACK_HAVE_MPI
  if (mpiSize() > 1) return std::make_unique<MpiRatingBackend>(std::move(local), timeoutS);
#else
  static_cast<void>(timeoutS);
#endif
  return local;
}

}  // namespace

TrackSummary runTracking(StereoSource& source, const StereoCamera& camera,
                         const HandModel& handFile, TrackerConfig config, const TrackOptions& o) {
  const HandModel model = withHandParams(handFile, config.hand);
  const Clock::time_point setupStart = Clock::now();
  const Clock::time_point programStart = o.programStart == Clock::time_point{} ? setupStart : o.programStart;
  OpenClOptions opencl = o.opencl;
  const int maxStep = maxBudgetStep(config.cues.budget, config.cues.processing, camera.imageSize());
  if (opencl.maxImageWidth == 0) opencl.maxImageWidth = sizeAtStep(config.cues.processing, maxStep).width;
  // A named backend is made here, so that one that cannot be used stops the run before its
  // first frame. `auto` is made at the first frame: its device then starts on a thread of
  // its own while the C++ rows rate (WarmStartBackend); started sooner, the device's loading
  // of LLVM holds the dynamic loader's lock while the first frame is decoded and its cue
  // images made (each library call's first binding waits for it).
  std::unique_ptr<RatingBackend> backend;
  if (o.backend != "auto") backend = distributed(makeBackend(o.backend, model, config.rating, opencl), o.mpiTimeoutS);
  Outputs outputs = makeOutputs(o, config, camera, model.stateDim());
  std::unique_ptr<PalmDetector> palmDetector = makePalmDetector(o.palmModel);
  JsonLinesWriter out(o.outPath);
  TrackSummary summary;
  std::unique_ptr<Tracker> tracker;
  CueExtractors cues;
  ViewCues views[2];
  StereoMatcher matcher(config.cues.stereo);
  bool matching = true;  // off for a rig the matcher cannot rectify (the cue's weight: depthWindow)
  HandState last = HandState::Zero();
  double lastSize = 1.0;  // the fitted hand size at the last valid estimate
  std::vector<double> robotDeg, gifuDeg;  // empty until the first valid estimate
  int badRun = 0;
  int validRun = 0;  // valid frames in a row: the skin model learns from a settled track only
  int budgetStepNow = 0;  // the pixel budget's last step (0: none yet)
  const Clock::time_point start = Clock::now();
  summary.setupMs = std::chrono::duration<double, std::milli>(start - setupStart).count();
  Clock::time_point firstRead{};
  const bool tty = isatty(fileno(stderr)) != 0;
  StereoFrame frame;
  StageTimings& times = summary.timings;
  while (o.maxFrames < 0 || summary.frames < o.maxFrames) {
    if (o.stopRequested) {
      summary.stoppedBy = o.stopRequested();
      if (summary.stoppedBy != 0) break;
    }
    const Clock::time_point t0 = Clock::now();
    LapClock clock;
    ReadStatus status;
    try {
      status = source.read(frame);
    } catch (const Error& e) {  // a camera that stopped: say what was kept
      throw Error(std::string(e.what()) + "; stopping. " + std::to_string(summary.frames) +
                  " frames are in " + o.outPath);
    }
    times.readMs += clock.lap();
    if (firstRead == Clock::time_point{}) firstRead = Clock::now();
    if (status == ReadStatus::kEnd) break;
    if (status == ReadStatus::kSkipped) {
      ++summary.skipped;
      const std::string why = source.problem().empty() ? "" : " (" + source.problem() + ")";
      std::fprintf(stderr, "\nhandtrack: warning: frame %d of %s unreadable%s, skipped\n",
                   frame.index, source.describe().c_str(), why.c_str());
      if (++badRun >= o.maxConsecutiveBadFrames)
        throw Error(source.describe() + ": " + std::to_string(badRun) +
                    " unreadable frames in a row (last: frame " + std::to_string(frame.index) + why +
                    "); giving up. " + std::to_string(summary.frames) + " frames are in " + o.outPath);
      continue;
    }
    badRun = 0;
    checkFrame(frame, camera);
    // What was read is saved as read, before anything is made of it.
    if (outputs.recorder) outputs.recorder->push(frame.left, frame.right, frame.index, msSince(firstRead));
    if (!cues[0]) {
      // The skin colour model may be learnt from the first frame.
      if (!o.skinSample.empty()) config.cues.skin = learnSkinThresholds(frame.left, parseRect(o.skinSample));
      for (int v = 0; v < 2; ++v) cues[v] = std::make_unique<CueExtractor>(camera, v, config.cues);
    }
    clock.lap();
    // The pixel budget: a hand being tracked sets the size from its last box; a hand being
    // searched for is seen at the search scale.
    const PixelBudget& budget = config.cues.budget;
    budgetStepNow = tracker && tracker->tracking()
        ? budgetStep(budget,
                     handBoxPixels(camera, tracker->model().keypoints(tracker->estimate(), tracker->handSize()),
                                   config.cues.processing),
                     budgetStepNow, maxStep)
        : searchStep(budget);
    const cv::Size processing = sizeAtStep(config.cues.processing, budgetStepNow);
    cues[0]->extract(frame.left, views[0], processing);
    cues[1]->extract(frame.right, views[1], processing);
    // The depth cue's stereo depth, about a tracked hand only: a hand being found is searched
    // for with the paper's cues.
    views[0].depth.release();
    if (matching && tracker) {
      const std::optional<DepthWindow> window = tracker->depthWindow(views[0].view);
      try {
        if (window) matcher.match(cues[0]->undistorted(), cues[1]->undistorted(), views[0], views[1], *window);
      } catch (const Error& e) {
        std::fprintf(stderr, "\nhandtrack: warning: %s; tracking without the depth cue\n", e.what());
        matching = false;
        views[0].depth.release();
      }
    }
    times.processingPixels += static_cast<double>(processing.area());
    times.cuesMs += clock.lap();
    if (!tracker) {
      if (!backend) backend = distributed(makeBackend(o.backend, model, config.rating, opencl), o.mpiTimeoutS);
      tracker = std::make_unique<Tracker>(model, config, *backend);
    }
    // The palm detector looks for a hand while none is tracked, and checks a tracked one
    // every init.palm_check_frames.
    std::optional<StereoPalms> palms;
    const int check = config.init.palmCheckFrames;
    double palmMs = 0;
    if (palmDetector && (!tracker->tracking() || (check > 0 && summary.frames % check == 0))) {
      palms = findPalms(*palmDetector, frame, camera, views);
      palmMs = clock.lap();
      times.detectMs += palmMs;
    }
    const double rate = config.cues.skinLearnRate;
    if (palms && !tracker->tracking() && rate > 0) {
      teachSkinFromPalms(*tracker, *palms, rate, cues, views);
      times.cuesMs += clock.lap();
    }
    const TrackResult r = tracker->track(views[0], views[1], palms ? &*palms : nullptr);
    if (r.initialised) times.initialiseMs += palmMs;  // the search that found it
    clock.lap();
    validRun = r.valid ? validRun + 1 : 0;
    if (validRun >= kSkinSettledFrames && rate > 0) {
      teachSkinFromEstimate(*tracker, r.estimate, rate, cues, views);
      times.cuesMs += clock.lap();
    }
    // Robot commands come from valid estimates only; while the hand is lost the last valid
    // command is held (the UDP sink says so in each datagram).
    if (r.valid) {
      last = r.estimate;
      lastSize = tracker->handSize();
      robotDeg = outputs.robot.anglesDeg(last);
      if (outputs.smoother) robotDeg = outputs.smoother->filter(robotDeg, frame.index / o.fps);
      gifuDeg = outputs.otherRobot ? outputs.gifu.anglesDeg(last) : robotDeg;
    } else if (outputs.smoother) {
      outputs.smoother->reset();  // a re-found hand must not be blended with the lost one
    }

    FrameRecord rec;
    rec.frame = frame.index;
    rec.timeMs = source.frameCount() >= 0 ? frame.index * 1000.0 / o.fps : msSince(start);
    rec.state = last;
    rec.stateDim = model.stateDim();
    rec.keypoints = (tracker ? tracker->model() : model).keypoints(last, lastSize);
    rec.valid = r.valid;
    rec.extra["quality"] = qualityJson(r.quality);
    // The hand's fitted size as it stands (what --save-hand writes), also on a withheld frame.
    rec.extra["hand"] = {{"scale", model.geometry().scale * tracker->handSize()},
                         {"size_settled", tracker->handSizeSettled()},
                         {"finger_length", tracker->handShape().fingerLength},
                         {"palm_width", tracker->handShape().palmWidth},
                         {"palm_length", tracker->handShape().palmLength},
                         {"thumb_length", tracker->handShape().thumbLength},
                         {"shape_settled", tracker->handShapeSettled()}};
    if (!gifuDeg.empty()) rec.extra["gifu_deg"] = jointsJson(outputs.gifu.jointNames(), gifuDeg);
    if (outputs.otherRobot && !robotDeg.empty()) {
      rec.extra["robot"] = outputs.robot.name();
      rec.extra["robot_deg"] = jointsJson(outputs.robot.jointNames(), robotDeg);
    }
    if (r.initialised) rec.extra["initialised"] = true;
    if (!r.valid) rec.extra["invalid_reason"] = r.reason;
    out.write(toJson(rec));
    if (!outputs.sinks.empty()) {
      FrameOutput fo{rec.frame, rec.timeMs, rec.valid, rec.state, rec.keypoints,
                     outputs.robot.name(), outputs.robot.jointNames(), robotDeg};
      for (auto& sink : outputs.sinks) sink->write(fo);
    }
    if (outputs.overlay || outputs.window) {
      cv::Mat l = frame.left.clone(), rr = frame.right.clone();
      if (tracker->tracking() || r.valid) {
        const HandModel shown = tracker->model().withScale(model.geometry().scale * lastSize);
        drawHandOverlay(l, shown, last, camera, kLeft);
        drawHandOverlay(rr, shown, last, camera, kRight);
      }
      const cv::Mat both = sideBySide(l, rr);
      if (outputs.overlay) outputs.overlay->write(both);
      if (outputs.window) outputs.window->show(both);
    }

    times.outputMs += clock.lap();
    ++summary.frames;
    if (r.valid && summary.firstValidMs < 0) {
      summary.firstValidMs = msSince(firstRead);
      summary.firstValidSinceStartMs = msSince(programStart);
    }
    summary.invalid += r.valid ? 0 : 1;
    summary.latencyMs.push_back(msSince(t0));
    summary.seconds = msSince(start) / 1000.0;
    if (o.progress) printProgress(summary.frames, source.frameCount(), summary.fps(), tty);
  }
  if (o.progress) std::fprintf(stderr, "\n");
  if (tracker) times += tracker->timings();  // the filter's stages, timed inside it
  // A warm start says at the end which device rated (or why none could).
  if (auto* warm = dynamic_cast<WarmStartBackend*>(backend.get())) warm->waitForDevice();
  summary.backendName = backend ? backend->name() : "none (no frame was read)";
#ifdef HANDTRACK_HAVE_MPI
  if (const auto* mpi = dynamic_cast<const MpiRatingBackend*>(backend.get())) {
    summary.mpiCommunicationMs = mpi->communicationMs();
    summary.mpiCommunicationBytes = mpi->communicationBytes();
  }
#endif
  if (outputs.recorder) {
    summary.recorded = outputs.recorder->finish();
    summary.recordedTo = outputs.recorder->dir();
  }
  summary.handScale = model.geometry().scale * (tracker ? tracker->handSize() : 1.0);
  summary.handSizeSettled = tracker && tracker->handSizeSettled();
  if (tracker) {
    summary.handShape = tracker->handShape();
    summary.handShapeSettled = tracker->handShapeSettled();
  }
  times.frames = summary.frames;
  return summary;
}

}  // namespace handtrack
