#include "handtrack/filter/tracker.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "handtrack/filter/refinement.hpp"
#include "handtrack/filter/stereo_depth_check.hpp"

namespace handtrack {
namespace {

// A blob refused for lack of edges is passed over for 5 s at 30 frames/s (then tried again:
// what sat there may have become a hand), and at most this many places are remembered.
constexpr int64_t kRefusedFrames = 150;
constexpr size_t kMaxRefused = 8;
// Radius of a refused place, in palm radii (HandDetector's excludedRadiusMm).
constexpr double kRefusedPalmRadii = 1.5;
// A palm whose wrist and knuckles the detector finds farther than this from the estimate's,
// on average, in palm radii (about 30 mm; the detector's points lie on the skin, about 10 mm
// off the model's joints), is not where the estimate is: the estimate slid off the hand.
constexpr double kPalmMovedRadii = 0.7;
// Rounds of the brief pose search that tries a moved palm against the estimate
// (palmExplainsBetter), and the cue mix by which the palm may fall short of the estimate and
// still take the track: on real hands the detector is seldom wrong where the likelihood is
// (a pose on a bare forearm rated 0.046 above the hand's palm on the real clip), while its
// false palms on T3's cone fist fall 0.2-0.28 short.
constexpr int kPalmTrialRounds = 4;
constexpr float kPalmTrialMargin = 0.1f;
// A frame is valid only where each view sees at least this many of the 21 joints (two thirds).
constexpr int kMinKeypointsInView = 14;

// How many of the keypoints project inside the view's image.
int keypointsInView(const Keypoints& k, const PinholeView& v) {
  int n = 0;
  for (const Eigen::Vector3d& X : k) {
    if ((v.R * X + v.t).z() <= 1.0) continue;
    const Eigen::Vector2d p = projectPoint(v, X);
    n += p.x() >= 0 && p.y() >= 0 && p.x() < v.width && p.y() < v.height ? 1 : 0;
  }
  return n;
}

// Share of the particles that take a palm check's pose (proposePalmPose).
constexpr double kPalmProposalShare = 0.5;
// Half the width of the band that looks for a forearm past the wrist cut: a forearm is
// 45-65 mm across, so half its width lies within it wherever the arm is.
constexpr double kForearmHalfWidthMm = 20.0;

// Weight of a frame in the recent frames' average cue mix (SizeParams::fittingExtraIterationDrop):
// a few frames' memory, so a slow change of the cues is not taken for falling behind.
constexpr double kRecentMixWeight = 0.2;

}  // namespace

Tracker::Tracker(const HandModel& model, const TrackerConfig& config, RatingBackend& backend)
    : model_(withHandParams(model, config.hand)),
      fileModel_(model_),
      config_(config),
      backend_(backend),
      resampler_(config.filter.resampling, config.filter.poseFraction, config.filter.perFingerDraws),
      jointResampler_(resampler_.joint()),
      // While the pose is still uncertain, searching fingers at the mean pose is futile:
      // the first iterations after (re)initialisation resample whole states.
      initResampler_(ResamplingMode::kFactored, 0.5),
      rng_(config.filter.seed),
      checker_(model_, config.rating),
      shapeRater_(model_, config.rating),
      shape_(model_.geometry().shape),
      shapeSettled_(!config.shape.fit || model_.geometry().shapeFitted),
      fitting_(config.size.fit),
      sizeLo_(config.size.lo),
      sizeHi_(config.size.hi) {}

bool fittedWell(const FrameQuality& q, const InitParams& init, bool palmSeen) {
  return q.bestMix >= init.lossQuality && (palmSeen || q.bestEdge >= init.minEdge);
}

namespace {

// Whether X (world) projects into one of the palms' boxes, grown by a quarter; true where
// the view has none (the detector saw nothing there to contradict).
bool inPalmBox(const PinholeView& v, const Eigen::Vector3d& X, const std::vector<PalmObservation>& palms) {
  if (palms.empty()) return true;
  if ((v.R * X + v.t).z() <= 0) return false;
  const Eigen::Vector2d q = projectPoint(v, X);
  const cv::Point2d p(q.x(), q.y());
  for (const PalmObservation& o : palms) {
    const cv::Rect2d& b = o.box;
    if (cv::Rect2d(b.x - b.width / 8, b.y - b.height / 8, b.width * 1.25, b.height * 1.25).contains(p)) return true;
  }
  return false;
}

}  // namespace

void Tracker::initialise(const HandDetection& d, const ViewCues& leftIn, const ViewCues& rightIn) {
  const HandState start = initialState(model_, d, config_.init.palmCentreDepthMm);
  // A palm the detector found has its wrist where the detector saw it: the forearm is cut
  // off there while the hand is searched, or the annealing slides the model up the arm.
  const ViewCues* views[2] = {&leftIn, &rightIn};
  if (d.palmPoints && config_.wristCut.marginMm > 0) {
    const Segments segs = model_.segments(start, size_);
    for (int v = 0; v < 2; ++v)
      if (const auto line = wristLine(views[v]->view, segs, config_.wristCut)) {
        cut_[v] = cutAtWrist(*views[v], *line);
        views[v] = &cut_[v];
      }
  }
  const ViewCues& left = *views[0];
  const ViewCues& right = *views[1];
  const size_t n = static_cast<size_t>(config_.filter.particles);
  set_.states.assign(n, start);
  set_.weights.assign(n, 1.0 / static_cast<double>(n));
  set_.sizes.clear();
  thumbJumps_ = false;
  if (fitting_) {
    // A hand not seen before may be any size within the bounds; one seen before keeps its.
    set_.sizes = sizeSettled_ ? std::vector<double>(n, size_)
                              : initialSizes(n, size_, sizeLo_, sizeHi_, config_.size, rng_);
  }
  explore_.assign(n, Explore::kAll);
  const int iters = std::max(1, config_.init.iterations);
  // Anneal the spread from sigmaScale and the likelihood from lambdaScale down to 1 over the
  // initial iterations.
  for (int k = 0; k < iters; ++k) {
    const double f = iters == 1 ? 1.0 : double(k) / (iters - 1);
    const double sigmaScale = config_.init.sigmaScale * (1.0 - f) + f;
    const double lambdaScale = config_.init.lambdaScale * (1.0 - f) + f;
    // The thumb is held at rest until the pose has settled: searched from the start, its
    // three DOF trade against the hand's orientation (perf/RESULTS.md).
    thumbHeld_ = model_.tracksThumb() && k < config_.init.thumbFrom * iters;
    lastEstimate_ = iterate(left, right, sigmaScale, lambdaScale, config_.init.secondViewShare, initResampler_);
  }
  thumbHeld_ = false;
}

HandState Tracker::iterate(const ViewCues& left, const ViewCues& right, double sigmaScale,
                           double lambdaScale, double secondViewShare,
                           const PartitionedResampler& resampler) {
  LapClock clock;
  HandState sigma = config_.filter.sigma * sigmaScale;
  if (thumbHeld_) sigma.tail<kNumThumbDof>().setZero();
  for (size_t i = 0; i < set_.size(); ++i) predictParticle(i, sigma);
  diffuseSizes(sigmaScale);

  ++iteration_;
  timings_.diffuseMs += clock.lap();
  fullyRated_.clear();
  if (secondViewShare < 1.0) {
    rateCascade(left, right, secondViewShare);
  } else {
    backend_.rate(set_.states, {&left, &right}, ratings_, set_.sizes);
  }
  timings_.rateMs += clock.lap();
  ++timings_.iterations;

  pi_.resize(ratings_.size());
  const double lambda = lambdaScale * config_.rating.lambda;
  for (size_t i = 0; i < ratings_.size(); ++i)
    pi_[i] = lambdaScale == 1.0 ? ratings_[i].pi
                                : static_cast<float>(std::exp(-lambda * (1.0 - ratings_[i].mix)));
  normaliseWeights(pi_, set_.weights);
  const HandState mean = weightedMean(set_);
  if (!set_.sizes.empty() && !sizeSettled_) size_ = weightedMeanSize(set_);

  // The quality is that of the best particle rated in every view: it is what says whether
  // the estimate explains the images.
  size_t best = pi_.size();
  for (size_t i = 0; i < pi_.size(); ++i) {
    if (!fullyRated_.empty() && !fullyRated_[i]) continue;
    if (best == pi_.size() || pi_[i] > pi_[best]) best = i;
  }
  const ParticleRating& b = ratings_[best];
  FrameQuality& q = lastQuality_;
  q.ess = effectiveSampleSize(set_.weights);
  q.bestPi = b.pi;
  q.meanPi = pi_.empty() ? 0.f : static_cast<float>(std::accumulate(pi_.begin(), pi_.end(), 0.0) / pi_.size());
  q.bestMix = b.mix;
  q.bestArea = b.area;
  q.bestEdge = b.edge;
  q.bestCollision = b.collision;
  timings_.estimateMs += clock.lap();

  ResampledSet next = resampler.resample(set_, mean, rng_);
  set_ = std::move(next.set);
  explore_ = std::move(next.explore);
  timings_.resampleMs += clock.lap();
  return mean;
}


void Tracker::rateCascade(const ViewCues& left, const ViewCues& right, double share) {
  const std::vector<const ViewCues*> both = {&left, &right};
  // The view rated first alternates, so neither camera's errors decide every selection.
  const uint32_t first = iteration_ % 2 == 0 ? 0u : 1u, second = 1u - first;
  const size_t n = set_.size();
  pairs_.resize(n);
  for (size_t i = 0; i < n; ++i) pairs_[i] = static_cast<uint32_t>(2 * i) + first;
  backend_.ratePairs(set_.states, both, pairs_, ratings_, set_.sizes);
  // Each particle's rating by its first view alone: its cues stay those of the particles
  // not rated again.
  const std::vector<const ViewCues*> one = {both[first]};
  ParticleRating single;
  firstMix_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    single.views.assign(1, ratings_[i].views[first]);
    single.collision = ratings_[i].collision;
    combineRating(one, config_.rating, single);
    ratings_[i].area = single.area;
    ratings_[i].edge = single.edge;
    firstMix_[i] = single.mix;
  }
  // The best share by it (ties by index: deterministic) is rated in the second view too.
  std::vector<uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  const size_t k = std::clamp<size_t>(
      static_cast<size_t>(std::lround(share * static_cast<double>(n))), 1, n);
  std::nth_element(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(k - 1), order.end(),
                   [&](uint32_t a, uint32_t b) {
                     return firstMix_[a] != firstMix_[b] ? firstMix_[a] > firstMix_[b] : a < b;
                   });
  order.resize(k);
  std::sort(order.begin(), order.end());
  pairs_.resize(k);
  for (size_t j = 0; j < k; ++j) pairs_[j] = 2 * order[j] + second;
  backend_.ratePairs(set_.states, both, pairs_, secondRatings_, set_.sizes);
  std::vector<float> shift(k);
  for (size_t j = 0; j < k; ++j) {
    ParticleRating& r = ratings_[order[j]];
    r.views[second] = secondRatings_[order[j]].views[second];
    combineRating(both, config_.rating, r);
    shift[j] = r.mix - firstMix_[order[j]];
  }
  // The rest are rated by their first view, moved by the median change the second view made
  // to the selected: their weights stay on the scale of the fully rated ones.
  std::nth_element(shift.begin(), shift.begin() + static_cast<std::ptrdiff_t>(k / 2), shift.end());
  const float median = shift[k / 2];
  fullyRated_.assign(n, 0);
  for (const uint32_t i : order) fullyRated_[i] = 1;
  for (size_t i = 0; i < n; ++i) {
    if (fullyRated_[i]) continue;
    ParticleRating& r = ratings_[i];
    r.mix = std::clamp(firstMix_[i] + median, 0.f, 1.f);
    r.pi = static_cast<float>(std::exp(-double(config_.rating.lambda) * (1.0 - r.mix)));
  }
}

