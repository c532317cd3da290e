// The evaluator against hand-computed values: zero error, constant offsets, the PCK/AUC
// convention, pairing by frame number, lost frames, and frames-to-converge (Table I).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "handtrack/common/errors.hpp"
#include "handtrack/eval/evaluation.hpp"

namespace handtrack {
namespace {

// Integer-valued keypoints, so differences of offsets are exact in floating point.
FrameRecord makeRecord(int frame) {
  FrameRecord r;
  r.frame = frame;
  r.state << 10 + frame, -20, 400, 0.1, -0.2, 0.3, 0.5, 0.05, 0.6, 0.0, 0.7, -0.05, 0.8, -0.1, 0.1, 0.2, 0.3;
  for (int k = 0; k < kNumKeypoints; ++k)
    r.keypoints[static_cast<size_t>(k)] = Eigen::Vector3d(10 * k + frame, -5 * k, 400 + k);
  return r;
}

std::vector<FrameRecord> makeSequence(int n) {
  std::vector<FrameRecord> seq;
  for (int f = 0; f < n; ++f) seq.push_back(makeRecord(f));
  return seq;
}

void setFlexion(FrameRecord& r, double flex) {
  for (int f = 0; f < kNumFingers; ++f) r.state[flexIndex(f)] = flex;
}

std::vector<double> thresholdsStep1() {
  std::vector<double> t;
  for (int mm = 20; mm <= 50; ++mm) t.push_back(mm);
  return t;
}

TEST(EvaluationMetrics, IdenticalTruthAndEstimateGiveZeroError) {
  const auto truth = makeSequence(12);
  const EvalReport r = evaluate(truth, truth);
  EXPECT_EQ(r.evaluatedFrames, 12);
  EXPECT_EQ(r.missingFrames, 0);
  EXPECT_EQ(r.invalidFrames, 0);
  for (int i = 0; i < kStateDim; ++i) {
    EXPECT_EQ(r.dofMse[static_cast<size_t>(i)], 0.0) << stateName(i);
    EXPECT_EQ(r.dofRmse[static_cast<size_t>(i)], 0.0) << stateName(i);
  }
  EXPECT_NEAR(r.orientationRad.max, 0.0, 1e-12);
  EXPECT_EQ(r.wristMm.max, 0.0);
  EXPECT_EQ(r.mcpMseRad2.max, 0.0);
  EXPECT_EQ(r.holdMcpMseMax, 0.0);
  EXPECT_EQ(r.keypoints.all.mean, 0.0);
  EXPECT_EQ(r.keypoints.all.max, 0.0);
  for (double f : r.keypoints.pckAll.fraction) EXPECT_EQ(f, 1.0);
  EXPECT_DOUBLE_EQ(r.keypoints.pckAll.auc, 1.0);
  EXPECT_DOUBLE_EQ(r.keypoints.pckFingers.auc, 1.0);
  EXPECT_TRUE(r.convergence.empty());
}

TEST(EvaluationMetrics, ConstantKeypointOffsetOf30mm) {
  const auto truth = makeSequence(8);
  auto estimate = truth;
  for (auto& rec : estimate)
    for (auto& p : rec.keypoints) p += Eigen::Vector3d(18, 24, 0);  // |offset| = 30 exactly
  const EvalReport r = evaluate(truth, estimate);
  for (const ErrorStats* s : {&r.keypoints.all, &r.keypoints.fingers, &r.keypoints.fingertips,
                              &r.keypoints.perFinger[0], &r.keypoints.perFinger[4]}) {
    EXPECT_DOUBLE_EQ(s->mean, 30.0);
    EXPECT_DOUBLE_EQ(s->median, 30.0);
  }
  EXPECT_EQ(r.keypoints.all.count, 8 * 21);
  EXPECT_EQ(r.keypoints.fingers.count, 8 * 16);
  EXPECT_EQ(r.keypoints.fingertips.count, 8 * 5);
  EXPECT_EQ(r.keypoints.perFinger[1].count, 8 * 4);
  EXPECT_DOUBLE_EQ(r.frames[3].keypointMeanMm, 30.0);

  // Default thresholds 20, 25, ..., 50; an error equal to the threshold counts (<=).
  const PckCurve& pck = r.keypoints.pckAll;
  ASSERT_EQ(pck.thresholdsMm.size(), 7u);
  EXPECT_EQ(pck.fraction[0], 0.0);  // 20 mm
  EXPECT_EQ(pck.fraction[1], 0.0);  // 25 mm
  EXPECT_EQ(pck.fraction[2], 1.0);  // 30 mm
  EXPECT_EQ(pck.fraction[6], 1.0);  // 50 mm
  // Trapezoids: 0 on [20,25], 0.5*5 on [25,30], 20 on [30,50]; over a 30 mm range.
  EXPECT_DOUBLE_EQ(pck.auc, 22.5 / 30.0);

  EvalOptions fine;
  fine.pckThresholdsMm = thresholdsStep1();
  const EvalReport r1 = evaluate(truth, estimate, fine);
  EXPECT_EQ(r1.keypoints.pckAll.fraction[9], 0.0);   // 29 mm
  EXPECT_EQ(r1.keypoints.pckAll.fraction[10], 1.0);  // 30 mm
  EXPECT_DOUBLE_EQ(r1.keypoints.pckAll.auc, 20.5 / 30.0);  // 0.5 on [29,30] + 20 on [30,50]
}

TEST(EvaluationMetrics, PckThresholdIsInclusiveDespiteRounding) {
  auto truth = makeSequence(3);
  for (auto& rec : truth)
    for (auto& p : rec.keypoints) p += Eigen::Vector3d(0.37, 0.1, -0.3);  // not exact in binary
  auto at30 = truth, above30 = truth;
  for (auto& rec : at30)
    for (auto& p : rec.keypoints) p.x() += 30.0;
  for (auto& rec : above30)
    for (auto& p : rec.keypoints) p.x() += 30.01;
  EXPECT_EQ(evaluate(truth, at30).keypoints.pckAll.fraction[2], 1.0);
  EXPECT_EQ(evaluate(truth, above30).keypoints.pckAll.fraction[2], 0.0);
  EXPECT_EQ(evaluate(truth, above30).keypoints.pckAll.fraction[3], 1.0);
}

TEST(EvaluationMetrics, FlexionOffsetOnAllFingers) {
  const auto truth = makeSequence(10);
  auto estimate = truth;
  for (auto& rec : estimate)
    for (int f = 0; f < kNumFingers; ++f) rec.state[flexIndex(f)] += 0.1;
  const EvalReport r = evaluate(truth, estimate);
  for (const FrameError& f : r.frames) EXPECT_NEAR(f.mcpMseRad2, 0.01, 1e-12);
  EXPECT_NEAR(r.mcpMseRad2.mean, 0.01, 1e-12);
  EXPECT_NEAR(r.holdMcpMseMax, 0.01, 1e-12);
  EXPECT_NEAR(r.holdMcpMseMean, 0.01, 1e-12);
  for (int f = 0; f < kNumFingers; ++f) {
    EXPECT_NEAR(r.dofMse[static_cast<size_t>(flexIndex(f))], 0.01, 1e-12);
    EXPECT_NEAR(r.dofRmse[static_cast<size_t>(flexIndex(f))], 0.1, 1e-12);
    EXPECT_EQ(r.dofMse[static_cast<size_t>(abdIndex(f))], 0.0);
  }
  EXPECT_EQ(r.dofMse[kTx], 0.0);
}

TEST(EvaluationMetrics, OrientationErrorIsTheAngleBetweenRotations) {
  const auto truth = makeSequence(4);
  auto estimate = truth;
  const Eigen::AngleAxisd delta(0.25, Eigen::Vector3d(1, 2, 2) / 3.0);
  for (auto& rec : estimate) {
    const Eigen::Vector3d r = rec.state.segment<3>(kRx);
    const Eigen::AngleAxisd est(Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix() *
                                delta.toRotationMatrix());
    rec.state.segment<3>(kRx) = est.angle() * est.axis();
  }
  const EvalReport r = evaluate(truth, estimate);
  EXPECT_NEAR(r.orientationRad.mean, 0.25, 1e-9);
  EXPECT_NEAR(r.orientationRmseRad, 0.25, 1e-9);
  EXPECT_NEAR(r.orientationMseRad2, 0.0625, 1e-9);
  // Per component: the plain difference of the rotation vectors.
  const Eigen::Vector3d d = estimate[0].state.segment<3>(kRx) - truth[0].state.segment<3>(kRx);
  EXPECT_NEAR(r.dofMse[kRx], d.x() * d.x(), 1e-12);
  EXPECT_NEAR(r.dofMse[kRz], d.z() * d.z(), 1e-12);
}

TEST(EvaluationPairing, ShuffledEstimateIsPairedByFrameNumber) {
  const auto truth = makeSequence(30);
  auto estimate = truth;
  for (auto& rec : estimate) rec.state[kTx] += rec.frame;  // error of frame n is n mm
  std::mt19937 rng(7);
  std::shuffle(estimate.begin(), estimate.end(), rng);
  const EvalReport r = evaluate(truth, estimate);
  ASSERT_EQ(r.frames.size(), 30u);
  for (size_t i = 0; i < r.frames.size(); ++i) {
    EXPECT_EQ(r.frames[i].frame, static_cast<int>(i));
    EXPECT_DOUBLE_EQ(r.frames[i].wristMm, static_cast<double>(i));
  }
  EXPECT_EQ(r.evaluatedFrames, 30);
}

TEST(EvaluationPairing, MissingEstimateFramesAreCounted) {
  const auto truth = makeSequence(10);
  std::vector<FrameRecord> estimate;
  for (const auto& rec : truth)
    if (rec.frame != 3 && rec.frame != 7) estimate.push_back(rec);
  const EvalReport r = evaluate(truth, estimate);
  EXPECT_EQ(r.missingFrames, 2);
  EXPECT_EQ(r.evaluatedFrames, 8);
  EXPECT_FALSE(r.frames[3].present);
  EXPECT_TRUE(std::isnan(r.frames[3].wristMm));
  EXPECT_EQ(r.keypoints.all.count, 8 * 21);
}

TEST(EvaluationPairing, EmptyEstimateLeavesStatisticsUndefined) {
  const auto truth = makeSequence(4);
  const EvalReport r = evaluate(truth, {});
  EXPECT_EQ(r.missingFrames, 4);
  EXPECT_EQ(r.evaluatedFrames, 0);
  EXPECT_TRUE(std::isnan(r.keypoints.all.mean));
  EXPECT_TRUE(std::isnan(r.keypoints.pckAll.auc));
  EXPECT_NE(formatReport(r).find("n/a"), std::string::npos);
  EXPECT_TRUE(reportToJson(r)["keypoints_mm"]["all"]["mean"].is_null());
}

TEST(EvaluationPairing, EstimateFrameWithoutTruthThrows) {
  const auto truth = makeSequence(5);
  auto estimate = truth;
  estimate.push_back(makeRecord(99));
  EXPECT_THROW(evaluate(truth, estimate), Error);
  auto duplicated = truth;
  duplicated.push_back(truth[2]);
  EXPECT_THROW(evaluate(truth, duplicated), Error);
}

TEST(EvaluationPairing, InvalidFramesAreExcludedAndCounted) {
  const auto truth = makeSequence(10);
  auto estimate = truth;
  for (int f : {2, 5}) {
    FrameRecord& lost = estimate[static_cast<size_t>(f)];
    lost.valid = false;
    lost.state.array() += 5.0;
    for (auto& p : lost.keypoints) p.x() += 1000;
  }
  const EvalReport r = evaluate(truth, estimate);
  EXPECT_EQ(r.invalidFrames, 2);
  EXPECT_EQ(r.missingFrames, 0);
  EXPECT_EQ(r.evaluatedFrames, 8);
  EXPECT_TRUE(r.frames[2].present);
  EXPECT_FALSE(r.frames[2].evaluated);
  EXPECT_EQ(r.keypoints.all.max, 0.0);
  EXPECT_EQ(r.keypoints.all.count, 8 * 21);
  EXPECT_EQ(r.dofMse[kIndexFlex], 0.0);
  EXPECT_EQ(r.wristMm.count, 8);
  EXPECT_DOUBLE_EQ(r.keypoints.pckAll.auc, 1.0);
}

// `valid` as a detector: frames 0-3 exact (one of them invalid), 4-6 30 mm off and valid
// (wrong poses a robot would follow), 7-8 30 mm off and invalid, 9 20 mm off (neither).
TEST(EvaluationValidity, CountsWrongPosesCalledValidAndGoodOnesWithheld) {
  const auto truth = makeSequence(10);
  auto estimate = truth;
  estimate[1].valid = false;
  for (int f = 4; f <= 9; ++f)
    for (auto& p : estimate[static_cast<size_t>(f)].keypoints) p.y() += f == 9 ? 20 : 30;
  estimate[7].valid = estimate[8].valid = false;
  const ValidityStats v = evaluate(truth, estimate).validity;
  EXPECT_EQ(v.frames, 10);
  EXPECT_EQ(v.valid, 7);
  EXPECT_EQ(v.wrong, 5);
  EXPECT_EQ(v.wrongValid, 3);
  EXPECT_EQ(v.right, 4);
  EXPECT_EQ(v.rightInvalid, 1);
  EXPECT_NEAR(evaluate(truth, estimate).frames[7].writtenKeypointMeanMm, 30.0, 1e-9);
  EXPECT_TRUE(std::isnan(evaluate(truth, estimate).frames[7].keypointMeanMm));
  const std::string text = formatReport(evaluate(truth, estimate));
  EXPECT_NE(text.find("over 25 mm: 5 frames, 3 of them valid"), std::string::npos) << text;
  EXPECT_EQ(reportToJson(evaluate(truth, estimate))["validity"]["wrong_valid"], 3);
}

// Truth frames saying valid: false have no hand in view: they are left out of the errors,
// the estimate frames called valid there are counted, and so is how long the tracker took to
// find the hand again after it came back.
TEST(EvaluationValidity, FramesWithoutTheHandAndItsReturn) {
  auto truth = makeSequence(12);
  for (int f = 3; f <= 6; ++f) truth[static_cast<size_t>(f)].valid = false;
  auto estimate = truth;
  for (int f = 3; f <= 6; ++f) {
    auto& e = estimate[static_cast<size_t>(f)];
    e.valid = f == 5;  // one absent frame called valid, with a wild pose
    for (auto& p : e.keypoints) p.x() += 500;
  }
  estimate[7].valid = false;  // back in view: not yet found
  for (auto& p : estimate[8].keypoints) p.x() += 40;  // found, but 40 mm off
  const EvalReport r = evaluate(truth, estimate);
  EXPECT_EQ(r.validity.absent, 4);
  EXPECT_EQ(r.validity.absentValid, 1);
  ASSERT_EQ(r.validity.refindFrames.size(), 1u);
  EXPECT_EQ(r.validity.refindFrames[0], 2);  // frame 9, two after the return at 7
  EXPECT_EQ(r.validity.frames, 8);
  EXPECT_EQ(r.validity.wrong, 1);  // frame 8; the absent frames are not judged by error
  EXPECT_EQ(r.keypoints.all.count, 7 * kNumKeypoints);  // valid and in view: 0-2, 8-11
  EXPECT_FALSE(r.frames[5].evaluated);
  EXPECT_TRUE(r.frames[5].saidValid);
  EXPECT_FALSE(r.frames[5].handInView);
  EXPECT_EQ(r.evaluatedFrames, 7);
  const std::string text = formatReport(r);
  EXPECT_NE(text.find("hand out of view: 4 frames, 1 of them valid"), std::string::npos) << text;
  EXPECT_NE(text.find("after each return (under 15 mm): 2"), std::string::npos) << text;
  const auto j = reportToJson(r)["validity"];
  EXPECT_EQ(j["absent_valid"], 1);
  EXPECT_EQ(j["refind_frames"][0], 2);
  // A hand that never comes back into a valid estimate: -1.
  for (size_t f = 7; f < estimate.size(); ++f) estimate[f].valid = false;
  EXPECT_EQ(evaluate(truth, estimate).validity.refindFrames[0], -1);
}

// ---- frames to converge ----

double postureFlexion(int p) { return 0.3 * p; }  // postures differ by >= 0.09 rad^2 MSE

struct Transitions {
  std::vector<FrameRecord> truth, estimate;
  std::map<std::pair<int, int>, std::vector<int>> lags;  // (from, to) -> lag of each change
  double holdMaxMse = 0;
};

// Holds `hold` frames at chain[0], then for each step a -> b: `change` frames of interpolation
// and `hold` frames at b. The estimate stays at a during the change and for lag(a, b) frames
// after it, then matches the truth.
template <typename LagFn>
Transitions makeTransitions(const std::vector<int>& chain, int hold, int change, LagFn lag) {
  Transitions t;
  int frame = 0;
  auto add = [&](double truthFlex, double estFlex, const char* phase, int from, int to) {
    FrameRecord rec = makeRecord(frame++);
    rec.phase = phase;
    rec.fromPosture = from;
    rec.toPosture = to;
    setFlexion(rec, truthFlex);
    t.truth.push_back(rec);
    setFlexion(rec, estFlex);
    rec.phase.clear();
    t.estimate.push_back(rec);
    if (std::string(phase) != "change")
      t.holdMaxMse = std::max(t.holdMaxMse, std::pow(truthFlex - estFlex, 2));
  };
  for (int h = 0; h < hold; ++h)
    add(postureFlexion(chain[0]), postureFlexion(chain[0]), "hold", chain[0], chain[1]);
  for (size_t i = 1; i < chain.size(); ++i) {
    const int a = chain[i - 1], b = chain[i], k = lag(a, b);
    t.lags[{a, b}].push_back(k);
    for (int c = 1; c <= change; ++c) {
      const double s = static_cast<double>(c) / (change + 1);
      add((1 - s) * postureFlexion(a) + s * postureFlexion(b), postureFlexion(a), "change", a, b);
    }
    for (int h = 0; h < hold; ++h)
      add(postureFlexion(b), postureFlexion(h < k ? a : b), "hold", a, b);
  }
  return t;
}

// Visits every ordered pair of postures 1..5 exactly once.
std::vector<int> allPairsChain() {
  return {1, 2, 1, 3, 1, 4, 1, 5, 2, 3, 2, 4, 2, 5, 3, 4, 3, 5, 4, 5, 1};
}

// Cells of the Table I text: cells[to][from] (1-based), read back by whitespace.
std::map<int, std::vector<std::string>> parseTable(const std::string& text, int n) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line) && line.find("to\\from") == std::string::npos) {
  }
  std::map<int, std::vector<std::string>> rows;
  for (int i = 0; i < n && std::getline(in, line); ++i) {
    std::istringstream ls(line);
    std::vector<std::string> tokens;
    for (std::string tok; ls >> tok;) tokens.push_back(tok);
    if (!tokens.empty()) rows[std::stoi(tokens[0])] = tokens;
  }
  return rows;
}

