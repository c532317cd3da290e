// The markerless tracker of paper IV: per frame, predict (diffuse), rate every particle on
// both views, estimate by the weighted mean (eq. 6), and resample (IV.E). It finds the hand
// by itself, notices when it has lost it, and finds it again.
#pragma once
#include <limits>
#include <string>
#include <random>
#include <vector>

#include "handtrack/cues/hand_detector.hpp"
#include "handtrack/rating/parallel_backend.hpp"
#include "handtrack/filter/shape_fit.hpp"
#include "handtrack/cues/stereo_matching.hpp"
#include "handtrack/filter/particle_set.hpp"
#include "handtrack/filter/partitioned_resampler.hpp"
#include "handtrack/filter/refinement.hpp"
#include "handtrack/rating/rating_backend.hpp"
#include "handtrack/filter/size_check.hpp"
#include "handtrack/common/stage_timings.hpp"
#include "handtrack/filter/tracker_config.hpp"

namespace handtrack {

struct FrameQuality {
  double ess = 0;        // effective sample size of the rated set
  float bestPi = 0;      // best pi_n (eq. 5, before normalisation)
  float meanPi = 0;
  float bestMix = 0;     // best particle's weighted cue mix, in [0, 1]: the tracking quality
  float bestArea = 0, bestEdge = 0, bestCollision = 0;
  // Depth of the skin under the estimate minus the estimate's own, from the two views'
  // disparities (stereo_depth_check.hpp); NaN where not measured.
  double depthGapMm = std::numeric_limits<double>::quiet_NaN();
  // The estimate's outline against the skin (size_check.hpp): the share of it on skin, and
  // the share of skin in the shell a slightly larger model adds; NaN where not measured.
  double onSkin = std::numeric_limits<double>::quiet_NaN();
  double skinBeyond = std::numeric_limits<double>::quiet_NaN();
};

// Whether a frame's estimate explains its images (no poor fit): its best cue mix reaches
// init.loss_quality and its edge cue init.min_edge. What counts towards a loss, and what the
// per-finger draws wait for.
// palmSeen: the palm detector saw a palm where the estimate is, lately; its edge cue is not asked.
bool fittedWell(const FrameQuality& q, const InitParams& init, bool palmSeen = false);

// The size factors of n particles where a size fit begins (the first one's is size): where
// the size check saw a model smaller than the hand (lo above p.lo), drawn evenly over
// [lo, hi]; else about size by p.initialSpread, within [lo, hi].
std::vector<double> initialSizes(size_t n, double size, double lo, double hi,
                                 const SizeParams& p, std::mt19937_64& rng);

struct TrackResult {
  HandState estimate = HandState::Zero();
  // False while no hand is found, when the estimate does not explain this frame's images
  // (its best cue mix below init.loss_quality, its edges too weak, its depth or size not the
  // hand's), and when the hand is lost; `reason` says which.
  bool valid = false;
  std::string reason;
  bool initialised = false;    // the hand was (re)found in this frame
  FrameQuality quality;
};

class Tracker {
 public:
  Tracker(const HandModel& model, const TrackerConfig& config, RatingBackend& backend);

  // palms: what the palm detector found in this frame's views, where it was run (it is
  // wanted while !tracking()); without them the hand is found on the skin blobs alone.
  TrackResult track(const ViewCues& left, const ViewCues& right, const StereoPalms* palms = nullptr);

