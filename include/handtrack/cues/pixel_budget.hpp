// Pixel budget: each frame's processing resolution is chosen so that the hand's box covers
// about a set number of pixels. The rating's cost grows with the rows and pixels the hand
// covers, so without it a hand at 300 mm costs twice what one at 900 mm does; with it a near
// hand is rated at a coarser resolution, where it covers about as many pixels as one at
// the budget's distance (and a far one, optionally, at a finer one).
#pragma once
#include <opencv2/core.hpp>

#include "handtrack/model/hand_model.hpp"
#include "handtrack/camera/stereo_camera.hpp"

namespace handtrack {

// Only handPixels is a config key (cues.hand_pixel_budget); the scales are measured values.
struct PixelBudget {
  int handPixels = 0;        // the box's pixels to aim at; 0: no budget (the processing size)
  double minScale = 0.25;    // never coarser than this share of the processing size ...
  // ... nor finer than this multiple of it (nor than the frame). Above 1 the kernels are
  // built for wider rows, which costs every row (PoCL here: a frame 1.7x slower at 2).
  double maxScale = 1.0;
  // A hand being (re)found is rated at this share of the processing size: its size is not
  // known yet, and the annealing's first iterations need only the coarse shape.
  double searchScale = 1.0;
};

// Processing sizes are the configured size times k / kBudgetSteps, so that they do not
// change with every small motion; k = kBudgetSteps is the configured size.
constexpr int kBudgetSteps = 16;

// The finest step the budget may choose for frames of size `frame`.
int maxBudgetStep(const PixelBudget& b, cv::Size processing, cv::Size frame);
// The step k for a hand whose box covers boxPixels at the configured processing size, at
// most maxStep; previousStep (0: none) is kept while the ideal step is within one of it.
int budgetStep(const PixelBudget& b, double boxPixels, int previousStep, int maxStep);
// The step at which a hand being (re)found is seen: searchScale in sixteenths.
int searchStep(const PixelBudget& b);
// The configured size at step k.
cv::Size sizeAtStep(cv::Size processing, int step);

// The larger of the two views' boxes around the keypoints, in pixels at the configured
// processing size, padded by a share of the box for the fingers' thickness.
double handBoxPixels(const StereoCamera& camera, const Keypoints& keypoints, cv::Size processing);

}  // namespace handtrack
