// The particle filter's host parts: the particle set (normalisation, effective sample size,
// the weighted mean of eq. 6, diffusion), resampling (systematic, and the partitioned
// resampling of paper IV.E), the tracker configuration file, and the hand detector that
// starts the filter.
#include <gtest/gtest.h>

#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "handtrack/cues/cue_images.hpp"
#include "handtrack/common/errors.hpp"
#include "handtrack/cues/hand_detector.hpp"
#include "handtrack/model/hand_model.hpp"
#include "handtrack/filter/particle_set.hpp"
#include "handtrack/filter/partitioned_resampler.hpp"
#include "handtrack/filter/shape_fit.hpp"
#include "handtrack/filter/tracker_config.hpp"
#include "handtrack/synth/workload.hpp"

namespace {

using handtrack::Explore;
using handtrack::HandState;
using handtrack::JointLimits;
using handtrack::kIndexFlex;
using handtrack::abdIndex;
using handtrack::flexIndex;
using handtrack::kNumFingers;
using handtrack::kThumbCmcAbd;
using handtrack::kThumbMcpFlex;
using handtrack::kRx;
using handtrack::kRy;
using handtrack::kRz;
using handtrack::kStateDim;
using handtrack::kTx;
using handtrack::kTy;
using handtrack::kTz;
using handtrack::ParticleSet;

constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------------------------------
// Helpers

Eigen::Vector3d rotationVector(const HandState& s) { return {s[kRx], s[kRy], s[kRz]}; }

Eigen::Matrix3d rotationOf(const Eigen::Vector3d& rv) {
  const double a = rv.norm();
  if (a < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, rv / a).toRotationMatrix();
}
Eigen::Matrix3d rotationOf(const HandState& s) { return rotationOf(rotationVector(s)); }

// Geodesic distance between two rotations, rad, in [0, pi].
double angleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

HandState withRotation(HandState s, const Eigen::Vector3d& rv) {
  s[kRx] = rv.x(), s[kRy] = rv.y(), s[kRz] = rv.z();
  return s;
}

// A state well inside the default model's limits: fingers half flexed, no abduction.
HandState interiorState() {
  HandState s = HandState::Zero();
  s[kTx] = 20, s[kTy] = -10, s[kTz] = 500;
  s = withRotation(s, Eigen::Vector3d(0.2, -0.3, 0.1));
  for (int f = 0; f < handtrack::kNumFingers; ++f) {
    s[handtrack::flexIndex(f)] = 0.6;
    s[handtrack::abdIndex(f)] = 0.0;
  }
  // The thumb in the middle of its ranges, well inside its limits.
  const handtrack::HandModel model = handtrack::HandModel::defaultModel();
  const JointLimits& lim = model.limits();
  for (int d = handtrack::kThumbCmcAbd; d < kStateDim; ++d) s[d] = 0.5 * (lim.lo[d] + lim.hi[d]);
  return s;
}

const JointLimits& limits() {
  static const handtrack::HandModel model = handtrack::HandModel::defaultModel();
  return model.limits();
}

HandState defaultSigma() { return handtrack::defaultTrackerConfig().filter.sigma; }

bool isPoseDof(int i) { return i < kIndexFlex; }

// A random state inside the limits (rotation up to 2 rad about a random axis).
HandState randomState(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const JointLimits& lim = limits();
  HandState s;
  for (int i = 0; i < kStateDim; ++i) s[i] = lim.lo[i] + u(rng) * (lim.hi[i] - lim.lo[i]);
  s[kTz] = 300 + 400 * u(rng);
  Eigen::Vector3d axis(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
  return withRotation(s, 2.0 * u(rng) * axis.normalized());
}

std::vector<double> normalised(std::vector<double> w) {
  double sum = 0;
  for (double x : w) sum += x;
  for (double& x : w) x /= sum;
  return w;
}

double sum(const std::vector<double>& w) {
  double s = 0;
  for (double x : w) s += x;
  return s;
}

// ---------------------------------------------------------------------------------------
// ParticleSet: weights

TEST(ParticleSet, NormaliseWeightsSumsToOneAndKeepsProportions) {
  const std::vector<float> pi = {1.f, 3.f, 0.f, 4.f};
  std::vector<double> w(10, 7.0);  // stale contents of another size
  handtrack::normaliseWeights(pi, w);
  ASSERT_EQ(w.size(), 4u);
  EXPECT_NEAR(sum(w), 1.0, 1e-12);
  EXPECT_NEAR(w[0], 0.125, 1e-12);
  EXPECT_NEAR(w[1], 0.375, 1e-12);
  EXPECT_EQ(w[2], 0.0);
  EXPECT_NEAR(w[3], 0.5, 1e-12);

  // Ratings as small as eq. 5 gives with a large lambda (e^-100 is a float denormal).
  std::vector<float> tiny(3000, std::exp(-100.f));
  tiny[17] = std::exp(-80.f);
  handtrack::normaliseWeights(tiny, w);
  ASSERT_EQ(w.size(), 3000u);
  EXPECT_NEAR(sum(w), 1.0, 1e-9);
  EXPECT_GT(w[17], 1e5 * w[0]);
}

TEST(ParticleSet, NormaliseWeightsOfAllZeroRatingsIsUniform) {
  const std::vector<float> pi(5, 0.f);
  std::vector<double> w;
  handtrack::normaliseWeights(pi, w);
  ASSERT_EQ(w.size(), 5u);
  for (double x : w) EXPECT_NEAR(x, 0.2, 1e-15);
}

TEST(ParticleSet, EffectiveSampleSize) {
  EXPECT_NEAR(handtrack::effectiveSampleSize(std::vector<double>(1000, 1e-3)), 1000.0, 1e-6);
  std::vector<double> oneHot(1000, 0.0);
  oneHot[123] = 1.0;
  EXPECT_NEAR(handtrack::effectiveSampleSize(oneHot), 1.0, 1e-12);
  EXPECT_NEAR(handtrack::effectiveSampleSize({0.5, 0.0, 0.5, 0.0}), 2.0, 1e-12);
  EXPECT_NEAR(handtrack::effectiveSampleSize({0.25, 0.75}), 1.0 / (0.0625 + 0.5625), 1e-12);
}

// ---------------------------------------------------------------------------------------
// ParticleSet: weighted mean (eq. 6)

TEST(ParticleSet, WeightedMeanOfTranslationAndFingersIsTheWeightedAverage) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ParticleSet set;
  std::vector<double> w;
  for (int i = 0; i < 50; ++i) {
    set.states.push_back(randomState(rng));
    w.push_back(u(rng) * u(rng));
  }
  set.weights = normalised(w);
  HandState expected = HandState::Zero();
  for (size_t i = 0; i < set.size(); ++i) expected += set.weights[i] * set.states[i];
  const HandState mean = handtrack::weightedMean(set);
  for (int i = 0; i < kStateDim; ++i) {
    if (i >= kRx && i <= kRz) continue;
    EXPECT_NEAR(mean[i], expected[i], 1e-9) << handtrack::stateName(i);
  }
}

TEST(ParticleSet, WeightedMeanOfEqualStatesIsThatState) {
  const HandState s = withRotation(interiorState(), Eigen::Vector3d(-1.1, 0.7, 2.0));
  ParticleSet set;
  set.states.assign(4, s);
  set.weights = {0.1, 0.2, 0.3, 0.4};
  const HandState mean = handtrack::weightedMean(set);
  for (int i = 0; i < kStateDim; ++i) EXPECT_NEAR(mean[i], s[i], 1e-9) << handtrack::stateName(i);
}

TEST(ParticleSet, WeightedMeanOrientationNearPiIsNotZero) {
  // (pi - 0.1) about an axis and (pi - 0.1) about the opposite axis are two rotations
  // 0.2 rad apart, either side of the rotation by pi. Averaging the rotation vectors gives
  // zero (no rotation at all); averaging the rotations gives pi about the axis.
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -1).normalized();
  const double a = kPi - 0.1;
  const HandState s1 = withRotation(interiorState(), a * axis);
  const HandState s2 = withRotation(interiorState(), -a * axis);
  for (const bool swap : {false, true}) {
    SCOPED_TRACE(swap ? "second first" : "first first");
    ParticleSet set;
    set.states = swap ? std::vector<HandState>{s2, s1} : std::vector<HandState>{s1, s2};
    set.weights = {0.5, 0.5};
    const HandState mean = handtrack::weightedMean(set);
    const Eigen::Matrix3d R = rotationOf(mean);
    EXPECT_GT(rotationVector(mean).norm(), kPi - 0.01) << rotationVector(mean).transpose();
    EXPECT_LT(angleBetween(R, rotationOf(Eigen::Vector3d(kPi * axis))), 1e-6);
    EXPECT_NEAR(angleBetween(R, rotationOf(s1)), 0.1, 1e-6);
    EXPECT_NEAR(angleBetween(R, rotationOf(s2)), 0.1, 1e-6);
    EXPECT_NEAR(std::fabs(rotationVector(mean).normalized().dot(axis)), 1.0, 1e-6);
  }
}