  const ParticleSet& particles() const { return set_; }
  bool tracking() const { return tracking_; }
  // Where the next frame's stereo depth is to be matched (the depth cue): about the last
  // estimate while a hand is tracked and the cue is weighted; nullopt otherwise (a hand
  // being found is searched for with the paper's cues).
  std::optional<DepthWindow> depthWindow(const PinholeView& left) const;
  // The last frame's estimate (meaningful while tracking()).
  const HandState& estimate() const { return lastEstimate_; }
  // The fitted size of the user's hand, as a factor of the model's (1 when not fitted), and
  // whether it has settled (is frozen). Keypoints are model.keypoints(estimate(), handSize()).
  double handSize() const { return size_; }
  bool handSizeSettled() const { return sizeSettled_; }
  // The hand model as it stands: the given one with the fitted shape (shape_fit.hpp), and
  // whether the shape is fitted: a fit ran and froze, or the hand file's shape was fitted
  // (false with the fit off). Keypoints are model().keypoints(estimate(), handSize()).
  const HandModel& model() const { return model_; }
  const HandShape& handShape() const { return shape_; }
  bool handShapeSettled() const {
    return shapeSettled_ && (config_.shape.fit || fileModel_.geometry().shapeFitted);
  }
  // Time spent in detection, diffusion, rating, estimation and resampling so far.
  const StageTimings& timings() const { return timings_; }
  // The hand the palm detector's views show, paired as the search pairs them (detectPalm).
  std::optional<HandDetection> pairPalms(const ViewCues& left, const ViewCues& right,
                                         const StereoPalms& palms);

 private:
  // The hand detector's parameters for this frame (views at `left`'s processing size).
  DetectorParams detectorParams(const ViewCues& left);
  void initialise(const HandDetection& d, const ViewCues& left, const ViewCues& right);
  // A palm check that found the palm near the estimate: a share of the particles take the
  // palm's wrist position and orientation (their fingers kept) and are rated beside the rest,
  // as ICondensation mixes a detector's proposals into the set. An estimate slid up a bare
  // forearm is drawn back where the palm fits better; where it does not, they die out.
  void proposePalmPose(const HandDetection& d);
  // One particle-filter iteration; returns the weighted mean.
  // lambdaScale softens the likelihood: weights are exp(-lambdaScale * lambda * (1 - mix)).
  // secondViewShare: of the particles rated in both views (rateCascade).
  HandState iterate(const ViewCues& left, const ViewCues& right, double sigmaScale,
                    double lambdaScale, double secondViewShare, const PartitionedResampler& resampler);
  // The pattern search of refinement.hpp from the frame's estimate, one diffusion sigma the
  // first step of each DOF, with the model's limits and the fitted size, rated by `backend`
  // (the shape fit's probes).
  RefinedEstimate searchPose(int rounds, RatingBackend& backend, const ViewCues& left, const ViewCues& right) const;
  // The same search from `start`.
  RefinedEstimate searchPose(const HandState& start, int rounds, RatingBackend& backend, const ViewCues& left,
                             const ViewCues& right) const;
  // Whether a palm the check found away from the estimate explains this frame's images about
  // as well as the estimate does, or better: the palm's pose (with the estimate's fingers) and
  // the estimate, each searched as briefly, rated alike.
  bool palmExplainsBetter(const HandDetection& palm, const ViewCues& left, const ViewCues& right);
  // Rates every particle in one view and the best share of them also in the other.
  void rateCascade(const ViewCues& left, const ViewCues& right, double share);
  void predictParticle(size_t i, const HandState& sigma);
  // Moves the velocity share of the particles by the last frame's motion.
  void predict();
  // Sets r.valid and r.reason from this frame's evidence; counts and declares a loss.
  void judge(const ViewCues& left, const ViewCues& right, TrackResult& r);
  // Size factors: diffused with the global pose (the spread scaled by sigmaScale) until
  // they settle; then every particle has the settled size.
  void diffuseSizes(double sigmaScale);
  // After a frame: counts a valid one towards settling the size, freezes it when due.
  void settleSize(bool valid);
  // This frame's size evidence (size_check.hpp), from the estimate rated at its size and
  // grown, added to the recent ones; the sample's two shares go into r.quality.
  void sampleSize(const ViewCues& left, const ViewCues& right, TrackResult& r);
  // This frame's step of the shape fit: every factor probed a step up and down, each shape
  // with its own search for the pose from the estimate; the surest gain moves its factor.
  void fitShape(const ViewCues& left, const ViewCues& right);
  // The model, the backend's and the size check's, with this shape.
  void setShape(const HandShape& shape);
  // A hand found again after kShapeRefitAfterLostFrames without a valid estimate: a shape
  // the fit settled is fitted again, from where it was.
  void refitShapeAfterLoss();

