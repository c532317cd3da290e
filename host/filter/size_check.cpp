// Whether the model is the hand's size (size_check.hpp).
#include "handtrack/filter/size_check.hpp"

#include <algorithm>
#include <cstdio>

namespace handtrack {
namespace {

double median(std::vector<double> v) {
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  if (v.size() % 2) return v[m];
  return 0.5 * (v[m] + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m)));
}

}  // namespace

SizeSample sizeSample(const std::vector<CueSums>& atSize, const std::vector<CueSums>& grown,
                      double gapMm, bool depthHeld, int rowStep) {
  SizeSample s;
  s.gapMm = gapMm;
  s.depthHeld = depthHeld;
  s.onSkin = 1.0;
  s.skinBeyond = 1.0;
  const auto smallest = std::min_element(atSize.begin(), atSize.end(), [](const CueSums& a, const CueSums& b) {
    return a.areaPixels < b.areaPixels;
  });
  s.modelPixels = smallest == atSize.end() ? 0.0 : double(smallest->areaPixels) * rowStep;
  const size_t views = std::min(atSize.size(), grown.size());
  for (size_t v = 0; v < views; ++v) {
    const CueSums& a = atSize[v];
    const CueSums& g = grown[v];
    if (a.areaPixels > 0) s.onSkin = std::min(s.onSkin, double(a.skinHits) / a.areaPixels);
    // The shell: what the grown model covers beyond the model. Its skin may be negative
    // (the grown fingers hide skin the model's palm covered); no shell, no skin beyond.
    const double shell = double(g.areaPixels) - a.areaPixels;
    const double beyond = shell > 0 ? (double(g.skinHits) - a.skinHits) / shell : 0.0;
    s.skinBeyond = std::min(s.skinBeyond, beyond);
  }
  if (views == 0) s.skinBeyond = 0.0;
  return s;
}

std::optional<SizeMismatch> sizeMismatch(const std::vector<SizeSample>& recent,
                                         const SizeCheckParams& p) {
  if (p.frames <= 0 || recent.empty()) return std::nullopt;
  const size_t n = std::min(recent.size(), static_cast<size_t>(p.frames));
  std::vector<double> on, beyond, gap, pixels;
  size_t held = 0;
  for (size_t i = recent.size() - n; i < recent.size(); ++i) {
    on.push_back(recent[i].onSkin);
    beyond.push_back(recent[i].skinBeyond);
    gap.push_back(recent[i].gapMm);
    pixels.push_back(recent[i].modelPixels);
    held += recent[i].depthHeld ? 1 : 0;
  }
  const double o = median(on), b = median(beyond), g = median(gap);
  char text[240];
  if (2 * held > n) {
    // Held at the skin's depth by the depth cue: the outline alone, where it is large enough.
    if (median(pixels) < p.heldMinPixels) return std::nullopt;
    if (o < p.heldMinOnSkin) {
      std::snprintf(text, sizeof text,
                    "model larger than the hand: %.1f %% of it on skin (under "
                    "%.1f %%) at the skin's stereo depth (track --fit-hand)",
                    100 * o, 100 * p.heldMinOnSkin);
      return SizeMismatch{true, text};
    }
    if (b > p.heldMaxSkinBeyond) {
      std::snprintf(text, sizeof text,
                    "model smaller than the hand: the skin goes on past its outline (%.0f %% of "
                    "the shell %.0f %% out, over %.0f %%) at the skin's "
                    "stereo depth (track --fit-hand)",
                    100 * b, 100 * (kShellGrowth - 1), 100 * p.heldMaxSkinBeyond);
      return SizeMismatch{false, text};
    }
    return std::nullopt;
  }
  if (o < p.minOnSkin && g < -p.farGapMm) {
    std::snprintf(text, sizeof text,
                  "model larger than the hand: %.1f %% of it on skin (under "
                  "%.1f %%), %.0f mm behind the skin (track --fit-hand)",
                  100 * o, 100 * p.minOnSkin, -g);
    return SizeMismatch{true, text};
  }
  if (b > p.maxSkinBeyond && g > p.nearGapMm) {
    std::snprintf(text, sizeof text,
                  "model smaller than the hand: the skin goes on past its outline (%.0f %% of "
                  "the shell %.0f %% out, over %.0f %%), %.0f mm in front "
                  "of the skin (track --fit-hand)",
                  100 * b, 100 * (kShellGrowth - 1), 100 * p.maxSkinBeyond, g);
    return SizeMismatch{false, text};
  }
  return std::nullopt;
}

}  // namespace handtrack
