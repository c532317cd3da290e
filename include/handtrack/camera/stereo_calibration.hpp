// Stereo calibration from chessboard pairs (what `handtrack calibrate` does), with OpenCV's
// calib3d: the board's inner corners found to a fraction of a pixel in both views of each
// pair, each camera calibrated on its own, then the right camera placed relative to the
// left with the intrinsics held. The figures a user needs to trust the result come with it:
// per-view and stereo RMS reprojection error, the epipolar error after rectification, and
// which pairs fit worst.
#pragma once
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "handtrack/camera/stereo_camera.hpp"

namespace handtrack {

struct Chessboard {
  cv::Size innerCorners;  // corners where four squares meet: columns × rows
  double squareMm = 0;    // side of one square; sets the unit of T
};

// "9x6" → 9 columns, 6 rows of inner corners. Throws handtrack::Error on anything else.
cv::Size parseBoardSize(const std::string& text);

// A still image of a board (PNG, JPEG or BMP, told by its first bytes, so that none of
// OpenCV's other decoders, some of which abort on bad input, is reached; its stated size
// checked before it is allocated), in BGR; empty with `why` saying what is wrong.
cv::Mat decodeBoardImage(const std::vector<unsigned char>& bytes, std::string& why);
cv::Mat readBoardImage(const std::string& path, std::string& why);

// The board's inner corners in `image` (colour or grey), refined to subpixel, in OpenCV's
// row-major order; empty when the whole board is not found. `fast` skips images without a
// board quickly (live video), at some cost on hard views.
std::vector<cv::Point2f> findBoard(const cv::Mat& image, cv::Size innerCorners, bool fast = false);

// One pair where the board was found in both views.
struct BoardPair {
  std::string name;  // for messages: the two files, or "live pair N"
  std::vector<cv::Point2f> left, right;
};

struct PairFit {
  std::string name;
  double rmsLeftPx = 0, rmsRightPx = 0;  // reprojection error of this pair's corners
  double epipolarPx = 0;                 // mean |y_left − y_right| after rectification
};

struct StereoCalibration {
  StereoCamera camera;  // T in mm (the square size's unit)
  double rmsLeftPx = 0, rmsRightPx = 0;  // calibrateCamera per view
  double rmsStereoPx = 0;                // stereoCalibrate, both views
  double epipolarPx = 0;                 // mean |y_left − y_right| of all matched corners
  std::vector<PairFit> pairs;            // in the order given
};

inline constexpr int kMinCalibrationPairs = 5;

// Calibrates from `pairs` seen in images of `imageSize`. Throws handtrack::Error when fewer
// than kMinCalibrationPairs are given or OpenCV cannot solve (the message says which).
StereoCalibration calibrateStereo(const std::vector<BoardPair>& pairs, const Chessboard& board,
                                  cv::Size imageSize);

// The pairs sorted worst first (by the larger of the two views' RMS, then the epipolar error).
std::vector<PairFit> worstPairs(const StereoCalibration& c, size_t count);

// Decides, frame by frame of a live stereo camera, when a pair is taken: the board is seen
// in both views and has held still (mean corner motion under `stillPx` for `stillFrames`
// frames in a row), and it has moved since the last pair taken (mean corner distance over
// `newPosePx`), so that the pairs differ.
class StillBoardPicker {
 public:
  struct Settings {
    double stillPx = 1.5;
    int stillFrames = 5;
    double newPosePx = 40;
  };
  StillBoardPicker() = default;
  explicit StillBoardPicker(Settings s) : s_(s) {}
  // The corners found in this frame (empty: not found in that view). True: take this pair.
  bool offer(const std::vector<cv::Point2f>& left, const std::vector<cv::Point2f>& right);
  // A pair taken by other means (a key): counts as the last pair taken.
  void taken(const std::vector<cv::Point2f>& left, const std::vector<cv::Point2f>& right);

 private:
  Settings s_;
  std::vector<cv::Point2f> previousLeft_, previousRight_, takenLeft_, takenRight_;
  int still_ = 0;
};

// Mean distance between corresponding corners; infinity when the counts differ or are 0.
double meanCornerMotion(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b);

}  // namespace handtrack
