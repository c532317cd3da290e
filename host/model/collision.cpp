#include "handtrack/model/collision.hpp"

#include <algorithm>
#include <array>

namespace handtrack {

void closestSegmentParams(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                          const Eigen::Vector3d& q0, const Eigen::Vector3d& q1, double& s,
                          double& t) {
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  const double c = d1.dot(r), b = d1.dot(d2);
  const double denom = a * e - b * b;
  // Closest point of the infinite lines, clamped; parallel lines take s = 0.
  s = denom > 1e-12 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
  t = e > 1e-12 ? (b * s + f) / e : 0.0;
  // If t left [0, 1], clamp it and recompute s for that end of the second segment.
  if (t < 0.0) {
    t = 0.0;
    s = a > 1e-12 ? std::clamp(-c / a, 0.0, 1.0) : 0.0;
  } else if (t > 1.0) {
    t = 1.0;
    s = a > 1e-12 ? std::clamp((b - c) / a, 0.0, 1.0) : 0.0;
  }
}

namespace {

// A ball around a segment's midpoint holding the segment and its widest radius.
struct Reach {
  Eigen::Vector3d mid;
  double half = 0, radius = 0;
};

Reach reachOf(const Segment& s) {
  return {0.5 * (s.a + s.b), 0.5 * (s.b - s.a).norm(), std::max(s.ra, s.rb)};
}

// Can u and v penetrate by more than the tolerance? Not when their midpoints are farther
// apart than both half lengths, both radii and a margin far above rounding: the pair's term
// is then exactly zero, and skipping it leaves the sum as it was.
bool mayPenetrate(const Reach& u, const Reach& v, double toleranceMm) {
  const double bound = u.half + v.half + u.radius + v.radius - toleranceMm + 1e-3;
  return bound > 0.0 && (u.mid - v.mid).squaredNorm() <= bound * bound;
}

// max(0, r_u + r_v - d - tolerance) at the closest points of the two axes (the order of
// operations of fk_project.cl's segmentPenetration).
double pairPenetrationMm(const Segment& u, const Segment& v, double toleranceMm) {
  double s = 0, t = 0;
  closestSegmentParams(u.a, u.b, v.a, v.b, s, t);
  const double d = ((u.a + s * (u.b - u.a)) - (v.a + t * (v.b - v.a))).norm();
  const double reach = u.ra + s * (u.rb - u.ra) + v.ra + t * (v.rb - v.ra);
  return std::max(0.0, reach - d - toleranceMm);
}

}  // namespace

double fingerPenetrationMm(const Segments& segs, const CollisionParams& p) {
  std::array<Reach, 3 * kNumFingers> balls;
  for (int f = 0; f < kNumFingers; ++f)
    for (int i = 0; i < 3; ++i)
      balls[static_cast<size_t>(3 * f + i)] = reachOf(segs[static_cast<size_t>(fingerSegment(f, i))]);
  double total = 0.0;
  for (int f = 0; f < kNumFingers; ++f) {
    for (int g = f + 1; g < kNumFingers; ++g) {
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
          if (!mayPenetrate(balls[static_cast<size_t>(3 * f + i)], balls[static_cast<size_t>(3 * g + j)],
                            p.toleranceMm))
            continue;
          total += pairPenetrationMm(segs[static_cast<size_t>(fingerSegment(f, i))],
                                     segs[static_cast<size_t>(fingerSegment(g, j))], p.toleranceMm);
        }
      }
    }
  }
  return total;
}

namespace {

// Adds the thumb's terms to `total` in fk_project.cl's order: its proximal and distal
// phalanx, each against the palm cones and the finger segments in segment order.
void addThumbPenetration(const Segments& segs, const CollisionParams& p, double& total) {
  for (int i = 5; i < 7; ++i) {
    const Segment& u = segs[static_cast<size_t>(i)];
    const Reach ball = reachOf(u);
    for (int j = 0; j < kNumSegments; ++j) {
      const Segment& v = segs[static_cast<size_t>(j)];
      if (v.part == kPartThumb || !mayPenetrate(ball, reachOf(v), p.toleranceMm)) continue;
      total += pairPenetrationMm(u, v, p.toleranceMm);
    }
  }
}

}  // namespace

double thumbPenetrationMm(const Segments& segs, const CollisionParams& p) {
  double total = 0.0;
  addThumbPenetration(segs, p, total);
  return total;
}

double collisionCue(const Segments& segs, const CollisionParams& p, bool withThumb) {
  double total = fingerPenetrationMm(segs, p);
  if (withThumb) addThumbPenetration(segs, p, total);
  return std::max(0.0, 1.0 - total / p.scaleMm);
}

}  // namespace handtrack