TEST(EvaluationConvergence, LaggingEstimateGivesFramesToConvergePerPair) {
  const int hold = 10;
  auto lag = [](int a, int b) { return a == 2 && b == 4 ? 99 : (3 * a + b) % 7; };
  const Transitions t = makeTransitions(allPairsChain(), hold, 4, lag);
  const EvalReport r = evaluate(t.truth, t.estimate);

  ASSERT_EQ(r.convergence.size(), 20u);
  ASSERT_EQ(r.table.numPostures, 5);
  EXPECT_EQ(r.table.pairs, 20);
  double sum = 0;
  for (const auto& [pair, lags] : t.lags) {
    const auto [from, to] = pair;
    const int expected = std::min(lags.front(), hold);
    const ConvergenceCell& cell = r.table.at(to, from);
    EXPECT_EQ(cell.events, 1) << from << "->" << to;
    EXPECT_DOUBLE_EQ(cell.meanFrames, expected) << from << "->" << to;
    EXPECT_EQ(cell.allConverged, lags.front() < hold) << from << "->" << to;
    sum += expected;
  }
  EXPECT_DOUBLE_EQ(r.table.averageFrames, sum / 20);
  EXPECT_EQ(r.convergence[0].fromPosture, 1);
  EXPECT_EQ(r.convergence[0].toPosture, 2);
  EXPECT_EQ(r.convergence[0].firstChangeFrame, hold);
  EXPECT_EQ(r.convergence[0].holdLength, hold);
  EXPECT_NEAR(r.holdMcpMseMax, t.holdMaxMse, 1e-12);

  const auto rows = parseTable(formatConvergenceTable(r.table), 5);
  ASSERT_EQ(rows.size(), 5u);
  for (int to = 1; to <= 5; ++to) {
    ASSERT_EQ(rows.at(to).size(), 6u);
    EXPECT_EQ(rows.at(to)[static_cast<size_t>(to)], "-");
  }
  EXPECT_EQ(rows.at(4)[1], "0");    // 1 -> 4: lag (3 + 4) % 7 = 0
  EXPECT_EQ(rows.at(3)[1], "6");    // 1 -> 3: lag 6
  EXPECT_EQ(rows.at(4)[2], "10*");  // 2 -> 4 never converged: the hold length, flagged
  EXPECT_NE(formatReport(r).find("to\\from"), std::string::npos);
}