  HandModel model_;
  HandModel fileModel_;  // as given: the fitted shape's factors are relative to it
  TrackerConfig config_;
  RatingBackend& backend_;
  PartitionedResampler resampler_;
  // The paper's draw, while a size is fitted or the track not yet fitted well for long.
  PartitionedResampler jointResampler_;
  PartitionedResampler initResampler_;
  std::mt19937_64 rng_;
  ParticleSet set_;
  std::vector<Explore> explore_;
  std::vector<ParticleRating> ratings_, secondRatings_;
  ReferenceBackend checker_;  // rates the estimate for the size check
  ParallelCpuBackend shapeRater_;  // rates the shape fit's probes
  HandShape shape_;
  bool shapeSettled_ = false;
  int shapeFrames_ = 0;
  std::array<ProbeGains, kShapeFactors> shapeGains_{};  // HandShape's order
  ZBuffer checkBuffer_;
  // The second-view cascade's work: pairs to rate, first-view mixes, which particles were
  // rated in both views (empty: all were).
  std::vector<uint32_t> pairs_;
  std::vector<float> firstMix_;
  std::vector<char> fullyRated_;
  std::vector<float> pi_;
  ViewCues cut_[2];     // this frame's cues cut at the wrist
  ViewCues banded_[2];  // and with the neutral band before the cut (WristCutParams::neutralMm)
  FrameQuality lastQuality_;
  bool thumbHeld_ = false;  // the thumb not searched (the first initialising iterations)
  HandState lastEstimate_ = HandState::Zero();
  HandState previousEstimate_ = HandState::Zero();  // the frame before's, for the motion
  bool hasMotion_ = false;  // both estimates are of this tracking run
  bool tracking_ = false;
  bool lastValid_ = false;  // the last frame's estimate was called valid
  int lastValidFrame_ = -1; // frame_ of the last estimate called valid (-1: none yet)
  bool fitting_ = false;  // the size is fitted (size.fit, or since the auto fit began)
  int largerRun_ = 0;     // frames in a row withheld as a model larger than the hand
  int smallerRun_ = 0;    // ... as a model smaller than the hand, with no bare forearm seen
  bool forearmSeen_ = true;  // this frame: a view may show a bare forearm past the wrist
  // Bounds of the fitted size (size.lo, size.hi; in an auto fit one is the model's).
  double sizeLo_ = 0, sizeHi_ = 0;
  double size_ = 1.0;
  bool sizeSettled_ = false;
  int settleCount_ = 0;
  double settleSum_ = 0.0;
  int lowQualityRun_ = 0;
  int fittedSinceFound_ = 0;  // frames fitted well since the hand was (re)found
  int fitRun_ = 0;  // frames fitted well in a row (no poor fit)
  bool thumbJumps_ = false;  // this frame redraws thumbs over their range (FilterParams::thumbJumpFraction)
  // Where the hand was last tracked well for a while (its palm centre), and on which frame
  // (-1: not yet): a place the tracker does not refuse after a loss.
  Eigen::Vector3d handPlace_ = Eigen::Vector3d::Zero();
  int64_t handPlaceFrame_ = -1;
  std::vector<SizeSample> sizeSamples_;  // the recent frames' since the hand was found
  // Exponential average of the tracked frames' best cue mix (-1: none since the hand was found).
  double recentMix_ = -1.0;
  // Where the detector last found the hand, and the places refused since for lack of edges
  // (each with the frame it expires at): the detector passes over them.
  Eigen::Vector3d lastFound_ = Eigen::Vector3d::Zero();
  // The frame the palm detector last saw a palm where the estimate is (-1: not since found).
  int64_t palmFrame_ = -1;
  struct Refused {
    Eigen::Vector3d at;
    int64_t untilFrame;
  };
  std::vector<Refused> refused_;
  int64_t frame_ = 0;
  int iteration_ = 0;
  StageTimings timings_;
};

}  // namespace handtrack
