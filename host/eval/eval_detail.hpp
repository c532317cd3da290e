// What the evaluation's files share (host/eval/): frames paired by number, the per-keypoint
// error, the statistics and convergence events the report is made of, and the formatting
// helpers. Internal to the library; the API is handtrack/eval/evaluation.hpp.
#pragma once
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "handtrack/eval/evaluation.hpp"

namespace handtrack::eval_detail {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Errors equal to a PCK threshold count as correct; the slack keeps rounding in |a - b|
// (30.000000000000004 for a 30 mm offset) from turning that into a miss.
inline constexpr double kPckSlackMm = 1e-9;
inline constexpr std::array<int, 5> kFingertips = {4, 8, 12, 16, 20};
inline constexpr std::array<const char*, 5> kFingerNames = {"thumb", "index", "middle", "ring",
                                                            "little"};

// snprintf into a std::string (GCC 12 has no <format>).
template <typename... Args>
std::string format(const char* fmt, Args... args) {
  char buf[512];
  std::snprintf(buf, sizeof buf, fmt, args...);
  return buf;
}

// A number for the text report; "n/a" where a statistic has no data.
inline std::string num(double v, int decimals = 4) {
  return std::isfinite(v) ? format("%.*f", decimals, v) : std::string("n/a");
}

inline size_t idx(int i) { return static_cast<size_t>(i); }

struct FramePair {
  const FrameRecord* truth;
  const FrameRecord* estimate;  // null when the tracker wrote no line for this frame
};

// Each truth frame with the estimate's line of the same number (evaluation.cpp). Throws
// handtrack::Error on a frame written twice or an estimate frame without truth.
std::vector<FramePair> pairFrames(const std::vector<FrameRecord>& truth,
                                  const std::vector<FrameRecord>& estimate);
std::array<double, kNumKeypoints> keypointErrors(const Keypoints& est, const Keypoints& truth);

// error_statistics.cpp
ValidityStats validityStats(const std::vector<FrameError>& frames);
KeypointErrors keypointStats(const std::vector<FramePair>& pairs,
                             const std::vector<double>& thresholds);
void stateStats(const std::vector<FramePair>& pairs, EvalReport& r);
void frameStats(EvalReport& r);

// convergence.cpp
std::vector<ConvergenceEvent> convergenceEvents(const std::vector<FramePair>& pairs,
                                                const std::vector<FrameError>& frames,
                                                const EvalOptions& o);
ConvergenceTable convergenceTable(const std::vector<ConvergenceEvent>& events);

}  // namespace handtrack::eval_detail
