#include "handtrack/camera/stereo_camera.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "handtrack/common/errors.hpp"
#include "handtrack/common/text_files.hpp"

namespace handtrack {

Eigen::Vector2d projectPoint(const PinholeView& v, const Eigen::Vector3d& X) {
  const Eigen::Vector3d c = v.R * X + v.t;
  return {v.fx * c.x() / c.z() + v.cx, v.fy * c.y() / c.z() + v.cy};
}

std::optional<Eigen::Vector3d> triangulate(const PinholeView& a, const Eigen::Vector2d& pa,
                                           const PinholeView& b, const Eigen::Vector2d& pb) {
  const auto projection = [](const PinholeView& v) {
    const cv::Matx33d K(v.fx, 0, v.cx, 0, v.fy, v.cy, 0, 0, 1);
    cv::Matx34d Rt;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) Rt(i, j) = v.R(i, j);
      Rt(i, 3) = v.t[i];
    }
    return cv::Mat(K * Rt);
  };
  cv::Mat pts4;
  const cv::Mat ma = (cv::Mat_<double>(2, 1) << pa.x(), pa.y()), mb = (cv::Mat_<double>(2, 1) << pb.x(), pb.y());
  cv::triangulatePoints(projection(a), projection(b), ma, mb, pts4);
  const double w = pts4.at<double>(3);
  if (std::fabs(w) < 1e-12) return std::nullopt;
  return Eigen::Vector3d(pts4.at<double>(0), pts4.at<double>(1), pts4.at<double>(2)) / w;
}
namespace {

// Where each group of values came from, so that messages name the right file: load() uses one
// file for all, loadStereoCalibPair() two, fromParts() a pseudo-name.
struct Origins {
  std::string size;        // image_width, image_height
  std::string intrinsics;  // M1 D1 M2 D2
  std::string extrinsics;  // R T
};

Origins sameOrigin(const std::string& file) { return {file, file, file}; }

std::string num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

std::string shapeOf(const cv::Mat& m) {
  return std::to_string(m.rows) + "x" + std::to_string(m.cols);
}

// OpenCV's messages span lines and name its own sources; keep one plain line.
std::string oneLine(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

bool allFinite(const cv::Mat& m) {
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c)
      if (!std::isfinite(m.at<double>(r, c))) return false;
  return true;
}

template <int M, int N>
bool allFinite(const cv::Matx<double, M, N>& m) {
  for (int i = 0; i < M * N; ++i)
    if (!std::isfinite(m.val[i])) return false;
  return true;
}

void openForRead(cv::FileStorage& fs, const std::string& path) {
  namespace fsys = std::filesystem;
  std::error_code ec;
  if (!fsys::exists(path, ec)) throwFileError(path, "", "file not found");
  if (fsys::is_directory(path, ec)) throwFileError(path, "", "is a directory, not a file");
  if (!std::ifstream(path).good()) throwFileError(path, "", "cannot be opened for reading");
  // OpenCV asserts on an empty file; say so plainly instead.
  if (fsys::file_size(path, ec) == 0 && !ec) throwFileError(path, "", "file is empty");
  checkYamlText(readTextFile(path, "calibration file"), path);
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    // Parse errors carry "file(line): reason" in func; other failures only in err.
    if (e.code == cv::Error::StsParseError)
      throwFileError(path, "", "not valid YAML (" + oneLine(e.func) + ")");
    throwFileError(path, "", "not a YAML file (OpenCV: " + oneLine(e.err) + ")");
  }
  if (!fs.isOpened()) throwFileError(path, "", "cannot be opened as a YAML file");
}

cv::FileNode requireNode(const cv::FileStorage& fs, const std::string& file,
                         const std::string& key) {
  cv::FileNode n = fs[key];
  if (n.empty() || n.isNone()) throwFileError(file, key, "missing");
  return n;
}

int readInt(const cv::FileStorage& fs, const std::string& file, const std::string& key) {
  cv::FileNode n = requireNode(fs, file, key);
  if (!n.isInt()) throwFileError(file, key, "must be an integer");
  return static_cast<int>(n);
}

