// Whether the model is the hand's size. A model larger or smaller than the hand still finds
// poses that match each view's skin: a larger one stands a little farther off and curls its
// fingers, so part of it lies off the skin; a smaller one stands nearer, and the skin goes on
// past its outline. A ragged skin mask or a finger in motion shows either sign now and then
// on a model of the right size, and the two views' disparity (stereo_depth_check.hpp) puts a
// right-sized model a few millimetres off the skin as often; both at once, over the last few
// frames, is the size (perf/RESULTS.md has the measurements behind the thresholds). Where
// the depth cue rated the frame, it holds the model at the skin's stereo depth whatever its
// size, so the gap says nothing of the size there; the outline then says it alone: at the
// skin's depth a larger model lies off the skin, a smaller one leaves skin beyond it.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "handtrack/rating/rating_backend.hpp"

namespace handtrack {

// The estimate's outline is grown by this factor (the model scaled about its wrist) to see
// whether the skin goes on beyond it.
inline constexpr double kShellGrowth = 1.1;

// Only `frames` is a config key (init.size_check_frames); the thresholds are measured values.
struct SizeCheckParams {
  int frames = 3;               // median over the last this many measured frames; 0: off
  double minOnSkin = 0.87;      // less of the model on skin than this, and ...
  double farGapMm = 5;          // ... standing this far behind the skin: larger than the hand
  double maxSkinBeyond = 0.25;  // more of the grown outline's shell on skin than this, and ...
  double nearGapMm = 8;         // ... standing this far in front of it: smaller than the hand
  // Where the depth cue held the model at the skin's depth, the outline alone: less on skin
  // than this, larger ...
  double heldMinOnSkin = 0.82;
  double heldMaxSkinBeyond = 0.25;  // ... more of the shell on skin than this, smaller;
  // and only where the model's image is this large (pixels): a small one's outline, a pixel
  // or two from the grown one's, is too ragged to tell.
  double heldMinPixels = 1500;
};

// One frame's evidence.
struct SizeSample {
  double onSkin = 0;      // share of the model's pixels that are skin, in the view where it is lower
  double skinBeyond = 0;  // share of the shell the grown model adds that is skin, likewise
  double gapMm = 0;       // StereoDepthGap::gapMm(): > 0 the skin is farther than the model
  bool depthHeld = false; // the depth cue rated the frame (a measured depth, weighted)
  double modelPixels = 0; // the model's image in the view where it is smaller (all rows)
};

// atSize: the estimate's sums in each view; grown: the same pose kShellGrowth times the size;
// rowStep: the z-buffer's (its sums count every rowStep-th row).
SizeSample sizeSample(const std::vector<CueSums>& atSize, const std::vector<CueSums>& grown,
                      double gapMm, bool depthHeld = false, int rowStep = 1);

struct SizeMismatch {
  bool modelLarger = false;  // the model is larger than the hand (else smaller)
  std::string reason;
};

// What the recent frames say of the model's size, over the medians of the last p.frames
// samples (the gap counting only where most were not depth-held); nullopt when they see no
// other size (or the check is off).
std::optional<SizeMismatch> sizeMismatch(const std::vector<SizeSample>& recent,
                                         const SizeCheckParams& p);

}  // namespace handtrack
