// The z-buffer's cue sums without a pixel buffer: each image row is painted as bit masks
// (64 pixels a word: what each segment shows, what is drawn at all), silhouettes and
// contours are found by shifting and combining masks, and the sums are population counts.
// The same code (kernels/z_buffer_rows.h) runs in the OpenCL kernel; host/rating/z_buffer.cpp is
// the per-pixel oracle both are tested against.
#pragma once
#include <cstdint>
#include <vector>

#include "handtrack/rating/rating_backend.hpp"
#include "handtrack/rating/z_buffer.hpp"

namespace handtrack {

// Widest processing image the row masks hold (64 pixels x 16 words).
inline constexpr int kMaxRowMaskWidth = 1024;
// 64-bit words a cue row holds (RowCues::cueBits): skin bits, edge bits, depth bits, 16 each.
inline constexpr int kCueRowWords = 3 * kMaxRowMaskWidth / 64;

// Sums the row algorithm counts per (particle, view): CueSums' fields, in their order.
inline constexpr int kCueSums = 6;

// One view's cue images as the row algorithm reads them: per row 16 words of Phi^a as bits
// (bit x % 64 of word x / 64), 16 words of bits where Phi^e is not zero (the edge energy is
// looked up only there), 16 words of bits where a depth was measured; Phi^e squared and
// the measured depth (mm, 0 where none) per pixel.
struct RowCues {
  int width = 0, height = 0;
  std::vector<uint64_t> cueBits;
  std::vector<uint16_t> edgeEnergy;
  std::vector<float> depth;
};

// Throws handtrack::Error for images wider than kMaxRowMaskWidth.
void computeRowCues(const ViewCues& v, RowCues& out);

// The cue sums of one particle in one view; equal to ReferenceBackend::rateView's.
CueSums rateViewByRows(const ProjectedSegments& segs, const RowCues& cues, const ZBufferParams& p);

}  // namespace handtrack