// Any numeric opencv-matrix (or a plain list of numbers, as 1xN) as single-channel CV_64F.
cv::Mat readMatrix(const cv::FileStorage& fs, const std::string& file, const std::string& key) {
  cv::FileNode n = requireNode(fs, file, key);
  cv::Mat m;
  if (n.isSeq()) {
    std::vector<double> values;
    for (const cv::FileNode& e : n) {
      if (!e.isInt() && !e.isReal()) throwFileError(file, key, "list holds a non-number");
      values.push_back(static_cast<double>(e));
    }
    m = cv::Mat(values, true).reshape(1, 1);
  } else if (n.isMap()) {
    if (n["rows"].isNone() || n["cols"].isNone() || n["dt"].isNone() || n["data"].isNone())
      throwFileError(file, key, "not an opencv-matrix (needs rows, cols, dt and data)");
    // OpenCV allocates rows x cols before it reads the data: a typo must not ask for
    // gigabytes. Calibration matrices are at most 3x3 or 1x14.
    constexpr int kMaxSide = 64;
    const cv::FileNode rows = n["rows"], cols = n["cols"], data = n["data"];
    if (!rows.isInt() || !cols.isInt() || static_cast<int>(rows) < 0 ||
        static_cast<int>(cols) < 0 || static_cast<int>(rows) > kMaxSide || static_cast<int>(cols) > kMaxSide)
      throwFileError(file, key, "rows and cols must be whole numbers from 0 to " + std::to_string(kMaxSide));
    if (!data.isSeq() || data.size() != static_cast<size_t>(static_cast<int>(rows)) * static_cast<int>(cols))
      throwFileError(file, key, "data must list rows x cols numbers");
    try {
      n >> m;
    } catch (const cv::Exception& e) {
      throwFileError(file, key, "not a valid opencv-matrix (" + oneLine(e.err) + ")");
    }
  } else {
    throwFileError(file, key, "must be a matrix, not a single value");
  }
  if (m.dims > 2) throwFileError(file, key, "must be a 2-D matrix");
  if (m.channels() != 1) throwFileError(file, key, "must be a single-channel matrix");
  if (m.empty()) return cv::Mat(1, 0, CV_64F);
  cv::Mat d;
  m.convertTo(d, CV_64F);
  return d;
}

cv::Matx33d toMatx33(const cv::Mat& m, const std::string& file, const std::string& key) {
  if (m.rows != 3 || m.cols != 3) throwFileError(file, key, "must be 3x3, got " + shapeOf(m));
  cv::Matx33d out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out(r, c) = m.at<double>(r, c);
  return out;
}

cv::Vec3d toVec3(const cv::Mat& m, const std::string& file, const std::string& key) {
  if (m.total() != 3 || (m.rows != 1 && m.cols != 1))
    throwFileError(file, key, "must hold 3 values (3x1 or 1x3), got " + shapeOf(m));
  const cv::Mat flat = m.reshape(1, 1);
  return {flat.at<double>(0), flat.at<double>(1), flat.at<double>(2)};
}

// Accepts any numeric 1xN / Nx1 (or empty) matrix and returns it as a fresh 1xN CV_64F.
cv::Mat toDistortion(const cv::Mat& m, const std::string& file, const std::string& key) {
  if (m.empty()) return cv::Mat(1, 0, CV_64F);
  if (m.dims > 2 || m.channels() != 1 || (m.rows != 1 && m.cols != 1))
    throwFileError(file, key, "must be a 1xN or Nx1 single-channel matrix, got " + shapeOf(m));
  const int n = static_cast<int>(m.total());
  static constexpr std::array<int, 5> kAllowed = {4, 5, 8, 12, 14};
  bool ok = false;
  for (int a : kAllowed) ok = ok || n == a;
  if (!ok)
    throwFileError(file, key,
                   "must hold 0, 4, 5, 8, 12 or 14 coefficients (OpenCV model), got " +
                       std::to_string(n));
  cv::Mat d;
  m.reshape(1, 1).convertTo(d, CV_64F);
  return d.clone();
}

