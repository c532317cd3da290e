// One tracking run from a stereo source to JSON Lines: what `handtrack track` and
// `handtrack demo` do (each frame tracked by a LiveTracker). Kept out of the command line so tests can run it directly.
#pragma once
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "handtrack/cli/live_tracker.hpp"
#include "handtrack/model/hand_model.hpp"
#include "handtrack/rating/opencl_backend.hpp"
#include "handtrack/common/stage_timings.hpp"
#include "handtrack/camera/stereo_camera.hpp"
#include "handtrack/camera/stereo_source.hpp"
#include "handtrack/filter/tracker_config.hpp"

namespace handtrack {

struct TrackOptions {
  std::string outPath;             // JSON Lines, flushed per frame
  std::string backend = "auto";    // cpu | reference | opencl | auto
  OpenClOptions opencl;            // device and kernel options of the opencl backend
  int maxFrames = -1;              // stop after this many (-1: all)
  int maxConsecutiveBadFrames = 5; // unreadable frames in a row before giving up
  double fps = 30.0;               // frame rate of file sources, for time_ms
  bool progress = true;            // progress line on stderr
  std::string skinSample;          // "X,Y,W,H" in the first left frame, or empty
  // The palm detector's network (palm_detector.hpp) that finds the hand; "" takes the one
  // shipped (defaultPalmModelPath), "none" finds it on the skin blobs alone.
  std::string palmModel;
  std::string robotFile;           // robot hand YAML; empty: the embedded Gifu Hand III
  std::string csvPath;             // also write a CSV file
  std::string udpTarget;           // also stream to HOST:PORT
  std::string overlayPath;         // overlay video (.mp4 / .avi) or PNG folder
  std::string recordDir;           // also save the frames read as a sequence folder
  bool show = false;               // live overlay window, when a display exists
  bool timings = false;            // print where the time went, stage by stage
  // A live camera's next frame read before this one is tracked (a file's always is): more
  // frames a second, a frame more of latency.
  bool pipeline = false;
  double mpiTimeoutS = 10;         // under mpirun: the wait for a rank's ratings
  // When the program started (its command line was being read), for the first estimate's
  // delay counted from there; unset: from when runTracking began.
  std::chrono::steady_clock::time_point programStart{};
  // Asked before each frame: a non-zero answer (the signal that asked, e.g. SIGINT) ends
  // the run there, its outputs finished as at the end of the input. Empty: never.
  std::function<int()> stopRequested;
};

struct TrackSummary {
  int frames = 0;          // frames tracked and written
  int skipped = 0;         // unreadable frames
  int invalid = 0;         // frames written with valid = false
  double seconds = 0;      // wall time of the loop
  std::vector<double> latencyMs;  // per frame: read to estimate written
  std::string backendName;
  int recorded = 0;                  // frames saved by recordDir
  std::string recordedTo;            // recordDir, when one was given
  double mpiCommunicationMs = 0;     // under mpirun: rank 0's communication in all
  double mpiCommunicationBytes = 0;
  StageTimings timings;           // where the time went, stage by stage
  double setupMs = 0;             // backend (device, kernels) and outputs made ready
  double firstValidMs = -1;       // first frame read to the first valid estimate written
  double firstValidSinceStartMs = -1;  // TrackOptions::programStart to the same
  int stoppedBy = 0;              // the stop request's answer, if one ended the run early
  double handScale = 1.0;         // the hand model's scale times the fitted size, at the end
  bool handSizeSettled = false;   // the fit had settled (was frozen) by the end
  HandShape handShape;            // the fitted shape at the end (shape_fit.hpp)
  bool handShapeSettled = false;
  double fps() const { return seconds > 0 ? frames / seconds : 0; }
  double latencyPercentile(double p) const;
};

TrackSummary runTracking(StereoSource& source, const StereoCamera& camera,
                         const HandModel& model, TrackerConfig config, const TrackOptions& o);

}  // namespace handtrack
