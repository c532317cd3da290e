#include "handtrack/cli/track_session.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <optional>
#include <unistd.h>

#include "handtrack/camera/sequence_io.hpp"
#include "handtrack/common/errors.hpp"
#include "handtrack/output/output_sinks.hpp"
#include "handtrack/output/overlay.hpp"
#include "handtrack/rating/warm_start_backend.hpp"
#ifdef HANDTRACK_HAVE_MPI
#include "handtrack/rating/mpi_rating.hpp"
#endif

namespace handtrack {
namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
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

// Everything a frame's estimate is written to besides the JSON Lines file.
struct Outputs {
  std::vector<std::unique_ptr<OutputSink>> sinks;
  std::unique_ptr<OverlayWriter> overlay;
  std::unique_ptr<LiveWindow> window;
  std::unique_ptr<SequenceRecorder> recorder;
};

// The overlay (both views side by side) is opened at twice a view's width, so an
// unwritable overlay is refused before the first frame.
Outputs makeOutputs(const TrackOptions& o, const StereoCamera& camera, const RobotHand& robot, int stateDim) {
  const cv::Size viewSize = camera.imageSize();
  Outputs out;
  if (!o.csvPath.empty()) out.sinks.push_back(std::make_unique<CsvSink>(o.csvPath, robot.jointNames(), stateDim));
  if (!o.udpTarget.empty()) out.sinks.push_back(std::make_unique<UdpSink>(parseUdpTarget(o.udpTarget)));
  if (!o.overlayPath.empty())
    out.overlay = std::make_unique<OverlayWriter>(o.overlayPath, o.fps, cv::Size(2 * viewSize.width, viewSize.height));
  if (o.show) out.window = std::make_unique<LiveWindow>("handtrack");
  // Made now, so a folder that already holds a sequence is refused before the first frame.
  if (!o.recordDir.empty()) out.recorder = std::make_unique<SequenceRecorder>(o.recordDir, &camera);
  return out;
}

}  // namespace