std::optional<DepthWindow> Tracker::depthWindow(const PinholeView& left) const {
  if (!tracking_ || config_.rating.weightDepth <= 0.f) return std::nullopt;
  return handWindow(model_.keypoints(lastEstimate_, size_), left, config_.cues.stereo);
}




// Whether this frame's estimate explains the images (r.valid, r.reason), and whether the
// hand is lost: a poor cue mix or an outline on no edges counts towards the loss; a depth gap
// between the estimate and the stereo skin withholds the frame only.
void Tracker::judge(const ViewCues& left, const ViewCues& right, TrackResult& r) {
  if (const auto gap = stereoDepthGap(model_.segments(r.estimate, size_), left, right))
    r.quality.depthGapMm = gap->gapMm();
  const bool poorMix = r.quality.bestMix < config_.init.lossQuality;
  // A palm the detector saw where the estimate is (found there, or its last check) is a
  // hand, not a smooth skin blob: its edge cue is not asked (a small blurred hand on a
  // webcam meets fewer edges than min_edge asks of a hand seen well).
  const int checkWindow = 2 * std::max(1, config_.init.palmCheckFrames);
  const bool palmSeen = palmFrame_ >= 0 && frame_ - palmFrame_ <= checkWindow;
  const bool poor = !fittedWell(r.quality, config_.init, palmSeen);
  lowQualityRun_ = poor ? lowQualityRun_ + 1 : 0;
  fitRun_ = poor ? 0 : fitRun_ + 1;
  fittedSinceFound_ += poor ? 0 : 1;
  if (!poor && fittedSinceFound_ >= config_.init.lossFrames) {
    // Tracked well for a while: a hand, and where it is.
    const Keypoints k = model_.keypoints(lastEstimate_, size_);
    handPlace_ = 0.5 * (k[0] + k[9]);  // halfway from the wrist to the middle knuckle
    handPlaceFrame_ = frame_;
  }
  // A pose that does not explain the images is not given to a robot, even while the
  // tracker still holds on to it for the frames until it calls the hand lost.
  r.valid = !poor;
  if (poor) {
    char text[160];
    if (poorMix)
      std::snprintf(text, sizeof text, "poor fit: best cue mix %.3f below init.loss_quality %.3f",
                    r.quality.bestMix, config_.init.lossQuality);
    else
      std::snprintf(text, sizeof text,
                    "poor fit: edge cue %.3f below init.min_edge %.3f (the outline meets no "
                    "image edges: a smooth skin blob, not a hand)",
                    r.quality.bestEdge, config_.init.minEdge);
    r.reason = text;
  }
  // The size fit counts the frame before the depth and size checks: an unfitted size is what
  // opens a depth gap, and the fit is what closes it.
  settleSize(r.valid);
  // After settleSize: on the frame the size settles, the check sees the settled size.
  sampleSize(left, right, r);
  const double gap = r.quality.depthGapMm;
  bool larger = false, smaller = false;
  if (r.valid && config_.init.maxDepthGapMm > 0 && std::fabs(gap) > config_.init.maxDepthGapMm) {
    // Not a loss: the hand is there, the model is not its size (or not at its depth).
    r.valid = false;
    larger = gap < 0;  // standing behind the skin
    smaller = gap > 0;
    char text[200];
    std::snprintf(text, sizeof text,
                  "stereo depth: the skin under the estimate is %.0f mm %s than the model, over "
                  "init.max_depth_gap_mm %.0f (a hand of another size? track --fit-hand)",
                  std::fabs(gap), gap > 0 ? "farther" : "nearer", config_.init.maxDepthGapMm);
    r.reason = text;
  }
  if (r.valid) {
    if (auto m = sizeMismatch(sizeSamples_, config_.init.sizeCheck)) {
      r.valid = false;  // not a loss either: the hand is there, the model is not its size
      r.reason = std::move(m->reason);
      larger = m->modelLarger;
      smaller = !m->modelLarger;
    }
  }
  if (r.valid) {
    // A view that sees little of the hand cannot confirm its pose: the rest of it is the
    // other view's alone, its depth guessed (the real clip's frames 10-11, the hand coming
    // in past the left view's edge, 6 and 10 of its 21 joints in that view). Not a loss.
    const Keypoints k = model_.keypoints(r.estimate, size_);
    const ViewCues* views[2] = {&left, &right};
    for (int v = 0; v < 2 && r.valid; ++v) {
      const int seen = keypointsInView(k, views[v]->view);
      if (seen >= kMinKeypointsInView) continue;
      r.valid = false;
      char text[160];
      std::snprintf(text, sizeof text, "the hand is mostly out of the %s view (%d of its %d joints in it)",
                    v == kLeft ? "left" : "right", seen, kNumKeypoints);
      r.reason = text;
    }
  }
  largerRun_ = larger ? largerRun_ + 1 : 0;
  // A bare forearm looks like a hand larger than the model: such frames do not count.
  smallerRun_ = smaller && !forearmSeen_ && config_.size.autoFitLarger ? smallerRun_ + 1 : 0;
  const int due = config_.size.autoFitFrames;
  if (!fitting_ && due > 0 && (largerRun_ >= due || smallerRun_ >= due)) {
    // The model is not this hand's size, frame after frame: find the hand again, fitting its
    // size on the side of the model's that the checks saw.
    fitting_ = true;
    if (largerRun_ >= due) sizeHi_ = std::max(size_, config_.size.lo);
    else sizeLo_ = std::min(size_, config_.size.hi);
    tracking_ = false;
    r.reason += "; fitting the hand's size from the next frame";
    return;
  }
  if (lowQualityRun_ >= config_.init.lossFrames) {
    // Lost: say so for this frame, and search afresh from the next, passing over the blob
    // just refused if fewer frames since it was found were fitted than make a loss (a face,
    // whose fit meets no edges, or a skin-coloured pair of background blobs that
    // triangulates to a palm: found again, either would be lost again, for ever) — unless
    // it is where a hand was recently tracked well: a hand lost in a pose the model does not
    // match (a fist of other proportions) is looked for again where it was.
    tracking_ = false;
    const double radius = kRefusedPalmRadii * palmRadiusMm(model_);
    const bool handWasHere = handPlaceFrame_ >= 0 && frame_ - handPlaceFrame_ < kRefusedFrames &&
                             (lastFound_ - handPlace_).norm() < radius;
    if (fittedSinceFound_ < config_.init.lossFrames && !handWasHere) {
      refused_.push_back({lastFound_, frame_ + kRefusedFrames});
      if (refused_.size() > kMaxRefused) refused_.erase(refused_.begin());
    }
    r.reason = "hand lost: " + std::to_string(lowQualityRun_) + " poor fits in a row";
  }
}

