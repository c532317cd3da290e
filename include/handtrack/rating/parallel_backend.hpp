// Parallel rating (paper IV.F, "multiple rating threads on each node") on the CPU: particles
// split over the cores, each view rated by the row algorithm (row_masks.hpp) instead of a
// pixel buffer. Its sums equal the reference's exactly, whatever the thread count.
#pragma once
#include <vector>

#include "handtrack/rating/rating_backend.hpp"
#include "handtrack/rating/row_masks.hpp"

namespace handtrack {

class ParallelCpuBackend final : public RatingBackend {
 public:
  // threads <= 0: as many as OpenCV's thread pool has.
  ParallelCpuBackend(HandModel model, RatingParams params, int threads = 0);
  std::string name() const override;
  void rate(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
            std::vector<ParticleRating>& out, const std::vector<double>& sizes = {}) override;
  void ratePairs(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
                 const std::vector<uint32_t>& pairs, std::vector<ParticleRating>& out,
                 const std::vector<double>& sizes = {}) override;
  void setModel(const HandModel& model) override { model_ = model; }

 private:
  // Sums and collision of each particle in the views its mask lists.
  void rateListed(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
                  const std::vector<uint32_t>& listed, std::vector<ParticleRating>& out,
                  const std::vector<double>& sizes);

  HandModel model_;
  RatingParams params_;
  int threads_ = 1;
  std::vector<RowCues> rowCues_;  // one per view, rebuilt when the view's images change
  std::vector<const uint8_t*> rowCuesOf_;
  std::vector<int64_t> rowCuesSequence_;
};

}  // namespace handtrack
