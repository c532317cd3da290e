// The tracker's fit of the user's hand (issue 11): the size particles carry while it is fitted
// and how it settles, the shape probes, and the size check's sample of each frame.
#include <algorithm>
#include <cmath>
#include <random>

#include "handtrack/filter/tracker.hpp"

namespace handtrack {
namespace {

// Share of a shape probe's gain kept from one probe of its factor to the next
// (ShapeFitParams::margin): a gain of m/(1 - 0.75) = 4m repeated moves the factor.
constexpr double kShapeGainMemory = 0.75;

}  // namespace

std::vector<double> initialSizes(size_t n, double size, double lo, double hi,
                                 const SizeParams& p, std::mt19937_64& rng) {
  std::vector<double> sizes(n, size);
  // A fit the size check began to grow the model: every size above it alike. A spread about
  // the model's size put half the particles at it (the bound) and most of the rest within a
  // spread, and the fit found a hand 15 % larger at 1.065, then grew it for 50 frames with
  // its poses 30-48 mm off. Not to shrink it: a right-sized model on a poorly fitted stretch
  // looks larger than the hand, and drawn evenly such a fit settled at 0.91, not 0.99
  // (perf/RESULTS.md).
  const bool grow = lo > p.lo;
  std::uniform_real_distribution<double> u(lo, hi);
  std::normal_distribution<double> g(0.0, p.initialSpread);
  for (size_t i = 1; i < n; ++i) sizes[i] = grow ? u(rng) : std::clamp(size * (1.0 + g(rng)), lo, hi);
  return sizes;
}

void Tracker::fitShape(const ViewCues& left, const ViewCues& right) {
  const ShapeFitParams& p = config_.shape;
  // A frame the estimate does not explain says nothing of the shape.
  if (probeStates_.empty() || lastQuality_.bestMix < config_.init.lossQuality) return;
  const std::vector<const ViewCues*> views = {&left, &right};
  const double lambda = config_.rating.lambda;
  const auto evidence = [&](const HandShape& s) {
    shapeRater_.setModel(fileModel_.withShape(s.fingerLength, s.palmWidth));
    shapeRater_.rate(probeStates_, views, probeRatings_, probeSizes_);
    probeTrial_.resize(probeRatings_.size());
    for (size_t i = 0; i < probeRatings_.size(); ++i) probeTrial_[i] = probeRatings_[i].mix;
    return shapeEvidence(probeTrial_, lambda);
  };
  // The factors take turns, one a frame.
  double HandShape::*factor = shapeFrames_ % 2 == 0 ? &HandShape::fingerLength : &HandShape::palmWidth;
  HandShape up = shape_, down = shape_;
  up.*factor = std::min(p.hi, shape_.*factor * (1.0 + p.step));
  down.*factor = std::max(p.lo, shape_.*factor * (1.0 - p.step));
  // The probes' own rating is the current shape's (every backend's sums are the same).
  const double here = shapeEvidence(probeMixes_, lambda);
  const double eu = up.*factor != shape_.*factor ? evidence(up) : -INFINITY;
  const double ed = down.*factor != shape_.*factor ? evidence(down) : -INFINITY;
  // Each probe's gain over the current shape, remembered over the factor's last few probes:
  // one frame's gain is within the noise of the particles drawn (perf/RESULTS.md).
  const int f = shapeFrames_ % 2;
  upGain_[f] = kShapeGainMemory * upGain_[f] + (std::isfinite(eu) ? eu - here : -p.margin);
  downGain_[f] = kShapeGainMemory * downGain_[f] + (std::isfinite(ed) ? ed - here : -p.margin);
  if (std::max(upGain_[f], downGain_[f]) > p.margin) {
    shape_ = upGain_[f] > downGain_[f] ? up : down;
    upGain_[f] = downGain_[f] = 0.0;
    model_ = fileModel_.withShape(shape_.fingerLength, shape_.palmWidth);
    backend_.setModel(model_);
    checker_.setModel(model_);
  }
  if (++shapeFrames_ >= p.frames) shapeSettled_ = true;
}

void Tracker::diffuseSizes(double sigmaScale) {
  if (set_.sizes.empty() || sizeSettled_) return;
  std::normal_distribution<double> g(0.0, config_.size.sigma * sigmaScale);
  for (size_t i = 0; i < set_.size(); ++i) {
    if (explore_[i] != Explore::kAll && explore_[i] != Explore::kPose) continue;  // sets 2, 3 hold the mean size
    set_.sizes[i] = std::clamp(set_.sizes[i] * (1.0 + g(rng_)), sizeLo_, sizeHi_);
  }
}

void Tracker::settleSize(bool valid) {
  if (!fitting_ || sizeSettled_ || config_.size.settleFrames <= 0 || !valid) return;
  // The mean over the second half of the valid frames: the first ones still move the size.
  const int frames = config_.size.settleFrames;
  ++settleCount_;
  if (2 * settleCount_ > frames) settleSum_ += size_;
  if (settleCount_ < frames) return;
  size_ = settleSum_ / (frames - frames / 2);  // the counts c with 2 c > frames
  sizeSettled_ = true;
  set_.sizes.assign(set_.size(), size_);
}

void Tracker::sampleSize(const ViewCues& left, const ViewCues& right, TrackResult& r) {
  const SizeCheckParams& p = config_.init.sizeCheck;
  if (p.frames <= 0 || std::isnan(r.quality.depthGapMm)) return;
  // Rated on the host: two poses are not worth a device launch (on PoCL one costs more than
  // the two rated here), and every backend's sums are the reference's.
  const Segments at = model_.segments(r.estimate, size_);
  const Segments larger = model_.segments(r.estimate, size_ * kShellGrowth);
  std::vector<CueSums> atSize, grown;
  for (const ViewCues* v : {&left, &right}) {
    atSize.push_back(checker_.rateView(at, *v, checkBuffer_));
    grown.push_back(checker_.rateView(larger, *v, checkBuffer_));
  }
  const bool depthHeld = config_.rating.weightDepth > 0.f && (!left.depth.empty() || !right.depth.empty());
  const SizeSample s = sizeSample(atSize, grown, r.quality.depthGapMm, depthHeld, config_.rating.zbuffer.rowStep);
  r.quality.onSkin = s.onSkin;
  r.quality.skinBeyond = s.skinBeyond;
  sizeSamples_.push_back(s);
  const size_t keep = static_cast<size_t>(p.frames);
  if (sizeSamples_.size() > keep) sizeSamples_.erase(sizeSamples_.begin(), sizeSamples_.end() - static_cast<std::ptrdiff_t>(keep));
}

}  // namespace handtrack
