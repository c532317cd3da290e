// The wrist cut: skin beyond the hand's wrist is not the hand. A bare forearm joins the
// hand's skin blob (short sleeves, the common case), and the area cue (eq. 3) rewards a
// model for every skin pixel it covers, so it slides and grows along the arm. Before a
// frame is rated, the skin mask and the edge image of each view are cut at a line across
// the hand's axis a margin beyond the last estimate's palm, and the forearm's pixels then
// count against a model that covers them. The cut follows the estimate, so an estimate that
// has slid toward the fingers would cut off the real palm and stay there: it is made only
// where skin goes on past the line as a forearm does (minForearmMm), never at a sleeve
// (perf/RESULTS.md).
#pragma once
#include <optional>

#include "handtrack/model/hand_model.hpp"
#include "handtrack/rating/rating_backend.hpp"

namespace handtrack {

// Only marginMm is a config key (cues.wrist_cut_mm); the rest are measured values.
struct WristCutParams {
  // Distance of the cut beyond the estimate's palm as it is seen (the outline of its palm
  // cones' wrist ends), mm at the wrist's depth; 0 switches the cut off. A wider margin
  // lets the estimate slide up a bare forearm, the cut following it (15 mm: 2-3 mm a frame
  // on the real webcam clip; perf/RESULTS.md).
  double marginMm = 3;
  // No cut where the hand's axis is seen this foreshortened or more (its image shorter than
  // this share of its length): seen end-on, the line would cross the palm itself.
  double minForeshortening = 0.6;
  // Cut only where the skin goes on past the line for at least this far (mm at the wrist's
  // depth): a bare forearm does, a sleeved wrist does not, and neither does the real palm
  // beyond an estimate that has slid toward the fingers, which the cut would otherwise hold
  // there. 0: cut wherever there is a line.
  double minForearmMm = 60;
  // A band this wide (mm at the wrist's depth) on the hand's side of the line counts neither
  // for nor against a model that covers it: its skin is kept on every other pixel, so a
  // model gains there what it loses. Without it a model shifted toward the fingers loses
  // the forearm's skin between its wrist and the line faster than it gains the fingers'
  // (a forearm is wider than a pointing finger), and the estimate, with the cut, creeps up
  // the arm: 14 % of the real clip's frames over 40 mm off, 1.3 % with it (20 mm; 30 mm
  // measured worse on the forearm renders; perf/RESULTS.md). 0: no band. Not a key: it
  // follows from the cut, not from the user's hands.
  double neutralMm = 20;
};

// Where a view is cut: pixels p with (p - point) . normal > 0 go. None when the cut is off,
// the hand's axis is too foreshortened in this view, or the wrist is behind the camera.
struct WristLine {
  double x = 0, y = 0;    // a point on the line, processing pixels
  double nx = 0, ny = 0;  // unit normal, toward the forearm
  double pxPerMm = 0;     // image scale at the wrist's depth
  double neutralPx = 0;   // the neutral band's width (WristCutParams::neutralMm), pixels
};
// segs: the last estimate's (HandModel::segments), whose first four are the palm cones from
// the wrist to the knuckles.
std::optional<WristLine> wristLine(const PinholeView& view, const Segments& segs,
                                   const WristCutParams& p);

// How far (mm at the wrist's depth) the skin runs on past the line: a band across the axis,
// `halfWidthMm` either side of its centre, is stepped along the normal while at least half of
// it is skin, re-centred on its skin at each step so a bent wrist is followed; it stops at
// the image's edge.
double skinRunBeyondMm(const ViewCues& v, const WristLine& line, double halfWidthMm);

// `in` with skin and edge pixels beyond the line removed (skinPixels recounted, the same
// sequence number: the cut is a function of the frame and the last estimate).
ViewCues cutAtWrist(const ViewCues& in, const WristLine& line);

// `cut` (cutAtWrist's) with the skin of the neutral band before the line thinned to a
// checkerboard, for rating; the checks of a frame's estimate (on skin, skin beyond, stereo
// depth) look at the cut alone, where the band is the skin it is.
ViewCues thinNeutralBand(const ViewCues& cut, const WristLine& line);

}  // namespace handtrack
