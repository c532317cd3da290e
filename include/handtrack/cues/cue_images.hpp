// Image acquisition and preprocessing of paper IV.A, per camera: the frame is undistorted
// and resized to the processing resolution, skin is found in HSV space (the area cue's
// binary map Phi^a), and the gradient of the grey image inside the (dilated) skin mask gives
// the mask-cut edge image Phi^e.
#pragma once
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

#include "handtrack/cues/pixel_budget.hpp"
#include "handtrack/rating/rating_backend.hpp"
#include "handtrack/camera/stereo_camera.hpp"
#include "handtrack/cues/skin_model.hpp"
#include "handtrack/cues/stereo_matching.hpp"

namespace handtrack {

struct CueParams {
  cv::Size processing{320, 240};
  SkinThresholds skin;  // the skin model's prior
  // How far one frame moves the skin model (skin_model.hpp) toward its sample, 0..1; 0 keeps
  // the prior's fixed box.
  double skinLearnRate = 0.2;
  int morphologyRadius = 1;  // no key: opening then closing of the skin mask, pixels
  int edgeMaskDilation = 2;  // no key: the edge image keeps gradients this close to skin, pixels
  PixelBudget budget{9000, 0.25, 1.0, 0.5};  // per-frame processing size (pixel_budget.hpp)
  StereoMatchParams stereo;  // the depth cue's stereo matching (stereo_matching.hpp)
};

// Thresholds learnt from a region of a frame that shows only skin (--skin-sample X,Y,W,H):
// the central range of its hue, saturation and value, widened by a margin.
SkinThresholds learnSkinThresholds(const cv::Mat& frameBgr, const cv::Rect& region);

// One camera's preprocessing. Maps and buffers are made once; extract() allocates nothing
// after the first frame of a given size.
class CueExtractor {
 public:
  CueExtractor(const StereoCamera& camera, int view, const CueParams& params);

  // frameBgr: a full-resolution frame of this camera (size must match the calibration;
  // throws handtrack::Error otherwise). Fills out.skin, out.edge, out.skinPixels,
  // out.maxIntensity and out.view.
  void extract(const cv::Mat& frameBgr, ViewCues& out);
  // The same at another processing size (at most the frame's own), the pixel budget's choice.
  void extract(const cv::Mat& frameBgr, ViewCues& out, cv::Size processing);

  // The undistorted processing-resolution colour image of the last extract() (overlays).
  const cv::Mat& undistorted() const { return small_; }

  // Teaches this camera's skin model from the last extract()'s image (masks at its size;
  // throws handtrack::Error otherwise); the next extract() or remask() uses it.
  void learnSkin(const SkinSample& sample, double rate);
  // The last extract()'s skin and edge images made again with the skin model as it now is:
  // the undistortion and the gradient are not done again. Throws before any extract().
  void remask(ViewCues& out);

 private:
  int index_;  // kLeft or kRight, for messages
  int64_t frames_ = 0;
  StereoCamera camera_;
  PinholeView view_;     // at the size of the last extract()
  bool distorted_ = true;  // false: the lens has no distortion and undistortion is skipped
  CueParams params_;
  cv::Size fullSize_;
  cv::Size workSize_;  // of the undistorted and gradient images: twice the processing size at most
  cv::Mat map1_, map2_;
  cv::Mat bgr_, undistortedWork_, small_, hsv_, grey_, gradX_, gradY_, magnitudeWork_, magnitude_,
      dilated_;
  cv::Mat openKernel_, edgeKernel_;
  SkinModel skinModel_;

  // Phi^a and Phi^e from small_ and magnitude_ (the skin mask, the cut edge image).
  void masks(ViewCues& out);
};

}  // namespace handtrack
