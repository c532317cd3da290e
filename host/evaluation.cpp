#include "handtrack/evaluation.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "handtrack/errors.hpp"

namespace handtrack {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Errors equal to a PCK threshold count as correct; the slack keeps rounding in |a - b|
// (30.000000000000004 for a 30 mm offset) from turning that into a miss.
constexpr double kPckSlackMm = 1e-9;
constexpr std::array<int, 5> kFingertips = {4, 8, 12, 16, 20};
constexpr std::array<const char*, 5> kFingerNames = {"thumb", "index", "middle", "ring",
                                                     "little"};

// snprintf into a std::string (GCC 12 has no <format>).
template <typename... Args>
std::string format(const char* fmt, Args... args) {
  char buf[512];
  std::snprintf(buf, sizeof buf, fmt, args...);
  return buf;
}

// A number for the text report; "n/a" where a statistic has no data.
std::string num(double v, int decimals = 4) {
  return std::isfinite(v) ? format("%.*f", decimals, v) : std::string("n/a");
}

size_t idx(int i) { return static_cast<size_t>(i); }

// ---- pairing ----

struct FramePair {
  const FrameRecord* truth;
  const FrameRecord* estimate;  // null when the tracker wrote no line for this frame
};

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

void checkOptions(const EvalOptions& o) {
  if (o.convergeHoldFrames < 1) throw Error("evaluation: convergeHoldFrames must be >= 1");
  if (!(o.convergeThresholdRad2 >= 0))
    throw Error("evaluation: convergeThresholdRad2 must be >= 0");
  if (o.pckThresholdsMm.empty()) throw Error("evaluation: no PCK thresholds");
  for (size_t i = 1; i < o.pckThresholdsMm.size(); ++i)
    if (!(o.pckThresholdsMm[i] > o.pckThresholdsMm[i - 1]))
      throw Error("evaluation: PCK thresholds must be strictly ascending");
}

// ---- per-frame errors ----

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

std::array<double, kNumKeypoints> keypointErrors(const Keypoints& est, const Keypoints& truth) {
  std::array<double, kNumKeypoints> e{};
  for (size_t k = 0; k < e.size(); ++k) e[k] = (est[k] - truth[k]).norm();
  return e;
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

// ---- statistics ----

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

// ---- convergence after posture changes (Table I) ----

struct ChangeRun {
  size_t first, last;  // indices into the frames, inclusive
};

// Consecutive "change" frames with the same posture pair form one run.
std::vector<ChangeRun> changeRuns(const std::vector<FramePair>& pairs) {
  std::vector<ChangeRun> runs;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const FrameRecord& t = *pairs[i].truth;
    if (t.phase != "change") continue;
    const bool extends = !runs.empty() && runs.back().last + 1 == i &&
                         pairs[i - 1].truth->fromPosture == t.fromPosture &&
                         pairs[i - 1].truth->toPosture == t.toPosture;
    if (extends)
      runs.back().last = i;
    else
      runs.push_back({i, i});
  }
  return runs;
}

bool settled(const FrameError& f, double threshold) {
  return f.evaluated && f.mcpMseRad2 <= threshold;
}

// Frames from `begin` until the error stays settled for holdFrames frames, within [begin, end).
ConvergenceEvent convergeAfter(const std::vector<FrameError>& frames, size_t begin, size_t end,
                               const EvalOptions& o) {
  ConvergenceEvent ev;
  ev.holdLength = static_cast<int>(end - begin);
  ev.frames = ev.holdLength;
  const size_t need = idx(o.convergeHoldFrames);
  size_t streak = 0;
  for (size_t i = begin; i < end; ++i) {
    streak = settled(frames[i], o.convergeThresholdRad2) ? streak + 1 : 0;
    if (streak == need) {
      ev.frames = static_cast<int>(i + 1 - need - begin);
      ev.converged = true;
      break;
    }
  }
  return ev;
}

std::vector<ConvergenceEvent> convergenceEvents(const std::vector<FramePair>& pairs,
                                                const std::vector<FrameError>& frames,
                                                const EvalOptions& o) {
  const auto runs = changeRuns(pairs);
  std::vector<ConvergenceEvent> events;
  for (size_t r = 0; r < runs.size(); ++r) {
    const size_t begin = runs[r].last + 1;
    const size_t end = r + 1 < runs.size() ? runs[r + 1].first : frames.size();
    ConvergenceEvent ev = convergeAfter(frames, begin, end, o);
    const FrameRecord& t = *pairs[runs[r].first].truth;
    ev.fromPosture = t.fromPosture;
    ev.toPosture = t.toPosture;
    ev.firstChangeFrame = t.frame;
    ev.lastChangeFrame = pairs[runs[r].last].truth->frame;
    events.push_back(ev);
  }
  return events;
}

ConvergenceTable convergenceTable(const std::vector<ConvergenceEvent>& events) {
  ConvergenceTable table;
  for (const auto& e : events)
    if (e.fromPosture >= 1 && e.toPosture >= 1)
      table.numPostures = std::max({table.numPostures, e.fromPosture, e.toPosture});
  const size_t n = idx(table.numPostures);
  table.cells.assign(n * n, ConvergenceCell{});
  std::vector<double> sums(n * n, 0.0);
  for (const auto& e : events) {
    if (e.fromPosture < 1 || e.toPosture < 1 || e.fromPosture == e.toPosture) continue;
    const size_t c = idx(e.toPosture - 1) * n + idx(e.fromPosture - 1);
    ++table.cells[c].events;
    sums[c] += e.frames;
    table.cells[c].allConverged = table.cells[c].allConverged && e.converged;
  }
  double sumOfMeans = 0;
  for (size_t c = 0; c < table.cells.size(); ++c) {
    if (table.cells[c].events == 0) continue;
    table.cells[c].meanFrames = sums[c] / table.cells[c].events;
    sumOfMeans += table.cells[c].meanFrames;
    ++table.pairs;
  }
  // The paper's 4.65 is the mean of its 20 table entries, so average pairs, not events.
  table.averageFrames = table.pairs > 0 ? sumOfMeans / table.pairs : kNaN;
  return table;
}

// ---- text ----

std::string statsLine(const std::string& name, const ErrorStats& s) {
  return format("  %-16s %7d %10s %10s %10s %10s\n", name.c_str(), s.count,
                num(s.mean, 3).c_str(), num(s.median, 3).c_str(), num(s.rms, 3).c_str(),
                num(s.max, 3).c_str());
}

std::string pckText(const std::string& name, const PckCurve& c) {
  std::string out = "PCK, " + name + " (fraction of keypoints with error <= threshold):\n";
  for (size_t i = 0; i < c.thresholdsMm.size(); ++i) {
    out += format("  %5.1f mm: %s", c.thresholdsMm[i], num(c.fraction[i], 3).c_str());
    if (i % 6 == 5 || i + 1 == c.thresholdsMm.size()) out += "\n";
  }
  out += format("  AUC %.0f-%.0f mm: %s\n", c.thresholdsMm.front(), c.thresholdsMm.back(),
                num(c.auc, 4).c_str());
  return out;
}

std::string cellText(const ConvergenceCell& c) {
  if (c.events == 0) return ".";
  const bool whole = std::abs(c.meanFrames - std::round(c.meanFrames)) < 1e-9;
  std::string s = whole ? format("%.0f", c.meanFrames) : format("%.1f", c.meanFrames);
  return c.allConverged ? s : s + "*";
}

std::string stateText(const EvalReport& r) {
  std::string out = "state error per DOF             MSE         RMSE\n";
  for (int i = 0; i < kStateDim; ++i) {
    if (i >= kPaperStateDim && std::isnan(r.dofMse[idx(i)])) {
      out += "  (thumb DOF: not in both files, the thumb fixed in one of them)\n";
      break;
    }
    const char* unit = i < kRx ? "mm" : "rad";
    out += format("  %-12s %-4s %12s %12s\n", std::string(stateName(i)).c_str(), unit,
                  num(r.dofMse[idx(i)], 6).c_str(), num(r.dofRmse[idx(i)], 6).c_str());
  }
  return out;
}

std::string convergenceText(const EvalReport& r) {
  int converged = 0;
  for (const auto& e : r.convergence) converged += e.converged ? 1 : 0;
  std::string out = format(
      "frames to converge after each change (theta_MCP MSE <= %g rad^2 for %d frame(s)): "
      "%d changes, %d converged\n",
      r.options.convergeThresholdRad2, r.options.convergeHoldFrames,
      static_cast<int>(r.convergence.size()), converged);
  return out + formatConvergenceTable(r.table);
}

// ---- json ----

// Statistics without data are NaN; JSON has no NaN, so they become null in the object itself
// (not only when dumped), for callers that read the object.
void nullNonFinite(nlohmann::json& j) {
  if (j.is_number_float() && !std::isfinite(j.get<double>()))
    j = nullptr;
  else if (j.is_structured())
    for (auto& v : j) nullNonFinite(v);
}

nlohmann::json statsJson(const ErrorStats& s) {
  return {{"count", s.count}, {"mean", s.mean}, {"median", s.median}, {"rms", s.rms},
          {"max", s.max}};
}

nlohmann::json pckJson(const PckCurve& c) {
  return {{"thresholds_mm", c.thresholdsMm}, {"fraction", c.fraction}, {"auc", c.auc}};
}

nlohmann::json tableJson(const ConvergenceTable& t) {
  nlohmann::json rows = nlohmann::json::array(), conv = nlohmann::json::array();
  for (int to = 1; to <= t.numPostures; ++to) {
    nlohmann::json row = nlohmann::json::array(), convRow = nlohmann::json::array();
    for (int from = 1; from <= t.numPostures; ++from) {
      const ConvergenceCell& c = t.at(to, from);
      row.push_back(c.events > 0 ? nlohmann::json(c.meanFrames) : nlohmann::json());
      convRow.push_back(c.events > 0 ? nlohmann::json(c.allConverged) : nlohmann::json());
    }
    rows.push_back(row);
    conv.push_back(convRow);
  }
  return {{"num_postures", t.numPostures}, {"rows_to_columns_from", rows},
          {"all_converged", conv}, {"pairs", t.pairs}, {"average_frames", t.averageFrames}};
}

nlohmann::json eventJson(const ConvergenceEvent& e) {
  return {{"from", e.fromPosture},           {"to", e.toPosture},
          {"first_change_frame", e.firstChangeFrame},
          {"last_change_frame", e.lastChangeFrame},
          {"hold_length", e.holdLength},     {"frames", e.frames},
          {"converged", e.converged}};
}

nlohmann::json frameJson(const FrameError& f) {
  return {{"frame", f.frame},
          {"phase", f.phase},
          {"present", f.present},
          {"hand_in_view", f.handInView},
          {"said_valid", f.saidValid},
          {"evaluated", f.evaluated},
          {"mcp_mse_rad2", f.mcpMseRad2},
          {"wrist_mm", f.wristMm},
          {"orientation_rad", f.orientationRad},
          {"keypoint_mean_mm", f.keypointMeanMm},
          {"written_keypoint_mean_mm", f.writtenKeypointMeanMm}};
}

// ---- plotting ----

struct Range {
  double lo, hi;
};

Range dataRange(const std::vector<PlotSeries>& series, bool xAxis) {
  Range r{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (const auto& s : series)
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      const double v = xAxis ? s.x[i] : s.y[i];
      r.lo = std::min(r.lo, v);
      r.hi = std::max(r.hi, v);
    }
  if (r.lo > r.hi) return {0, 1};
  if (r.hi - r.lo < 1e-12) {  // a flat curve still needs a span to draw on
    const double pad = std::abs(r.lo) > 0 ? 0.1 * std::abs(r.lo) : 1.0;
    return {r.lo - pad, r.hi + pad};
  }
  if (!xAxis) {
    const double pad = 0.05 * (r.hi - r.lo);
    return {r.lo - pad, r.hi + pad};
  }
  return r;
}

// A 1, 2 or 5 times a power of ten, giving about `target` ticks over the span.
double niceStep(double span, int target) {
  const double raw = span / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double n = raw / mag;
  return (n < 1.5 ? 1.0 : n < 3.5 ? 2.0 : n < 7.5 ? 5.0 : 10.0) * mag;
}

std::vector<double> ticksOf(const Range& r, double step) {
  std::vector<double> t;
  for (double v = std::ceil(r.lo / step) * step; v <= r.hi + 1e-9 * step; v += step)
    t.push_back(std::abs(v) < 1e-9 * step ? 0.0 : v);  // no "-0.00"
  return t;
}

std::string tickLabel(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
  return format("%.*f", decimals, v);
}

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kFontScale = 0.4;
const cv::Scalar kBlack(0, 0, 0), kGrid(225, 225, 225), kShade(240, 232, 222),
    kWhite(255, 255, 255);

void putCentred(cv::Mat& img, const std::string& text, cv::Point centreBottom, double scale) {
  int base = 0;
  const cv::Size sz = cv::getTextSize(text, kFont, scale, 1, &base);
  cv::putText(img, text, {centreBottom.x - sz.width / 2, centreBottom.y}, kFont, scale, kBlack,
              1, cv::LINE_AA);
}

struct Mapper {
  cv::Rect plot;
  Range x, y;
  cv::Point operator()(double vx, double vy) const {
    return {plot.x + cvRound((vx - x.lo) / (x.hi - x.lo) * plot.width),
            plot.y + plot.height - cvRound((vy - y.lo) / (y.hi - y.lo) * plot.height)};
  }
};

void drawAxes(cv::Mat& img, const Mapper& m, const PlotAxes& axes) {
  for (const auto& [a, b] : axes.shadedX) {
    const double lo = std::max(a, m.x.lo), hi = std::min(b, m.x.hi);
    if (lo < hi) cv::rectangle(img, cv::Rect(m(lo, m.y.hi), m(hi, m.y.lo)), kShade, cv::FILLED);
  }
  const double xs = niceStep(m.x.hi - m.x.lo, 8), ys = niceStep(m.y.hi - m.y.lo, 5);
  for (double v : ticksOf(m.x, xs)) {
    const cv::Point p = m(v, m.y.lo);
    cv::line(img, {p.x, m.plot.y}, p, kGrid);
    cv::line(img, p, {p.x, p.y + 4}, kBlack);
    putCentred(img, tickLabel(v, xs), {p.x, p.y + 17}, kFontScale);
  }
  for (double v : ticksOf(m.y, ys)) {
    const cv::Point p = m(m.x.lo, v);
    cv::line(img, p, {m.plot.x + m.plot.width, p.y}, kGrid);
    cv::line(img, {p.x - 4, p.y}, p, kBlack);
    int base = 0;
    const std::string label = tickLabel(v, ys);
    const cv::Size sz = cv::getTextSize(label, kFont, kFontScale, 1, &base);
    cv::putText(img, label, {p.x - 7 - sz.width, p.y + sz.height / 2}, kFont, kFontScale,
                kBlack, 1, cv::LINE_AA);
  }
  cv::rectangle(img, m.plot, kBlack);
}

void drawCurve(cv::Mat& img, const Mapper& m, const PlotSeries& s) {
  const size_t n = std::min(s.x.size(), s.y.size());
  for (size_t i = 1; i < n; ++i) {
    const bool ok = std::isfinite(s.x[i - 1]) && std::isfinite(s.y[i - 1]) &&
                    std::isfinite(s.x[i]) && std::isfinite(s.y[i]);
    if (ok) cv::line(img, m(s.x[i - 1], s.y[i - 1]), m(s.x[i], s.y[i]), s.colour, 1, cv::LINE_AA);
  }
  if (n == 1 && std::isfinite(s.x[0]) && std::isfinite(s.y[0]))
    cv::circle(img, m(s.x[0], s.y[0]), 2, s.colour, cv::FILLED);
}

void drawLegend(cv::Mat& img, const cv::Rect& plot, const std::vector<PlotSeries>& series) {
  int width = 0, base = 0;
  for (const auto& s : series)
    width = std::max(width, cv::getTextSize(s.label, kFont, kFontScale, 1, &base).width);
  const cv::Rect box(plot.x + plot.width - width - 42, plot.y + 6, width + 36,
                     static_cast<int>(series.size()) * 16 + 6);
  cv::rectangle(img, box, kWhite, cv::FILLED);
  cv::rectangle(img, box, kBlack);
  for (size_t i = 0; i < series.size(); ++i) {
    const int y = box.y + 13 + 16 * static_cast<int>(i);
    cv::line(img, {box.x + 6, y - 4}, {box.x + 26, y - 4}, series[i].colour, 2, cv::LINE_AA);
    cv::putText(img, series[i].label, {box.x + 31, y}, kFont, kFontScale, kBlack, 1, cv::LINE_AA);
  }
}

const cv::Scalar kTruthColour(200, 110, 0), kEstimateColour(0, 0, 220),
    kThirdColour(0, 150, 0), kThresholdColour(150, 150, 150);

void writePng(const std::string& path, const cv::Mat& img) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception& e) {
    throw Error(path + ": cannot write plot: " + e.what());
  }
  if (!ok) throw Error(path + ": cannot write plot");
}