// The mean of a 0.9 / 0.1 mix of rotations a and b lies between them (on the geodesic),
// about a tenth of the way from a.
void expectBetweenCloserToA(const Eigen::Vector3d& a, const Eigen::Vector3d& b, bool heavyFirst) {
  ParticleSet set;
  const HandState sa = withRotation(interiorState(), a), sb = withRotation(interiorState(), b);
  if (heavyFirst) {
    set.states = {sa, sb};
    set.weights = {0.9, 0.1};
  } else {
    set.states = {sb, sa};
    set.weights = {0.1, 0.9};
  }
  const Eigen::Matrix3d R = rotationOf(handtrack::weightedMean(set));
  const double ab = angleBetween(rotationOf(a), rotationOf(b));
  const double toA = angleBetween(R, rotationOf(a)), toB = angleBetween(R, rotationOf(b));
  EXPECT_LT(toA, toB);
  EXPECT_NEAR(toA + toB, ab, 1e-6) << "not between the two rotations";
  EXPECT_GT(toA / ab, 0.05);
  EXPECT_LT(toA / ab, 0.15);
}

TEST(ParticleSet, WeightedMeanOrientationRespectsWeights) {
  {
    SCOPED_TRACE("two general rotations");
    const Eigen::Vector3d a(0.3, -0.2, 0.1), b(-0.5, 0.8, 0.6);
    expectBetweenCloserToA(a, b, true);
    expectBetweenCloserToA(a, b, false);
    expectBetweenCloserToA(b, a, true);
    expectBetweenCloserToA(b, a, false);
  }
  {
    SCOPED_TRACE("either side of pi");
    const Eigen::Vector3d axis = Eigen::Vector3d(-0.3, 1, 0.4).normalized();
    const Eigen::Vector3d a = (kPi - 0.05) * axis, b = -(kPi - 0.15) * axis;  // 0.2 rad apart
    expectBetweenCloserToA(a, b, true);
    expectBetweenCloserToA(a, b, false);
    expectBetweenCloserToA(b, a, true);
    expectBetweenCloserToA(b, a, false);
  }
}

// ---------------------------------------------------------------------------------------
// ParticleSet: diffusion

TEST(ParticleSet, DiffuseRespectsExploreSets) {
  const HandState start = interiorState();
  const HandState sigma = defaultSigma();
  std::mt19937_64 rng(3);
  for (int k = 0; k < 100; ++k) {
    HandState pose = start, hand = start, all = start;
    handtrack::diffuse(pose, sigma, Explore::kPose, limits(), rng);
    handtrack::diffuse(hand, sigma, Explore::kHand, limits(), rng);
    handtrack::diffuse(all, sigma, Explore::kAll, limits(), rng);
    for (int i = 0; i < kStateDim; ++i) {
      SCOPED_TRACE(handtrack::stateName(i));
      if (isPoseDof(i)) {
        EXPECT_NE(pose[i], start[i]);
        EXPECT_EQ(hand[i], start[i]);
      } else {
        EXPECT_EQ(pose[i], start[i]);
        EXPECT_NE(hand[i], start[i]);
      }
      EXPECT_NE(all[i], start[i]);
    }
  }
}

TEST(ParticleSet, DiffuseClampsToJointLimits) {
  const JointLimits& lim = limits();
  const HandState sigma = 10.0 * defaultSigma();
  for (const bool upper : {true, false}) {
    SCOPED_TRACE(upper ? "from the upper limits" : "from the lower limits");
    HandState start = upper ? lim.hi : lim.lo;
    start = withRotation(start, Eigen::Vector3d(0.1, 0.2, 0.3));
    std::mt19937_64 rng(5);
    std::array<int, kStateDim> atLimit{};
    const int n = 400;
    for (int k = 0; k < n; ++k) {
      HandState s = start;
      handtrack::diffuse(s, sigma, Explore::kAll, lim, rng);
      for (int i = 0; i < kStateDim; ++i) {
        ASSERT_GE(s[i], lim.lo[i]) << handtrack::stateName(i);
        ASSERT_LE(s[i], lim.hi[i]) << handtrack::stateName(i);
        if (s[i] == (upper ? lim.hi[i] : lim.lo[i])) ++atLimit[static_cast<size_t>(i)];
      }
    }
    // About half the draws leave the range and are clamped onto the limit (not reflected,
    // not redrawn).
    for (int i = 0; i < kStateDim; ++i) {
      if (i >= kRx && i <= kRz) continue;
      EXPECT_GT(atLimit[static_cast<size_t>(i)], n / 3) << handtrack::stateName(i);
      EXPECT_LT(atLimit[static_cast<size_t>(i)], 2 * n / 3) << handtrack::stateName(i);
    }
  }
}

TEST(ParticleSet, DiffuseIsDeterministicForASeed) {
  const HandState start = interiorState();
  const HandState sigma = defaultSigma();
  auto run = [&](uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<HandState> out;
    for (const Explore e : {Explore::kAll, Explore::kPose, Explore::kHand, Explore::kAll}) {
      for (int k = 0; k < 20; ++k) {
        HandState s = start;
        handtrack::diffuse(s, sigma, e, limits(), rng);
        out.push_back(s);
      }
    }
    return out;
  };
  const auto a = run(42), b = run(42), c = run(43);
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k)
    for (int i = 0; i < kStateDim; ++i) ASSERT_EQ(a[k][i], b[k][i]) << "sample " << k << " " << handtrack::stateName(i);
  bool differs = false;
  for (size_t k = 0; k < a.size(); ++k) differs = differs || a[k] != c[k];
  EXPECT_TRUE(differs) << "another seed gives the same samples";
}

TEST(ParticleSet, DiffuseStandardDeviationMatchesSigma) {
  const HandState start = withRotation(interiorState(), Eigen::Vector3d::Zero());
  HandState sigma = defaultSigma();
  sigma[kRx] = 0.10, sigma[kRy] = 0.03, sigma[kRz] = 0.05;  // tell the axes apart
  const JointLimits& lim = limits();
  for (int i = 0; i < kStateDim; ++i) {  // clamping must not bias the spread
    if (i >= kRx && i <= kRz) continue;
    ASSERT_GT(start[i] - lim.lo[i], 4 * sigma[i]) << handtrack::stateName(i);
    ASSERT_GT(lim.hi[i] - start[i], 4 * sigma[i]) << handtrack::stateName(i);
  }
  std::mt19937_64 rng(17);
  const int n = 20000;
  HandState s1 = HandState::Zero(), s2 = HandState::Zero();
  for (int k = 0; k < n; ++k) {
    HandState s = start;
    handtrack::diffuse(s, sigma, Explore::kAll, lim, rng);
    const HandState d = s - start;  // from the identity, the rotation vector is the perturbation
    s1 += d;
    s2 += d.cwiseProduct(d);
  }
  for (int i = 0; i < kStateDim; ++i) {
    SCOPED_TRACE(handtrack::stateName(i));
    const double mean = s1[i] / n;
    const double sd = std::sqrt(s2[i] / n - mean * mean);
    EXPECT_NEAR(sd, sigma[i], 0.1 * sigma[i]);
    EXPECT_LT(std::fabs(mean), 0.05 * sigma[i]);
  }
}

TEST(ParticleSet, DiffuseRotationAngleHasTheExpectedScale) {
  // The rotation is perturbed by a small rotation w ~ N(0, diag(sigma_r^2)), so the angle
  // between the old and the new orientation is |w|: E|w|^2 = sum sigma_r^2, whatever the old
  // orientation (near pi too, where adding to the rotation vector would go wrong).
  const HandState sigma = defaultSigma();
  const double expectedRms = std::sqrt(sigma[kRx] * sigma[kRx] + sigma[kRy] * sigma[kRy] + sigma[kRz] * sigma[kRz]);
  const Eigen::Vector3d axis = Eigen::Vector3d(1, -1, 2).normalized();
  for (const double angle : {0.0, 1.0, kPi - 0.03}) {
    SCOPED_TRACE("start angle " + std::to_string(angle));
    const HandState start = withRotation(interiorState(), angle * axis);
    const Eigen::Matrix3d R0 = rotationOf(start);
    std::mt19937_64 rng(23);
    const int n = 20000;
    double sq = 0, maxAngle = 0;
    for (int k = 0; k < n; ++k) {
      HandState s = start;
      handtrack::diffuse(s, sigma, Explore::kPose, limits(), rng);
      const double d = angleBetween(R0, rotationOf(s));
      sq += d * d;
      maxAngle = std::max(maxAngle, d);
    }
    EXPECT_NEAR(std::sqrt(sq / n), expectedRms, 0.1 * expectedRms);
    EXPECT_LT(maxAngle, 8 * expectedRms);
  }
}

// ---------------------------------------------------------------------------------------
// Resampler: systematic resampling

