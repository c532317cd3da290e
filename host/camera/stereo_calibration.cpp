#include "handtrack/camera/stereo_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>

#include "handtrack/common/errors.hpp"
#include "handtrack/camera/stereo_source.hpp"

namespace handtrack {

cv::Size parseBoardSize(const std::string& text) {
  static const std::regex kBoard(R"(\s*(\d{1,3})\s*[xX×]\s*(\d{1,3})\s*)");
  std::smatch m;
  if (!std::regex_match(text, m, kBoard))
    throw Error("--board " + text + ": expected COLSxROWS of inner corners, e.g. 9x6");
  const cv::Size s(std::stoi(m[1]), std::stoi(m[2]));
  // findChessboardCorners needs at least 3 corners each way; a square board has no
  // orientation, so its corners could be numbered from either end.
  if (s.width < 3 || s.height < 3)
    throw Error("--board " + text + ": a board needs at least 3x3 inner corners");
  if (s.width == s.height)
    throw Error("--board " + text + ": a square board is ambiguous (rotated 90° it looks the same); use one "
                "with different numbers of columns and rows");
  return s;
}

cv::Mat decodeBoardImage(const std::vector<unsigned char>& b, std::string& why) {
  auto starts = [&b](std::initializer_list<int> sig) {
    return b.size() >= sig.size() && std::equal(sig.begin(), sig.end(), b.begin());
  };
  const bool jpeg = starts({0xFF, 0xD8, 0xFF});
  if (!jpeg && !starts({0x89, 'P', 'N', 'G'}) && !starts({'B', 'M'})) {
    why = b.empty() ? "is empty" : "is not a PNG, JPEG or BMP image";
    return {};
  }
  // The size its header states, before OpenCV allocates it.
  const std::optional<cv::Size> stated = statedImageSize(b);
  if (!stated) {
    why = "is truncated or corrupt (no image size in its header)";
    return {};
  }
  if (!plausibleImageSize(*stated)) {
    why = "states an image of " + std::to_string(stated->width) + "x" + std::to_string(stated->height) +
          " pixels (corrupt, or larger than any camera's)";
    return {};
  }
  // libjpeg decodes a truncated file without complaint, the missing rows grey: a JPEG
  // must end with its end-of-image marker (trailing bytes after it are allowed).
  if (jpeg) {
    bool end = false;
    for (size_t i = b.size() > 1024 ? b.size() - 1024 : 0; i + 1 < b.size() && !end; ++i)
      end = b[i] == 0xFF && b[i + 1] == 0xD9;
    if (!end) {
      why = "is truncated (a JPEG without its end marker)";
      return {};
    }
  }
  cv::Mat m;
  try {
    m = cv::imdecode(b, cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
  }
  if (m.empty()) why = "is corrupt or truncated (OpenCV cannot decode it)";
  return m;
}

cv::Mat readBoardImage(const std::string& path, std::string& why) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    why = "cannot be opened";
    return {};
  }
  const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return decodeBoardImage(bytes, why);
}

std::vector<cv::Point2f> findBoard(const cv::Mat& image, cv::Size innerCorners, bool fast) {
  cv::Mat grey;
  if (image.channels() == 1) grey = image;
  else cv::cvtColor(image, grey, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  std::vector<cv::Point2f> corners;
  int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE;
  if (fast) flags |= cv::CALIB_CB_FAST_CHECK;
  if (!cv::findChessboardCorners(grey, innerCorners, corners, flags)) return {};
  cv::cornerSubPix(grey, corners, cv::Size(11, 11), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 30, 0.01));
  return corners;
}

namespace {

std::vector<cv::Point3f> boardPoints(const Chessboard& b) {
  std::vector<cv::Point3f> p;
  for (int r = 0; r < b.innerCorners.height; ++r)
    for (int c = 0; c < b.innerCorners.width; ++c)
      p.emplace_back(static_cast<float>(c * b.squareMm), static_cast<float>(r * b.squareMm), 0.f);
  return p;
}

double rmsDistance(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const cv::Point2f d = a[i] - b[i];
    s += d.x * d.x + d.y * d.y;
  }
  return a.empty() ? 0 : std::sqrt(s / static_cast<double>(a.size()));
}

struct ViewFit {
  cv::Matx33d K;
  cv::Mat D;
  double rms = 0;
  std::vector<double> perPair;
};

ViewFit calibrateView(const std::vector<std::vector<cv::Point3f>>& object,
                      const std::vector<std::vector<cv::Point2f>>& image, cv::Size size, const char* which) {
  ViewFit f;
  cv::Mat K, D;
  std::vector<cv::Mat> rvecs, tvecs;
  try {
    // k3 held at 0: with the dozen or so views a user takes, it trades against k1 and k2
    // and wanders; webcam lenses rarely need it.
    f.rms = cv::calibrateCamera(object, image, size, K, D, rvecs, tvecs, cv::CALIB_FIX_K3);
  } catch (const cv::Exception& e) {
    throw Error(std::string("calibrating the ") + which + " camera failed: " + e.err);
  }
  f.K = cv::Matx33d(K);
  f.D = D.reshape(1, 1);
  for (size_t i = 0; i < object.size(); ++i) {
    std::vector<cv::Point2f> projected;
    cv::projectPoints(object[i], rvecs[i], tvecs[i], K, D, projected);
    f.perPair.push_back(rmsDistance(projected, image[i]));
  }
  return f;
}