std::vector<std::pair<double, double>> changeIntervals(const EvalReport& r) {
  std::vector<std::pair<double, double>> out;
  for (const auto& e : r.convergence)
    out.emplace_back(e.firstChangeFrame - 0.5, e.lastChangeFrame + 0.5);
  return out;
}

// Truth and estimate of one DOF over the truth frames; missing or lost frames break the curve.
std::vector<PlotSeries> dofSeries(const std::vector<FramePair>& pairs, int dof) {
  PlotSeries truth{"truth", {}, {}, kTruthColour}, est{"estimate", {}, {}, kEstimateColour};
  for (const FramePair& p : pairs) {
    const double x = p.truth->frame;
    truth.x.push_back(x);
    truth.y.push_back(p.truth->state[dof]);
    est.x.push_back(x);
    est.y.push_back(p.estimate != nullptr && p.estimate->valid ? p.estimate->state[dof] : kNaN);
  }
  return {truth, est};
}

PlotSeries frameSeries(const EvalReport& r, const std::string& label, cv::Scalar colour,
                       double FrameError::*value) {
  PlotSeries s{label, {}, {}, colour};
  for (const FrameError& f : r.frames) {
    s.x.push_back(f.frame);
    s.y.push_back(f.*value);
  }
  return s;
}

cv::Mat errorPlot(const EvalReport& r) {
  const int w = 1000, h = 300;
  cv::Mat img(3 * h, w, CV_8UC3, kWhite);
  const auto shade = changeIntervals(r);
  PlotSeries mcp = frameSeries(r, "mean sq. theta_MCP error", kEstimateColour,
                               &FrameError::mcpMseRad2);
  PlotSeries thr{"converge threshold", mcp.x, std::vector<double>(mcp.x.size(),
                                                                  r.options.convergeThresholdRad2),
                 kThresholdColour};
  drawSeries(img, {0, 0, w, h}, {mcp, thr},
             {"Mean squared theta_MCP error (4 fingers)", "frame", "rad^2", shade});
  drawSeries(img, {0, h, w, h},
             {frameSeries(r, "wrist position error", kTruthColour, &FrameError::wristMm)},
             {"Wrist position error", "frame", "mm", shade});
  drawSeries(img, {0, 2 * h, w, h},
             {frameSeries(r, "orientation error", kThirdColour, &FrameError::orientationRad)},
             {"Orientation error (angle of R_est^T R_true)", "frame", "rad", shade});
  return img;
}

}  // namespace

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

