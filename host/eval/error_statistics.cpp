// The statistics of the evaluation: per-keypoint errors with PCK, per-DOF state errors,
// per-frame pose errors and "valid" as a detector.
#include "eval_detail.hpp"

#include <algorithm>

namespace handtrack {
namespace eval_detail {
namespace {

// Frames from each return of the hand (an in-view frame after absent ones) to the first
// valid estimate under `rightMm`.
std::vector<int> refindFrames(const std::vector<FrameError>& frames, double rightMm) {
  std::vector<int> out;
  for (size_t i = 1; i < frames.size(); ++i) {
    if (frames[i - 1].handInView || !frames[i].handInView) continue;
    int found = -1;
    for (size_t j = i; j < frames.size() && frames[j].handInView; ++j)
      if (frames[j].evaluated && frames[j].keypointMeanMm < rightMm) {
        found = static_cast<int>(j - i);
        break;
      }
    out.push_back(found);
  }
  return out;
}

ErrorStats statsOf(std::vector<double> v) {
  ErrorStats s;
  s.count = static_cast<int>(v.size());
  if (v.empty()) {
    s.mean = s.median = s.rms = s.max = kNaN;
    return s;
  }
  double sum = 0, sumSq = 0, mx = v.front();
  for (double x : v) {
    sum += x;
    sumSq += x * x;
    mx = std::max(mx, x);
  }
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  s.median = v[mid];
  if (v.size() % 2 == 0)  // even count: average the two middle values
    s.median = 0.5 * (s.median + *std::max_element(v.begin(), v.begin() +
                                                             static_cast<std::ptrdiff_t>(mid)));
  const double n = static_cast<double>(v.size());
  s.mean = sum / n;
  s.rms = std::sqrt(sumSq / n);
  s.max = mx;
  return s;
}

PckCurve pckOf(std::vector<double> errors, const std::vector<double>& thresholds) {
  PckCurve c;
  c.thresholdsMm = thresholds;
  std::sort(errors.begin(), errors.end());
  for (double t : thresholds) {
    const auto hit = std::upper_bound(errors.begin(), errors.end(), t + kPckSlackMm);
    c.fraction.push_back(errors.empty() ? kNaN
                                        : static_cast<double>(hit - errors.begin()) /
                                              static_cast<double>(errors.size()));
  }
  if (thresholds.size() == 1) {
    c.auc = c.fraction.front();
    return c;
  }
  double area = 0;
  for (size_t i = 1; i < thresholds.size(); ++i)
    area += 0.5 * (c.fraction[i] + c.fraction[i - 1]) * (thresholds[i] - thresholds[i - 1]);
  c.auc = area / (thresholds.back() - thresholds.front());
  return c;
}

}  // namespace

ValidityStats validityStats(const std::vector<FrameError>& frames) {
  ValidityStats v;
  v.refindFrames = refindFrames(frames, v.rightMm);
  for (const FrameError& f : frames) {
    if (f.present && !f.handInView) {
      ++v.absent;
      v.absentValid += f.saidValid ? 1 : 0;
    }
    if (!f.present || std::isnan(f.writtenKeypointMeanMm)) continue;
    ++v.frames;
    v.valid += f.evaluated ? 1 : 0;
    if (f.writtenKeypointMeanMm > v.wrongMm) {
      ++v.wrong;
      v.wrongValid += f.evaluated ? 1 : 0;
    } else if (f.writtenKeypointMeanMm < v.rightMm) {
      ++v.right;
      v.rightInvalid += f.evaluated ? 0 : 1;
    }
  }
  return v;
}

KeypointErrors keypointStats(const std::vector<FramePair>& pairs,
                             const std::vector<double>& thresholds) {
  std::vector<double> all, fingers, tips;
  std::array<std::vector<double>, 5> perFinger;
  for (const FramePair& p : pairs) {
    if (p.estimate == nullptr || !p.estimate->valid || !p.truth->valid) continue;
    const auto e = keypointErrors(p.estimate->keypoints, p.truth->keypoints);
    for (int k = 0; k < kNumKeypoints; ++k) {
      all.push_back(e[idx(k)]);
      if (k >= 5) fingers.push_back(e[idx(k)]);
      if (k >= 1) perFinger[idx((k - 1) / 4)].push_back(e[idx(k)]);
    }
    for (int k : kFingertips) tips.push_back(e[idx(k)]);
  }
  KeypointErrors out;
  out.pckAll = pckOf(all, thresholds);
  out.pckFingers = pckOf(fingers, thresholds);
  out.all = statsOf(std::move(all));
  out.fingers = statsOf(std::move(fingers));
  out.fingertips = statsOf(std::move(tips));
  for (size_t f = 0; f < perFinger.size(); ++f) out.perFinger[f] = statsOf(perFinger[f]);
  return out;
}

void stateStats(const std::vector<FramePair>& pairs, EvalReport& r) {
  std::array<double, kStateDim> sumSq{};
  int n = 0, nThumb = 0;  // the thumb's DOF count where both files hold them
  for (const FramePair& p : pairs) {
    if (p.estimate == nullptr || !p.estimate->valid || !p.truth->valid) continue;
    if (!p.estimate->hasState || !p.truth->hasState) continue;
    const HandState d = p.estimate->state - p.truth->state;
    const bool thumb = p.estimate->stateDim == kStateDim && p.truth->stateDim == kStateDim;
    for (int i = 0; i < (thumb ? kStateDim : kPaperStateDim); ++i) sumSq[idx(i)] += d[i] * d[i];
    ++n;
    nThumb += thumb;
  }
  for (size_t i = 0; i < sumSq.size(); ++i) {
    const int count = static_cast<int>(i) < kPaperStateDim ? n : nThumb;
    r.dofMse[i] = count > 0 ? sumSq[i] / count : kNaN;
    r.dofRmse[i] = std::sqrt(r.dofMse[i]);
  }
}

void frameStats(EvalReport& r) {
  std::vector<double> wrist, orient, mcp;
  double holdSum = 0;
  r.holdMcpMseMax = kNaN;
  for (const FrameError& f : r.frames) {
    if (!f.evaluated || std::isnan(f.mcpMseRad2)) continue;  // no state: keypoints only
    wrist.push_back(f.wristMm);
    orient.push_back(f.orientationRad);
    mcp.push_back(f.mcpMseRad2);
    if (f.phase == "change") continue;
    ++r.holdFrames;
    holdSum += f.mcpMseRad2;
    if (!(f.mcpMseRad2 <= r.holdMcpMseMax)) {  // also true while the max is still NaN
      r.holdMcpMseMax = f.mcpMseRad2;
      r.holdMcpMseMaxFrame = f.frame;
    }
  }
  r.holdMcpMseMean = r.holdFrames > 0 ? holdSum / r.holdFrames : kNaN;
  r.wristMm = statsOf(std::move(wrist));
  r.orientationRad = statsOf(std::move(orient));
  r.orientationRmseRad = r.orientationRad.rms;
  r.orientationMseRad2 = r.orientationRad.rms * r.orientationRad.rms;
  r.mcpMseRad2 = statsOf(std::move(mcp));
}

}  // namespace eval_detail

}  // namespace handtrack
