// The user's hand shape, fitted while tracking (issues 11, 37): beyond the overall size
// (SizeParams), people's fingers, palms and thumbs differ from the model's by about 10 %
// against each other, and a model of other proportions bends its fingers toward the camera
// or spreads them to match the images. The shape is fitted as a profile likelihood: on a
// frame fitted well, each factor of HandShape is probed a step up and a step down, and each
// probed shape gets its own short search for the pose from the frame's estimate, so that a
// shape is judged at the pose that suits it, not at poses found for the current one (rated
// at those, the fit only ever shrank the hand). The factor whose gain is surest (ProbeGains)
// moves, one a frame; when the fit has run its frames each factor is set where its evidence
// peaks, and the shape is frozen.
#pragma once
#include <array>

namespace handtrack {

// Frames without a valid estimate after which a hand found again has its shape fitted
// again (from the shape it had): after three seconds at 30 frames/s the hand in view may be
// another person's. A shape the user gave (--hand-shape, a --hand file's fitted one) stays.
inline constexpr int kShapeRefitAfterLostFrames = 90;

// fit and frames are config keys (shape.fit, shape.frames); the rest are measured values
// (perf/history/, the shape fit's experiments).
struct ShapeFitParams {
  bool fit = true;       // false: the hand file's proportions
  int frames = 60;       // frames fitted well the fit runs over (then the shape is frozen)
  double step = 0.03;    // relative step of a factor's probes and of its moves
  double lo = 0.8, hi = 1.2;  // bounds of each factor
  int rounds = 3;        // rounds of each shape's search for the pose (refinement.hpp)
  // How many standard errors a probe's mean gain in log likelihood over the current shape,
  // over its factor's probes since it last moved, must stand above 0 for the factor to move.
  double margin = 2.5;
};

// One factor's probe gains (lambda times the cue mix of the probed shape less the current
// shape's, each posed by its own search) since the factor last moved; direction 0 is the
// step up, 1 the step down.
struct ProbeGains {
  static constexpr int kMinProbes = 4;  // fewer tell no spread
  std::array<int, 2> count{};
  std::array<double, 2> sum{}, squares{};
  void add(int direction, double gain);
  double mean(int direction) const;
  // The mean gain in standard errors (0 with fewer than kMinProbes): the one frame's gain is
  // within the noise of the search, and a factor at the hand's own value gains nothing
  // either way on average, so a fixed threshold on the gain moved it by chance.
  double confidence(int direction) const;
  // Where between the two probes the evidence peaks, in steps from the current value, from
  // the parabola through the mean gains (-0.5..0.5; 0 unless it curves down): the fit's last
  // word, finer than its step.
  double peak() const;
};

// The factors of HandShape the fit moves: finger length, palm width, palm length, thumb length.
inline constexpr int kShapeFactors = 4;

}  // namespace handtrack
