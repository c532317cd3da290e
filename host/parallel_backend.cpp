#include "handtrack/parallel_backend.hpp"

#include <algorithm>
#include <opencv2/core/utility.hpp>

namespace handtrack {

ParallelCpuBackend::ParallelCpuBackend(const HandModel& model, const RatingParams& params,
                                       int threads) {
  const int n = threads > 0 ? threads : std::max(1, cv::getNumThreads());
  for (int i = 0; i < n; ++i) workers_.push_back(std::make_unique<ReferenceBackend>(model, params));
}

std::string ParallelCpuBackend::name() const {
  return "cpu (" + std::to_string(workers_.size()) + " threads)";
}

void ParallelCpuBackend::rate(const std::vector<HandState>& particles,
                              const std::vector<const ViewCues*>& views,
                              std::vector<ParticleRating>& out) {
  out.resize(particles.size());
  const int chunks = static_cast<int>(workers_.size());
  const size_t per = (particles.size() + workers_.size() - 1) / workers_.size();
  cv::parallel_for_(cv::Range(0, chunks), [&](const cv::Range& r) {
    for (int c = r.start; c < r.end; ++c) {
      const size_t begin = std::min(particles.size(), static_cast<size_t>(c) * per);
      const size_t end = std::min(particles.size(), begin + per);
      workers_[static_cast<size_t>(c)]->rateRange(particles, views, begin, end, out);
    }
  }, chunks);
}

}  // namespace handtrack