std::vector<int> countsOf(const std::vector<size_t>& idx, size_t n) {
  std::vector<int> c(n, 0);
  for (size_t i : idx) {
    EXPECT_LT(i, n);
    if (i < n) ++c[i];
  }
  return c;
}

TEST(Resampler, SystematicResampleIsProportionalToWeights) {
  const std::vector<double> w = {0.5, 0.25, 0.25};
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937_64 rng(seed);
    const auto idx = handtrack::systematicResample(w, 1000, rng);
    ASSERT_EQ(idx.size(), 1000u);
    const auto c = countsOf(idx, w.size());
    EXPECT_NEAR(c[0], 500, 1);
    EXPECT_NEAR(c[1], 250, 1);
    EXPECT_NEAR(c[2], 250, 1);
  }
}

TEST(Resampler, SystematicResampleOfRandomWeights) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> w(37);
  for (double& x : w) x = u(rng) * u(rng);
  w = normalised(w);
  for (const size_t count : {size_t{1}, size_t{10}, size_t{37}, size_t{1000}, size_t{3000}}) {
    SCOPED_TRACE(count);
    const auto idx = handtrack::systematicResample(w, count, rng);
    ASSERT_EQ(idx.size(), count);
    const auto c = countsOf(idx, w.size());
    for (size_t i = 0; i < w.size(); ++i)
      EXPECT_LT(std::fabs(c[i] - w[i] * static_cast<double>(count)), 1.0 + 1e-9) << "index " << i;
  }
  EXPECT_TRUE(handtrack::systematicResample(w, 0, rng).empty());
}

TEST(Resampler, SystematicResampleNeverDrawsAZeroWeight) {
  const std::vector<double> w = {0.0, 0.4, 0.0, 0.0, 0.6, 0.0};
  for (uint64_t seed = 1; seed <= 50; ++seed) {
    SCOPED_TRACE(seed);
    std::mt19937_64 rng(seed);
    for (const size_t count : {size_t{1}, size_t{7}, size_t{100}}) {
      const auto c = countsOf(handtrack::systematicResample(w, count, rng), w.size());
      EXPECT_EQ(c[0] + c[2] + c[3] + c[5], 0) << count << " draws";
      EXPECT_EQ(c[1] + c[4], static_cast<int>(count));
    }
  }
}

TEST(Resampler, SystematicResampleIsDeterministicForASeed) {
  std::mt19937_64 wr(4);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> w(500);
  for (double& x : w) x = u(wr);
  w = normalised(w);
  auto draw = [&](uint64_t seed) {
    std::mt19937_64 rng(seed);
    return handtrack::systematicResample(w, 500, rng);
  };
  EXPECT_EQ(draw(77), draw(77));
  bool differs = false;
  for (uint64_t seed = 78; seed < 82; ++seed) differs = differs || draw(seed) != draw(77);
  EXPECT_TRUE(differs) << "the draw does not depend on the generator";
}

// ---------------------------------------------------------------------------------------
// Resampler: partitioned resampling (paper IV.E)

using Pose = std::array<double, 6>;
using Fingers = std::array<double, 8>;
Pose poseOf(const HandState& s) {
  Pose p;
  for (size_t i = 0; i < 6; ++i) p[i] = s[static_cast<int>(i)];
  return p;
}
Fingers fingersOf(const HandState& s) {
  Fingers f;
  for (size_t i = 0; i < 8; ++i) f[i] = s[kIndexFlex + static_cast<int>(i)];
  return f;
}

constexpr size_t kHeavy = 700;  // weight 0.2
constexpr size_t kLight = 300;  // weight 1e-6

// N rated particles, all different, with random weights; one heavy and one light one.
ParticleSet ratedSet(size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ParticleSet set;
  std::vector<double> w;
  for (size_t i = 0; i < n; ++i) {
    set.states.push_back(randomState(rng));
    w.push_back(0.5 + u(rng));
  }
  w = normalised(w);
  for (double& x : w) x *= 0.8;
  w[kHeavy] += 0.2;
  w[kLight] = 1e-6;
  set.weights = normalised(w);
  return set;
}

TEST(Resampler, PartitionedSplitsIntoPoseAndFingerSets) {
  const size_t n = 1000;
  const ParticleSet rated = ratedSet(n, 31);
  const HandState mean = handtrack::weightedMean(rated);
  std::map<Pose, size_t> poseSource;
  std::map<Fingers, size_t> fingerSource;
  for (size_t i = 0; i < n; ++i) {
    poseSource[poseOf(rated.states[i])] = i;
    fingerSource[fingersOf(rated.states[i])] = i;
  }
  ASSERT_EQ(poseSource.size(), n);
  ASSERT_EQ(fingerSource.size(), n);
  ASSERT_EQ(poseSource.count(poseOf(mean)), 0u);
  ASSERT_EQ(fingerSource.count(fingersOf(mean)), 0u);

  const handtrack::PartitionedResampler resampler(handtrack::ResamplingMode::kPartitioned, 0.5);
  EXPECT_EQ(resampler.mode(), handtrack::ResamplingMode::kPartitioned);
  std::mt19937_64 rng(8);
  const handtrack::ResampledSet out = resampler.resample(rated, mean, rng);
  ASSERT_EQ(out.set.states.size(), n);
  ASSERT_EQ(out.set.weights.size(), n);
  ASSERT_EQ(out.explore.size(), n);
  for (double w : out.set.weights) EXPECT_NEAR(w, 1.0 / n, 1e-15);

  std::vector<int> poseDrawn(n, 0), fingersDrawn(n, 0);
  for (size_t i = 0; i < n; ++i) {
    SCOPED_TRACE("new particle " + std::to_string(i));
    const HandState& s = out.set.states[i];
    if (i < n / 2) {
      // Set 1: pose drawn from the rated particles, fingers at the mean.
      ASSERT_EQ(out.explore[i], Explore::kPose);
      ASSERT_EQ(fingersOf(s), fingersOf(mean));
      const auto it = poseSource.find(poseOf(s));
      ASSERT_NE(it, poseSource.end()) << "pose is no rated particle's";
      ++poseDrawn[it->second];
    } else {
      // Set 2: fingers (and thumb) drawn from the rated particles, pose at the mean.
      ASSERT_EQ(out.explore[i], Explore::kHand);
      ASSERT_EQ(poseOf(s), poseOf(mean));
      const auto it = fingerSource.find(fingersOf(s));
      ASSERT_NE(it, fingerSource.end()) << "finger configuration is no rated particle's";
      ++fingersDrawn[it->second];
    }
  }
  // Both sets draw by weight, from all rated particles: the heavy one (0.2) about 100 times
  // in each set of 500, the nearly weightless one at most once.
  EXPECT_GT(poseDrawn[kHeavy], 80);
  EXPECT_LT(poseDrawn[kHeavy], 120);
  EXPECT_GT(fingersDrawn[kHeavy], 80);
  EXPECT_LT(fingersDrawn[kHeavy], 120);
  EXPECT_LE(poseDrawn[kLight], 1);
  EXPECT_LE(fingersDrawn[kLight], 1);
  int distinctPoses = 0, distinctFingers = 0;
  for (size_t i = 0; i < n; ++i) distinctPoses += poseDrawn[i] > 0, distinctFingers += fingersDrawn[i] > 0;
  EXPECT_GT(distinctPoses, 200);  // not one particle copied
  EXPECT_GT(distinctFingers, 200);
}

