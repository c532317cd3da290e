// Comparing a tracker's output with ground truth (paper V): state errors per DOF, the
// per-frame mean squared theta_MCP error of Fig. 10, 3D keypoint errors and PCK as on the
// Stereo Hand Pose Benchmark, and the frames-to-converge table (Table I) of the
// `transitions` motion. Plots (Fig. 9 / Fig. 10 style) are drawn with OpenCV only.
#pragma once
#include <array>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "handtrack/model/hand_state.hpp"
#include "handtrack/camera/sequence_io.hpp"

namespace handtrack {

struct EvalOptions {
  // A frame counts as converged when its mean squared theta_MCP error is <= this (rad^2)
  // for convergeHoldFrames consecutive frames.
  double convergeThresholdRad2 = 0.02;
  int convergeHoldFrames = 1;
  // PCK thresholds (mm), ascending; the AUC is taken over [front, back].
  std::vector<double> pckThresholdsMm = {20, 25, 30, 35, 40, 45, 50};
};

// Summary of a set of non-negative errors. All NaN (and count 0) when the set is empty.
struct ErrorStats {
  int count = 0;
  double mean = 0;
  double median = 0;
  double rms = 0;
  double max = 0;
};

// One truth frame. `evaluated` = the estimate has this frame and it is valid; otherwise the
// error values are NaN.
struct FrameError {
  int frame = 0;
  std::string phase;  // the truth's phase ("hold", "change" or "")
  bool present = false;
  bool handInView = true;  // false: the truth says "valid": false (the hand had left the view)
  bool saidValid = false;  // the estimate has this frame and says valid
  bool evaluated = false;  // saidValid and the hand in view: its errors are counted
  double mcpMseRad2 = 0;      // mean over the four fingers of the squared flexion error
  double wristMm = 0;         // |t_est - t_true|
  double orientationRad = 0;  // angle of R_est^T R_true
  double keypointMeanMm = 0;  // mean end-point error over the 21 keypoints
  // The same for the pose written on this frame, valid or not (an invalid frame holds the
  // last valid pose): what `valid` is judged against. NaN when the estimate has no frame.
  double writtenKeypointMeanMm = 0;
};

// `valid` judged as a detector of good estimates, over frames with an estimate: how many of
// the frames whose written pose is over `wrongMm` off say valid (a robot would follow them),
// and how many under `rightMm` say invalid (a good pose withheld).
struct ValidityStats {
  double wrongMm = 25, rightMm = 15;
  int wrong = 0, wrongValid = 0;
  int right = 0, rightInvalid = 0;
  int valid = 0, frames = 0;  // frames with the hand in view
  // Frames where the truth has no hand (it left the view), and how many of them say valid.
  int absent = 0, absentValid = 0;
  // For each return of the hand after an absence: frames from its first frame back in view
  // to the first valid estimate under rightMm (that frame counted from 0); -1 if never.
  std::vector<int> refindFrames;
};

// Fraction of keypoints with error <= threshold, and the normalised trapezoidal area under
// that curve over the threshold range.
struct PckCurve {
  std::vector<double> thresholdsMm;
  std::vector<double> fraction;
  double auc = 0;
};

// Keypoint end-point errors (mm) over all frames, per group of keypoints.
struct KeypointErrors {
  ErrorStats all;                  // keypoints 0-20
  ErrorStats fingers;              // keypoints 5-20: the set comparable on real data
  ErrorStats fingertips;           // 4, 8, 12, 16, 20
  std::array<ErrorStats, 5> perFinger;  // thumb 1-4, index 5-8, middle 9-12, ring, little
  PckCurve pckAll;
  PckCurve pckFingers;
};

// One run of "change" frames and how long the estimate took to settle after it.
struct ConvergenceEvent {
  int fromPosture = 0;
  int toPosture = 0;
  int firstChangeFrame = 0;
  int lastChangeFrame = 0;
  int holdLength = 0;  // frames after the change, up to the next change or the end
  int frames = 0;      // frames to converge; holdLength when it never converged
  bool converged = false;
};

struct ConvergenceCell {
  int events = 0;
  double meanFrames = 0;
  bool allConverged = true;
};

// Paper's Table I: rows = 'to' posture, columns = 'from' posture (1-based).
struct ConvergenceTable {
  int numPostures = 0;
  std::vector<ConvergenceCell> cells;  // row-major, numPostures x numPostures
  int pairs = 0;                       // cells with at least one event
  double averageFrames = 0;            // mean of the per-pair means; NaN when no pairs
  const ConvergenceCell& at(int toPosture, int fromPosture) const {
    return cells.at(static_cast<size_t>((toPosture - 1) * numPostures + (fromPosture - 1)));
  }
};

struct EvalReport {
  EvalOptions options;
  int truthFrames = 0;
  int estimateFrames = 0;
  int missingFrames = 0;    // truth frames with no estimate
  int invalidFrames = 0;    // estimate frames with valid = false (excluded from statistics)
  int evaluatedFrames = 0;  // present and valid

  std::array<double, kStateDim> dofMse{};   // per DOF (rx, ry, rz per component)
  std::array<double, kStateDim> dofRmse{};
  double orientationMseRad2 = 0;  // the global rotation as a whole
  double orientationRmseRad = 0;
  ErrorStats orientationRad;
  ErrorStats wristMm;
  ErrorStats mcpMseRad2;  // over all evaluated frames
  // Per-frame mean squared theta_MCP error over frames whose truth phase is not "change".
  int holdFrames = 0;
  double holdMcpMseMean = 0;
  double holdMcpMseMax = 0;
  int holdMcpMseMaxFrame = -1;

  KeypointErrors keypoints;
  ValidityStats validity;
  std::vector<FrameError> frames;  // one per truth frame, in frame order
  std::vector<ConvergenceEvent> convergence;
  ConvergenceTable table;
};

// Pairs records by `frame`. Throws handtrack::Error for an estimate frame absent from the
// truth, duplicate frame numbers, or bad options.
EvalReport evaluate(const std::vector<FrameRecord>& truth,
                    const std::vector<FrameRecord>& estimate, const EvalOptions& options = {});

// Plain-text summary; includes the Table I layout when the truth has transitions.
std::string formatReport(const EvalReport& report);
// The Table I layout alone: '-' on the diagonal, '.' for pairs without data, '*' marks a
// pair that did not converge within its hold.
std::string formatConvergenceTable(const ConvergenceTable& table);
nlohmann::json reportToJson(const EvalReport& report);

// ---- plotting (OpenCV drawing only) ----

struct PlotSeries {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;  // non-finite values break the curve
  cv::Scalar colour;
};

struct PlotAxes {
  std::string title;
  std::string xLabel;
  std::string yLabel;
  std::vector<std::pair<double, double>> shadedX;  // x intervals to shade (e.g. changes)
};

// Draws the series on axes with ticks, tick labels and a legend inside `area` of `canvas`
// (CV_8UC3).
void drawSeries(cv::Mat& canvas, const cv::Rect& area, const std::vector<PlotSeries>& series,
                const PlotAxes& axes);

// Writes DIR/dof_<name>.png (estimate vs truth per DOF, Fig. 9) and DIR/errors.png (per-frame
// errors, Fig. 10); creates DIR. Throws handtrack::Error when a file cannot be written.
void writePlots(const std::vector<FrameRecord>& truth, const std::vector<FrameRecord>& estimate,
                const EvalReport& report, const std::string& dir);

}  // namespace handtrack