void validateIntrinsics(const CameraIntrinsics& c, cv::Size size, const std::string& file,
                        const std::string& kKey, const std::string& dKey) {
  const cv::Matx33d& K = c.K;
  if (!allFinite(K)) throwFileError(file, kKey, "holds a non-finite number");
  // project() and pinholeView() know only fx, fy, cx, cy: any other entry would be ignored.
  constexpr double kTol = 1e-12;
  if (std::abs(K(0, 1)) > kTol || std::abs(K(1, 0)) > kTol || std::abs(K(2, 0)) > kTol ||
      std::abs(K(2, 1)) > kTol || std::abs(K(2, 2) - 1.0) > kTol)
    throwFileError(file, kKey, "must have the form [fx 0 cx; 0 fy cy; 0 0 1]");
  if (!(K(0, 0) > 0) || !(K(1, 1) > 0))
    throwFileError(file, kKey,
                   "focal length must be positive, got fx=" + num(K(0, 0)) +
                       " fy=" + num(K(1, 1)));
  const double cx = K(0, 2), cy = K(1, 2);
  if (cx < 0 || cx > size.width || cy < 0 || cy > size.height)
    throwFileError(file, kKey,
                   "principal point (" + num(cx) + ", " + num(cy) + ") lies outside the " +
                       std::to_string(size.width) + "x" + std::to_string(size.height) +
                       " image");
  if (!allFinite(c.distortion)) throwFileError(file, dKey, "holds a non-finite number");
}

void validate(cv::Size size, const CameraIntrinsics& left, const CameraIntrinsics& right,
              const cv::Matx33d& R, const cv::Vec3d& T, const Origins& o) {
  if (size.width <= 0)
    throwFileError(o.size, "image_width", "must be positive, got " + std::to_string(size.width));
  if (size.height <= 0)
    throwFileError(o.size, "image_height",
                   "must be positive, got " + std::to_string(size.height));
  validateIntrinsics(left, size, o.intrinsics, "M1", "D1");
  validateIntrinsics(right, size, o.intrinsics, "M2", "D2");
  if (!allFinite(R)) throwFileError(o.extrinsics, "R", "holds a non-finite number");
  const double orthoErr = cv::norm(R.t() * R - cv::Matx33d::eye(), cv::NORM_INF);
  const double det = cv::determinant(R);
  if (orthoErr > 1e-3 || std::abs(det - 1.0) > 1e-3)
    throwFileError(o.extrinsics, "R",
                   "not a rotation (max |R^T R - I| = " + num(orthoErr) +
                       ", det = " + num(det) + "; need within 1e-3 of I and +1)");
  if (!allFinite(T)) throwFileError(o.extrinsics, "T", "holds a non-finite number");
}

CameraIntrinsics readIntrinsics(const cv::FileStorage& fs, const std::string& file,
                                const std::string& kKey, const std::string& dKey) {
  CameraIntrinsics c;
  c.K = toMatx33(readMatrix(fs, file, kKey), file, kKey);
  c.distortion = toDistortion(readMatrix(fs, file, dKey), file, dKey);
  return c;
}

// K at another resolution. Pixel centres follow cv::resize: a pixel's centre at x maps to
// (x + 0.5) * s - 0.5, so that the image borders, not the first pixel centres, line up.
cv::Matx33d scaleK(const cv::Matx33d& K, double sx, double sy) {
  cv::Matx33d out = K;
  out(0, 0) = K(0, 0) * sx;
  out(0, 2) = (K(0, 2) + 0.5) * sx - 0.5;
  out(1, 1) = K(1, 1) * sy;
  out(1, 2) = (K(1, 2) + 0.5) * sy - 0.5;
  return out;
}

void checkView(int view) {
  if (view != kLeft && view != kRight)
    throw Error("stereo camera: view " + std::to_string(view) +
                " is neither left (0) nor right (1)");
}