// Per-finger draws: in that share of set 2 each finger (and the tracked thumb) comes from a
// particle drawn by weight for it alone, so those particles' fingers mostly come from
// different rated ones, and each finger's sources still follow the weights.
TEST(Resampler, PerFingerDrawsTakeEachFingerFromItsOwnParticle) {
  const size_t n = 1000;
  const ParticleSet rated = ratedSet(n, 34);
  const HandState mean = handtrack::weightedMean(rated);
  // Which rated particle a value of a DOF came from (all values differ).
  std::map<double, size_t> source;
  for (size_t i = 0; i < n; ++i)
    for (int d = kIndexFlex; d < kStateDim; ++d) source[rated.states[i][d]] = i;
  auto from = [&](const HandState& s, int d) {
    const auto it = source.find(s[d]);
    return it == source.end() ? n : it->second;
  };
  for (const double share : {0.0, 0.5, 1.0}) {
    SCOPED_TRACE(share);
    const handtrack::PartitionedResampler resampler(handtrack::ResamplingMode::kPartitioned, 0.5, share);
    std::mt19937_64 rng(5);
    const auto out = resampler.resample(rated, mean, rng);
    ASSERT_EQ(out.set.states.size(), n);
    // The first of set 2 draw as the paper, the last `share` of it per finger.
    const size_t firstOwn = n / 2 + (n / 2 - static_cast<size_t>(std::lround(share * static_cast<double>(n / 2))));
    size_t mixed = 0, mixedJoint = 0;
    std::vector<std::vector<int>> drawn(kNumFingers + 1, std::vector<int>(n + 1, 0));
    for (size_t i = n / 2; i < n; ++i) {
      const HandState& s = out.set.states[i];
      ASSERT_EQ(poseOf(s), poseOf(mean));
      // Each chain's DOF come together from one rated particle.
      std::vector<size_t> src;
      for (int f = 0; f < kNumFingers; ++f) {
        ASSERT_EQ(from(s, flexIndex(f)), from(s, abdIndex(f))) << i;
        src.push_back(from(s, flexIndex(f)));
      }
      ASSERT_EQ(from(s, kThumbCmcAbd), from(s, kThumbMcpFlex)) << i;
      src.push_back(from(s, kThumbCmcAbd));
      for (size_t c = 0; c < src.size(); ++c) {
        ASSERT_LT(src[c], n) << "chain " << c << " of particle " << i << " is no rated particle's";
        ++drawn[c][src[c]];
      }
      const bool mixes = std::any_of(src.begin(), src.end(), [&](size_t k) { return k != src[0]; });
      mixed += mixes;
      mixedJoint += mixes && i < firstOwn;
    }
    // Of 500, the share draws per finger (nearly all of those mix: the heavy particle pairs
    // with itself now and then), the rest as the paper (none mixes).
    EXPECT_EQ(mixedJoint, 0u);
    EXPECT_LE(mixed, static_cast<size_t>(share * 500));
    EXPECT_GE(mixed, static_cast<size_t>(share * 450));
    // Every chain draws by weight: the heavy particle (0.2) about 100 times in 500.
    for (size_t c = 0; c < drawn.size(); ++c) {
      EXPECT_GT(drawn[c][kHeavy], 80) << "chain " << c;
      EXPECT_LT(drawn[c][kHeavy], 120) << "chain " << c;
      EXPECT_LE(drawn[c][kLight], 1) << "chain " << c;
    }
  }
}

// Size factors go with the global pose: set 1 draws them with it, set 2 holds their mean.
TEST(Resampler, SizesGoWithThePose) {
  const size_t n = 1000;  // ratedSet's heavy particle is number 700
  ParticleSet rated = ratedSet(n, 17);
  for (size_t i = 0; i < n; ++i) rated.sizes.push_back(0.8 + 0.001 * static_cast<double>(i));
  const HandState mean = handtrack::weightedMean(rated);
  const double meanSize = handtrack::weightedMeanSize(rated);
  std::map<Pose, double> sizeOfPose;
  for (size_t i = 0; i < n; ++i) sizeOfPose[poseOf(rated.states[i])] = rated.sizes[i];
  std::mt19937_64 rng(3);
  const handtrack::PartitionedResampler partitioned(handtrack::ResamplingMode::kPartitioned, 0.5);
  const handtrack::ResampledSet out = partitioned.resample(rated, mean, rng);
  ASSERT_EQ(out.set.sizes.size(), n);
  for (size_t i = 0; i < n; ++i) {
    if (i < n / 2) {
      const auto it = sizeOfPose.find(poseOf(out.set.states[i]));
      ASSERT_NE(it, sizeOfPose.end());
      EXPECT_EQ(out.set.sizes[i], it->second) << i;
    } else {
      EXPECT_EQ(out.set.sizes[i], meanSize) << i;
    }
  }
  const handtrack::PartitionedResampler factored(handtrack::ResamplingMode::kFactored, 0.5);
  const handtrack::ResampledSet whole = factored.resample(rated, mean, rng);
  ASSERT_EQ(whole.set.sizes.size(), n);
  for (size_t i = 0; i < n; ++i) EXPECT_EQ(whole.set.sizes[i], sizeOfPose[poseOf(whole.set.states[i])]);
  // A set without sizes stays without.
  rated.sizes.clear();
  EXPECT_TRUE(partitioned.resample(rated, mean, rng).set.sizes.empty());
  EXPECT_EQ(handtrack::weightedMeanSize(rated), 1.0);
}

TEST(Resampler, PartitionedHonoursThePoseFraction) {
  const size_t n = 1000;
  const ParticleSet rated = ratedSet(n, 32);
  const HandState mean = handtrack::weightedMean(rated);
  for (const auto& [fraction, nPose] :
       std::vector<std::pair<double, size_t>>{{0.3, 300}, {0.0, 0}, {1.0, 1000}, {0.75, 750}}) {
    SCOPED_TRACE(fraction);
    const handtrack::PartitionedResampler resampler(handtrack::ResamplingMode::kPartitioned, fraction);
    std::mt19937_64 rng(1);
    const auto out = resampler.resample(rated, mean, rng);
    ASSERT_EQ(out.set.states.size(), n);
    ASSERT_EQ(out.explore.size(), n);
    for (size_t i = 0; i < n; ++i) {
      ASSERT_EQ(out.explore[i], i < nPose ? Explore::kPose : Explore::kHand) << i;
      if (i < nPose) {
        ASSERT_EQ(fingersOf(out.set.states[i]), fingersOf(mean)) << i;
      } else {
        ASSERT_EQ(poseOf(out.set.states[i]), poseOf(mean)) << i;
      }
    }
  }
}

TEST(Resampler, FactoredCopiesWholeRatedStates) {
  const size_t n = 1000;
  const ParticleSet rated = ratedSet(n, 33);
  const HandState mean = handtrack::weightedMean(rated);
  std::map<std::array<double, kStateDim>, size_t> source;
  for (size_t i = 0; i < n; ++i) {
    std::array<double, kStateDim> a;
    for (size_t k = 0; k < a.size(); ++k) a[k] = rated.states[i][static_cast<int>(k)];
    source[a] = i;
  }
  const handtrack::PartitionedResampler resampler(handtrack::ResamplingMode::kFactored, 0.5);
  EXPECT_EQ(resampler.mode(), handtrack::ResamplingMode::kFactored);
  std::mt19937_64 rng(2);
  const auto out = resampler.resample(rated, mean, rng);
  ASSERT_EQ(out.set.states.size(), n);
  ASSERT_EQ(out.set.weights.size(), n);
  ASSERT_EQ(out.explore.size(), n);
  std::vector<int> drawn(n, 0);
  for (size_t i = 0; i < n; ++i) {
    EXPECT_EQ(out.explore[i], Explore::kAll) << i;
    EXPECT_NEAR(out.set.weights[i], 1.0 / n, 1e-15);
    std::array<double, kStateDim> a;
    for (size_t k = 0; k < a.size(); ++k) a[k] = out.set.states[i][static_cast<int>(k)];
    const auto it = source.find(a);
    ASSERT_NE(it, source.end()) << "new particle " << i << " is no rated state";
    ++drawn[it->second];
  }
  EXPECT_GT(drawn[kHeavy], 170);  // about 200 of 1000
  EXPECT_LT(drawn[kHeavy], 230);
  EXPECT_LE(drawn[kLight], 1);
}

// ---------------------------------------------------------------------------------------
// TrackerConfig

const std::string kDefaultYml = std::string(HANDTRACK_SOURCE_DIR) + "/config/tracker_default.yml";

using handtrack::TrackerConfig;

// Every numeric key of the config file and the field it sets. filter.sigma and hand.thumb
// are compared separately.
const std::map<std::string, std::function<double(const TrackerConfig&)>>& numericKeys() {
  using C = TrackerConfig;
  static const std::map<std::string, std::function<double(const C&)>> keys = {
      {"filter.particles", [](const C& c) { return double(c.filter.particles); }},
      {"filter.seed", [](const C& c) { return double(c.filter.seed); }},
      {"filter.iterations_per_frame", [](const C& c) { return double(c.filter.iterationsPerFrame); }},
      {"filter.second_view_share", [](const C& c) { return c.filter.secondViewShare; }},
      {"init.iterations", [](const C& c) { return double(c.init.iterations); }},
      {"init.palm_check_frames", [](const C& c) { return double(c.init.palmCheckFrames); }},
      {"init.loss_quality", [](const C& c) { return c.init.lossQuality; }},
      {"init.min_edge", [](const C& c) { return c.init.minEdge; }},
      {"init.loss_frames", [](const C& c) { return double(c.init.lossFrames); }},
      {"init.max_depth_gap_mm", [](const C& c) { return c.init.maxDepthGapMm; }},
      {"init.size_check_frames", [](const C& c) { return double(c.init.sizeCheck.frames); }},
      {"rating.lambda", [](const C& c) { return double(c.rating.lambda); }},
      {"rating.weight_edge", [](const C& c) { return double(c.rating.weightEdge); }},
      {"rating.weight_area", [](const C& c) { return double(c.rating.weightArea); }},
      {"rating.weight_collision", [](const C& c) { return double(c.rating.weightCollision); }},
      {"rating.weight_depth", [](const C& c) { return double(c.rating.weightDepth); }},
      {"rating.row_step", [](const C& c) { return double(c.rating.zbuffer.rowStep); }},
      {"cues.processing_width", [](const C& c) { return double(c.cues.processing.width); }},
      {"cues.processing_height", [](const C& c) { return double(c.cues.processing.height); }},
      {"cues.hand_pixel_budget", [](const C& c) { return double(c.cues.budget.handPixels); }},
      {"cues.hue_lo", [](const C& c) { return double(c.cues.skin.hueLo); }},
      {"cues.hue_hi", [](const C& c) { return double(c.cues.skin.hueHi); }},
      {"cues.sat_lo", [](const C& c) { return double(c.cues.skin.satLo); }},
      {"cues.sat_hi", [](const C& c) { return double(c.cues.skin.satHi); }},
      {"cues.val_lo", [](const C& c) { return double(c.cues.skin.valLo); }},
      {"cues.val_hi", [](const C& c) { return double(c.cues.skin.valHi); }},
      {"cues.skin_learn_rate", [](const C& c) { return c.cues.skinLearnRate; }},
      {"cues.wrist_cut_mm", [](const C& c) { return c.wristCut.marginMm; }},
      {"size.fit", [](const C& c) { return c.size.fit ? 1.0 : 0.0; }},
      {"size.lo", [](const C& c) { return c.size.lo; }},
      {"size.hi", [](const C& c) { return c.size.hi; }},
      {"size.settle_frames", [](const C& c) { return double(c.size.settleFrames); }},
      {"size.auto_fit_frames", [](const C& c) { return double(c.size.autoFitFrames); }},
      {"shape.fit", [](const C& c) { return c.shape.fit ? 1.0 : 0.0; }},
      {"shape.frames", [](const C& c) { return double(c.shape.frames); }},
      {"output.smoothing", [](const C& c) { return c.output.smoothing ? 1.0 : 0.0; }},
      {"output.min_cutoff_hz", [](const C& c) { return double(c.output.minCutoffHz); }},
      {"output.beta", [](const C& c) { return double(c.output.beta); }},
      {"output.d_cutoff_hz", [](const C& c) { return double(c.output.dCutoffHz); }},
  };
  return keys;
}

