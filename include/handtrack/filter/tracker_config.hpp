// Every tunable number of the tracker in one plain struct, read from a YAML file (the
// embedded config/tracker_default.yml, or --config FILE, which need only name what it changes).
#pragma once
#include <cstdint>
#include <string>

#include "handtrack/cues/cue_images.hpp"
#include "handtrack/model/hand_model.hpp"
#include "handtrack/filter/partitioned_resampler.hpp"
#include "handtrack/rating/rating_backend.hpp"
#include "handtrack/filter/shape_fit.hpp"
#include "handtrack/filter/size_check.hpp"
#include "handtrack/cues/wrist_cut.hpp"

namespace handtrack {

struct FilterParams {
  int particles = 3000;
  uint64_t seed = 1;
  HandState sigma = HandState::Zero();  // per-DOF diffusion per iteration
  ResamplingMode resampling = ResamplingMode::kPartitioned;
  double poseFraction = 0.5;  // share of set 1 (pose) in partitioned resampling
  double thumbShare = 0.0;    // share of set 2 that searches the tracked thumb alone (a set 3)
  double perFingerDraws = 0.5;  // share of set 2 drawing each finger and the thumb from its own particle
  // Frames fitted well in a row (no poor fit: init.loss_quality, init.min_edge) before those
  // draws begin: a pose still settling after the hand is found is drawn whole, as the paper's.
  int perFingerAfterFitted = 10;
  double thumbMoveShare = 1.0;  // share of particles whose thumb moves in an iteration while tracking
  double thumbRestJump = 0.0;   // share of finger-set particles whose thumb jumps to rest while tracking
  double thumbJumpFraction = 0.0;  // share of them whose thumb is redrawn over its whole range
  double thumbReturn = 0.1;   // share of its way back to rest the tracked thumb goes per iteration
  // The tracked thumb's sigma follows its pace (thumbPaceScale): over the last
  // thumbPaceFrames estimates (0: off, the default), a pace of thumbPaceFull sigmas a frame or
  // more keeps the full sigma, a thumb at rest goes down to thumbPaceFloor of it.
  int thumbPaceFrames = 0;
  double thumbPaceFull = 0.1;
  double thumbPaceFloor = 0.35;
  int iterationsPerFrame = 1;
  // A second iteration on a frame whose best cue mix fell more than this below the recent
  // frames' (their exponential average): the search catches up where one iteration fell
  // behind (a turn, a posture change) at no cost on the other frames. 0: never.
  double extraIterationDrop = 0.0;
  // Share of the finger-exploring particles that redraw one finger's flexion uniformly over
  // its range: diffusion alone follows a fast closing or opening of the hand only slowly.
  double fingerJumpFraction = 0.0;
  // Share that redraws all four flexions together, to one share of their ranges: fingers
  // mostly close and open together (postural synergies), which one-finger jumps miss.
  double handJumpFraction = 0.0;
  // Share of the particles whose diffusion at a frame's first iteration is centred on the
  // state moved by the last frame's motion (last estimate minus the one before): a hand in
  // steady motion is then followed without lag, while the rest still cover a stop.
  double velocityFraction = 0.0;
  bool interleaveViews = false;  // rate one view per iteration, alternating (IV.F)
  // Share of the particles rated in the second view: all are rated in one view (alternating
  // per iteration), the best of them by that view also in the other (1: all in both).
  double secondViewShare = 0.5;
  // The estimate reported on a tracked frame is the weighted mean refined by a pattern
  // search on the likelihood (refinement.hpp): this many rounds, each trying every searched
  // DOF refine_step diffusion sigmas up and down (halved where no step gains), then all
  // gaining steps at once. The weighted mean averages the particles' errors; the
  // likelihood's optimum near it is closer to the hand. The filter itself goes on from its
  // mean (perf/RESULTS.md). 0: the weighted mean, as the paper reports it.
  int refineRounds = 0;
  double refineStep = 1.0;
};

struct InitParams {
  int minBlobPixels = 150;          // at processing resolution, per view
  int iterations = 10;              // filter iterations on the frame where the hand is found
  double secondViewShare = 0.5;     // FilterParams::secondViewShare for those iterations
  double thumbFrom = 0.5;           // share of those iterations that hold the tracked thumb at rest
  double sigmaScale = 3.0;          // initial spread, in units of FilterParams::sigma, annealed to 1
  double lambdaScale = 0.25;        // initial lambda, as a share of rating.lambda, annealed to 1
  double palmCentreDepthMm = 10.0;  // palm axis behind the skin seen at the palm centre
  // While a hand is tracked, the palm detector (palm_detector.hpp) looks on every this many
  // frames: a palm it finds in both views away from the estimate's is where the hand is (the
  // estimate slid onto the arm, or onto another blob), and the hand is found there again.
  // 0: the detector looks only while no hand is tracked.
  int palmCheckFrames = 10;
  double lossQuality = 0.25;        // best particle's cue mix below this ...
  // ... or its edge cue (eq. 4) below this: the model's outline meets no image edges, as on
  // a face or another smooth skin-coloured blob the model was fitted to (0.03 there; 0.10 and
  // more on every hand measured, the real STB frame 0.13) ...
  double minEdge = 0.06;
  int lossFrames = 5;               // ... for this many frames in a row: the hand is lost
  // A frame whose skin lies farther or nearer than the estimate by more than this, by the two
  // views' disparities (stereo_depth_check.hpp), is invalid though the hand is not lost: a
  // model larger or smaller than the hand matches each view by standing at the wrong depth.
  // 0 turns the check off.
  double maxDepthGapMm = 20.0;
  // A model larger or smaller than the hand by its outline and the depth gap together
  // (size_check.hpp): invalid, not lost.
  SizeCheckParams sizeCheck;
};

// The user's hand size, fitted while tracking (`track --fit-hand`): every particle carries a
// size factor (the hand model scaled about the wrist), diffused with the global pose and
// resampled with it; once the hand has been seen well for a while the size is frozen, so
// that a fist (whose finger lengths are hidden) cannot shrink it. Off by default: on hands
// of the model's size it costs accuracy (perf/RESULTS.md); a user fits once, with the hand
// open, and keeps the result (--save-hand, then --hand).
struct SizeParams {
  bool fit = false;           // false: the model's size (the paper's fixed hand)
  double sigma = 0.02;        // relative diffusion per iteration while tracking
  double initialSpread = 0.08;  // relative spread of the sizes when a hand is first found
  double lo = 0.75, hi = 1.35;  // bounds of the factor
  int settleFrames = 60;      // valid frames after which the size is frozen (0: never)
  // Without fit: after this many frames in a row withheld by the depth or size check as a
  // model larger than the hand, the hand is found again with the fit on, the size bounded
  // above by the model's. 0: never.
  int autoFitFrames = 5;
  // The same for a model smaller than the hand (the size then bounded below by the model's),
  // counting only frames on which neither view shows a bare forearm past the wrist (the
  // wrist cut's test, cues.wrist_cut_min_forearm_mm): a forearm looks like a hand larger
  // than the model, and a fit let grow there follows it up the arm. With the wrist cut off
  // or made on every frame, nothing tells a forearm, and such a model is only withheld.
  bool autoFitLarger = true;
  // While the size is being fitted, a frame whose best cue mix fell this far behind the
  // recent frames' gets a second iteration (FilterParams::extraIterationDrop, when that is
  // not larger): the fit's extra dimension needs the search. 0: as the filter says.
  double fittingExtraIterationDrop = 0.01;
};

// What reaches a robot: optional One Euro smoothing of its joint angles.
struct OutputParams {
  bool smoothing = false;
  double minCutoffHz = 1.0, beta = 0.05, dCutoffHz = 1.0;
};

// What the tracker config may change in the hand model: the thumb tracked (17 DOF) or fixed
// at rest as in the paper (14); unset, the hand file's `thumb.mode` holds.
struct HandParams {
  enum class Thumb { kAsHandFile, kTracked, kFixed };
  Thumb thumb = Thumb::kAsHandFile;
};

struct TrackerConfig {
  HandParams hand;
  FilterParams filter;
  InitParams init;
  RatingParams rating;
  CueParams cues;
  OutputParams output;
  SizeParams size;
  ShapeFitParams shape;
  WristCutParams wristCut;
};

// The hand model with the config's changes to it (HandParams).
HandModel withHandParams(const HandModel& model, const HandParams& p);

// The embedded defaults.
TrackerConfig defaultTrackerConfig();
// Defaults overridden by the keys present in `path`. Unknown keys are errors (they are
// usually typos). Throws handtrack::Error naming the file and key.
TrackerConfig loadTrackerConfig(const std::string& path);
TrackerConfig parseTrackerConfig(const std::string& yaml, const std::string& source,
                                 TrackerConfig base);

}  // namespace handtrack
