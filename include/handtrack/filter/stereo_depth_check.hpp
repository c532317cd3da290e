// Whether an estimate stands where the two views put the hand. A hand model of the wrong size
// can match each view's skin on its own by moving along the viewing rays (a model too large
// stands too far away), which the per-view cues barely see; the two views' disparity does.
// The check compares the disparity of the skin under the estimate with the disparity of the
// estimate's own silhouette: both centroids are triangulated, and their depths compared.
#pragma once
#include <optional>

#include "handtrack/model/hand_model.hpp"
#include "handtrack/rating/rating_backend.hpp"

namespace handtrack {

struct StereoDepthGap {
  double skinDepthMm = 0;   // triangulated centroid of the skin under the model (left camera z)
  double modelDepthMm = 0;  // triangulated centroid of the model's silhouette
  double gapMm() const { return skinDepthMm - modelDepthMm; }  // > 0: the skin is farther
};

// The skin counted in a view is the skin within `margin` of the silhouette's size around it
// (a forearm, a face or clutter joined to the hand's blob count only where they meet it).
// nullopt when a view has no silhouette or no such skin, or the centroids do not
// triangulate.
std::optional<StereoDepthGap> stereoDepthGap(const Segments& segs, const ViewCues& left,
                                             const ViewCues& right, double margin = 0.15);

}  // namespace handtrack
