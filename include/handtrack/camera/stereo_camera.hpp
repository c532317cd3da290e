// The calibrated stereo camera (paper IV.A): two pinhole cameras with lens distortion,
// the right one placed relative to the left. World frame = left camera frame (DESIGN.md).
#pragma once
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace handtrack {

inline constexpr int kLeft = 0;
inline constexpr int kRight = 1;

struct CameraIntrinsics {
  cv::Matx33d K = cv::Matx33d::eye();  // camera matrix (fx 0 cx; 0 fy cy; 0 0 1), pixels
  cv::Mat distortion;                  // 1xN CV_64F, N in {0, 4, 5, 8, 12, 14} (OpenCV model)
};

// A distortion-free pinhole view: what the rating sees after cue images are undistorted.
// X_view = R * X_world + t; pixel = (fx*x/z + cx, fy*y/z + cy).
struct PinholeView {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

// The pixel of world point X (mm) in the view; X must lie in front of it (z > 0).
Eigen::Vector2d projectPoint(const PinholeView& v, const Eigen::Vector3d& X);

// The world point (mm) seen at pixel pa in view a and pb in view b (linear triangulation,
// cv::triangulatePoints); nullopt when the rays are parallel.
std::optional<Eigen::Vector3d> triangulate(const PinholeView& a, const Eigen::Vector2d& pa,
                                           const PinholeView& b, const Eigen::Vector2d& pb);

class StereoCamera {
 public:
  StereoCamera() = default;

  // Reads the project's calibration file (DESIGN.md keys: image_width, image_height, M1, D1,
  // M2, D2, R, T with T in mm). Throws handtrack::Error naming the file and key on any
  // missing, malformed or out-of-range value.
  static StereoCamera load(const std::string& path);

  // Reads the two files OpenCV's stereo_calib sample writes (intrinsics.yml: M1 D1 M2 D2,
  // extrinsics.yml: R T). That sample measures T in chessboard squares, so squareSizeMm
  // scales it to mm. It records no image size, so the caller gives it (e.g. from a frame).
  static StereoCamera loadStereoCalibPair(const std::string& intrinsicsPath,
                                          const std::string& extrinsicsPath,
                                          double squareSizeMm, cv::Size imageSize);

  // Writes the project's calibration file; load(save(x)) == x.
  void save(const std::string& path) const;

  cv::Size imageSize() const { return imageSize_; }
  const CameraIntrinsics& intrinsics(int view) const { return view == kLeft ? left_ : right_; }
  const cv::Matx33d& R() const { return R_; }
  const cv::Vec3d& T() const { return T_; }
  double baselineMm() const { return cv::norm(T_); }

  // Builds a camera from parts (synthetic sequences, tests). Validates like load().
  static StereoCamera fromParts(cv::Size imageSize, CameraIntrinsics left, CameraIntrinsics right,
                                cv::Matx33d R, cv::Vec3d T);

  // Projects world points (mm, left camera frame) into the full-resolution image of `view`,
  // with the lens distortion of that camera (same result as cv::projectPoints).
  std::vector<cv::Point2d> project(int view, const std::vector<Eigen::Vector3d>& world) const;

  // The same camera with intrinsics scaled to another resolution (distortion unchanged,
  // since it acts on normalised coordinates).
  StereoCamera atResolution(cv::Size size) const;

  // The undistorted pinhole view at `processing` resolution; its K is the full-resolution K
  // scaled to that size.
  PinholeView pinholeView(int view, cv::Size processing) const;

  // Maps for cv::remap that take a full-resolution distorted frame of `view` straight to the
  // undistorted processing-resolution image described by pinholeView(view, processing).
  void undistortMaps(int view, cv::Size processing, cv::Mat& map1, cv::Mat& map2) const;

 private:
  cv::Size imageSize_;
  CameraIntrinsics left_, right_;
  cv::Matx33d R_ = cv::Matx33d::eye();
  cv::Vec3d T_ = cv::Vec3d(0, 0, 0);
};

}  // namespace handtrack