TEST(EvaluationConvergence, RepeatedPairIsAveraged) {
  int call = 0;
  const std::vector<int> lagsInOrder = {2, 0, 4};
  auto lag = [&](int, int) { return lagsInOrder[static_cast<size_t>(call++)]; };
  const Transitions t = makeTransitions({1, 2, 1, 2}, 8, 3, lag);
  const EvalReport r = evaluate(t.truth, t.estimate);
  ASSERT_EQ(r.convergence.size(), 3u);
  EXPECT_EQ(r.table.at(2, 1).events, 2);
  EXPECT_DOUBLE_EQ(r.table.at(2, 1).meanFrames, 3.0);
  EXPECT_DOUBLE_EQ(r.table.at(1, 2).meanFrames, 0.0);
  EXPECT_EQ(r.table.pairs, 2);
  EXPECT_DOUBLE_EQ(r.table.averageFrames, 1.5);
  const auto rows = parseTable(formatConvergenceTable(r.table), 2);
  EXPECT_EQ(rows.at(1)[1], "-");
  EXPECT_EQ(rows.at(2)[1], "3");
}

TEST(EvaluationConvergence, HoldFramesRequireAStreakBelowThreshold) {
  // After the change the estimate is wrong, right, wrong, then right for good.
  Transitions t = makeTransitions({1, 2}, 8, 2, [](int, int) { return 0; });
  const size_t afterChange = 8 + 2;
  for (size_t i : {afterChange, afterChange + 2}) setFlexion(t.estimate[i], postureFlexion(1));
  EvalOptions once;
  EXPECT_EQ(evaluate(t.truth, t.estimate, once).convergence[0].frames, 1);
  EvalOptions streak;
  streak.convergeHoldFrames = 3;
  EXPECT_EQ(evaluate(t.truth, t.estimate, streak).convergence[0].frames, 3);
  // A lost frame is never counted as converged.
  t.estimate[afterChange + 1].valid = false;
  EXPECT_EQ(evaluate(t.truth, t.estimate, once).convergence[0].frames, 3);
}

