// The per-camera z-buffer of paper IV.C: the model projected into one view, every pixel
// labelled nothing, area or edge together with the segment seen there. Segments are sorted
// by the depth of their centre and drawn far to near, so nearer ones overwrite farther ones
// and self-occluded parts are never rated. The rules (outline, order, edges) live in
// kernels/z_buffer_rows.h, shared with the OpenCL kernel; this is their per-pixel oracle.
#pragma once
#include <array>
#include <cstdint>
#include <opencv2/core.hpp>

#include "handtrack/model/hand_model.hpp"
#include "handtrack/model/round_cone.hpp"
#include "handtrack/camera/stereo_camera.hpp"

namespace handtrack {

enum PixelLabel : uint8_t { kNothing = 0, kArea = 1, kEdge = 2 };
inline constexpr uint8_t kNoSegment = 255;

// One segment in one view: its 2D outline (pixels) and the depth of its axis ends (mm).
struct ProjectedSegment {
  RoundCone2D shape;
  float za = 0, zb = 0;  // axis depth at a and b
  float ra = 0, rb = 0;  // radii in mm, for surface depth
  bool inFront = false;  // both ends in front of the camera
};
using ProjectedSegments = std::array<ProjectedSegment, kNumSegments>;

// Z-buffer of one particle in one view, over the region the model covers (roi, in image
// pixels). Outside roi every pixel is kNothing.
struct ZBuffer {
  cv::Rect roi;
  cv::Mat1b label;    // PixelLabel
  cv::Mat1b segment;  // index into Segments, kNoSegment where nothing
  cv::Mat1f depth;    // centre depth (mm) of the segment seen there, +inf where nothing
};

// Pinhole projection of the segments into `view` (undistorted processing image).
ProjectedSegments projectSegments(const Segments& segs, const PinholeView& view);

// Where a covered pixel is an edge: next to an uncovered pixel inside the image, or next to
// a pixel of a segment that is not joined to its own and whose centre lies more than
// edgeDepthGapMm nearer or farther (an occluding contour). Joints draw no edge.
//
// rowStep (1, 2 or 4): rate the lattice of every rowStep-th image row (y % rowStep == 0),
// whose vertical neighbours are the lattice rows rowStep above and below. 1 rates every
// pixel; 2 halves the rating's work for half the evidence.
//
// depthCapMm: the depth cue's residual at a pixel (|measured - model surface depth|) is
// capped here, so a pixel matched wrongly by the stereo costs no more than one far off.
// Only rowStep is a config key (rating.row_step).
struct ZBufferParams {
  float edgeDepthGapMm = 12.f;
  int rowStep = 1;
  float depthCapMm = 15.f;
};

// log2 of rowStep; throws handtrack::Error unless it is 1, 2 or 4.
int rowShift(const ZBufferParams& p);

// The depth cue's residual (0.1 mm, capped at capMm) at pixel (x, y) of a view `height`
// rows tall, where segment s is seen and the stereo measured `measured` mm.
uint32_t surfaceDepthResidual(const ProjectedSegment& s, int x, int y, float measured, float capMm,
                              int height);

// Paints every segment far to near, pixel by pixel, then labels the pixels of the lattice
// rows (others stay kNothing). Reuses `out`'s memory. roi is the bounding box of the drawn
// pixels.
void rasterise(const ProjectedSegments& segs, int width, int height, const ZBufferParams& p,
               ZBuffer& out);

}  // namespace handtrack
