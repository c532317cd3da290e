// Every tunable number of the tracker in one plain struct, read from a YAML file (the
// embedded config/tracker_default.yml, or --config FILE, which need only name what it changes).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "handtrack/cues/cue_images.hpp"
#include "handtrack/model/hand_model.hpp"
#include "handtrack/filter/partitioned_resampler.hpp"
#include "handtrack/rating/rating_backend.hpp"
#include "handtrack/filter/shape_fit.hpp"
#include "handtrack/filter/size_check.hpp"
#include "handtrack/cues/wrist_cut.hpp"

namespace handtrack {

// Fields without a config key (the comment says so) are the tracker's internals: their
// values were measured (perf/RESULTS.md and perf/history/) and a user has no reason to
// turn them; tests and the perf harness may still set them in code.
struct FilterParams {
  int particles = 3000;
  uint64_t seed = 1;
  HandState sigma = HandState::Zero();  // per-DOF diffusion per iteration
  // No key. Partitioned (paper IV.E): set 1 searches the pose, set 2 the fingers and thumb;
  // factored (plain resampling) is the comparison, and the search on a newly found hand.
  ResamplingMode resampling = ResamplingMode::kPartitioned;
  double poseFraction = 0.5;  // no key: share of set 1 (pose), the paper's half
  // No key. Share of set 2 drawing each finger and the thumb from a particle of its own, by
  // weight; the rest draw all five from one particle (the paper's). Where the fingers are
  // seen apart the weight is nearly a product over them; on a fist it is not. Over filter
  // seeds 1-4, 0.5 was 0.04-0.78 mm better on six of eight synthetic sequences, the same on
  // one, 0.6 worse on the moving sweep S7cn, at the same frame rate.
  double perFingerDraws = 0.5;
  // No key. Frames fitted well in a row (no poor fit: init.loss_quality, init.min_edge) before
  // those draws begin: a pose still settling after the hand is found is drawn whole, as the
  // paper's. 3 failed a test of a hand found again after a loss.
  int perFingerAfterFitted = 10;
  // No key. Share of the finger-searching particles whose thumb is redrawn anywhere in its
  // range, once perFingerAfterFitted frames were fitted well since the hand was found and no
  // size is being fitted: a thumb swinging across the palm is otherwise followed by bending
  // its MCP, a pose that fits nearly as well. 0.1 took the moving thumbs' tips from 1.15-2.32
  // to 0.97-1.81 times the index tip's (filter seeds 1-4), at the same frame rate.
  double thumbJumpFraction = 0.1;
  // No key. Share of its way back to rest the tracked thumb goes per iteration before
  // diffusion: in front of the palm the thumb barely changes the silhouette, and a free
  // random walk there drifts until it explains the fingers' pixels.
  double thumbReturn = 0.1;
  int iterationsPerFrame = 1;
  // No key. Share of the finger-exploring particles that redraw one finger's flexion
  // uniformly over its range: diffusion alone follows a fast closing or opening only slowly.
  double fingerJumpFraction = 0.1;
  // No key. Share that redraws all four flexions together, to one share of their ranges:
  // fingers mostly close and open together (postural synergies), which one-finger jumps miss.
  double handJumpFraction = 0.05;
  // No key. Share of the particles whose diffusion at a frame's first iteration is centred on
  // the state moved by the last frame's motion: steady motion is followed without lag, while
  // the rest still cover a stop or a turn.
  double velocityFraction = 0.5;
  // Share of the particles rated in the second view: all are rated in one view (alternating
  // per iteration), the best of them by that view also in the other (1: all in both).
  double secondViewShare = 0.5;
};

struct InitParams {
  int minBlobPixels = 150;          // no key: smallest skin blob looked at, processing pixels per view
  int iterations = 10;              // filter iterations on the frame where the hand is found
  // No key: FilterParams::secondViewShare for those iterations; a quarter found the hand
  // about 100 ms sooner but left the fingers off for many frames after.
  double secondViewShare = 0.5;
  // No key: share of those iterations that hold the tracked thumb at rest: searched from the
  // first, its three DOF trade against the hand's orientation.
  double thumbFrom = 0.5;
  // No key: initial spread, in units of FilterParams::sigma, and initial lambda, as a share of
  // rating.lambda, both annealed to 1 over those iterations (Deutscher's annealed particle
  // filter), so particles do not collapse onto a wrong pose.
  double sigmaScale = 3.0;
  double lambdaScale = 0.25;
  double palmCentreDepthMm = 10.0;  // no key: palm axis behind the skin seen at the palm centre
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
  double sigma = 0.02;        // no key: relative diffusion per iteration while tracking
  double initialSpread = 0.08;  // no key: relative spread of the sizes when a hand is first found
  double lo = 0.75, hi = 1.35;  // bounds of the factor
  int settleFrames = 60;      // valid frames after which the size is frozen (0: never)
  // Without fit: after this many frames in a row withheld by the depth or size check as a
  // model larger than the hand, the hand is found again with the fit on, the size bounded
  // above by the model's. 0: never.
  int autoFitFrames = 5;
  // No key. The same for a model smaller than the hand (the size then bounded below by the model's),
  // counting only frames on which neither view shows a bare forearm past the wrist (the
  // wrist cut's test, WristCutParams::minForearmMm): a forearm looks like a hand larger
  // than the model, and a fit let grow there follows it up the arm. With the wrist cut off
  // or made on every frame, nothing tells a forearm, and such a model is only withheld.
  bool autoFitLarger = true;
  // No key. While the size is being fitted, a frame whose best cue mix fell this far behind
  // the recent frames' (their exponential average) gets a second iteration: the fit's extra
  // dimension needs the search. (On every frame, 0.01 was 0.4-2 mm better on six of eight
  // synthetic sequences for 9-20 % of the frame rate, which two cores cannot spare.) 0: never.
  double fittingExtraIterationDrop = 0.01;
};

// What reaches a robot: optional One Euro smoothing of its joint angles.
struct OutputParams {
  bool smoothing = false;
  double minCutoffHz = 1.0, beta = 0.05, dCutoffHz = 1.0;
};

// What the tracker config may change in the hand model: the thumb tracked (17 DOF) or fixed
// at rest as in the paper (14); `hand_file` (the default), the hand file's `thumb.mode` holds.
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
// Every key the parser accepts, "section.key", in the order of the default file.
std::vector<std::string> trackerConfigKeys();

}  // namespace handtrack
