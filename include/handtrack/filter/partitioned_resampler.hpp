// Resampling for the next iteration (paper IV.E). Partitioned: the set is split in two;
// set 1 draws its global pose from all particles by weight and takes the last mean finger
// configuration, set 2 draws its fingers and thumb by weight and takes the last mean pose;
// both then merge. Factored (Isard and Blake's plain resampling) is kept for comparison and
// for the search on a newly found hand.
#pragma once
#include <random>

#include "handtrack/filter/particle_set.hpp"

namespace handtrack {

enum class ResamplingMode { kPartitioned, kFactored };

struct ResampledSet {
  ParticleSet set;              // uniform weights
  std::vector<Explore> explore; // which DOFs each new particle should diffuse
};

class PartitionedResampler {
 public:
  // perFingerShare: the share of set 2 that draws each finger and the thumb from a particle
  // of its own, by weight
  // (partitioned sampling down to the fingers): where the fingers are seen apart the weight
  // is nearly a product over them, so a good finger is kept though its particle's others
  // were poor. The rest draw them all from one particle, as the paper.
  PartitionedResampler(ResamplingMode mode, double poseFraction, double perFingerShare = 0.0)
      : mode_(mode), poseFraction_(poseFraction), perFingerShare_(perFingerShare) {}

  // `mean` is the estimate of this iteration (eq. 6). Size factors, where the set has them,
  // go with the global pose: set 1 draws them with it, set 2 takes their weighted mean.
  ResampledSet resample(const ParticleSet& rated, const HandState& mean, std::mt19937_64& rng) const;

  ResamplingMode mode() const { return mode_; }
  // The same with every finger-set particle drawing its fingers from one particle (the paper's).
  PartitionedResampler joint() const { return PartitionedResampler(mode_, poseFraction_); }

 private:
  ResamplingMode mode_;
  double poseFraction_;  // share of particles in set 1 (pose)
  double perFingerShare_;
};

// Systematic (low-variance) resampling: `count` indices drawn in proportion to `weights`.
std::vector<size_t> systematicResample(const std::vector<double>& weights, size_t count,
                                       std::mt19937_64& rng);

}  // namespace handtrack