std::string formatConvergenceTable(const ConvergenceTable& t) {
  if (t.numPostures == 0) return "(no posture changes)\n";
  std::string out = "rows: to posture, columns: from posture (paper's Table I)\n";
  out += format("%8s", "to\\from");
  for (int from = 1; from <= t.numPostures; ++from) out += format("%7d", from);
  out += "\n";
  for (int to = 1; to <= t.numPostures; ++to) {
    out += format("%8d", to);
    for (int from = 1; from <= t.numPostures; ++from)
      out += format("%7s", from == to ? "-" : cellText(t.at(to, from)).c_str());
    out += "\n";
  }
  out += format("average over %d pairs: %s frames\n", t.pairs, num(t.averageFrames, 2).c_str());
  out += "(* = did not converge within the following hold; its length is counted)\n";
  return out;
}

std::string formatReport(const EvalReport& r) {
  std::string out = "handtrack evaluation\n";
  out += format("frames: truth %d, estimate %d, missing %d, invalid (hand lost) %d, "
                "evaluated %d\n\n",
                r.truthFrames, r.estimateFrames, r.missingFrames, r.invalidFrames,
                r.evaluatedFrames);
  out += stateText(r);
  out += format("orientation as a whole (angle of R_est^T R_true): MSE %s rad^2, RMSE %s rad, "
                "mean %s, median %s, max %s rad\n",
                num(r.orientationMseRad2, 6).c_str(), num(r.orientationRmseRad).c_str(),
                num(r.orientationRad.mean).c_str(), num(r.orientationRad.median).c_str(),
                num(r.orientationRad.max).c_str());
  out += format("wrist position error: mean %s, median %s, RMSE %s, max %s mm\n",
                num(r.wristMm.mean, 2).c_str(), num(r.wristMm.median, 2).c_str(),
                num(r.wristMm.rms, 2).c_str(), num(r.wristMm.max, 2).c_str());
  out += format("mean squared theta_MCP error per frame: mean %s, max %s rad^2\n",
                num(r.mcpMseRad2.mean, 5).c_str(), num(r.mcpMseRad2.max, 5).c_str());
  out += format("  outside changes (%d frames): mean %s, max %s rad^2 at frame %d\n\n",
                r.holdFrames, num(r.holdMcpMseMean, 5).c_str(), num(r.holdMcpMseMax, 5).c_str(),
                r.holdMcpMseMaxFrame);
  out += "keypoint end-point error (mm):\n";
  out += format("  %-16s %7s %10s %10s %10s %10s\n", "", "count", "mean", "median", "RMSE", "max");
  const KeypointErrors& k = r.keypoints;
  out += statsLine("all (0-20)", k.all);
  out += statsLine("fingers (5-20)", k.fingers);
  out += statsLine("fingertips", k.fingertips);
  for (size_t f = 0; f < k.perFinger.size(); ++f) out += statsLine(kFingerNames[f], k.perFinger[f]);
  // Appended piecewise: GCC 12 warns falsely (-Wrestrict) on "\n" + std::string.
  out += '\n';
  out += pckText("all 21 keypoints", k.pckAll);
  out += pckText("keypoints 5-20", k.pckFingers);
  const ValidityStats& v = r.validity;
  out += format("\nvalid as a detector (mean keypoint error of the pose written, valid or not):\n"
                "  over %s mm: %d frames, %d of them valid (%s %% of them, %s %% of all %d frames)\n"
                "  under %s mm: %d frames, %d of them invalid (%s %%)\n",
                num(v.wrongMm, 0).c_str(), v.wrong, v.wrongValid,
                num(v.wrong ? 100.0 * v.wrongValid / v.wrong : 0.0, 1).c_str(),
                num(v.frames ? 100.0 * v.wrongValid / v.frames : 0.0, 1).c_str(), v.frames,
                num(v.rightMm, 0).c_str(), v.right, v.rightInvalid,
                num(v.right ? 100.0 * v.rightInvalid / v.right : 0.0, 1).c_str());
  if (v.absent > 0) {
    out += format("  hand out of view: %d frames, %d of them valid\n", v.absent, v.absentValid);
    std::string found;
    for (int n : v.refindFrames) found += (found.empty() ? "" : ", ") + (n < 0 ? std::string("never") : std::to_string(n));
    out += "  frames to find it again after each return (under " + num(v.rightMm, 0) + " mm): " +
           (found.empty() ? std::string("(it did not return)") : found) + "\n";
  }
  if (!r.convergence.empty()) {
    out += '\n';
    out += convergenceText(r);
  }
  return out;
}

