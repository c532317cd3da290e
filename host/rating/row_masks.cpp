#include "handtrack/rating/row_masks.hpp"

#include <cmath>
#include <string>

#include "handtrack/common/errors.hpp"
#include "z_buffer_rows.hpp"

namespace handtrack {

static_assert(kCueRowWords == HT_CUE_ROW_WORDS, "row_masks.hpp and z_buffer_rows.h disagree on the cue row");
static_assert(kCueSums == HT_NUM_SUMS, "row_masks.hpp and z_buffer_rows.h disagree on the sums");

void computeRowCues(const ViewCues& v, RowCues& out) {
  if (v.skin.cols > kMaxRowMaskWidth)
    throw Error("processing images of " + std::to_string(v.skin.cols) + " pixels width are wider than the " +
                std::to_string(kMaxRowMaskWidth) + " the rating supports; lower the processing resolution");
  out.width = v.skin.cols;
  out.height = v.skin.rows;
  out.cueBits.assign(static_cast<size_t>(out.height) * HT_CUE_ROW_WORDS, 0);
  const size_t pixels = static_cast<size_t>(out.height) * static_cast<size_t>(out.width);
  out.edgeEnergy.resize(pixels);
  out.depth.assign(pixels, 0.f);
  const bool withDepth = !v.depth.empty();
  if (withDepth && v.depth.size() != v.skin.size())
    throw Error("the depth image (" + std::to_string(v.depth.cols) + "x" + std::to_string(v.depth.rows) +
                ") is not the size of the skin mask (" + std::to_string(v.skin.cols) + "x" +
                std::to_string(v.skin.rows) + ")");
  for (int y = 0; y < out.height; ++y) {
    const uint8_t* skin = v.skin.ptr<uint8_t>(y);
    const uint8_t* edge = v.edge.ptr<uint8_t>(y);
    uint64_t* bits = &out.cueBits[static_cast<size_t>(y) * HT_CUE_ROW_WORDS];
    uint16_t* e2 = &out.edgeEnergy[static_cast<size_t>(y) * static_cast<size_t>(out.width)];
    for (int x = 0; x < out.width; ++x) {
      if (skin[x]) bits[x / 64] |= uint64_t(1) << (x % 64);
      e2[x] = static_cast<uint16_t>(edge[x] * edge[x]);
      if (edge[x]) bits[HT_SKIN_WORDS + x / 64] |= uint64_t(1) << (x % 64);
    }
    if (!withDepth) continue;
    const float* depth = v.depth.ptr<float>(y);
    float* d = &out.depth[static_cast<size_t>(y) * static_cast<size_t>(out.width)];
    for (int x = 0; x < out.width; ++x) {
      if (!std::isfinite(depth[x])) continue;
      bits[2 * HT_SKIN_WORDS + x / 64] |= uint64_t(1) << (x % 64);
      d[x] = depth[x];
    }
  }
}

// A population count instruction where the CPU has one (chosen at load time); same sums.
__attribute__((target_clones("popcnt", "default")))
CueSums rateViewByRows(const ProjectedSegments& segs, const RowCues& cues, const ZBufferParams& p) {
  rows::HtShape shapes[kNumSegments];
  for (int i = 0; i < kNumSegments; ++i) shapes[i] = rows::shapeOf(segs[i], cues.height);
  unsigned int s[HT_NUM_SUMS];
  rows::ht_rate_rows(shapes, p.edgeDepthGapMm, rowShift(p), cues.width, cues.height, 0, cues.height,
                     cues.cueBits.data(), cues.edgeEnergy.data(), cues.depth.data(), p.depthCapMm, s);
  return {s[0], s[1], s[2], s[3], s[4], s[5]};
}

}  // namespace handtrack