TEST(EvaluationReport, TextAndJsonCarryTheMetrics) {
  const auto truth = makeSequence(6);
  auto estimate = truth;
  for (auto& rec : estimate)
    for (auto& p : rec.keypoints) p += Eigen::Vector3d(18, 24, 0);
  estimate.pop_back();  // one missing frame: its per-frame values are NaN -> null
  const EvalReport r = evaluate(truth, estimate);
  const std::string text = formatReport(r);
  EXPECT_NE(text.find("missing 1"), std::string::npos);
  EXPECT_NE(text.find("AUC 20-50 mm: 0.7500"), std::string::npos);
  EXPECT_NE(text.find("index_flex"), std::string::npos);
  EXPECT_EQ(text.find("to\\from"), std::string::npos);  // no transitions, no Table I

  const nlohmann::json j = reportToJson(r);
  EXPECT_DOUBLE_EQ(j["keypoints_mm"]["all"]["mean"].get<double>(), 30.0);
  EXPECT_DOUBLE_EQ(j["keypoints_mm"]["pck_all"]["auc"].get<double>(), 0.75);
  EXPECT_EQ(j["counts"]["missing"].get<int>(), 1);
  EXPECT_EQ(j["per_frame"].size(), 6u);
  EXPECT_TRUE(j["per_frame"][5]["wrist_mm"].is_null());
  EXPECT_EQ(nlohmann::json::parse(j.dump())["counts"]["evaluated"].get<int>(), 5);
}