nlohmann::json reportToJson(const EvalReport& r) {
  nlohmann::json state = nlohmann::json::object();
  for (int i = 0; i < kStateDim; ++i)
    state[std::string(stateName(i))] = {{"mse", r.dofMse[idx(i)]}, {"rmse", r.dofRmse[idx(i)]}};
  nlohmann::json fingers = nlohmann::json::object();
  for (size_t f = 0; f < r.keypoints.perFinger.size(); ++f)
    fingers[kFingerNames[f]] = statsJson(r.keypoints.perFinger[f]);
  nlohmann::json events = nlohmann::json::array(), frames = nlohmann::json::array();
  for (const auto& e : r.convergence) events.push_back(eventJson(e));
  for (const auto& f : r.frames) frames.push_back(frameJson(f));
  nlohmann::json orientation = statsJson(r.orientationRad);
  orientation["mse_rad2"] = r.orientationMseRad2;
  orientation["rmse_rad"] = r.orientationRmseRad;
  nlohmann::json j = {
      {"options",
       {{"converge_threshold_rad2", r.options.convergeThresholdRad2},
        {"converge_hold_frames", r.options.convergeHoldFrames},
        {"pck_thresholds_mm", r.options.pckThresholdsMm}}},
      {"counts",
       {{"truth", r.truthFrames}, {"estimate", r.estimateFrames}, {"missing", r.missingFrames},
        {"invalid", r.invalidFrames}, {"evaluated", r.evaluatedFrames}}},
      {"validity",
       {{"wrong_mm", r.validity.wrongMm}, {"right_mm", r.validity.rightMm},
        {"wrong", r.validity.wrong}, {"wrong_valid", r.validity.wrongValid},
        {"right", r.validity.right}, {"right_invalid", r.validity.rightInvalid},
        {"valid", r.validity.valid}, {"frames", r.validity.frames},
        {"absent", r.validity.absent}, {"absent_valid", r.validity.absentValid},
        {"refind_frames", r.validity.refindFrames}}},
      {"state", state},
      {"orientation_rad", orientation},
      {"wrist_mm", statsJson(r.wristMm)},
      {"mcp_mse_rad2", statsJson(r.mcpMseRad2)},
      {"hold",
       {{"frames", r.holdFrames}, {"mcp_mse_mean", r.holdMcpMseMean},
        {"mcp_mse_max", r.holdMcpMseMax}, {"mcp_mse_max_frame", r.holdMcpMseMaxFrame}}},
      {"keypoints_mm",
       {{"all", statsJson(r.keypoints.all)},
        {"fingers_5_20", statsJson(r.keypoints.fingers)},
        {"fingertips", statsJson(r.keypoints.fingertips)},
        {"per_finger", fingers},
        {"pck_all", pckJson(r.keypoints.pckAll)},
        {"pck_fingers_5_20", pckJson(r.keypoints.pckFingers)}}},
      {"convergence", {{"events", events}, {"table", tableJson(r.table)}}},
      {"per_frame", frames}};
  nullNonFinite(j);
  return j;
}