void checkTargetSize(cv::Size own, cv::Size target, const char* what) {
  if (own.width <= 0 || own.height <= 0)
    throw Error(std::string("stereo camera: ") + what + " needs a calibrated camera");
  if (target.width <= 0 || target.height <= 0)
    throw Error(std::string("stereo camera: ") + what + ": size " +
                std::to_string(target.width) + "x" + std::to_string(target.height) +
                " must be positive");
}

}  // namespace

StereoCamera StereoCamera::load(const std::string& path) {
  return namingSource(path, [&] {
    cv::FileStorage fs;
    openForRead(fs, path);
    StereoCamera cam;
    try {
      cam.imageSize_ = {readInt(fs, path, "image_width"), readInt(fs, path, "image_height")};
      cam.left_ = readIntrinsics(fs, path, "M1", "D1");
      cam.right_ = readIntrinsics(fs, path, "M2", "D2");
      cam.R_ = toMatx33(readMatrix(fs, path, "R"), path, "R");
      cam.T_ = toVec3(readMatrix(fs, path, "T"), path, "T");
    } catch (const cv::Exception& e) {
      // Node access should not throw, but no raw OpenCV error may reach the user.
      throwFileError(path, "", "unreadable calibration (" + oneLine(e.err) + ")");
    }
    validate(cam.imageSize_, cam.left_, cam.right_, cam.R_, cam.T_, sameOrigin(path));
    return cam;
  });
}

StereoCamera StereoCamera::loadStereoCalibPair(const std::string& intrinsicsPath,
                                               const std::string& extrinsicsPath,
                                               double squareSizeMm, cv::Size imageSize) {
  return namingSource(intrinsicsPath + " / " + extrinsicsPath, [&] {
    if (!std::isfinite(squareSizeMm) || squareSizeMm <= 0)
      throwFileError(extrinsicsPath, "T",
                     "square size must be a positive number of mm to convert T from chessboard "
                     "squares, got " + num(squareSizeMm));
    cv::FileStorage fi, fe;
    openForRead(fi, intrinsicsPath);
    openForRead(fe, extrinsicsPath);
    StereoCamera cam;
    cam.imageSize_ = imageSize;
    try {
      cam.left_ = readIntrinsics(fi, intrinsicsPath, "M1", "D1");
      cam.right_ = readIntrinsics(fi, intrinsicsPath, "M2", "D2");
      cam.R_ = toMatx33(readMatrix(fe, extrinsicsPath, "R"), extrinsicsPath, "R");
      cam.T_ = toVec3(readMatrix(fe, extrinsicsPath, "T"), extrinsicsPath, "T") * squareSizeMm;
    } catch (const cv::Exception& e) {
      throwFileError(intrinsicsPath + " / " + extrinsicsPath, "",
                     "unreadable calibration (" + oneLine(e.err) + ")");
    }
    // The files hold no image size; the caller's goes by the intrinsics file's name.
    const Origins o{intrinsicsPath + " (image size given by the caller)", intrinsicsPath,
                    extrinsicsPath};
    validate(cam.imageSize_, cam.left_, cam.right_, cam.R_, cam.T_, o);
    return cam;
  });
}

void StereoCamera::save(const std::string& path) const {
  // Checked here so the user gets this line rather than OpenCV's log of a failed open.
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty() && !std::filesystem::is_directory(parent, ec))
    throwFileError(path, "", "cannot be written: no directory " + parent.string());
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) throwFileError(path, "", "cannot be opened for writing");
    fs << "image_width" << imageSize_.width;
    fs << "image_height" << imageSize_.height;
    fs << "M1" << cv::Mat(left_.K);
    fs << "D1" << (left_.distortion.empty() ? cv::Mat(1, 0, CV_64F) : left_.distortion);
    fs << "M2" << cv::Mat(right_.K);
    fs << "D2" << (right_.distortion.empty() ? cv::Mat(1, 0, CV_64F) : right_.distortion);
    fs << "R" << cv::Mat(R_);
    // A cv::Vec would be written as a plain list; the project format has an opencv-matrix.
    fs << "T" << cv::Mat(T_);
    fs.release();
  } catch (const cv::Exception& e) {
    throwFileError(path, "", "cannot be written (" + oneLine(e.err) + ")");
  }
}

