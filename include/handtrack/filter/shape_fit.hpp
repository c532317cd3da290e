// The user's hand shape, fitted while tracking (issues 11, 37): beyond the overall size
// (SizeParams), people's fingers, palms and thumbs differ from the model's by about 10 %
// against each other, and a model of other proportions bends its fingers toward the camera
// or spreads them to match the images. The shape is fitted as a profile likelihood: on a
// frame fitted well, each factor of HandShape is probed a step up and a step down, and each
// probed shape gets its own short search for the pose from the frame's estimate, so that a
// shape is judged at the pose that suits it, not at poses found for the current one (rated
// at those, the fit only ever shrank the hand). The factor that gains most over recent
// frames moves, one a frame, until the fit has run its frames.
#pragma once

namespace handtrack {

struct ShapeFitParams {
  bool fit = false;      // false: the hand file's proportions (the default: perf/RESULTS.md)
  int frames = 60;       // frames fitted well the fit runs over (then the shape is frozen)
  double step = 0.03;    // relative step of a factor's probes and of its moves
  double lo = 0.8, hi = 1.2;  // bounds of each factor
  int rounds = 3;        // rounds of each shape's search for the pose (refinement.hpp)
  // A probe's gain in log likelihood over the current shape, summed over its factor's recent
  // probes (each earlier one kept at 3/4), above which the factor moves there.
  double margin = 0.8;
};

// The factors of HandShape the fit moves: finger length, palm width, palm length, thumb length.
inline constexpr int kShapeFactors = 4;

}  // namespace handtrack
