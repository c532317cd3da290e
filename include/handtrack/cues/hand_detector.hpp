// Finding the hand without a hand-placed start (initialisation and recovery after loss):
// the largest skin blobs in each view, each one's palm centre (the middle of its widest part,
// where the blob's distance transform is near its peak), triangulated from the two views.
#pragma once
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "handtrack/model/hand_model.hpp"
// After hand_model.hpp: HandSide's kLeft and kRight would shadow the camera's otherwise.
#include "handtrack/cues/palm_detector.hpp"
#include "handtrack/rating/rating_backend.hpp"

namespace handtrack {

struct BlobObservation {
  double x = 0, y = 0;      // palm centre, processing pixels
  double radiusPx = 0;      // the distance-transform peak: the palm's radius
  int pixels = 0;           // blob area
  double fingerAngle = 0;   // image-plane angle from the palm centre toward the fingers, rad
};

// The palm keypoints a hand's pose is started from: wrist, the four knuckles, thumb base.
inline constexpr int kPosePalmPoints = 6;

struct HandDetection {
  Eigen::Vector3d palmCentre;  // mm, world (left camera) frame, on the skin surface
  BlobObservation left, right;
  // Found by the palm detector: its keypoints (PalmKeypoint order, up to the thumb base)
  // triangulated, world mm, on the skin surface; they give the hand's whole orientation.
  std::optional<std::array<Eigen::Vector3d, kPosePalmPoints>> palmPoints;
  PalmObservation leftPalm, rightPalm;  // the observations they came from
};

struct DetectorParams {
  int minPixels = 150;         // smallest blob worth a look, processing pixels
  int candidates = 5;          // largest blobs tried in each view
  double palmRadiusMm = 42;    // expected distance-transform peak of a palm (about half its width)
  double minDepthMm = 150, maxDepthMm = 1500;
  double maxReprojectionPx = 6;  // a left and a right blob must be the same 3D thing ...
  double palmWanderShare = 0.6;  // ... to this share of the palm radius in pixels, if larger
  // Places (world, mm) where a hand was found and then refused because its outline met no
  // image edges (a face, say): a candidate within excludedRadiusMm of one is passed over,
  // so that the tracker does not fit the same skin blob again and again.
  std::vector<Eigen::Vector3d> excluded;
  double excludedRadiusMm = 60;
};

// The `count` largest skin blobs of at least minPixels, largest first.
std::vector<BlobObservation> skinBlobs(const ViewCues& cues, int minPixels, int count);
std::optional<BlobObservation> largestSkinBlob(const ViewCues& cues, int minPixels);

// The hand is the pair of blobs, one per view, that triangulates consistently (small
// reprojection error, depth in range) and whose palm has the size of a hand's at that depth:
// a face or a skin-coloured object is usually larger, or not seen alike by both cameras.
std::optional<HandDetection> detectHand(const ViewCues& left, const ViewCues& right,
                                        const DetectorParams& p);

// The hand as the palm detector saw it (palm_detector.hpp), observations in each view's
// processing pixels: the pair of palms, one per view, whose keypoints triangulate to one 3D
// palm (small reprojection error: the epipolar constraint of whatever rig it is), at a depth
// in range and of a hand's size; the most confident such pair.
std::optional<HandDetection> detectPalm(const PinholeView& left, const std::vector<PalmObservation>& ls,
                                        const PinholeView& right, const std::vector<PalmObservation>& rs,
                                        const DetectorParams& p, const HandModel& model);

// Mean distance (mm) of a palm detection's wrist and four knuckles from those keypoints.
double palmPointsDistance(const HandDetection& d, const Keypoints& k);

// An open hand, palm toward the camera, placed so that its palm centre lies palmDepthMm
// behind the detected one, turned in the image plane toward the detected finger direction;
// where the palm detector found it, the open hand's wrist, knuckles and thumb base fitted
// to the detected ones (rotation and position), palmDepthMm behind the skin.
HandState initialState(const HandModel& model, const HandDetection& d, double palmDepthMm);

// The hand-frame point the detector calls palm centre: the middle of the palm.
Eigen::Vector3d palmCentreInHand(const HandModel& model);
// The palm radius the detector should expect of this model: half its knuckle width.
double palmRadiusMm(const HandModel& model);

}  // namespace handtrack