RefinedEstimate Tracker::searchPose(int rounds, RatingBackend& backend, const ViewCues& left,
                                    const ViewCues& right) const {
  return searchPose(lastEstimate_, rounds, backend, left, right);
}

RefinedEstimate Tracker::searchPose(const HandState& start, int rounds, RatingBackend& backend,
                                    const ViewCues& left, const ViewCues& right) const {
  // A fixed thumb's limits hold it at rest, so the search leaves it there.
  const std::optional<double> size = set_.sizes.empty() ? std::nullopt : std::optional<double>(size_);
  return refineEstimate(start, config_.filter.sigma, rounds, model_.limits(), backend, {&left, &right}, size);
}

bool Tracker::palmExplainsBetter(const HandDetection& palm, const ViewCues& left, const ViewCues& right) {
  HandState there = lastEstimate_;
  there.head<kRz + 1>() = initialState(model_, palm, config_.init.palmCentreDepthMm).head<kRz + 1>();
  shapeRater_.setModel(model_);
  const float atPalm = searchPose(there, kPalmTrialRounds, shapeRater_, left, right).mix;
  const float atEstimate = searchPose(lastEstimate_, kPalmTrialRounds, shapeRater_, left, right).mix;
  return atPalm >= atEstimate - kPalmTrialMargin;
}

