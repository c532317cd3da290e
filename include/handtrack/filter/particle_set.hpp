// The particle set S = {(s_n, pi_n)} of the paper (II.C, IV.D-E): states and normalised
// weights, prediction by diffusion, and the weighted mean of eq. 6.
#pragma once
#include <random>
#include <vector>

#include "handtrack/model/hand_state.hpp"

namespace handtrack {

struct ParticleSet {
  std::vector<HandState> states;
  std::vector<double> weights;  // normalised to sum 1
  // Each particle's hand size factor (HandModel::segments), fitted with the global pose;
  // empty: all 1 (the model's size).
  std::vector<double> sizes;

  size_t size() const { return states.size(); }
};

// Which DOFs a particle explores: set 1 of the partitioned resampler moves the global pose,
// set 2 the fingers and thumb (kHand); plain (factored) resampling moves all.
enum class Explore { kAll, kPose, kHand };

// Diffusion of one frame: s += N(0, sigma) per DOF (the rotation composed as a small
// rotation rather than added to the rotation vector), then clamped to the limits.
void diffuse(HandState& s, const HandState& sigma, Explore what, const JointLimits& limits,
             std::mt19937_64& rng);

// pi_n -> weights summing to 1. All-zero ratings give uniform weights.
void normaliseWeights(const std::vector<float>& pi, std::vector<double>& weights);

// Eq. 6, with the orientation averaged as a rotation (sign-aligned quaternion mean) instead
// of averaging rotation vectors, which is wrong near +-pi.
HandState weightedMean(const ParticleSet& set);

// The weighted mean of the size factors (1 when the set carries none).
double weightedMeanSize(const ParticleSet& set);

// Effective sample size 1 / sum w^2: N for uniform weights, 1 when one particle has all.
double effectiveSampleSize(const std::vector<double>& weights);

}  // namespace handtrack
