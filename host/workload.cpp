#include "handtrack/workload.hpp"

#include <random>

#include "handtrack/cue_images.hpp"
#include "handtrack/motion.hpp"
#include "handtrack/particle_set.hpp"
#include "handtrack/synthetic_sequence.hpp"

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
  for (int v = 0; v < 2; ++v) {
    w.frames[v] = renderer.render(segs, v, 0).colour;
    CueExtractor(w.camera, v, w.config.cues).extract(w.frames[v], w.cues[v]);
  }
  std::mt19937_64 rng(spec.seed);
  w.particles.assign(static_cast<size_t>(spec.particles), w.truth);
  const HandState sigma = w.config.filter.sigma * spec.spread;
  for (HandState& s : w.particles) diffuse(s, sigma, Explore::kAll, w.model.limits(), rng);
  return w;
}

}  // namespace handtrack