// Floats of the config are compared at float precision.
void expectSameValue(double actual, double expected, const std::string& key) {
  EXPECT_NEAR(actual, expected, 1e-6 * std::max(1.0, std::fabs(expected))) << key;
}

// Every field of a equals b's, except the keys named.
void expectSameExcept(const TrackerConfig& a, const TrackerConfig& b, const std::vector<std::string>& except) {
  auto skipped = [&](const std::string& k) { return std::find(except.begin(), except.end(), k) != except.end(); };
  for (const auto& [key, get] : numericKeys())
    if (!skipped(key)) {
      expectSameValue(get(a), get(b), key);
    }
  if (!skipped("filter.sigma")) {
    for (int i = 0; i < kStateDim; ++i) EXPECT_EQ(a.filter.sigma[i], b.filter.sigma[i]) << "filter.sigma " << i;
  }
  if (!skipped("hand.thumb")) {
    EXPECT_EQ(a.hand.thumb, b.hand.thumb) << "hand.thumb";
  }
}

TEST(TrackerConfig, DefaultsMatchTheConfigFile) {
  const TrackerConfig c = handtrack::defaultTrackerConfig();
  // A few values spelled out, so a change of the file is a deliberate one.
  EXPECT_EQ(c.filter.particles, 3000);
  EXPECT_EQ(c.filter.iterationsPerFrame, 1);
  EXPECT_EQ(c.rating.zbuffer.rowStep, 2);
  EXPECT_FLOAT_EQ(c.rating.lambda, 150.f);
  EXPECT_EQ(c.hand.thumb, handtrack::HandParams::Thumb::kAsHandFile);
  // Internals without a key keep the values they were measured at.
  EXPECT_EQ(c.filter.resampling, handtrack::ResamplingMode::kPartitioned);
  EXPECT_DOUBLE_EQ(c.filter.poseFraction, 0.5);
  EXPECT_DOUBLE_EQ(c.filter.perFingerDraws, 0.5);
  EXPECT_EQ(c.filter.perFingerAfterFitted, 10);
  EXPECT_DOUBLE_EQ(c.filter.velocityFraction, 0.5);
  EXPECT_DOUBLE_EQ(c.filter.handJumpFraction, 0.05);
  EXPECT_DOUBLE_EQ(c.filter.fingerJumpFraction, 0.1);
  EXPECT_DOUBLE_EQ(c.filter.thumbJumpFraction, 0.1);
  EXPECT_DOUBLE_EQ(c.init.sizeCheck.minOnSkin, 0.87);
  EXPECT_DOUBLE_EQ(c.filter.sigma[kTz], 8.0);
  EXPECT_DOUBLE_EQ(c.filter.sigma[kIndexFlex], 0.2);

  // Every key of the file, read independently, is what the parser put into the struct.
  cv::FileStorage fs(kDefaultYml, cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened()) << kDefaultYml;
  std::vector<std::string> seen;
  for (const cv::FileNode section : fs.root()) {
    ASSERT_TRUE(section.isMap()) << section.name();
    for (const cv::FileNode value : section) {
      const std::string key = section.name() + "." + value.name();
      seen.push_back(key);
      if (key == "filter.sigma") {
        ASSERT_TRUE(value.isSeq());
        ASSERT_EQ(value.size(), size_t{kStateDim});
        for (int i = 0; i < kStateDim; ++i)
          EXPECT_DOUBLE_EQ(c.filter.sigma[i], static_cast<double>(value[i])) << "filter.sigma " << i;
      } else if (key == "hand.thumb") {
        EXPECT_EQ(static_cast<std::string>(value), "hand_file");
      } else {
        const auto it = numericKeys().find(key);
        if (it == numericKeys().end()) {
          ADD_FAILURE() << "this test does not know the config key " << key << ": add it to numericKeys()";
          continue;
        }
        expectSameValue(it->second(c), static_cast<double>(value), key);
      }
    }
  }
  for (const auto& [key, get] : numericKeys())
    EXPECT_NE(std::find(seen.begin(), seen.end(), key), seen.end()) << key << " missing from " << kDefaultYml;
  // Every key the parser accepts is in the file, in its order, and every key of the file is
  // one the parser reads: no key is hidden from a user reading the file, none is dead.
  EXPECT_EQ(seen, handtrack::trackerConfigKeys());
  // At most 60 keys with the section names, each with a comment line of its own above it.
  std::vector<std::string> sections;
  for (const std::string& k : seen) {
    const std::string section = k.substr(0, k.find('.'));
    if (std::find(sections.begin(), sections.end(), section) == sections.end()) sections.push_back(section);
  }
  EXPECT_LE(seen.size() + sections.size(), 60u);
  std::ifstream file(kDefaultYml);
  std::string line, previous;
  int keyLines = 0;
  while (std::getline(file, line)) {
    const size_t start = line.find_first_not_of(' ');
    // A key line: indented, a name and a colon (the sigma list's second line is no key).
    if (start == 2 && line.find(':') != std::string::npos && line[start] != '#') {
      ++keyLines;
      EXPECT_EQ(previous.find_first_not_of(' '), previous.find('#')) << "no comment above: " << line;
    }
    previous = line;
  }
  EXPECT_EQ(keyLines, static_cast<int>(seen.size()));
}

TEST(TrackerConfig, AccurateConfigForRecordedSequencesLoads) {
  const TrackerConfig c =
      handtrack::loadTrackerConfig(std::string(HANDTRACK_SOURCE_DIR) + "/config/tracker_accurate.yml");
  EXPECT_EQ(c.filter.iterationsPerFrame, 2);
  EXPECT_EQ(c.rating.zbuffer.rowStep, 1);
  const TrackerConfig d = handtrack::defaultTrackerConfig();
  EXPECT_EQ(c.filter.particles, d.filter.particles);  // the rest as the defaults
  EXPECT_DOUBLE_EQ(c.init.iterations, d.init.iterations);
}

TEST(TrackerConfig, EveryKeyOfTheFileReachesItsField) {
  // Each numeric key of the default file, set alone to another valid value, changes its own
  // field and nothing else (a setter that drops or misroutes its value fails here even where
  // the struct's built-in default equals the file's).
  const TrackerConfig base = handtrack::defaultTrackerConfig();
  cv::FileStorage fs(kDefaultYml, cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened()) << kDefaultYml;
  int tried = 0;
  for (const cv::FileNode section : fs.root()) {
    for (const cv::FileNode value : section) {
      const std::string key = section.name() + "." + value.name();
      const auto it = numericKeys().find(key);
      if (it == numericKeys().end()) continue;  // sigma, hand.thumb: PartialFileOverridesOnlyItsKeys
      SCOPED_TRACE(key);
      std::ostringstream text;
      double changed = 0;
      if (value.isInt()) {
        const int v = static_cast<int>(value);
        // row_step 2 -> 1: 3 is not a valid step; the switches flip (1 -> 0).
        const bool sw = key == "size.fit" || key == "shape.fit" || key == "output.smoothing";
        const int w = sw ? 1 - v : v > 1 ? v - 1 : v + 1;
        text << w;
        changed = w;
      } else {
        const double v = static_cast<double>(value);
        // size.hi must stay at or above 1 (and size.lo): it is doubled instead.
        changed = key == "size.hi" ? 2.0 * v : v > 0 ? 0.5 * v : 0.5;
        text.precision(17);
        text << std::showpoint << changed;
      }
      const std::string yaml = "%YAML:1.0\n---\n" + section.name() + ":\n  " + value.name() + ": " + text.str() + "\n";
      TrackerConfig c;
      try {
        c = handtrack::parseTrackerConfig(yaml, "one-key.yml", base);
      } catch (const handtrack::Error& e) {
        ADD_FAILURE() << e.what();
        continue;
      }
      expectSameValue(it->second(c), changed, key);
      expectSameExcept(c, base, {key});
      ++tried;
    }
  }
  EXPECT_GE(tried, 30);
}

