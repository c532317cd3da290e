// Frames to converge after each posture change, and the paper's Table I of them.
#include "eval_detail.hpp"

#include <algorithm>

namespace handtrack {
namespace eval_detail {
namespace {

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

std::string cellText(const ConvergenceCell& c) {
  if (c.events == 0) return ".";
  const bool whole = std::abs(c.meanFrames - std::round(c.meanFrames)) < 1e-9;
  std::string s = whole ? format("%.0f", c.meanFrames) : format("%.1f", c.meanFrames);
  return c.allConverged ? s : s + "*";
}

}  // namespace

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

}  // namespace eval_detail

using namespace eval_detail;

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

}  // namespace handtrack
