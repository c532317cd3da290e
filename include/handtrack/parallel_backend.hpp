// Parallel rating (paper IV.F, "multiple rating threads on each node"): the reference
// rating split over the cores, one chunk of particles per thread. Each particle is rated
// exactly as by the reference, so results are identical to it whatever the thread count.
#pragma once
#include <memory>
#include <vector>

#include "handtrack/rating_backend.hpp"

namespace handtrack {

class ParallelCpuBackend final : public RatingBackend {
 public:
  // threads <= 0: as many as OpenCV's thread pool has.
  ParallelCpuBackend(const HandModel& model, const RatingParams& params, int threads = 0);
  std::string name() const override;
  void rate(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
            std::vector<ParticleRating>& out) override;

 private:
  std::vector<std::unique_ptr<ReferenceBackend>> workers_;
};

}  // namespace handtrack