StereoCamera StereoCamera::fromParts(cv::Size imageSize, CameraIntrinsics left,
                                     CameraIntrinsics right, cv::Matx33d R, cv::Vec3d T) {
  const std::string file = "<parts>";
  StereoCamera cam;
  cam.imageSize_ = imageSize;
  cam.left_.K = left.K;
  cam.left_.distortion = toDistortion(left.distortion, file, "D1");
  cam.right_.K = right.K;
  cam.right_.distortion = toDistortion(right.distortion, file, "D2");
  cam.R_ = R;
  cam.T_ = T;
  validate(cam.imageSize_, cam.left_, cam.right_, cam.R_, cam.T_, sameOrigin(file));
  return cam;
}

std::vector<cv::Point2d> StereoCamera::project(int view,
                                               const std::vector<Eigen::Vector3d>& world) const {
  checkView(view);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<cv::Point2d> out(world.size(), cv::Point2d(nan, nan));
  // Move to the view's camera frame here so that points behind it can be left out: OpenCV
  // would project them through the lens as if they were in front.
  std::vector<cv::Point3d> cam;
  std::vector<size_t> index;
  cam.reserve(world.size());
  index.reserve(world.size());
  for (size_t i = 0; i < world.size(); ++i) {
    const cv::Vec3d X(world[i].x(), world[i].y(), world[i].z());
    const cv::Vec3d Xc = view == kLeft ? X : R_ * X + T_;
    if (!(Xc[2] > 0) || !std::isfinite(Xc[0]) || !std::isfinite(Xc[1])) continue;
    cam.emplace_back(Xc[0], Xc[1], Xc[2]);
    index.push_back(i);
  }
  if (cam.empty()) return out;
  const CameraIntrinsics& in = intrinsics(view);
  std::vector<cv::Point2d> px;
  cv::projectPoints(cam, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), in.K, in.distortion, px);
  for (size_t k = 0; k < index.size(); ++k) out[index[k]] = px[k];
  return out;
}

StereoCamera StereoCamera::atResolution(cv::Size size) const {
  checkTargetSize(imageSize_, size, "atResolution");
  const double sx = static_cast<double>(size.width) / imageSize_.width;
  const double sy = static_cast<double>(size.height) / imageSize_.height;
  StereoCamera out = *this;
  out.imageSize_ = size;
  out.left_.K = scaleK(left_.K, sx, sy);
  out.right_.K = scaleK(right_.K, sx, sy);
  // Distortion acts on normalised coordinates, so it stays; a copy keeps the two independent.
  out.left_.distortion = left_.distortion.clone();
  out.right_.distortion = right_.distortion.clone();
  return out;
}

PinholeView StereoCamera::pinholeView(int view, cv::Size processing) const {
  checkView(view);
  checkTargetSize(imageSize_, processing, "pinholeView");
  const double sx = static_cast<double>(processing.width) / imageSize_.width;
  const double sy = static_cast<double>(processing.height) / imageSize_.height;
  const cv::Matx33d K = scaleK(intrinsics(view).K, sx, sy);
  PinholeView v;
  v.fx = K(0, 0);
  v.fy = K(1, 1);
  v.cx = K(0, 2);
  v.cy = K(1, 2);
  v.width = processing.width;
  v.height = processing.height;
  if (view == kRight) {
    cv::cv2eigen(R_, v.R);
    v.t = Eigen::Vector3d(T_[0], T_[1], T_[2]);
  }
  return v;
}

void StereoCamera::undistortMaps(int view, cv::Size processing, cv::Mat& map1,
                                 cv::Mat& map2) const {
  const PinholeView v = pinholeView(view, processing);
  const cv::Matx33d newK(v.fx, 0, v.cx, 0, v.fy, v.cy, 0, 0, 1);
  const CameraIntrinsics& in = intrinsics(view);
  // Identity rectification: the view keeps its orientation, only lens and scale change.
  cv::initUndistortRectifyMap(in.K, in.distortion, cv::noArray(), newK, processing, CV_16SC2,
                              map1, map2);
}

}  // namespace handtrack
