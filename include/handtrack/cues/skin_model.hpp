// The skin colour model of one camera, which makes the area cue's binary map Phi^a.
//
// It starts from the fixed HSV box (SkinThresholds: the prior, any skin tone in ordinary
// light) and then learns the colour of the hand being tracked, as Jones and Rehg's
// classifier does: a histogram of the chromaticity (r, g) = (R, G) / (R + G + B) of the
// pixels under the estimate's silhouette, against one of the pixels around it, and a pixel
// is skin where the skin histogram's density is at least half the background's.
// Chromaticity does not change with shading, and the learnt histogram moves with the
// camera's white balance, the light and the person, which the fixed box cannot. It learns
// only from what the caller says is the hand (a well-fitted estimate, or a palm the palm
// detector found in both views), at a bounded rate, so one bad frame cannot carry it onto
// the background.
#pragma once
#include <opencv2/core.hpp>
#include <vector>

#include "handtrack/model/hand_model.hpp"
// After hand_model.hpp: HandSide's kLeft and kRight would shadow the camera's otherwise.
#include "handtrack/camera/stereo_camera.hpp"
#include "handtrack/cues/palm_detector.hpp"

namespace handtrack {

// OpenCV 8-bit HSV ranges: H in 0..179 (half degrees), S and V in 0..255. A hue range with
// hueLo > hueHi wraps through red (e.g. 170..20).
// Defaults: the literature's HSV skin box (H 0-50 deg, often with reds from 340 deg; S
// 0.23-0.68), widened to S 0.16-0.78 and V from 0.1 so light and dark skin in shadow stay
// in, and reds only from 344 deg: between the two lay mostly pink background (STB frame).
struct SkinThresholds {
  int hueLo = 172, hueHi = 25;
  int satLo = 40, satHi = 200;
  int valLo = 25, valHi = 255;
};

class SkinModel {
 public:
  explicit SkinModel(const SkinThresholds& prior = {});

  // Phi^a of an 8-bit BGR image and its HSV twin (same size): 1 where skin, 0 elsewhere.
  // The prior's box until something is learnt; after that the learnt histograms, with the
  // prior's value range (too dark or saturated pixels carry no chromaticity).
  void classify(const cv::Mat& bgr, const cv::Mat& hsv, cv::Mat1b& mask) const;

  // Learns from one frame (bgr at any size; the masks at its size): `skin` marks pixels of
  // the hand, `background` pixels that are not. Each histogram moves `rate` (0..1] of the
  // way to this frame's; the first sample is taken whole. Fewer than kMinSamples skin
  // pixels teach nothing.
  void learn(const cv::Mat& bgr, const cv::Mat1b& skin, const cv::Mat1b& background, double rate);

  bool learnt() const { return learnt_; }
  static constexpr int kMinSamples = 20;

 private:
  SkinThresholds prior_;
  bool learnt_ = false;
  std::vector<float> skin_, background_;  // chromaticity histograms, each summing to 1
  std::vector<uchar> table_;              // skin (1) or not per 5-bit-quantised BGR colour

  void buildTable();
};

// What the skin model learns from in one view: pixels of the hand, and pixels that are not.
struct SkinSample {
  cv::Mat1b skin, background;
};

// The pixels the hand model's segments cover in `view` (a mask of the view's size).
cv::Mat1b handSilhouette(const Segments& segs, const PinholeView& view);
// A well-fitted estimate's sample: its silhouette less two pixels all round (its outline may
// be a pixel off, and the pixels at the outline blend with the background: taught as skin,
// they widen the mask, and with it the estimate), against everything beyond `margin` pixels of it.
SkinSample silhouetteSample(const cv::Mat1b& silhouette, int margin);
// A detected palm's sample (the palm's keypoints in the image of this size): the middle of
// the polygon of its wrist, knuckles and thumb base and of its box, against everything
// beyond one and a half of its box's width from its centre (the fingers reach about one box
// beyond it).
SkinSample palmSample(const PalmObservation& palm, cv::Size size);

}  // namespace handtrack
