// The user's hand shape, fitted while tracking (issue 11): beyond the overall size
// (SizeParams), people's fingers are longer or shorter and their palms wider or narrower
// than the model's, and a model of other proportions bends its fingers toward the camera or
// spreads them to match the images. The shape is fitted as a profile likelihood: on a
// tracked frame, the best particles of the frame's rating are rated again with one shape
// factor a step up and a step down; the factor moves to whichever explains the images
// clearly better, one factor a frame, until the fit has run its frames.
#pragma once
#include <vector>

#include "handtrack/rating/rating_backend.hpp"

namespace handtrack {

struct ShapeFitParams {
  bool fit = false;      // false: the hand file's proportions (the default: perf/RESULTS.md)
  int frames = 90;       // tracked frames the fit runs over (then the shape is frozen)
  double step = 0.03;    // relative step of a factor's probes and of its moves
  double lo = 0.8, hi = 1.2;  // bounds of each factor
  int particles = 150;   // best particles of the frame rated again for each probe
  // A probe's gain in log likelihood over the current shape, summed over its factor's recent
  // probes (each earlier one kept at 3/4), above which the factor moves there.
  double margin = 0.8;
};

// The two shape factors, as HandModel::withShape takes them.
struct HandShape {
  double fingerLength = 1.0;
  double palmWidth = 1.0;
};

// How well a shape explains the frame, from the cue mixes of the same particles rated with
// it: the log of their summed likelihood (eq. 5 with `lambda`), the particles standing in
// for the poses that shape might take.
double shapeEvidence(const std::vector<float>& mixes, double lambda);

}  // namespace handtrack
