// Where a tracking run's time goes (`handtrack track --timings`): wall time per stage of the
// pipeline, summed over the run, so a slow run can be blamed on a stage and not guessed at.
#pragma once
#include <chrono>
#include <string>
#include <vector>

namespace handtrack {

struct StageTimings {
  // Per frame, in the order the data flows (ms, summed over the run).
  double readMs = 0;      // frame grab or file decode
  double cuesMs = 0;      // undistortion, skin mask, edge image, wrist cut (both views)
  double detectMs = 0;    // skin blob search for a new hand
  double diffuseMs = 0;   // prediction, diffusion and jumps of every particle
  double rateMs = 0;      // the rating backend: projection, z-buffers, cue sums, eq. 5
  double estimateMs = 0;  // weights, weighted mean, quality
  double resampleMs = 0;  // partitioned resampling
  double shapeMs = 0;     // the hand shape fit's probes (shape_fit.hpp), while it runs
  double outputMs = 0;    // keypoints, robot commands, JSON Lines, sinks, overlays
  double initialiseMs = 0;  // frames on which the hand was (re)found: detection + annealing
  // The next frame's cue images and palms, made on a thread of their own while a frame is
  // rated (LiveTracker::setNextFrame): work off the frames' path, not in their wall time.
  double aheadMs = 0;
  int frames = 0;
  int initialisations = 0;
  int iterations = 0;       // particle-filter iterations (ratings of the whole set)
  int extraIterations = 0;  // of them, second iterations on frames that fell behind (size fit)
  double processingPixels = 0;  // summed over frames: the pixel budget's choice of image size

  // Adds another part of the pipeline's timings (the tracker's to the session's).
  StageTimings& operator+=(const StageTimings& o);
};

// Laps of a steady clock: each call returns the ms since the one before.
class LapClock {
 public:
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - last_).count();
    last_ = now;
    return ms;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

// The stages in the order the data flows: a label for the table, a key for programs (the
// Python module's timings), and the ms spent.
struct NamedStage {
  const char* label;
  const char* key;
  double ms;
};
std::vector<NamedStage> namedStages(const StageTimings& t);

// A table of the stages: total, ms a frame, share of the run's wall time.
std::string formatStageTimings(const StageTimings& t, double wallSeconds);

}  // namespace handtrack
