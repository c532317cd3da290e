// kernels/z_buffer_rows.h for C++: the same C code the OpenCL kernel compiles, in a
// namespace, with a converter from a projected segment.
#pragma once
#include <cmath>
#include <cstddef>

#include "handtrack/rating/z_buffer.hpp"

namespace handtrack::rows {
// C casts and functions a given file does not call are the C code's way, not a mistake.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Wunused-function"
#include "z_buffer_rows.h"
#pragma GCC diagnostic pop

inline HtShape shapeOf(const ProjectedSegment& s, int height) {
  const RoundCone2D& c = s.shape;
  HtShape h;
  ht_make_shape(c.ax, c.ay, c.ra, c.bx, c.by, c.rb, c.ex, c.ey, c.len, c.sinA, c.cosA,
                c.degenerate ? 1 : 0, s.za, s.zb, s.ra, s.rb, s.inFront ? 1 : 0, height, &h);
  return h;
}

}  // namespace handtrack::rows
