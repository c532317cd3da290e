#include "handtrack/rating/rating_backend.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "handtrack/common/errors.hpp"

namespace handtrack {

float areaCue(const CueSums& s, const ViewCues& v, int rowStep) {
  if (v.skinPixels <= 0) return 0.f;
  const double found = s.skinHits;                      // mu^a, eq. 1
  const double missing = double(s.areaPixels) - found;  // mu^m, eq. 2
  // |Phi^a| on the rated rows, taken as |Phi^a| / rowStep: a constant of the frame, so it
  // scales the cue alike for every particle.
  const double skin = double(v.skinPixels) / rowStep;
  return static_cast<float>(std::max(found - missing, 0.0) / skin);  // eq. 3
}

float edgeCue(const CueSums& s, const ViewCues& v) {
  if (s.edgePixels == 0 || v.maxIntensity <= 0) return 0.f;
  const double max2 = double(v.maxIntensity) * v.maxIntensity;
  return static_cast<float>(double(s.edgeEnergy) / (double(s.edgePixels) * max2));  // eq. 4
}

void combineRating(const std::vector<const ViewCues*>& views, const RatingParams& p,
                   ParticleRating& r) {
  double a = 0, e = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    a += areaCue(r.views[i], *views[i], p.zbuffer.rowStep);
    e += edgeCue(r.views[i], *views[i]);
  }
  const double n = views.empty() ? 1.0 : double(views.size());
  r.area = static_cast<float>(a / n);
  r.edge = static_cast<float>(e / n);
  const std::optional<float> depth =
      p.weightDepth > 0.f ? depthCue(r.views, views, p.zbuffer.depthCapMm) : std::nullopt;
  r.depth = depth.value_or(0.f);
  const double wd = depth ? double(p.weightDepth) : 0.0;
  const double wsum = double(p.weightEdge) + p.weightArea + p.weightCollision + wd;
  const double mix = (p.weightEdge * r.edge + p.weightArea * r.area +
                      p.weightCollision * r.collision + wd * r.depth) / wsum;
  r.mix = static_cast<float>(mix);
  r.pi = static_cast<float>(std::exp(-double(p.lambda) * (1.0 - mix)));  // eq. 5
}

std::optional<float> depthCue(const std::vector<CueSums>& sums,
                              const std::vector<const ViewCues*>& views, float capMm) {
  bool measured = false;
  uint64_t pixels = 0, residual = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    if (views[i]->depth.empty()) continue;
    measured = true;
    pixels += sums[i].depthPixels;
    residual += sums[i].depthResidual;
  }
  if (!measured) return std::nullopt;
  if (pixels == 0) return 0.f;
  return static_cast<float>(1.0 - 0.1 * double(residual) / (double(pixels) * double(capMm)));
}

void checkSizes(const std::vector<double>& sizes, size_t particles) {
  if (!sizes.empty() && sizes.size() != particles)
    throw Error("rating: " + std::to_string(sizes.size()) + " size factors for " +
                std::to_string(particles) + " particles");
}

double sizeOf(const std::vector<double>& sizes, size_t n) { return sizes.empty() ? 1.0 : sizes[n]; }

std::vector<uint32_t> listedViews(size_t particles, size_t views, const std::vector<uint32_t>& pairs) {
  if (views > 32) throw Error("ratePairs: at most 32 views");
  std::vector<uint32_t> m(particles, 0u);
  for (const uint32_t p : pairs) {
    if (p >= particles * views)
      throw Error("ratePairs: pair " + std::to_string(p) + " beyond " + std::to_string(particles) +
                  " particles in " + std::to_string(views) + " views");
    m[p / views] |= 1u << (p % views);
  }
  return m;
}