void drawSeries(cv::Mat& canvas, const cv::Rect& area, const std::vector<PlotSeries>& series,
                const PlotAxes& axes) {
  const cv::Rect a = area & cv::Rect(0, 0, canvas.cols, canvas.rows);
  if (a.width < 120 || a.height < 100) return;  // no room for axes and labels
  canvas(a).setTo(kWhite);
  const cv::Rect plot(a.x + 64, a.y + 36, a.width - 80, a.height - 76);
  const Mapper m{plot, dataRange(series, true), dataRange(series, false)};
  drawAxes(canvas, m, axes);
  for (const auto& s : series) drawCurve(canvas, m, s);
  drawLegend(canvas, plot, series);
  putCentred(canvas, axes.title, {a.x + a.width / 2, a.y + 16}, 0.5);
  cv::putText(canvas, axes.yLabel, {a.x + 8, plot.y - 8}, kFont, kFontScale, kBlack, 1,
              cv::LINE_AA);
  putCentred(canvas, axes.xLabel, {plot.x + plot.width / 2, a.y + a.height - 6}, kFontScale);
}

void writePlots(const std::vector<FrameRecord>& truth, const std::vector<FrameRecord>& estimate,
                const EvalReport& report, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw Error(dir + ": cannot create plot folder: " + ec.message());
  const auto pairs = pairFrames(truth, estimate);
  const auto shade = changeIntervals(report);
  for (int i = 0; i < kStateDim; ++i) {
    if (i >= kPaperStateDim && std::isnan(report.dofMse[idx(i)])) break;  // no thumb DOF in one
    const std::string name(stateName(i));
    cv::Mat img(360, 1000, CV_8UC3, kWhite);
    drawSeries(img, {0, 0, img.cols, img.rows}, dofSeries(pairs, i),
               {name + ": estimate vs ground truth", "frame", i < kRx ? "mm" : "rad", shade});
    writePng((std::filesystem::path(dir) / ("dof_" + name + ".png")).string(), img);
  }
  writePng((std::filesystem::path(dir) / "errors.png").string(), errorPlot(report));
}

}  // namespace handtrack
