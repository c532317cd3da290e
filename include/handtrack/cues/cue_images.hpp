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

  // The part of extract() that no model state enters (undistortion, scaling, the gradient),
  // for a later frame, into buffers of its own: another thread may run it while this one
  // uses the last extract()'s images. Throws as extract() does.
  void prepare(const cv::Mat& frameBgr, cv::Size processing);
  // extract() for the frame prepare() was given, at the size it was given: its images become
  // the current ones and the masks are made from them.
  void extractPrepared(ViewCues& out);

  // The undistorted processing-resolution colour image of the last extract() (overlays).
  const cv::Mat& undistorted() const { return now_.small; }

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
  // A frame undistorted and scaled, with its gradient: the current one, and the one
  // prepare() makes.
  struct Images {
    cv::Mat bgr, undistortedWork, small, grey, gradX, gradY, magnitudeWork, magnitude;
    cv::Size processing;
  };
  Images now_, next_;
  cv::Mat hsv_, dilated_;
  cv::Mat openKernel_, edgeKernel_;
  SkinModel skinModel_;

  // What is wrong with a frame or a size, as a thrown handtrack::Error.
  void check(const cv::Mat& frameBgr, cv::Size processing) const;
  // The model-free images of a frame.
  void undistort(const cv::Mat& frameBgr, cv::Size processing, Images& into) const;
  // Phi^a and Phi^e from now_'s small and magnitude (the skin mask, the cut edge image), and
  // the view of now_'s size.
  void masks(ViewCues& out);
};

}  // namespace handtrack
