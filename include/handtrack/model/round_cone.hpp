// The shape of one model segment: a truncated cone whose ends are closed by spheres, i.e. the
// convex hull of sphere(a, ra) and sphere(b, rb). Its projection is, to first order, the
// convex hull of the two projected circles, so one distance function serves in 3D (the
// synthetic renderer) and in 2D (the z-buffer rasteriser).
#pragma once
#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace handtrack {

// Precomputed 2D round cone: circles (a, ra) and (b, rb) in pixels.
struct RoundCone2D {
  float ax = 0, ay = 0, ra = 0;  // first circle
  float bx = 0, by = 0, rb = 0;  // second circle
  float ex = 1, ey = 0;          // unit axis a -> b
  float len = 0;                 // |b - a|
  float sinA = 0, cosA = 1;      // side-line slope: sin = (ra - rb) / len
  bool degenerate = false;       // one circle contains the other: the shape is that circle
};

inline RoundCone2D makeRoundCone2D(float ax, float ay, float ra, float bx, float by, float rb) {
  RoundCone2D c{ax, ay, ra, bx, by, rb};
  const float dx = bx - ax, dy = by - ay;
  c.len = std::sqrt(dx * dx + dy * dy);
  if (c.len <= std::fabs(ra - rb) + 1e-4f) {
    c.degenerate = true;
    if (rb > ra) { c.ax = bx; c.ay = by; c.ra = rb; }
    return c;
  }
  c.ex = dx / c.len;
  c.ey = dy / c.len;
  c.sinA = (ra - rb) / c.len;
  c.cosA = std::sqrt(1.f - c.sinA * c.sinA);
  return c;
}

// Signed distance (pixels) of point (x, y) to the shape, and in `t` the position of its
// closest axis point as a fraction of the way from a to b (for depth interpolation).
inline float roundConeDistance2D(const RoundCone2D& c, float x, float y, float& t) {
  const float qx = x - c.ax, qy = y - c.ay;
  if (c.degenerate) {
    t = 0.f;
    return std::sqrt(qx * qx + qy * qy) - c.ra;
  }
  const float u = qx * c.ex + qy * c.ey;             // along the axis
  const float v = std::fabs(qx * c.ey - qy * c.ex);  // away from it
  t = std::min(std::max(u / c.len, 0.f), 1.f);
  const float side = u * c.cosA - v * c.sinA;  // position along the side line
  if (side < 0.f) return std::sqrt(u * u + v * v) - c.ra;
  if (side > c.len * c.cosA) {
    const float w = u - c.len;
    return std::sqrt(w * w + v * v) - c.rb;
  }
  return u * c.sinA + v * c.cosA - c.ra;
}

// Signed distance (mm) from p to the 3D round cone (a, ra)-(b, rb). Same construction as
// the 2D case in the plane through the axis and p.
double roundConeDistance3D(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                           const Eigen::Vector3d& b, double ra, double rb);

}  // namespace handtrack
