#include "handtrack/synth/workload.hpp"

#include <random>

#include "handtrack/cues/cue_images.hpp"
#include "handtrack/synth/motion.hpp"
#include "handtrack/filter/particle_set.hpp"
#include "handtrack/synth/synthetic_sequence.hpp"

namespace handtrack {

Workload makeWorkload(const WorkloadSpec& spec) {
  Workload w;
  w.camera = defaultSyntheticCamera();
  w.config = defaultTrackerConfig();
  w.config.filter.particles = spec.particles;
  if (!spec.processing.empty()) w.config.cues.processing = spec.processing;
  w.truth = posture(w.model, spec.posture, transitionsPose());
  if (spec.depthMm > 0) {
    // Along the ray through the hand's origin, so it stays where the camera sees it.
    const double k = spec.depthMm / w.truth[kTz];
    for (int i : {kTx, kTy, kTz}) w.truth[i] *= k;
  }
  RenderOptions ro;
  ro.background = spec.background;
  ro.noiseSigma = spec.noiseSigma;
  ro.seed = spec.seed;
  const Renderer renderer(w.camera, ro);
  const Segments segs = w.model.segments(w.truth);
  CueExtractor ex[2] = {CueExtractor(w.camera, kLeft, w.config.cues), CueExtractor(w.camera, kRight, w.config.cues)};
  for (int v = 0; v < 2; ++v) {
    w.frames[v] = renderer.render(segs, v, 0).colour;
    ex[v].extract(w.frames[v], w.cues[v]);
  }
  if (spec.stereoDepth) {
    // As the tracker would ask for it with its estimate at the truth.
    const auto window = handWindow(w.model.keypoints(w.truth), w.cues[0].view, w.config.cues.stereo);
    if (window) StereoMatcher(w.config.cues.stereo).match(ex[0].undistorted(), ex[1].undistorted(), w.cues[0], w.cues[1], *window);
  }
  std::mt19937_64 rng(spec.seed);
  w.particles.assign(static_cast<size_t>(spec.particles), w.truth);
  const HandState sigma = w.config.filter.sigma * spec.spread;
  for (HandState& s : w.particles) diffuse(s, sigma, Explore::kAll, w.model.limits(), rng);
  return w;
}

}  // namespace handtrack
