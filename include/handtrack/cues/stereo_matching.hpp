// The depth cue's evidence (beyond the paper): the stereo depth of the skin, measured by
// semi-global block matching (OpenCV's StereoSGBM) between the two undistorted processing
// images, rectified first. A silhouette says little about depth: a palm tilted with its
// fingers bent back and a straight one with its fingers slightly curled draw nearly the same
// outline in both views, while the skin's own shading and texture match across the views
// at the depth it really has (perf/RESULTS.md). Matching is confined to a window about the
// tracked hand, its box in the left view and its depth range, which bounds the disparities
// searched and so the cost.
#pragma once
#include <opencv2/core.hpp>
#include <optional>

#include "handtrack/model/hand_model.hpp"
#include "handtrack/rating/rating_backend.hpp"

namespace handtrack {

// No config keys: values measured for the depth cue (perf/history/).
struct StereoMatchParams {
  int blockSize = 5;      // SGBM's matched block, pixels (odd)
  int uniqueness = 5;     // SGBM's uniqueness ratio, percent
  int stride = 4;         // depth kept on every stride-th pixel of every stride-th row
  double marginMm = 60;   // the depth range searched reaches this far beyond the hand's joints
  double marginPx = 8;    // and the box this far beyond them (and 15 % of its size)
};

// Where to match: a box of the left processing image and the depth range (mm along the
// left camera's axis) the hand may stand in.
struct DepthWindow {
  cv::Rect box;
  double nearMm = 0, farMm = 0;
};

// The window about a hand whose joints are `keypoints` (world = left camera frame, mm), in
// the left view `left`. nullopt when the hand is not in front of the camera or not in view.
std::optional<DepthWindow> handWindow(const Keypoints& keypoints, const PinholeView& left,
                                      const StereoMatchParams& p);

class StereoMatcher {
 public:
  explicit StereoMatcher(const StereoMatchParams& p);
  // Fills left.depth (the size of left.skin): the depth of the skin pixels inside `window`
  // that matched, on the stride lattice; NaN elsewhere. Empty where none matched. leftBgr, rightBgr: the undistorted
  // processing images whose cues left and right are. Any side-by-side pair: either way
  // round, or one camera above the other. Throws handtrack::Error when the views' images
  // differ in size, the two cameras stand at one place, or they are turned more than a few
  // degrees from each other (a converging pair, whose rectified images do not match).
  void match(const cv::Mat& leftBgr, const cv::Mat& rightBgr, ViewCues& left, const ViewCues& right,
             const DepthWindow& window);

 private:
  void rectify(const PinholeView& left, const PinholeView& right);

  StereoMatchParams params_;
  // The rectification of the last views seen, remade when they change (the pixel budget
  // changes the processing size).
  PinholeView left_, right_;
  cv::Mat leftMap1_, leftMap2_, rightMap1_, rightMap2_;
  cv::Mat1f rectX_, rectY_, depthScale_;  // per left pixel: where it is rectified, z_left / z_rect
  double q23_ = 0, q32_ = 0, q33_ = 0;     // Q's entries giving rectified depth from disparity
  // How the rectified pair is matched: along its columns (a baseline mostly vertical),
  // mirrored (the "right" camera to the left of or above the left one).
  bool vertical_ = false, mirrored_ = false;
  // The rectified images' size as matched (transposed where vertical_).
  cv::Size matchedSize(cv::Size rectified) const {
    return vertical_ ? cv::Size(rectified.height, rectified.width) : rectified;
  }
  cv::Mat greyL_, greyR_, rectL_, rectR_, cropL_, cropR_, disparity_;
};

}  // namespace handtrack
