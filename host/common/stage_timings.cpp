#include "handtrack/common/stage_timings.hpp"

#include <cstdio>
#include <utility>
#include <vector>

namespace handtrack {

StageTimings& StageTimings::operator+=(const StageTimings& o) {
  readMs += o.readMs;
  cuesMs += o.cuesMs;
  detectMs += o.detectMs;
  diffuseMs += o.diffuseMs;
  rateMs += o.rateMs;
  estimateMs += o.estimateMs;
  resampleMs += o.resampleMs;
  shapeMs += o.shapeMs;
  outputMs += o.outputMs;
  initialiseMs += o.initialiseMs;
  aheadMs += o.aheadMs;
  frames += o.frames;
  initialisations += o.initialisations;
  iterations += o.iterations;
  extraIterations += o.extraIterations;
  processingPixels += o.processingPixels;
  return *this;
}

std::vector<NamedStage> namedStages(const StageTimings& t) {
  return {{"read (decode)", "read", t.readMs},          {"cue images", "cue_images", t.cuesMs},
          {"hand detection", "hand_detection", t.detectMs}, {"diffusion", "diffusion", t.diffuseMs},
          {"rating", "rating", t.rateMs},                  {"weights and mean", "weights_and_mean", t.estimateMs},
          {"resampling", "resampling", t.resampleMs},      {"shape fit", "shape_fit", t.shapeMs},
          {"output", "output", t.outputMs}};
}

std::string formatStageTimings(const StageTimings& t, double wallSeconds) {
  const double wallMs = wallSeconds * 1000.0;
  const double frames = t.frames > 0 ? t.frames : 1;
  std::string s;
  char line[160];
  std::snprintf(line, sizeof line, "stage timings over %d frames (%d filter iterations, %d of them extra):\n",
                t.frames, t.iterations, t.extraIterations);
  s += line;
  std::snprintf(line, sizeof line, "  %-18s %10s %12s %7s\n", "stage", "total ms", "ms / frame", "share");
  s += line;
  double sum = 0;
  for (const auto& [name, key, ms] : namedStages(t)) {
    sum += ms;
    std::snprintf(line, sizeof line, "  %-18s %10.1f %12.2f %6.1f%%\n", name, ms, ms / frames,
                  wallMs > 0 ? 100.0 * ms / wallMs : 0.0);
    s += line;
  }
  std::snprintf(line, sizeof line, "  %-18s %10.1f %12.2f %6.1f%%\n", "other", wallMs - sum,
                (wallMs - sum) / frames, wallMs > 0 ? 100.0 * (wallMs - sum) / wallMs : 0.0);
  s += line;
  std::snprintf(line, sizeof line,
                "  of which initialising: %d frames, %.1f ms (%.1f ms each: detection and annealed iterations)\n",
                t.initialisations, t.initialiseMs,
                t.initialisations > 0 ? t.initialiseMs / t.initialisations : 0.0);
  s += line;
  std::snprintf(line, sizeof line, "  processing size: %.0f pixels a view on average (pixel budget)\n",
                t.processingPixels / frames);
  s += line;
  if (t.aheadMs > 0) {
    s += "  made ahead on a thread of its own while frames were rated (not in the wall time above):\n";
    std::snprintf(line, sizeof line, "    the next frame's cue images and palms, %.1f ms (%.2f ms a frame)\n",
                  t.aheadMs, t.aheadMs / frames);
    s += line;
  }
  return s;
}

}  // namespace handtrack
