#include "handtrack/rating/parallel_backend.hpp"

#include <algorithm>
#include <opencv2/core/utility.hpp>

namespace handtrack {

ParallelCpuBackend::ParallelCpuBackend(HandModel model, RatingParams params, int threads)
    : model_(std::move(model)),
      params_(params),
      threads_(threads > 0 ? threads : std::max(1, cv::getNumThreads())) {}

std::string ParallelCpuBackend::name() const {
  return "cpu (" + std::to_string(threads_) + " threads, row masks)";
}

void ParallelCpuBackend::rate(const std::vector<HandState>& particles,
                              const std::vector<const ViewCues*>& views,
                              std::vector<ParticleRating>& out, const std::vector<double>& sizes) {
  const uint32_t all = views.size() >= 32 ? ~0u : (1u << views.size()) - 1u;
  rateListed(particles, views, std::vector<uint32_t>(particles.size(), all), out, sizes);
  for (ParticleRating& r : out) combineRating(views, params_, r);
}

void ParallelCpuBackend::ratePairs(const std::vector<HandState>& particles,
                                   const std::vector<const ViewCues*>& views,
                                   const std::vector<uint32_t>& pairs, std::vector<ParticleRating>& out,
                                   const std::vector<double>& sizes) {
  rateListed(particles, views, listedViews(particles.size(), views.size(), pairs), out, sizes);
}

void ParallelCpuBackend::rateListed(const std::vector<HandState>& particles,
                                    const std::vector<const ViewCues*>& views,
                                    const std::vector<uint32_t>& listed, std::vector<ParticleRating>& out,
                                    const std::vector<double>& sizes) {
  checkSizes(sizes, particles.size());
  out.resize(particles.size());
  // Row cues once per frame and view (ViewCues::sequence says when images change).
  rowCues_.resize(views.size());
  rowCuesOf_.resize(views.size(), nullptr);
  rowCuesSequence_.resize(views.size(), -2);
  for (size_t v = 0; v < views.size(); ++v) {
    const ViewCues& c = *views[v];
    if (c.sequence >= 0 && rowCuesOf_[v] == c.skin.data && rowCuesSequence_[v] == c.sequence) continue;
    computeRowCues(c, rowCues_[v]);
    rowCuesOf_[v] = c.skin.data;
    rowCuesSequence_[v] = c.sequence;
  }
  // Several chunks a thread, so that a thread whose particles cost more does not leave
  // the others idle at the end.
  const int chunks = threads_ == 1 ? 1 : 8 * threads_;
  const size_t per = (particles.size() + static_cast<size_t>(chunks) - 1) / static_cast<size_t>(chunks);
  cv::parallel_for_(cv::Range(0, chunks), [&](const cv::Range& r) {
    for (int c = r.start; c < r.end; ++c) {
      const size_t begin = std::min(particles.size(), static_cast<size_t>(c) * per);
      const size_t end = std::min(particles.size(), begin + per);
      for (size_t n = begin; n < end; ++n) {
        ParticleRating& pr = out[n];
        pr.views.resize(views.size());
        std::fill(pr.views.begin(), pr.views.end(), CueSums{});
        pr.collision = 1.f;
        if (listed[n] == 0u) continue;
        const Segments segs = model_.segments(particles[n], sizeOf(sizes, n));
        for (size_t v = 0; v < views.size(); ++v)
          if ((listed[n] >> v) & 1u)
            pr.views[v] = rateViewByRows(projectSegments(segs, views[v]->view), rowCues_[v], params_.zbuffer);
        pr.collision = static_cast<float>(collisionCue(segs, params_.collision, model_.tracksThumb()));
      }
    }
  }, chunks);
}

}  // namespace handtrack
