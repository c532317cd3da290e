#include "handtrack/synth/motion.hpp"

#include <cmath>
#include <numbers>
#include <random>

#include "handtrack/model/collision.hpp"
#include "handtrack/common/errors.hpp"

namespace handtrack {
namespace {

double smoothStep(double x) { return x * x * (3.0 - 2.0 * x); }

constexpr int kClearWindow = 12;  // frames

// The thumb may not pass through the hand: where a motion would push it in, it swings back out
// of the palm (its flexions eased toward their lower limits) until it is clear.
HandState clearOfTheThumb(const HandModel& model, HandState s) {
  const JointLimits& lim = model.limits();
  const CollisionParams touching{1.0f, 1.f};
  for (int k = 0; k < 30 && thumbPenetrationMm(model.segments(s), touching) > 0; ++k)
    for (int d : {kThumbCmcFlex, kThumbMcpFlex}) s[d] = lim.lo[d] + 0.85 * (s[d] - lim.lo[d]);
  return s;
}

// How far each frame's thumb must swing out of the palm, widened to the largest push within
// +-w frames and averaged over that window: the thumb then leaves before a contact and
// returns after it, without jumps.
std::vector<HandState> smoothPushes(const HandModel& model, const std::vector<MotionFrame>& frames,
                                    int w) {
  const int n = static_cast<int>(frames.size());
  std::vector<HandState> push(static_cast<size_t>(n)), widest(static_cast<size_t>(n)),
      out(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const HandState& s = frames[static_cast<size_t>(i)].state;
    push[static_cast<size_t>(i)] = clearOfTheThumb(model, s) - s;  // <= 0 in the flexions
  }
  for (int i = 0; i < n; ++i) {
    widest[static_cast<size_t>(i)] = HandState::Zero();
    for (int j = std::max(0, i - w); j <= std::min(n - 1, i + w); ++j)
      widest[static_cast<size_t>(i)] = widest[static_cast<size_t>(i)].cwiseMin(push[static_cast<size_t>(j)]);
  }
  for (int i = 0; i < n; ++i) {
    HandState sum = HandState::Zero();
    int count = 0;
    for (int j = std::max(0, i - w); j <= std::min(n - 1, i + w); ++j, ++count)
      sum += widest[static_cast<size_t>(j)];
    out[static_cast<size_t>(i)] = sum / count;
  }
  return out;
}

// Clears the thumb of the hand in every frame of a smooth motion without making it jump (a
// few smoothed passes, then any frame still touching on its own). Frame i depends on frames
// up to i + 6 w only: the caller makes that many more, so a shorter motion is a prefix of a
// longer one.
void smoothThumbClearance(const HandModel& model, std::vector<MotionFrame>& frames, int w) {
  for (int pass = 0; pass < 3; ++pass) {
    const std::vector<HandState> push = smoothPushes(model, frames, w);
    for (size_t i = 0; i < frames.size(); ++i)
      frames[i].state = model.limits().clamp(frames[i].state + push[i]);
  }
  for (MotionFrame& f : frames) f.state = clearOfTheThumb(model, f.state);
}

// Hierholzer's algorithm on the complete directed graph of n postures from node 0.
std::vector<std::pair<int, int>> eulerianCircuit(int n) {
  std::vector<std::vector<int>> next(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i)
    for (int j = n - 1; j >= 0; --j)
      if (j != i) next[static_cast<size_t>(i)].push_back(j);
  std::vector<int> stack = {0}, path;
  while (!stack.empty()) {
    auto& out = next[static_cast<size_t>(stack.back())];
    if (out.empty()) {
      path.push_back(stack.back());
      stack.pop_back();
    } else {
      stack.push_back(out.back());
      out.pop_back();
    }
  }
  std::vector<std::pair<int, int>> edges;
  for (size_t k = path.size() - 1; k > 0; --k) edges.emplace_back(path[k], path[k - 1]);
  return edges;
}

std::vector<MotionFrame> transitions(const HandModel& model, int frames) {
  const HandState pose = transitionsPose();
  const auto pairs = eulerianCircuit(kNumPostures);
  const int per = std::max(2, frames / (static_cast<int>(pairs.size()) + 1));
  const int change = std::max(1, (per * 2) / 5);
  std::vector<MotionFrame> out;
  out.reserve(static_cast<size_t>(frames));
  // Initial hold: lets a tracker find the hand before the first change.
  while (static_cast<int>(out.size()) < std::min(per, frames))
    out.push_back({posture(model, 1, pose), "hold", 0, 1});
  for (const auto& [from, to] : pairs) {
    const HandState a = posture(model, from + 1, pose), b = posture(model, to + 1, pose);
    for (int k = 0; k < per && static_cast<int>(out.size()) < frames; ++k) {
      const bool changing = k < change;
      const double w = changing ? smoothStep(double(k + 1) / change) : 1.0;
      out.push_back({clearOfTheThumb(model, a + w * (b - a)), changing ? "change" : "hold", from + 1,
                     to + 1});
    }
  }
  while (static_cast<int>(out.size()) < frames) out.push_back(out.back());
  return out;
}

std::vector<MotionFrame> sweep(const HandModel& model, int frames, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
  const JointLimits& lim = model.limits();
  std::vector<double> ph(kStateDim);
  for (double& p : ph) p = phase(rng);
  std::vector<MotionFrame> out;
  const int made = frames + 6 * kClearWindow;  // see smoothThumbClearance
  out.reserve(static_cast<size_t>(made));
  for (int i = 0; i < made; ++i) {
    const double t = i;
    HandState s = HandState::Zero();
    auto wave = [&](int dof, double period) { return std::sin(2.0 * std::numbers::pi * t / period + ph[static_cast<size_t>(dof)]); };
    s[kTx] = 10 + 50 * wave(kTx, 310);
    s[kTy] = 60 + 40 * wave(kTy, 270);
    s[kTz] = 470 + 90 * wave(kTz, 350);
    s[kRx] = 0.25 + 0.30 * wave(kRx, 290);
    s[kRy] = -0.30 + 0.45 * wave(kRy, 370);
    s[kRz] = 0.05 + 0.30 * wave(kRz, 330);
    for (int f = 0; f < kNumFingers; ++f) {
      // Cover 5-90 % of each finger's range, each finger at its own pace.
      const int fi = flexIndex(f), ai = abdIndex(f);
      const double flexMid = lim.lo[fi] + 0.475 * (lim.hi[fi] - lim.lo[fi]);
      s[fi] = flexMid + 0.425 * (lim.hi[fi] - lim.lo[fi]) * wave(fi, 70 + 17 * f);
      // Abduction: all fingers tilting together (which never makes them collide) plus one
      // spreading wave (index toward the thumb, little away from it), as real hands move.
      const double spreadDir[kNumFingers] = {1.0, 0.1, -0.5, -1.0};
      const double tilt = wave(kMiddleAbd, 170);
      const double spread = 0.35 + 0.65 * wave(kIndexAbd, 130);
      s[ai] = 0.5 * (lim.lo[ai] + lim.hi[ai]) +
              0.5 * (lim.hi[ai] - lim.lo[ai]) * (0.6 * tilt + 0.4 * spreadDir[f] * spread);
    }
    // The thumb over most of its range, each DOF at its own pace (fixed: held at rest).
    for (int d = kThumbCmcAbd; d < kStateDim; ++d) {
      const double mid = 0.5 * (lim.lo[d] + lim.hi[d]), half = 0.5 * (lim.hi[d] - lim.lo[d]);
      s[d] = mid + 0.8 * half * wave(d, 90 + 23 * (d - kThumbCmcAbd));
    }
    s = lim.clamp(s);
    // Fingers must not pass through one another: where the waves would push neighbours
    // together, shrink all abductions toward zero until no two fingers overlap.
    const CollisionParams strict{0.f, 1.f};
    for (int k = 0; k < 20 && fingerPenetrationMm(model.segments(s), strict) > 0; ++k)
      for (int f = 0; f < kNumFingers; ++f) s[abdIndex(f)] *= 0.8;
    out.push_back({s, "", 0, 0});
  }
  smoothThumbClearance(model, out, kClearWindow);
  out.resize(static_cast<size_t>(frames));
  return out;
}

}  // namespace

HandState transitionsPose() {
  HandState s = HandState::Zero();
  s[kTx] = 10;
  s[kTy] = 70;
  s[kTz] = 450;
  s[kRx] = 0.30;
  s[kRy] = -0.45;
  s[kRz] = 0.10;
  return s;
}

HandState posture(const HandModel& model, int number, const HandState& globalPose) {
  if (number < 1 || number > kNumPostures) throw Error("posture number must be 1..5");
  const double open = 0.08, closed = 1.35;
  // flexion and abduction of index, middle, ring, little
  static const double kFlex[kNumPostures][4] = {{open, open, open, open},
                                                {closed, closed, closed, closed},
                                                {open, closed, closed, closed},
                                                {open, open, closed, closed},
                                                {0.75, 0.75, 0.75, 0.75}};
  static const double kAbd[kNumPostures][4] = {{0.15, 0.0, -0.12, -0.22},
                                               {0.0, 0.0, 0.0, 0.0},
                                               {0.05, 0.0, 0.0, 0.0},
                                               {0.18, -0.15, 0.0, 0.0},
                                               {0.05, 0.0, -0.05, -0.1}};
  // The thumb: CMC abduction, CMC flexion, MCP flexion. Open: spread out of the palm; fist
  // and pointing: in front of the curled index; V sign: over the curled ring finger;
  // half-closed: half way. Each is clear of the fingers (collision.hpp's thumbPenetrationMm);
  // a fixed thumb stays at rest, held by its limits.
  static const double kThumb[kNumPostures][kNumThumbDof] = {{0.1, -0.3, 0.05},
                                                            {0.4, -0.05, 0.3},
                                                            {0.4, 0.1, 0.3},
                                                            {0.3, 0.65, 0.15},
                                                            {0.2, 0.1, 0.3}};
  HandState s = globalPose;
  for (int f = 0; f < kNumFingers; ++f) {
    s[flexIndex(f)] = kFlex[number - 1][f];
    s[abdIndex(f)] = kAbd[number - 1][f];
  }
  for (int d = 0; d < kNumThumbDof; ++d) s[kThumbCmcAbd + d] = kThumb[number - 1][d];
  return model.limits().clamp(s);
}

std::vector<std::string> motionNames() { return {"transitions", "sweep"}; }

std::vector<MotionFrame> makeMotion(const std::string& name, const HandModel& model, int frames,
                                    uint64_t seed) {
  if (frames <= 0) throw Error("--frames must be positive (got " + std::to_string(frames) + ")");
  if (name == "transitions") return transitions(model, frames);
  if (name == "sweep") return sweep(model, frames, seed);
  throw Error("--motion: unknown motion '" + name + "' (known: transitions, sweep)");
}

}  // namespace handtrack