std::vector<cv::Point2f> rectified(const std::vector<cv::Point2f>& p, const ViewFit& v, const cv::Mat& R,
                                   const cv::Mat& P) {
  std::vector<cv::Point2f> out;
  cv::undistortPoints(p, out, v.K, v.D, R, P);
  return out;
}

}  // namespace

StereoCalibration calibrateStereo(const std::vector<BoardPair>& pairs, const Chessboard& board, cv::Size imageSize) {
  if (static_cast<int>(pairs.size()) < kMinCalibrationPairs)
    throw Error(std::to_string(pairs.size()) + " usable pair" + (pairs.size() == 1 ? "" : "s") +
                " (the board found in both views): at least " + std::to_string(kMinCalibrationPairs) +
                " are needed, better 10-20 with the board at different angles and distances");
  if (!(board.squareMm > 0)) throw Error("--square-size: give the chessboard square's side in mm");
  const size_t n = static_cast<size_t>(board.innerCorners.area());
  std::vector<std::vector<cv::Point3f>> object(pairs.size(), boardPoints(board));
  std::vector<std::vector<cv::Point2f>> left, right;
  for (const BoardPair& p : pairs) {
    if (p.left.size() != n || p.right.size() != n)
      throw Error(p.name + ": " + std::to_string(p.left.size()) + " and " + std::to_string(p.right.size()) +
                  " corners, expected " + std::to_string(n));
    left.push_back(p.left);
    right.push_back(p.right);
  }
  const ViewFit l = calibrateView(object, left, imageSize, "left");
  const ViewFit r = calibrateView(object, right, imageSize, "right");

  StereoCalibration c;
  c.rmsLeftPx = l.rms;
  c.rmsRightPx = r.rms;
  cv::Mat K1(l.K), K2(r.K), D1 = l.D.clone(), D2 = r.D.clone(), R, T, E, F;
  try {
    // Each camera's intrinsics are better fixed from its own views; the pair then only has
    // to place the right camera (6 unknowns from every corner of every pair).
    c.rmsStereoPx = cv::stereoCalibrate(object, left, right, K1, D1, K2, D2, imageSize, R, T, E, F,
                                        cv::CALIB_FIX_INTRINSIC,
                                        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-6));
  } catch (const cv::Exception& e) {
    throw Error(std::string("placing the right camera (stereoCalibrate) failed: ") + e.err);
  }
  CameraIntrinsics li{l.K, l.D}, ri{r.K, r.D};
  c.camera = StereoCamera::fromParts(imageSize, li, ri, cv::Matx33d(R), cv::Vec3d(T.reshape(1, 3)));

  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(K1, D1, K2, D2, imageSize, R, T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, 0);
  double sum = 0;
  size_t count = 0;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const std::vector<cv::Point2f> a = rectified(left[i], l, R1, P1), b = rectified(right[i], r, R2, P2);
    double pairSum = 0;
    for (size_t k = 0; k < a.size(); ++k) pairSum += std::abs(a[k].y - b[k].y);
    sum += pairSum;
    count += a.size();
    c.pairs.push_back({pairs[i].name, l.perPair[i], r.perPair[i], pairSum / static_cast<double>(a.size())});
  }
  c.epipolarPx = sum / static_cast<double>(count);
  return c;
}

std::vector<PairFit> worstPairs(const StereoCalibration& c, size_t count) {
  std::vector<PairFit> p = c.pairs;
  std::stable_sort(p.begin(), p.end(), [](const PairFit& a, const PairFit& b) {
    const double ea = std::max(a.rmsLeftPx, a.rmsRightPx), eb = std::max(b.rmsLeftPx, b.rmsRightPx);
    return ea != eb ? ea > eb : a.epipolarPx > b.epipolarPx;
  });
  p.resize(std::min(count, p.size()));
  return p;
}

double meanCornerMotion(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b) {
  if (a.empty() || a.size() != b.size()) return std::numeric_limits<double>::infinity();
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += cv::norm(a[i] - b[i]);
  return s / static_cast<double>(a.size());
}

bool StillBoardPicker::offer(const std::vector<cv::Point2f>& left, const std::vector<cv::Point2f>& right) {
  const bool seen = !left.empty() && !right.empty();
  const bool still = seen && meanCornerMotion(left, previousLeft_) < s_.stillPx &&
                     meanCornerMotion(right, previousRight_) < s_.stillPx;
  still_ = still ? still_ + 1 : 0;
  previousLeft_ = left;
  previousRight_ = right;
  // The first pair has nothing to differ from; later ones must have moved in either view.
  const bool moved = takenLeft_.empty() || std::max(meanCornerMotion(left, takenLeft_),
                                                    meanCornerMotion(right, takenRight_)) > s_.newPosePx;
  if (still_ + 1 < s_.stillFrames || !moved) return false;
  taken(left, right);
  return true;
}

void StillBoardPicker::taken(const std::vector<cv::Point2f>& left, const std::vector<cv::Point2f>& right) {
  takenLeft_ = left;
  takenRight_ = right;
  still_ = 0;
}

}  // namespace handtrack