TEST(TrackerConfig, PartialFileOverridesOnlyItsKeys) {
  const TrackerConfig base = handtrack::defaultTrackerConfig();
  const std::string yaml =
      "%YAML:1.0\n---\n"
      "filter:\n  particles: 500\n  iterations_per_frame: 2\n"
      "rating:\n  lambda: 42.\n"
      "cues:\n  hue_lo: 3\n";
  const TrackerConfig c = handtrack::parseTrackerConfig(yaml, "partial.yml", base);
  EXPECT_EQ(c.filter.particles, 500);
  EXPECT_EQ(c.filter.iterationsPerFrame, 2);
  EXPECT_FLOAT_EQ(c.rating.lambda, 42.f);
  EXPECT_EQ(c.cues.skin.hueLo, 3);
  expectSameExcept(c, base, {"filter.particles", "filter.iterations_per_frame", "rating.lambda", "cues.hue_lo"});

  // The base need not be the defaults: what the file leaves out stays the base's.
  TrackerConfig other = base;
  other.filter.particles = 77;
  other.filter.sigma.setConstant(0.5);
  other.init.iterations = 3;
  const TrackerConfig d = handtrack::parseTrackerConfig(
      "%YAML:1.0\n---\nfilter:\n  seed: 9\n  sigma: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14]\n",
      "partial.yml", other);
  EXPECT_EQ(d.filter.seed, 9u);
  // 14 values are the paper's DOF: the thumb's keep the base's.
  for (int i = 0; i < kStateDim; ++i)
    EXPECT_EQ(d.filter.sigma[i], i < handtrack::kPaperStateDim ? i + 1.0 : 0.5) << i;
  expectSameExcept(d, other, {"filter.seed", "filter.sigma"});
  const TrackerConfig e = handtrack::parseTrackerConfig(
      "%YAML:1.0\n---\nfilter:\n  sigma: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17]\n",
      "partial.yml", other);
  for (int i = 0; i < kStateDim; ++i) EXPECT_EQ(e.filter.sigma[i], i + 1.0) << i;
  // The thumb fixed or tracked by the config, whatever the hand file says.
  const TrackerConfig f = handtrack::parseTrackerConfig("%YAML:1.0\n---\nhand:\n  thumb: fixed\n",
                                                        "partial.yml", other);
  EXPECT_EQ(f.hand.thumb, handtrack::HandParams::Thumb::kFixed);
  EXPECT_FALSE(handtrack::withHandParams(handtrack::HandModel::defaultModel(), f.hand).tracksThumb());
  EXPECT_EQ(other.hand.thumb, handtrack::HandParams::Thumb::kAsHandFile);
  EXPECT_EQ(handtrack::parseTrackerConfig("%YAML:1.0\n---\nhand:\n  thumb: hand_file\n", "partial.yml", f).hand.thumb,
            handtrack::HandParams::Thumb::kAsHandFile);
  EXPECT_TRUE(handtrack::withHandParams(handtrack::HandModel::defaultModel(), other.hand).tracksThumb());

  // An empty file changes nothing.
  expectSameExcept(handtrack::parseTrackerConfig("%YAML:1.0\n---\n", "empty.yml", other), other, {});
}

// parseTrackerConfig(yaml) must throw a handtrack::Error whose message names the source
// and every one of `names`.
void expectError(const std::string& body, const std::vector<std::string>& names) {
  const std::string source = "my-tracker-config.yml";
  SCOPED_TRACE(body);
  try {
    handtrack::parseTrackerConfig("%YAML:1.0\n---\n" + body, source, handtrack::defaultTrackerConfig());
    ADD_FAILURE() << "no error";
  } catch (const handtrack::Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(source), std::string::npos) << msg;
    for (const std::string& n : names) EXPECT_NE(msg.find(n), std::string::npos) << "'" << n << "' not in: " << msg;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a handtrack::Error: " << e.what();
  }
}

TEST(TrackerConfig, ErrorsNameTheSourceAndTheKey) {
  expectError("filter:\n  particle: 100\n", {"filter.particle"});
  expectError("filters:\n  particles: 100\n", {"filters"});
  expectError("particles: 100\n", {"particles"});
  expectError("rating:\n  lambda: abc\n", {"rating.lambda"});
  expectError("filter:\n  sigma: [6, 6, 8, 0.06, 0.06, 0.06, 0.2, 0.06, 0.2, 0.06, 0.2, -0.06, 0.2, 0.06]\n",
              {"filter.sigma"});
  expectError("filter:\n  sigma: [6, 6, 8, 0.06, 0.06, 0.06, 0.2, 0.06, 0.2, 0.06, 0.2, 0.06, 0.2]\n",
              {"filter.sigma"});
  expectError("filter:\n  sigma: 6\n", {"filter.sigma"});
  expectError("rating:\n  weight_edge: 0\n  weight_area: 0\n  weight_collision: 0\n", {"weight"});
  expectError("cues:\n  sat_lo: 200\n  sat_hi: 100\n", {"sat_lo"});
  expectError("cues:\n  hue_lo: 180\n", {"cues.hue_lo"});
  expectError("cues:\n  hue_hi: 200\n", {"cues.hue_hi"});
  expectError("filter:\n  particles: 0\n", {"filter.particles"});
  expectError("filter:\n  particles: 2.5\n", {"filter.particles"});
  expectError("filter:\n  sigma: [1, 2, 3]\n", {"filter.sigma", "14 or 17"});
  expectError("filter:\n  second_view_share: 2\n", {"filter.second_view_share"});
  expectError("hand:\n  thumb: loose\n", {"hand.thumb", "'tracked' or 'fixed'"});
  expectError("rating:\n  row_step: 3\n", {"rating.row_step", "1, 2 or 4"});
  expectError("cues:\n  wrist_cut_mm: -5\n", {"cues.wrist_cut_mm"});
  expectError("cues:\n  hand_pixel_budget: -1\n", {"cues.hand_pixel_budget"});
  expectError("rating:\n  weight_depth: 1.5\n", {"rating.weight_depth"});
  expectError("init:\n  size_check_frames: -1\n", {"init.size_check_frames"});
  expectError("init:\n  loss_frames: 0\n", {"init.loss_frames"});
  expectError("size:\n  lo: 1.2\n", {"size.lo", "size.hi"});
  expectError("output:\n  min_cutoff_hz: 0\n", {"output.min_cutoff_hz"});
  // Keys of experiments that lost, and internals that became fixed values, are unknown.
  for (const char* gone : {"filter:\n  refine_rounds: 5\n", "filter:\n  thumb_pace_frames: 20\n",
                           "filter:\n  resampling: factored\n", "cues:\n  stereo_block_size: 7\n",
                           "init:\n  min_on_skin: 0.9\n"})
    expectError(gone, {"unknown key"});
  expectError("filter: [\n", {});
}