void RatingBackend::ratePairs(const std::vector<HandState>& particles,
                              const std::vector<const ViewCues*>& views,
                              const std::vector<uint32_t>& pairs, std::vector<ParticleRating>& out,
                              const std::vector<double>& sizes) {
  checkSizes(sizes, particles.size());
  const std::vector<uint32_t> listed = listedViews(particles.size(), views.size(), pairs);
  out.assign(particles.size(), ParticleRating{});
  for (ParticleRating& r : out) r.views.assign(views.size(), CueSums{});
  std::vector<HandState> subset;
  std::vector<double> subsetSizes;
  std::vector<size_t> index;
  std::vector<ParticleRating> rated;
  for (size_t v = 0; v < views.size(); ++v) {
    subset.clear();
    subsetSizes.clear();
    index.clear();
    for (size_t i = 0; i < particles.size(); ++i)
      if ((listed[i] >> v) & 1u) {
        subset.push_back(particles[i]);
        subsetSizes.push_back(sizeOf(sizes, i));
        index.push_back(i);
      }
    if (subset.empty()) continue;
    rate(subset, {views[v]}, rated, subsetSizes);
    for (size_t j = 0; j < index.size(); ++j) {
      out[index[j]].views[v] = rated[j].views[0];
      out[index[j]].collision = rated[j].collision;
    }
  }
}

ReferenceBackend::ReferenceBackend(HandModel model, RatingParams params)
    : model_(std::move(model)), params_(params) {}

CueSums ReferenceBackend::rateView(const Segments& segs, const ViewCues& v, ZBuffer& zbuf) const {
  const ProjectedSegments projected = projectSegments(segs, v.view);
  rasterise(projected, v.skin.cols, v.skin.rows, params_.zbuffer, zbuf);
  CueSums s;
  for (int y = 0; y < zbuf.roi.height; ++y) {
    for (int x = 0; x < zbuf.roi.width; ++x) {
      const uint8_t label = zbuf.label(y, x);
      if (label == kNothing) continue;
      const int gx = x + zbuf.roi.x, gy = y + zbuf.roi.y;
      ++s.areaPixels;
      s.skinHits += v.skin(gy, gx) ? 1u : 0u;
      if (label == kEdge) {
        const uint32_t e = v.edge(gy, gx);
        ++s.edgePixels;
        s.edgeEnergy += e * e;
      }
      if (!v.depth.empty() && std::isfinite(v.depth(gy, gx))) {
        ++s.depthPixels;
        s.depthResidual += surfaceDepthResidual(projected[zbuf.segment(y, x)], gx, gy, v.depth(gy, gx),
                                                params_.zbuffer.depthCapMm, v.skin.rows);
      }
    }
  }
  return s;
}

void ReferenceBackend::rate(const std::vector<HandState>& particles,
                            const std::vector<const ViewCues*>& views,
                            std::vector<ParticleRating>& out, const std::vector<double>& sizes) {
  out.resize(particles.size());
  rateRange(particles, views, 0, particles.size(), out, sizes);
}

void ReferenceBackend::ratePairs(const std::vector<HandState>& particles,
                                 const std::vector<const ViewCues*>& views,
                                 const std::vector<uint32_t>& pairs, std::vector<ParticleRating>& out,
                                 const std::vector<double>& sizes) {
  checkSizes(sizes, particles.size());
  const std::vector<uint32_t> listed = listedViews(particles.size(), views.size(), pairs);
  out.assign(particles.size(), ParticleRating{});
  for (size_t n = 0; n < particles.size(); ++n) {
    ParticleRating& r = out[n];
    r.views.assign(views.size(), CueSums{});
    if (listed[n] == 0u) continue;
    const Segments segs = model_.segments(particles[n], sizeOf(sizes, n));
    for (size_t v = 0; v < views.size(); ++v)
      if ((listed[n] >> v) & 1u) r.views[v] = rateView(segs, *views[v], scratch_);
    r.collision = static_cast<float>(collisionCue(segs, params_.collision, model_.tracksThumb()));
  }
}

void ReferenceBackend::rateRange(const std::vector<HandState>& particles,
                                 const std::vector<const ViewCues*>& views, size_t begin,
                                 size_t end, std::vector<ParticleRating>& out,
                                 const std::vector<double>& sizes) {
  checkSizes(sizes, particles.size());
  for (size_t n = begin; n < end; ++n) {
    const Segments segs = model_.segments(particles[n], sizeOf(sizes, n));
    ParticleRating& r = out[n];
    r.views.resize(views.size());
    for (size_t v = 0; v < views.size(); ++v) r.views[v] = rateView(segs, *views[v], scratch_);
    r.collision = static_cast<float>(collisionCue(segs, params_.collision, model_.tracksThumb()));
    combineRating(views, params_, r);
  }
}

}  // namespace handtrack
