#include "handtrack/filter/particle_set.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>

namespace handtrack {
namespace {

bool explores(Explore what, int dof) {
  switch (what) {
    case Explore::kAll: return true;
    case Explore::kPose: return dof < kIndexFlex;
    case Explore::kHand: return dof >= kIndexFlex;
  }
  return false;
}

}  // namespace

void diffuse(HandState& s, const HandState& sigma, Explore what, const JointLimits& limits,
             std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < kStateDim; ++i) {
    if (i >= kRx && i <= kRz) continue;
    // A DOF its limits hold (the fixed thumb) draws nothing: the stream of random numbers,
    // and so the paper model's output, stays as without it.
    if (limits.lo[i] == limits.hi[i]) continue;
    if (explores(what, i)) s[i] += sigma[i] * n(rng);
  }
  if (explores(what, kRx)) {
    const Eigen::Vector3d w(sigma[kRx] * n(rng), sigma[kRy] * n(rng), sigma[kRz] * n(rng));
    const double a = w.norm();
    if (a > 1e-12) setHandRotation(s, Eigen::Quaterniond(Eigen::AngleAxisd(a, w / a)) * handRotation(s));
  }
  s = limits.clamp(s);
}

void normaliseWeights(const std::vector<float>& pi, std::vector<double>& weights) {
  weights.resize(pi.size());
  const double sum = std::accumulate(pi.begin(), pi.end(), 0.0);
  for (size_t i = 0; i < pi.size(); ++i)
    weights[i] = sum > 0 ? pi[i] / sum : 1.0 / static_cast<double>(pi.size());
}

HandState weightedMean(const ParticleSet& set) {
  HandState mean = HandState::Zero();
  if (set.states.empty()) return mean;
  size_t best = 0;
  for (size_t i = 1; i < set.size(); ++i)
    if (set.weights[i] > set.weights[best]) best = i;
  const Eigen::Quaterniond ref = handRotation(set.states[best]);
  Eigen::Vector4d q = Eigen::Vector4d::Zero();
  for (size_t i = 0; i < set.size(); ++i) {
    mean += set.weights[i] * set.states[i];
    Eigen::Vector4d qi = handRotation(set.states[i]).coeffs();
    if (qi.dot(ref.coeffs()) < 0) qi = -qi;  // q and -q are the same rotation
    q += set.weights[i] * qi;
  }
  setHandRotation(mean, Eigen::Quaterniond(q[3], q[0], q[1], q[2]));
  return mean;
}

double weightedMeanSize(const ParticleSet& set) {
  if (set.sizes.empty()) return 1.0;
  double s = 0;
  for (size_t i = 0; i < set.size(); ++i) s += set.weights[i] * set.sizes[i];
  return s;
}

double effectiveSampleSize(const std::vector<double>& weights) {
  double s2 = 0;
  for (double w : weights) s2 += w * w;
  return s2 > 0 ? 1.0 / s2 : 0.0;
}

}  // namespace handtrack
