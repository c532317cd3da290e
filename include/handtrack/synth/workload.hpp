// One description of the rating workload, shared by the tests and the perf harness so the
// two never drift apart: a rendered stereo frame of a known state, its cue images at the
// processing resolution, and a batch of particles scattered around the true state.
#pragma once
#include <cstdint>
#include <vector>

#include "handtrack/model/hand_model.hpp"
#include "handtrack/rating/rating_backend.hpp"
#include "handtrack/synth/renderer.hpp"
#include "handtrack/camera/stereo_camera.hpp"
#include "handtrack/filter/tracker_config.hpp"

namespace handtrack {

struct Workload {
  HandModel model = HandModel::defaultModel();
  StereoCamera camera;
  HandState truth;
  cv::Mat frames[2];          // full-resolution BGR renderings
  ViewCues cues[2];           // processing resolution
  std::vector<HandState> particles;
  TrackerConfig config;

  std::vector<const ViewCues*> views() const { return {&cues[0], &cues[1]}; }
};

struct WorkloadSpec {
  int particles = 3000;
  uint64_t seed = 1;
  int posture = 1;          // 1..5 of the transitions motion
  Background background = Background::kPlain;
  double noiseSigma = 0;
  double spread = 1.0;      // particle scatter in units of the filter's diffusion sigma
  double depthMm = 0;       // > 0: the hand moved along its viewing ray to this depth
  cv::Size processing{};    // non-empty: cue images at this size instead of the config's
  bool stereoDepth = false; // the left view's stereo depth matched about the truth (the depth cue)
};

Workload makeWorkload(const WorkloadSpec& spec);

}  // namespace handtrack