DetectorParams Tracker::detectorParams(const ViewCues& left) {
  DetectorParams dp;
  // InitParams::minBlobPixels is counted at the configured processing size; the pixel budget may
  // have chosen a coarser one for this frame.
  const double share = static_cast<double>(left.view.width) / config_.cues.processing.width;
  dp.minPixels = std::max(1, static_cast<int>(std::lround(config_.init.minBlobPixels * share * share)));
  dp.palmRadiusMm = palmRadiusMm(model_);
  dp.minDepthMm = model_.limits().lo[kTz];
  dp.maxDepthMm = model_.limits().hi[kTz];
  std::erase_if(refused_, [&](const Refused& x) { return x.untilFrame <= frame_; });
  for (const Refused& x : refused_) dp.excluded.push_back(x.at);
  dp.excludedRadiusMm = kRefusedPalmRadii * dp.palmRadiusMm;
  return dp;
}

void Tracker::proposePalmPose(const HandDetection& d) {
  const HandState palmPose = initialState(model_, d, config_.init.palmCentreDepthMm);
  // Every k-th particle, so that the share holds in each part of the set whatever its order.
  double due = 0.0;
  for (size_t i = 0; i < set_.size(); ++i) {
    due += kPalmProposalShare;
    if (due < 1.0) continue;
    due -= 1.0;
    set_.states[i].head<kRz + 1>() = palmPose.head<kRz + 1>();
  }
}

