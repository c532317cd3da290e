// The tracker's fit of the user's hand (issue 11): the size particles carry while it is fitted
// and how it settles, the shape probes, and the size check's sample of each frame.
#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "handtrack/filter/tracker.hpp"

namespace handtrack {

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

namespace {

// The shape's factors, in the order the fit takes them.
constexpr std::array<double HandShape::*, kShapeFactors> kFactor = {
    &HandShape::fingerLength, &HandShape::palmWidth, &HandShape::palmLength, &HandShape::thumbLength};

}  // namespace

void Tracker::fitShape(const ViewCues& left, const ViewCues& right) {
  const ShapeFitParams& p = config_.shape;
  // A frame the estimate does not explain says nothing of the shape, nor one of a pose still
  // settling: moved from there, a shape followed a wrong pose (perf/RESULTS.md). Nor one
  // after a withheld frame: a model of another size is the size fit's to mend, and grown in
  // its proportions past a bare forearm's wrist it was called valid 20 mm off.
  if (!lastValid_ || lastQuality_.bestMix < config_.init.lossQuality ||
      fitRun_ < config_.filter.perFingerAfterFitted)
    return;
  // Each shape gets its own search for the pose from the frame's estimate: rated at the
  // particles of the current shape, another shape lacks the pose that would fit it (a longer
  // finger bent to the same image), and the fit only ever shrank the hand (perf/RESULTS.md).
  const auto evidence = [&](const HandShape& s) {
    shapeRater_.setModel(fileModel_.withShape(s));
    return config_.rating.lambda * static_cast<double>(searchPose(p.rounds, shapeRater_, left, right).mix);
  };
  // Every factor probed a step up and down (the thumb's only where it is tracked); the one
  // whose probes have gained most surely moves, one a frame, so that two factors that trade
  // against each other (a palm's length and its fingers') do not both.
  const int factors = model_.tracksThumb() ? kShapeFactors : kShapeFactors - 1;
  const double here = evidence(shape_);
  int moveFactor = -1;
  HandShape moveTo = shape_;
  double moveConfidence = p.margin;
  for (int f = 0; f < factors; ++f) {
    double HandShape::*factor = kFactor[static_cast<size_t>(f)];
    ProbeGains& g = shapeGains_[static_cast<size_t>(f)];
    HandShape probe[2] = {shape_, shape_};
    probe[0].*factor = std::min(p.hi, shape_.*factor * (1.0 + p.step));
    probe[1].*factor = std::max(p.lo, shape_.*factor * (1.0 - p.step));
    for (int d = 0; d < 2; ++d) {
      if (probe[d].*factor == shape_.*factor) continue;  // at its bound
      g.add(d, evidence(probe[d]) - here);
      if (g.confidence(d) > moveConfidence) {
        moveConfidence = g.confidence(d);
        moveFactor = f;
        moveTo = probe[d];
      }
    }
  }
  if (moveFactor >= 0) {
    shapeGains_[static_cast<size_t>(moveFactor)] = ProbeGains{};
    setShape(moveTo);
  }
  if (++shapeFrames_ < p.frames) return;
  // Frozen where each factor's evidence peaks between its probes.
  HandShape last = shape_;
  for (int f = 0; f < factors; ++f) {
    double HandShape::*factor = kFactor[static_cast<size_t>(f)];
    last.*factor = std::clamp(shape_.*factor * (1.0 + p.step * shapeGains_[static_cast<size_t>(f)].peak()), p.lo, p.hi);
  }
  if (!(last == shape_)) setShape(last);
  shapeSettled_ = true;
}

void Tracker::refitShapeAfterLoss() {
  const bool fittedHere = config_.shape.fit && !fileModel_.geometry().shapeFitted;
  if (!fittedHere || !shapeSettled_ || lastValidFrame_ < 0 ||
      frame_ - lastValidFrame_ <= kShapeRefitAfterLostFrames)
    return;
  shapeSettled_ = false;
  shapeFrames_ = 0;
  shapeGains_ = {};
}

void Tracker::setShape(const HandShape& shape) {
  shape_ = shape;
  model_ = fileModel_.withShape(shape_);
  backend_.setModel(model_);
  checker_.setModel(model_);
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