double TrackSummary::latencyPercentile(double p) const {
  if (latencyMs.empty()) return 0;
  std::vector<double> v = latencyMs;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p / 100.0 * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

TrackSummary runTracking(StereoSource& source, const StereoCamera& camera,
                         const HandModel& handFile, TrackerConfig config, const TrackOptions& o) {
  const Clock::time_point setupStart = Clock::now();
  const Clock::time_point programStart = o.programStart == Clock::time_point{} ? setupStart : o.programStart;
  LiveTrackerOptions lo;
  lo.backend = o.backend;
  lo.opencl = o.opencl;
  lo.palmModel = o.palmModel;
  lo.skinSample = o.skinSample;
  lo.robotFile = o.robotFile;
  lo.fps = o.fps;
  lo.mpiTimeoutS = o.mpiTimeoutS;
  LiveTracker live(camera, handFile, std::move(config), lo);
  Outputs outputs = makeOutputs(o, camera, live.robot(), live.model().stateDim());
  JsonLinesWriter out(o.outPath);
  TrackSummary summary;
  int badRun = 0;
  const Clock::time_point start = Clock::now();
  summary.setupMs = std::chrono::duration<double, std::milli>(start - setupStart).count();
  Clock::time_point firstRead{};
  const bool tty = isatty(fileno(stderr)) != 0;
  StageTimings times;  // reading and output; the rest is the live tracker's
  // A file's frames are timed by their number; a live camera's when the estimate is made.
  const bool file = source.frameCount() >= 0;
  // The next frame is read before this one is tracked, so that the live tracker makes its
  // model-free cue images while this one is rated: always for a file, for a live camera only
  // when asked (it waits for the camera's next frame: a frame more of latency).
  const bool readNextFirst = file || o.pipeline;
  struct Read {
    ReadStatus status = ReadStatus::kEnd;
    StereoFrame frame;
    std::exception_ptr error;  // a camera that stopped
  };
  const auto readOne = [&source] {
    Read r;
    try {
      r.status = source.read(r.frame);
    } catch (const Error&) {
      r.error = std::current_exception();
    }
    return r;
  };
  std::optional<Read> ahead;
  StereoFrame frame;
  while (o.maxFrames < 0 || summary.frames < o.maxFrames) {
    if (o.stopRequested) {
      summary.stoppedBy = o.stopRequested();
      if (summary.stoppedBy != 0) break;
    }
    const Clock::time_point t0 = Clock::now();
    LapClock clock;
    Read read = ahead ? std::move(*ahead) : readOne();
    ahead.reset();
    if (read.error) {  // a camera that stopped: say what was kept
      try {
        std::rethrow_exception(read.error);
      } catch (const Error& e) {
        throw Error(std::string(e.what()) + "; stopping. " + std::to_string(summary.frames) +
                    " frames are in " + o.outPath);
      }
    }
    const ReadStatus status = read.status;
    frame = std::move(read.frame);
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
    checkStereoFrame(frame.left, frame.right, frame.index, camera);
    // What was read is saved as read, before anything is made of it.
    if (outputs.recorder) outputs.recorder->push(frame.left, frame.right, frame.index, msSince(firstRead));
    clock.lap();  // the check and the recording are neither reading nor the tracker's
    if (readNextFirst && (o.maxFrames < 0 || summary.frames + 1 < o.maxFrames)) {
      ahead = readOne();
      if (ahead->status == ReadStatus::kFrame && !ahead->error)
        live.setNextFrame(ahead->frame.left, ahead->frame.right, ahead->frame.index);
    }
    times.readMs += clock.lap();
    TrackedFrame tf = live.track(frame.left, frame.right, frame.index, file ? frame.index * 1000.0 / o.fps : 0.0);
    if (!file) tf.record.timeMs = msSince(start);
    const FrameRecord& rec = tf.record;
    clock.lap();
    out.write(toJson(rec));
    if (!outputs.sinks.empty()) {
      FrameOutput fo{rec.frame, rec.timeMs, rec.valid, rec.state, rec.keypoints,
                     live.robot().name(), live.robot().jointNames(), tf.robotDeg};
      for (auto& sink : outputs.sinks) sink->write(fo);
    }
    if (outputs.overlay || outputs.window) {
      cv::Mat l = frame.left.clone(), rr = frame.right.clone();
      live.drawOverlay(l, rr);
      const cv::Mat both = sideBySide(l, rr);
      if (outputs.overlay) outputs.overlay->write(both);
      if (outputs.window) outputs.window->show(both);
    }

    times.outputMs += clock.lap();
    ++summary.frames;
    if (rec.valid && summary.firstValidMs < 0) {
      summary.firstValidMs = msSince(firstRead);
      summary.firstValidSinceStartMs = msSince(programStart);
    }
    summary.invalid += rec.valid ? 0 : 1;
    summary.latencyMs.push_back(msSince(t0));
    summary.seconds = msSince(start) / 1000.0;
    if (o.progress) printProgress(summary.frames, source.frameCount(), summary.fps(), tty);
  }
  if (o.progress) std::fprintf(stderr, "\n");
  summary.timings = live.timings();
  summary.timings.readMs += times.readMs;
  summary.timings.outputMs += times.outputMs;
  RatingBackend* backend = live.backend();
  // A warm start says at the end which device rated (or why none could).
  if (auto* warm = dynamic_cast<WarmStartBackend*>(backend)) warm->waitForDevice();
  summary.backendName = backend ? backend->name() : "none (no frame was read)";
#ifdef HANDTRACK_HAVE_MPI
  if (const auto* mpi = dynamic_cast<const MpiRatingBackend*>(backend)) {
    summary.mpiCommunicationMs = mpi->communicationMs();
    summary.mpiCommunicationBytes = mpi->communicationBytes();
  }
#endif
  if (outputs.recorder) {
    summary.recorded = outputs.recorder->finish();
    summary.recordedTo = outputs.recorder->dir();
  }
  const Tracker* tracker = live.tracker();
  summary.handScale = live.model().geometry().scale * (tracker ? tracker->handSize() : 1.0);
  summary.handSizeSettled = tracker && tracker->handSizeSettled();
  if (tracker) {
    summary.handShape = tracker->handShape();
    summary.handShapeSettled = tracker->handShapeSettled();
  }
  summary.timings.frames = summary.frames;
  return summary;
}

}  // namespace handtrack
