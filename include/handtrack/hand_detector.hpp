// Finding the hand without a hand-placed start (initialisation and recovery after loss):
// the largest skin blob in each view, its palm centre (the blob point farthest from the
// blob's border), triangulated from the two views.
#pragma once
#include <Eigen/Core>
#include <optional>

#include "handtrack/hand_model.hpp"
#include "handtrack/rating_backend.hpp"

namespace handtrack {

struct BlobObservation {
  double x = 0, y = 0;      // palm centre, processing pixels
  double radiusPx = 0;      // distance from there to the blob border
  int pixels = 0;           // blob area
  double fingerAngle = 0;   // image-plane angle from the palm centre toward the fingers, rad
};

struct HandDetection {
  Eigen::Vector3d palmCentre;  // mm, world (left camera) frame, on the skin surface
  BlobObservation left, right;
};

std::optional<BlobObservation> largestSkinBlob(const ViewCues& cues, int minPixels);

// Both views must show a blob; their centres are triangulated with the views' projections.
std::optional<HandDetection> detectHand(const ViewCues& left, const ViewCues& right, int minPixels);

// An open hand, palm toward the camera, placed so that its palm centre lies palmDepthMm
// behind the detected one, turned in the image plane toward the detected finger direction.
HandState initialState(const HandModel& model, const HandDetection& d, double palmDepthMm);

// The hand-frame point the detector calls palm centre: the middle of the palm.
Eigen::Vector3d palmCentreInHand(const HandModel& model);

}  // namespace handtrack
