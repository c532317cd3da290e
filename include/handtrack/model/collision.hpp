// The collision cue of paper IV.D: fingers may not pass through one another. Two segments of
// different fingers collide when the shortest distance between their axes is less than the
// sum of their radii there.
#pragma once
#include "handtrack/model/hand_model.hpp"

namespace handtrack {

// No config keys: the collision cue's tolerance and scale are fixed values.
struct CollisionParams {
  float toleranceMm = 1.5f;  // touching fingers are normal; only deeper overlap counts
  float scaleMm = 10.f;      // total penetration at which pi_coll reaches 0
};

// Closest points between segments p0-p1 and q0-q1: parameters s, t in [0, 1].
void closestSegmentParams(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                          const Eigen::Vector3d& q0, const Eigen::Vector3d& q1, double& s,
                          double& t);

// Sum over pairs of segments of different fingers of max(0, r_i + r_j - d_ij - tolerance).
double fingerPenetrationMm(const Segments& segs, const CollisionParams& p);

// The same sum for the thumb's two phalanges against every finger segment and palm cone:
// how far a thumb posture passes through the hand.
double thumbPenetrationMm(const Segments& segs, const CollisionParams& p);

// pi_coll in [0, 1]: 1 without collision, falling linearly with the total penetration of
// the fingers and, where the thumb is tracked (withThumb), of the thumb (a fixed thumb, as in
// the paper, is left out). A tracked thumb is otherwise free to lie inside the palm or the
// fingers, where the silhouettes cannot see it.
double collisionCue(const Segments& segs, const CollisionParams& p, bool withThumb = false);

}  // namespace handtrack
