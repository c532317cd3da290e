// Scoring a tracking output against ground truth: frames paired by number, each frame's
// errors, and the report they make (evaluation.hpp).
#include "eval_detail.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <map>

#include "handtrack/common/errors.hpp"

namespace handtrack {
namespace eval_detail {
namespace {

std::vector<const FrameRecord*> sortedByFrame(const std::vector<FrameRecord>& records,
                                              const std::string& what) {
  std::vector<const FrameRecord*> out;
  out.reserve(records.size());
  for (const auto& r : records) out.push_back(&r);
  std::stable_sort(out.begin(), out.end(),
                   [](const FrameRecord* a, const FrameRecord* b) { return a->frame < b->frame; });
  for (size_t i = 1; i < out.size(); ++i)
    if (out[i]->frame == out[i - 1]->frame)
      throw Error(what + ": frame " + std::to_string(out[i]->frame) + " appears more than once");
  return out;
}

void checkOptions(const EvalOptions& o) {
  if (o.convergeHoldFrames < 1) throw Error("evaluation: convergeHoldFrames must be >= 1");
  if (!(o.convergeThresholdRad2 >= 0))
    throw Error("evaluation: convergeThresholdRad2 must be >= 0");
  if (o.pckThresholdsMm.empty()) throw Error("evaluation: no PCK thresholds");
  for (size_t i = 1; i < o.pckThresholdsMm.size(); ++i)
    if (!(o.pckThresholdsMm[i] > o.pckThresholdsMm[i - 1]))
      throw Error("evaluation: PCK thresholds must be strictly ascending");
}

Eigen::Matrix3d rotationFromVector(const Eigen::Vector3d& r) {
  const double angle = r.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
}

double orientationError(const HandState& est, const HandState& truth) {
  const Eigen::Matrix3d d = rotationFromVector(est.segment<3>(kRx)).transpose() *
                            rotationFromVector(truth.segment<3>(kRx));
  return Eigen::AngleAxisd(d).angle();  // via a quaternion: accurate near zero
}

double mcpMse(const HandState& est, const HandState& truth) {
  double sum = 0;
  for (int f = 0; f < kNumFingers; ++f) {
    const double d = est[flexIndex(f)] - truth[flexIndex(f)];
    sum += d * d;
  }
  return sum / kNumFingers;
}

FrameError frameError(const FramePair& p) {
  FrameError f;
  f.frame = p.truth->frame;
  f.phase = p.truth->phase;
  f.present = p.estimate != nullptr;
  f.handInView = p.truth->valid;
  f.saidValid = f.present && p.estimate->valid;
  f.evaluated = f.saidValid && f.handInView;
  f.writtenKeypointMeanMm = kNaN;
  if (f.present && f.handInView) {
    double sum = 0;
    for (double v : keypointErrors(p.estimate->keypoints, p.truth->keypoints)) sum += v;
    f.writtenKeypointMeanMm = sum / kNumKeypoints;
  }
  if (!f.evaluated) {
    f.mcpMseRad2 = f.wristMm = f.orientationRad = f.keypointMeanMm = kNaN;
    return f;
  }
  const HandState& e = p.estimate->state;
  const HandState& t = p.truth->state;
  if (p.estimate->hasState && p.truth->hasState) {
    f.mcpMseRad2 = mcpMse(e, t);
    f.wristMm = (e.segment<3>(kTx) - t.segment<3>(kTx)).norm();
    f.orientationRad = orientationError(e, t);
  } else {  // keypoint-only truth (real data): no state to compare
    f.mcpMseRad2 = f.wristMm = f.orientationRad = kNaN;
  }
  const auto kp = keypointErrors(p.estimate->keypoints, p.truth->keypoints);
  double sum = 0;
  for (double v : kp) sum += v;
  f.keypointMeanMm = sum / kNumKeypoints;
  return f;
}

}  // namespace

std::vector<FramePair> pairFrames(const std::vector<FrameRecord>& truth,
                                  const std::vector<FrameRecord>& estimate) {
  const auto sortedTruth = sortedByFrame(truth, "ground truth");
  std::map<int, const FrameRecord*> byFrame;
  for (const FrameRecord* e : sortedByFrame(estimate, "estimate")) byFrame[e->frame] = e;
  std::vector<FramePair> pairs;
  pairs.reserve(sortedTruth.size());
  for (const FrameRecord* t : sortedTruth) {
    auto it = byFrame.find(t->frame);
    pairs.push_back({t, it == byFrame.end() ? nullptr : it->second});
    if (it != byFrame.end()) byFrame.erase(it);
  }
  if (!byFrame.empty())
    throw Error("estimate: frame " + std::to_string(byFrame.begin()->first) +
                " has no ground-truth frame (" + std::to_string(byFrame.size()) +
                " such frames)");
  return pairs;
}

std::array<double, kNumKeypoints> keypointErrors(const Keypoints& est, const Keypoints& truth) {
  std::array<double, kNumKeypoints> e{};
  for (size_t k = 0; k < e.size(); ++k) e[k] = (est[k] - truth[k]).norm();
  return e;
}

}  // namespace eval_detail

using namespace eval_detail;

EvalReport evaluate(const std::vector<FrameRecord>& truth,
                    const std::vector<FrameRecord>& estimate, const EvalOptions& options) {
  checkOptions(options);
  const auto pairs = pairFrames(truth, estimate);
  EvalReport r;
  r.options = options;
  r.truthFrames = static_cast<int>(truth.size());
  r.estimateFrames = static_cast<int>(estimate.size());
  for (const FramePair& p : pairs) {
    r.frames.push_back(frameError(p));
    if (!r.frames.back().present) ++r.missingFrames;
    else if (!r.frames.back().saidValid) ++r.invalidFrames;
    else if (r.frames.back().evaluated) ++r.evaluatedFrames;
  }
  stateStats(pairs, r);
  frameStats(r);
  r.keypoints = keypointStats(pairs, options.pckThresholdsMm);
  r.validity = validityStats(r.frames);
  r.convergence = convergenceEvents(pairs, r.frames, options);
  r.table = convergenceTable(r.convergence);
  return r;
}

}  // namespace handtrack
