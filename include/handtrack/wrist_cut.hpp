// The wrist cut: skin beyond the hand's wrist is not the hand. A bare forearm joins the
// hand's skin blob (short sleeves, the common case), and the area cue (eq. 3) rewards a
// model for every skin pixel it covers, so it slides and grows along the arm. Before a
// frame is rated, the skin mask and the edge image of each view are cut at a line across
// the hand's axis a margin beyond the last estimate's palm, and the forearm's pixels then
// count against a model that covers them. Off by default (`cues.wrist_cut_mm`): the cut
// follows the estimate, so an estimate that has slid toward the fingers cuts off the real
// palm and stays there; measured, it helps a bare forearm and costs a sleeved hand about as
// much (perf/RESULTS.md).
#pragma once
#include <optional>

#include "handtrack/hand_model.hpp"
#include "handtrack/rating_backend.hpp"

namespace handtrack {

struct WristCutParams {
  // Distance of the cut beyond the estimate's palm as it is seen (the outline of its palm
  // cones' wrist ends), mm at the wrist's depth; 0 switches the cut off.
  double marginMm = 0;
  // No cut where the hand's axis is seen this foreshortened or more (its image shorter than
  // this share of its length): seen end-on, the line would cross the palm itself.
  double minForeshortening = 0.6;
};

// Where a view is cut: pixels p with (p - point) . normal > 0 go. None when the cut is off,
// the hand's axis is too foreshortened in this view, or the wrist is behind the camera.
struct WristLine {
  double x = 0, y = 0;    // a point on the line, processing pixels
  double nx = 0, ny = 0;  // unit normal, toward the forearm
};
// segs: the last estimate's (HandModel::segments), whose first four are the palm cones from
// the wrist to the knuckles.
std::optional<WristLine> wristLine(const PinholeView& view, const Segments& segs,
                                   const WristCutParams& p);

// `in` with skin and edge pixels beyond the line removed (skinPixels recounted, the same
// sequence number: the cut is a function of the frame and the last estimate).
ViewCues cutAtWrist(const ViewCues& in, const WristLine& line);

}  // namespace handtrack