std::optional<HandDetection> Tracker::pairPalms(const ViewCues& left, const ViewCues& right,
                                                const StereoPalms& palms) {
  return detectPalm(left.view, palms[kLeft], right.view, palms[kRight], detectorParams(left), model_);
}

TrackResult Tracker::track(const ViewCues& left, const ViewCues& right, const StereoPalms* palms) {
  ++frame_;
  TrackResult r;
  // The views as rated (cut at the wrist or not, with the neutral band) and as the
  // estimate is judged (cut alone).
  const ViewCues* rated[2] = {&left, &right};
  const ViewCues* judged[2] = {&left, &right};
  std::optional<HandDetection> d;
  std::optional<HandDetection> seenPalm;  // a palm near the estimate, from this frame's check
  if (tracking_ && palms) {
    // The palm detector's look while tracking: a palm in both views away from the
    // estimate's is the hand, found again there.
    LapClock clock;
    d = pairPalms(left, right, *palms);
    const Keypoints k = model_.keypoints(lastEstimate_, size_);
    const Eigen::Vector3d centre = 0.5 * (k[0] + k[9]);
    // Moved: its points are off the estimate's, and the estimate's palm centre lies outside
    // the palm's box in both views (the detector's points are rough on hands unlike those
    // it learnt, a model's cones 40-95 mm off, and its box in one view now and then; the
    // real clip's estimate slid up the arm leaves both boxes).
    const bool moved = d && palmPointsDistance(*d, k) > kPalmMovedRadii * palmRadiusMm(model_) &&
                       !inPalmBox(left.view, centre, {d->leftPalm}) && !inPalmBox(right.view, centre, {d->rightPalm});
    // A palm that explains the images worse than the estimate does is the detector's mistake
    // (a false palm on a cone hand's fist took a track that fitted well 115 mm off).
    if (moved && palmExplainsBetter(*d, left, right)) {
      tracking_ = false;
    } else {
      if (d && !moved) {
        palmFrame_ = frame_;
        seenPalm = std::move(d);
      }
      d.reset();
    }
    timings_.detectMs += clock.lap();
  }
  if (!tracking_) {
    LapClock clock;
    if (!d) {
      const DetectorParams dp = detectorParams(left);
      if (palms) d = detectPalm(left.view, (*palms)[kLeft], right.view, (*palms)[kRight], dp, model_);
      if (!d) d = detectHand(left, right, dp);
      // A blob where a view's palm detector saw palms elsewhere is not the hand (an arm,
      // with the hand out of the other view's sight).
      if (d && !d->palmPoints && palms &&
          (!inPalmBox(left.view, d->palmCentre, (*palms)[kLeft]) ||
           !inPalmBox(right.view, d->palmCentre, (*palms)[kRight])))
        d.reset();
    }
    const double detectMs = clock.lap();
    timings_.detectMs += detectMs;
    if (!d) {  // no hand yet: not valid, nothing estimated
      r.reason = "no hand found in both views";
      return r;
    }
    refitShapeAfterLoss();
    initialise(*d, left, right);
    lastFound_ = d->palmCentre;
    palmFrame_ = d->palmPoints ? frame_ : -1;
    timings_.initialiseMs += detectMs + clock.lap();
    ++timings_.initialisations;
    tracking_ = true;
    lowQualityRun_ = 0;
    fittedSinceFound_ = 0;
    fitRun_ = 0;
    recentMix_ = -1.0;
    sizeSamples_.clear();
    largerRun_ = 0;
    smallerRun_ = 0;
    forearmSeen_ = true;  // the views of a frame the hand is found on are not looked at
    r.initialised = true;
    hasMotion_ = false;
  } else {
    const HandState before = lastEstimate_;
    LapClock clock;
    // The forearm cut off at the last estimate's wrist (wrist_cut.hpp; with the cut off, not
    // even the estimate's segments are made).
    if (config_.wristCut.marginMm > 0) {
      // At the palm a check found near the estimate, where there is one: the detector saw
      // the wrist there, and a cut that followed an estimate slid up the arm leaves the arm
      // to the slid particles, so the palm's proposals (proposePalmPose) could not win.
      const Segments segs = model_.segments(
          seenPalm ? initialState(model_, *seenPalm, config_.init.palmCentreDepthMm) : lastEstimate_, size_);
      // Only where a forearm goes on past the line (WristCutParams::minForearmMm). Whether a
      // view may show a forearm is noted on the way: where it is cut, and where it has no
      // wrist line (the hand seen end-on), which cannot tell.
      forearmSeen_ = config_.wristCut.minForearmMm <= 0;  // cut on every frame: not told
      const auto cutHere = [&](const ViewCues& v) -> std::optional<WristLine> {
        const auto line = wristLine(v.view, segs, config_.wristCut);
        const double need = config_.wristCut.minForearmMm;
        if (line && need > 0 && skinRunBeyondMm(v, *line, kForearmHalfWidthMm) < need) return std::nullopt;
        forearmSeen_ = true;
        return line;
      };
      for (int v = 0; v < 2; ++v)
        if (const auto line = cutHere(*judged[v])) {
          cut_[v] = cutAtWrist(*judged[v], *line);
          judged[v] = &cut_[v];
          if (line->neutralPx > 0) {
            banded_[v] = thinNeutralBand(cut_[v], *line);
            rated[v] = &banded_[v];
          } else {
            rated[v] = &cut_[v];
          }
        }
      timings_.cuesMs += clock.lap();  // the cut is part of the cue images
    }
    // The fingers are drawn together (the paper's draw) while a size is being fitted, where a
    // finger's weight tells more of the size than of that finger, and until the images have
    // been fitted well for a while, since a pose still settling after the hand was found is
    // not near enough for the weight to be a product over the fingers. (Fitted, not valid: the
    // depth and size checks withhold frames, they do not steer the filter.) Thumbs are
    // redrawn over their range neither while a size is being fitted nor before as many frames
    // have been fitted well since the hand was found: a pose still settling needs every
    // particle. (Not frames in a row: a thumb in the wrong place makes poor fits.)
    const bool sizing = fitting_ && !sizeSettled_;
    const bool drawWhole = sizing || fitRun_ < config_.filter.perFingerAfterFitted;
    thumbJumps_ = !sizing && fittedSinceFound_ >= config_.filter.perFingerAfterFitted;
    predict();
    if (seenPalm) proposePalmPose(*seenPalm);
    timings_.diffuseMs += clock.lap();
    const PartitionedResampler& resampler = drawWhole ? jointResampler_ : resampler_;
    const auto step = [&] {
      lastEstimate_ = iterate(*rated[0], *rated[1], 1.0, 1.0, config_.filter.secondViewShare, resampler);
    };
    for (int k = 0; k < config_.filter.iterationsPerFrame; ++k) step();
    // One more while a size is fitted, where this frame's best fit fell behind the recent
    // frames'.
    const double drop = sizing ? config_.size.fittingExtraIterationDrop : 0.0;
    if (drop > 0 && recentMix_ >= 0 && lastQuality_.bestMix < recentMix_ - drop) {
      step();
      ++timings_.extraIterations;
    }
    recentMix_ = recentMix_ < 0 ? lastQuality_.bestMix
                                : (1.0 - kRecentMixWeight) * recentMix_ + kRecentMixWeight * lastQuality_.bestMix;
    if (!shapeSettled_) {
      LapClock shapeClock;
      fitShape(*rated[0], *rated[1]);
      timings_.shapeMs += shapeClock.lap();
    }
    previousEstimate_ = before;
    hasMotion_ = true;
  }
  r.estimate = lastEstimate_;
  r.quality = lastQuality_;
  judge(*judged[0], *judged[1], r);
  lastValid_ = r.valid;
  if (r.valid) lastValidFrame_ = frame_;
  return r;
}

}  // namespace handtrack