TEST(EvaluationPlots, WritesReadablePngs) {
  const auto lag = [](int a, int b) { return (a + b) % 4; };
  Transitions t = makeTransitions({1, 3, 2, 5}, 12, 5, lag);
  t.estimate[20].valid = false;  // a gap in the curves
  t.estimate.erase(t.estimate.begin() + 30);
  const EvalReport r = evaluate(t.truth, t.estimate);
  const auto dir = std::filesystem::temp_directory_path() / "handtrack_test_evaluation";
  std::filesystem::remove_all(dir);
  const auto plots = dir / "nested" / "plots";
  writePlots(t.truth, t.estimate, r, plots.string());
  for (int i = 0; i < kStateDim; ++i) {
    const auto path = plots / ("dof_" + std::string(stateName(i)) + ".png");
    ASSERT_TRUE(std::filesystem::exists(path)) << path;
    EXPECT_GT(std::filesystem::file_size(path), 0u);
    const cv::Mat img = cv::imread(path.string());
    EXPECT_FALSE(img.empty()) << path;
  }
  const cv::Mat errors = cv::imread((plots / "errors.png").string());
  ASSERT_FALSE(errors.empty());
  EXPECT_GT(errors.rows, errors.cols / 2);
  std::filesystem::remove_all(dir);
}