TEST(TrackerConfig, LoadNamesAMissingFile) {
  const std::string path = ::testing::TempDir() + "/no-such-dir-handtrack/tracker.yml";
  try {
    handtrack::loadTrackerConfig(path);
    ADD_FAILURE() << "no error";
  } catch (const handtrack::Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(TrackerConfig, LoadReadsAPartialFileOverTheDefaults) {
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / ("handtrack_pf_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "tracker.yml").string();
  {
    std::ofstream out(path);
    out << "%YAML:1.0\n---\ninit:\n  iterations: 7\n";
  }
  const TrackerConfig c = handtrack::loadTrackerConfig(path);
  EXPECT_EQ(c.init.iterations, 7);
  expectSameExcept(c, handtrack::defaultTrackerConfig(), {"init.iterations"});
  {
    std::ofstream out(path);
    out << "%YAML:1.0\n---\ninit:\n  iteratons: 7\n";
  }
  try {
    handtrack::loadTrackerConfig(path);
    ADD_FAILURE() << "no error";
  } catch (const handtrack::Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("init.iteratons"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

// ---------------------------------------------------------------------------------------
// HandDetector

using handtrack::DetectorParams;
using handtrack::HandModel;
using handtrack::ViewCues;

DetectorParams detectorParams(const HandModel& model, const TrackerConfig& config) {
  DetectorParams p;  // as the tracker sets it up
  p.minPixels = config.init.minBlobPixels;
  p.palmRadiusMm = handtrack::palmRadiusMm(model);
  p.minDepthMm = model.limits().lo[kTz];
  p.maxDepthMm = model.limits().hi[kTz];
  return p;
}

// The model's palm centre for a state: the detector's hand-frame point in the camera frame.
Eigen::Vector3d palmCentre(const HandModel& model, const HandState& s) {
  return rotationOf(s) * handtrack::palmCentreInHand(model) + s.head<3>();
}

Eigen::Vector2d project(const handtrack::PinholeView& v, const Eigen::Vector3d& X) {
  const Eigen::Vector3d c = v.R * X + v.t;
  return {v.fx * c.x() / c.z() + v.cx, v.fy * c.y() / c.z() + v.cy};
}

ViewCues blank(const ViewCues& like) {
  ViewCues c = like;
  c.skin = cv::Mat1b(like.skin.size(), uchar{0});
  c.edge = cv::Mat1b(like.edge.size(), uchar{0});
  c.skinPixels = 0;
  return c;
}

const handtrack::Workload& syntheticWorkload() {
  static const handtrack::Workload w = [] {
    handtrack::WorkloadSpec spec;
    spec.particles = 1;  // only the rendered frame is used
    return handtrack::makeWorkload(spec);
  }();
  return w;
}

TEST(HandDetector, PalmCentreIsTheMiddleOfThePalm) {
  // Cross-check of the truth used below: halfway between the wrist (keypoint 0) and the
  // middle finger's knuckle (keypoint 9).
  const HandModel model = HandModel::defaultModel();
  const HandState s = withRotation(interiorState(), Eigen::Vector3d(0.3, -0.45, 0.1));
  const auto kp = model.keypoints(s);
  EXPECT_LT((palmCentre(model, s) - 0.5 * (kp[0] + kp[9])).norm(), 1e-9);
  EXPECT_GT(handtrack::palmRadiusMm(model), 30.0);
  EXPECT_LT(handtrack::palmRadiusMm(model), 55.0);
}

TEST(HandDetector, FindsTheRenderedHand) {
  const handtrack::Workload& w = syntheticWorkload();
  const DetectorParams p = detectorParams(w.model, w.config);
  const auto d = handtrack::detectHand(w.cues[0], w.cues[1], p);
  ASSERT_TRUE(d.has_value());
  const Eigen::Vector3d truth = palmCentre(w.model, w.truth);
  EXPECT_LT((d->palmCentre - truth).norm(), 25.0)
      << "detected " << d->palmCentre.transpose() << ", palm centre " << truth.transpose();
  // Each view's blob centre lies near where the palm centre projects (the palm's image
  // radius here is about 20 px).
  EXPECT_LT((Eigen::Vector2d(d->left.x, d->left.y) - project(w.cues[0].view, truth)).norm(), 12.0);
  EXPECT_LT((Eigen::Vector2d(d->right.x, d->right.y) - project(w.cues[1].view, truth)).norm(), 12.0);
}

TEST(HandDetector, FindsADarkHandAmongSkinColouredClutter) {
  // Render seed 2: a dark skin tone before clutter with skin-coloured shapes. The palm's
  // distance-transform peak lies 13 px apart in height between the views here (its plateau
  // is flat), which once made a small far shape the better-matching pair.
  handtrack::WorkloadSpec spec;
  spec.particles = 1;
  spec.seed = 2;
  spec.background = handtrack::Background::kClutter;
  spec.noiseSigma = 3;
  const handtrack::Workload w = handtrack::makeWorkload(spec);
  const auto d = handtrack::detectHand(w.cues[0], w.cues[1], detectorParams(w.model, w.config));
  ASSERT_TRUE(d.has_value());
  const Eigen::Vector3d truth = palmCentre(w.model, w.truth);
  EXPECT_LT((d->palmCentre - truth).norm(), 25.0)
      << "detected " << d->palmCentre.transpose() << ", palm centre " << truth.transpose();
  EXPECT_LT(std::fabs(d->left.y - d->right.y), 4.0) << "rectified views: the same palm row";
}

TEST(HandDetector, InitialStatePutsThePalmCentreAtTheDetection) {
  const handtrack::Workload& w = syntheticWorkload();
  const auto d = handtrack::detectHand(w.cues[0], w.cues[1], detectorParams(w.model, w.config));
  ASSERT_TRUE(d.has_value());
  const double depth = w.config.init.palmCentreDepthMm;
  const HandState s = handtrack::initialState(w.model, *d, depth);
  const Eigen::Vector3d centre = palmCentre(w.model, s);
  EXPECT_LT((centre - (d->palmCentre + Eigen::Vector3d(0, 0, depth))).norm(), 1e-6)
      << "initial palm centre " << centre.transpose() << ", detection " << d->palmCentre.transpose();
  EXPECT_LT((centre - palmCentre(w.model, w.truth)).norm(), 25.0);
  EXPECT_TRUE(s == w.model.limits().clamp(s)) << "outside the joint limits";
  // An open hand, turned in the image plane only.
  const HandState open = w.model.openHand(Eigen::Vector3d::Zero());
  EXPECT_TRUE((s.tail<8>().array() == open.tail<8>().array()).all()) << s.transpose();
  EXPECT_EQ(s[kRx], 0.0);
  EXPECT_EQ(s[kRy], 0.0);
}

TEST(HandDetector, NoSkinNoHand) {
  const handtrack::Workload& w = syntheticWorkload();
  const DetectorParams p = detectorParams(w.model, w.config);
  const ViewCues l = blank(w.cues[0]), r = blank(w.cues[1]);
  EXPECT_FALSE(handtrack::largestSkinBlob(l, p.minPixels).has_value());
  EXPECT_TRUE(handtrack::skinBlobs(l, p.minPixels, 5).empty());
  EXPECT_FALSE(handtrack::detectHand(l, r, p).has_value());
}

TEST(HandDetector, ABlobInOneViewOnlyIsNoHand) {
  const handtrack::Workload& w = syntheticWorkload();
  const DetectorParams p = detectorParams(w.model, w.config);
  ASSERT_TRUE(handtrack::detectHand(w.cues[0], w.cues[1], p).has_value());
  EXPECT_FALSE(handtrack::detectHand(w.cues[0], blank(w.cues[1]), p).has_value());
  EXPECT_FALSE(handtrack::detectHand(blank(w.cues[0]), w.cues[1], p).has_value());
  // The same picture in both views (no disparity: infinitely far) is no hand either, nor
  // is the left picture shifted 40 rows in the right view (no 3D point projects there).
  EXPECT_FALSE(handtrack::detectHand(w.cues[0], ViewCues{w.cues[1].view, w.cues[0].skin, w.cues[0].edge,
                                                         w.cues[0].skinPixels, w.cues[0].maxIntensity},
                                     p)
                   .has_value());
  ViewCues shifted = w.cues[1];
  shifted.skin = cv::Mat1b(w.cues[1].skin.size(), uchar{0});
  w.cues[1].skin(cv::Rect(0, 0, shifted.skin.cols, shifted.skin.rows - 40))
      .copyTo(shifted.skin(cv::Rect(0, 40, shifted.skin.cols, shifted.skin.rows - 40)));
  EXPECT_FALSE(handtrack::detectHand(w.cues[0], shifted, p).has_value());
}

// An empty cue image of the synthetic camera's view `v` with filled disks drawn in.
ViewCues disks(int v, const std::vector<std::pair<cv::Point, int>>& centreRadius) {
  ViewCues c = blank(syntheticWorkload().cues[v]);
  for (const auto& [centre, radius] : centreRadius) cv::circle(c.skin, centre, radius, cv::Scalar(1), cv::FILLED);
  c.skinPixels = cv::countNonZero(c.skin);
  return c;
}

TEST(HandDetector, SkinBlobsAreLargestFirst) {
  const ViewCues c = disks(0, {{{60, 60}, 10}, {{160, 120}, 30}, {{260, 60}, 20}, {{300, 200}, 3}});
  const auto all = handtrack::skinBlobs(c, 150, 5);
  ASSERT_EQ(all.size(), 3u);  // the radius-3 disk is below minPixels
  const std::array<cv::Point, 3> centres = {cv::Point(160, 120), cv::Point(260, 60), cv::Point(60, 60)};
  const std::array<double, 3> radii = {30, 20, 10};
  for (size_t i = 0; i < all.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_NEAR(all[i].x, centres[i].x, 1.0);
    EXPECT_NEAR(all[i].y, centres[i].y, 1.0);
    EXPECT_NEAR(all[i].radiusPx, radii[i], 1.5);
    EXPECT_NEAR(all[i].pixels, kPi * radii[i] * radii[i], 0.06 * kPi * radii[i] * radii[i]);
    if (i > 0) {
      EXPECT_GT(all[i - 1].pixels, all[i].pixels);
    }
  }
  const auto two = handtrack::skinBlobs(c, 150, 2);
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[0].pixels, all[0].pixels);
  EXPECT_EQ(two[1].pixels, all[1].pixels);
  const auto largest = handtrack::largestSkinBlob(c, 150);
  ASSERT_TRUE(largest.has_value());
  EXPECT_EQ(largest->pixels, all[0].pixels);
  EXPECT_FALSE(handtrack::largestSkinBlob(c, 4000).has_value());
}

TEST(HandDetector, TriangulatesAPalmSizedDiskPairAndRejectsOtherSizes) {
  const handtrack::Workload& w = syntheticWorkload();
  const handtrack::PinholeView& lv = w.cues[0].view;
  const handtrack::PinholeView& rv = w.cues[1].view;
  // A point seen at pixel (140, 110) on the left and 45 px further left on the right.
  const double disparity = 45;
  const double z = lv.fx * w.camera.baselineMm() / disparity;
  const Eigen::Vector3d X((140 - lv.cx) * z / lv.fx, (110 - lv.cy) * z / lv.fy, z);
  const Eigen::Vector2d pl = project(lv, X), pr = project(rv, X);
  ASSERT_NEAR(pl.x(), 140, 1e-6);
  ASSERT_NEAR(pr.x(), 95, 1e-6);
  ASSERT_NEAR(pr.y(), 110, 1e-6);
  const DetectorParams p = detectorParams(w.model, w.config);
  const double palmPx = p.palmRadiusMm * lv.fx / z;  // about 21 px
  const cv::Point cl(140, 110), cr(95, 110);
  {
    SCOPED_TRACE("palm-sized");
    const int r = static_cast<int>(std::lround(palmPx));
    const auto d = handtrack::detectHand(disks(0, {{cl, r}}), disks(1, {{cr, r}}), p);
    ASSERT_TRUE(d.has_value());
    EXPECT_LT((d->palmCentre - X).norm(), 2.0) << d->palmCentre.transpose() << " vs " << X.transpose();
    EXPECT_NEAR(d->left.x, 140, 1e-9);
    EXPECT_NEAR(d->right.x, 95, 1e-9);
  }
  for (const double share : {0.4, 2.4}) {
    SCOPED_TRACE("disks of " + std::to_string(share) + " palms");
    const int r = static_cast<int>(std::lround(share * palmPx));
    EXPECT_FALSE(handtrack::detectHand(disks(0, {{cl, r}}), disks(1, {{cr, r}}), p).has_value());
  }
  {
    SCOPED_TRACE("a palm among larger blobs seen by one camera only");
    const int r = static_cast<int>(std::lround(palmPx));
    const auto d = handtrack::detectHand(disks(0, {{{250, 60}, 45}, {cl, r}}),
                                         disks(1, {{{30, 200}, 28}, {cr, r}}), p);
    ASSERT_TRUE(d.has_value());
    EXPECT_LT((d->palmCentre - X).norm(), 2.0) << d->palmCentre.transpose();
  }
}

TEST(HandDetector, InitialStatePointsTheFingersAlongTheBlob) {
  // A palm disk with one thick finger stroke: the detector's finger direction, and the
  // initial state's fingers, follow the stroke.
  const HandModel model = HandModel::defaultModel();
  for (const double angle : {-kPi / 2, -kPi / 4, -3 * kPi / 4}) {
    SCOPED_TRACE("finger angle " + std::to_string(angle));
    ViewCues c = disks(0, {{{160, 150}, 20}});
    const cv::Point tip(160 + static_cast<int>(std::lround(70 * std::cos(angle))),
                        150 + static_cast<int>(std::lround(70 * std::sin(angle))));
    cv::line(c.skin, cv::Point(160, 150), tip, cv::Scalar(1), 12);
    const auto blob = handtrack::largestSkinBlob(c, 150);
    ASSERT_TRUE(blob.has_value());
    EXPECT_NEAR(blob->fingerAngle, angle, 0.15);
    handtrack::HandDetection d;
    d.palmCentre = Eigen::Vector3d(0, 0, 500);
    d.left = d.right = *blob;
    const HandState s = handtrack::initialState(model, d, 10.0);
    const auto kp = model.keypoints(s);
    const Eigen::Vector3d finger = kp[12] - kp[9];  // middle finger, knuckle to tip
    EXPECT_NEAR(std::atan2(finger.y(), finger.x()), blob->fingerAngle, 0.1);
  }
}

const std::string kStb = std::string(HANDTRACK_TEST_DATA_DIR) + "/stb_b1counting_frame0";

Eigen::Vector3d stbPalmCentre() {
  std::ifstream in(kStb + "/truth.jsonl");
  std::string line;
  std::getline(in, line);
  const auto j = nlohmann::json::parse(line);
  const auto& p = j.at("keypoints_mm").at(0);  // STB keypoint 0: the palm centre
  return {p.at(0).get<double>(), p.at(1).get<double>(), p.at(2).get<double>()};
}

TEST(HandDetector, FindsTheHandOfTheRealFrameBesideALargerFace) {
  const handtrack::StereoCamera cam = handtrack::StereoCamera::load(kStb + "/calib.yml");
  const TrackerConfig config = handtrack::defaultTrackerConfig();
  ViewCues cues[2];
  for (const int v : {handtrack::kLeft, handtrack::kRight}) {
    const cv::Mat frame = cv::imread(kStb + (v == handtrack::kLeft ? "/left/000000.png" : "/right/000000.png"));
    ASSERT_FALSE(frame.empty());
    handtrack::CueExtractor(cam, v, config.cues).extract(frame, cues[v]);
  }
  const HandModel model = HandModel::defaultModel();
  const DetectorParams p = detectorParams(model, config);
  const Eigen::Vector3d truth = stbPalmCentre();

  // The largest skin blob of the left view is the face, not the hand.
  const auto largest = handtrack::largestSkinBlob(cues[0], p.minPixels);
  ASSERT_TRUE(largest.has_value());
  const Eigen::Vector2d palmPx = project(cues[0].view, truth);
  EXPECT_GT((Eigen::Vector2d(largest->x, largest->y) - palmPx).norm(), 60.0)
      << "largest blob at " << largest->x << "," << largest->y << ", palm at " << palmPx.transpose();

  const auto d = handtrack::detectHand(cues[0], cues[1], p);
  ASSERT_TRUE(d.has_value());
  EXPECT_GT(largest->pixels, d->left.pixels) << "the face is the larger blob";
  EXPECT_LT((d->palmCentre - truth).norm(), 40.0)
      << "detected " << d->palmCentre.transpose() << ", palm centre " << truth.transpose();
}

}  // namespace

using handtrack::ProbeGains;

// The shape fit's test of a probe (ShapeFitParams::margin): the mean gain in standard
// errors, nothing before kMinProbes probes; gains that go either way by chance stay below a
// margin however large they are, the same gain made steadily passes it.
TEST(ShapeFit, AProbeMovesOnASteadyGainNotOnALargeNoisyOne) {
  ProbeGains steady, noisy;
  const double noise[] = {1.5, -1.2, 1.8, -1.0, 1.1, -1.6, 1.4, -0.9};
  for (int i = 0; i < ProbeGains::kMinProbes - 1; ++i) steady.add(0, 0.3 + 0.02 * i);
  EXPECT_EQ(steady.confidence(0), 0.0) << "too few probes";
  steady.add(0, 0.32);
  for (const double g : noise) noisy.add(0, g);
  EXPECT_GT(steady.confidence(0), 2.5);
  EXPECT_LT(std::abs(noisy.confidence(0)), 1.0);
  EXPECT_NEAR(noisy.mean(0), 0.1375, 1e-12);
  EXPECT_EQ(steady.confidence(1), 0.0) << "the other direction has no probes";
}

// The fit's last word: where the parabola through the mean gains of the two probes (a step
// up, a step down) and the current value peaks, in steps; nowhere unless it curves down.
TEST(ShapeFit, TheShapeFreezesWhereTheEvidencePeaksBetweenItsProbes) {
  const auto gains = [](double up, double down) {
    ProbeGains g;
    for (int i = 0; i < ProbeGains::kMinProbes; ++i) {
      g.add(0, up);
      g.add(1, down);
    }
    return g;
  };
  EXPECT_DOUBLE_EQ(gains(-1.0, -1.0).peak(), 0.0);           // at the peak
  EXPECT_DOUBLE_EQ(gains(-0.5, -1.5).peak(), 0.25);          // a quarter step up
  EXPECT_DOUBLE_EQ(gains(-1.5, -0.5).peak(), -0.25);
  EXPECT_DOUBLE_EQ(gains(0.9, -1.0).peak(), 0.5);            // beyond the probe: held at half a step
  EXPECT_DOUBLE_EQ(gains(0.5, 0.5).peak(), 0.0);             // a dip: no peak
  ProbeGains few;
  few.add(0, -0.5);
  few.add(1, -1.5);
  EXPECT_DOUBLE_EQ(few.peak(), 0.0);
}