TEST(EvaluationPlots, DrawSeriesDrawsCurvesInTheirColour) {
  cv::Mat img(300, 600, CV_8UC3, cv::Scalar(255, 255, 255));
  PlotSeries line{"ramp", {0, 1, 2, 3}, {0, 1, 2, 3}, cv::Scalar(0, 0, 255)};
  drawSeries(img, {0, 0, 600, 300}, {line}, {"title", "x", "y", {}});
  int red = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const auto& p = img.at<cv::Vec3b>(y, x);
      red += p[2] > 200 && p[0] < 80 && p[1] < 80 ? 1 : 0;
    }
  EXPECT_GT(red, 200);  // the diagonal across the plot area
}

}  // namespace
// The thumb's DOF are scored where both files hold them; an estimate of the paper's 14 DOF
// (the thumb fixed) against a 17-DOF truth leaves them undefined and says so.
TEST(EvaluationMetrics, ThumbDofScoredWhereBothFilesHoldThem) {
  const auto truth = makeSequence(6);
  auto est = truth;
  for (FrameRecord& r : est) r.state[kThumbMcpFlex] += 0.2;
  const EvalReport r = evaluate(truth, est);
  EXPECT_NEAR(r.dofMse[kThumbMcpFlex], 0.04, 1e-12);
  EXPECT_EQ(r.dofMse[kThumbCmcAbd], 0.0);
  EXPECT_NE(formatReport(r).find("thumb_mcp_flex"), std::string::npos);
  for (FrameRecord& r14 : est) r14.stateDim = kPaperStateDim;
  const EvalReport q = evaluate(truth, est);
  EXPECT_EQ(q.dofMse[kIndexFlex], 0.0);
  for (int d = kThumbCmcAbd; d < kStateDim; ++d) EXPECT_TRUE(std::isnan(q.dofMse[d])) << stateName(d);
  const std::string text = formatReport(q);
  EXPECT_EQ(text.find("thumb_mcp_flex"), std::string::npos);
  EXPECT_NE(text.find("thumb DOF: not in both files"), std::string::npos) << text;
}

}  // namespace handtrack

TEST(EvaluationMetrics, KeypointOnlyTruthScoresKeypointsAlone) {
  using namespace handtrack;
  std::vector<FrameRecord> truth(3), est(3);
  for (int i = 0; i < 3; ++i) {
    truth[i].frame = est[i].frame = i;
    truth[i].hasState = false;
    est[i].state[kIndexFlex] = 1.0;  // would be a large error if it were compared
    for (int k = 0; k < kNumKeypoints; ++k) {
      truth[i].keypoints[k] = {0.0, 0.0, 500.0};
      est[i].keypoints[k] = {10.0, 0.0, 500.0};
    }
  }
  const EvalReport r = evaluate(truth, est, EvalOptions{});
  EXPECT_NEAR(r.keypoints.all.mean, 10.0, 1e-9);
  EXPECT_TRUE(std::isnan(r.dofMse[kIndexFlex]));
  EXPECT_EQ(r.mcpMseRad2.count, 0);
}
