#include "handtrack/output/overlay.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <filesystem>
#include <functional>
#include <iostream>
#include <numbers>
#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <stdexcept>

#include "handtrack/common/errors.hpp"

namespace handtrack {
namespace {

constexpr double kMinDepthMm = 1.0;
constexpr int kShift = 4;  // cv:: drawing with 1/16 px precision

// A world point (mm) in pixels, with the pixel radius of a sphere of radius r there.
struct Projected {
  cv::Point2d p;
  double r = 0;
};
using Projector = std::function<std::optional<Projected>(const Eigen::Vector3d&, double)>;

cv::Point toFixed(const cv::Point2d& p) {
  return {static_cast<int>(std::lround(p.x * (1 << kShift))),
          static_cast<int>(std::lround(p.y * (1 << kShift)))};
}

void appendArc(std::vector<cv::Point2d>& out, const cv::Point2d& c, double r, double from,
               double to, int n) {
  for (int i = 0; i <= n; ++i) {
    const double t = from + (to - from) * i / n;
    out.emplace_back(c.x + r * std::cos(t), c.y + r * std::sin(t));
  }
}

int keypointPart(int k) { return k == 0 ? kPartPalm : 1 + (k - 1) / 4; }

void drawOutlines(cv::Mat& image, const Segments& segs, const Projector& proj, int thickness,
                  int line) {
  for (const Segment& seg : segs) {
    const auto a = proj(seg.a, seg.ra);
    const auto b = proj(seg.b, seg.rb);
    if (!a || !b) continue;  // behind the camera or far outside the view
    std::vector<cv::Point> pts;
    for (const cv::Point2d& q : roundConeOutline(a->p, a->r, b->p, b->r)) pts.push_back(toFixed(q));
    cv::polylines(image, pts, true, partColour(seg.part), thickness, line, kShift);
  }
}

void drawKeypoints(cv::Mat& image, const Keypoints& kp, const Projector& proj, int radius,
                   int line) {
  for (int k = 0; k < kNumKeypoints; ++k) {
    const auto q = proj(kp[static_cast<size_t>(k)], 0.0);
    if (!q) continue;
    cv::circle(image, toFixed(q->p), radius << kShift, partColour(keypointPart(k)), cv::FILLED,
               line, kShift);
  }
}

void drawWith(cv::Mat& image, const HandModel& model, const HandState& s, const Projector& proj,
              const OverlayStyle& style) {
  const int line = style.antialias ? cv::LINE_AA : cv::LINE_8;
  if (style.outlines) drawOutlines(image, model.segments(s), proj, style.thickness, line);
  if (style.keypointRadius > 0)
    drawKeypoints(image, model.keypoints(s), proj, style.keypointRadius, line);
}

// Undistorted pinhole: the same first-order circle the z-buffer rasterises (f * r / z).
Projector pinholeProjector(const PinholeView& v) {
  return [v](const Eigen::Vector3d& w, double r) -> std::optional<Projected> {
    const Eigen::Vector3d c = v.R * w + v.t;
    if (c.z() < kMinDepthMm) return std::nullopt;
    const double f = 0.5 * (v.fx + v.fy);
    return Projected{{v.fx * c.x() / c.z() + v.cx, v.fy * c.y() / c.z() + v.cy}, f * r / c.z()};
  };
}

// Distorted full-resolution camera. The distortion polynomial folds points far outside the
// field of view back into the image, so those are dropped; the radius is the projected
// length of r at right angles to the viewing ray, which includes the local distortion.
Projector distortedProjector(const StereoCamera& cam, int view) {
  const cv::Matx33d& K = cam.intrinsics(view).K;
  const cv::Size size = cam.imageSize();
  const double maxX = 1.5 * std::max(K(0, 2), size.width - K(0, 2)) / K(0, 0);
  const double maxY = 1.5 * std::max(K(1, 2), size.height - K(1, 2)) / K(1, 1);
  // This camera's extrinsics (identity for the left one), as the pinhole view carries them.
  const PinholeView pv = cam.pinholeView(view, size);
  const Eigen::Matrix3d R = pv.R;
  const Eigen::Vector3d T = pv.t;
  return [&cam, view, maxX, maxY, R, T](const Eigen::Vector3d& w,
                                        double r) -> std::optional<Projected> {
    const Eigen::Vector3d c = R * w + T;
    if (c.z() < kMinDepthMm || std::fabs(c.x() / c.z()) > maxX || std::fabs(c.y() / c.z()) > maxY)
      return std::nullopt;
    const Eigen::Vector3d side = R.transpose() * c.cross(Eigen::Vector3d::UnitY()).normalized();
    const std::vector<cv::Point2d> p = cam.project(view, {w, w + r * side});
    return Projected{p[0], cv::norm(p[1] - p[0])};
  };
}

std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return ext;
}

cv::Mat toBgr(const cv::Mat& m) {
  if (m.channels() == 3) return m;
  cv::Mat out;
  cv::cvtColor(m, out, m.channels() == 4 ? cv::COLOR_BGRA2BGR : cv::COLOR_GRAY2BGR);
  return out;
}

}  // namespace

cv::Scalar partColour(int part) {
  // BGR; distinct hues so crossing fingers stay apart on the video.
  switch (part) {
    case kPartPalm: return {255, 255, 255};    // white
    case kPartThumb: return {0, 0, 255};       // red
    case fingerPart(0): return {0, 200, 0};    // index: green
    case fingerPart(1): return {255, 128, 0};  // middle: blue
    case fingerPart(2): return {0, 220, 255};  // ring: yellow
    case fingerPart(3): return {255, 0, 255};  // little: magenta
    default: return {128, 128, 128};
  }
}

std::vector<cv::Point2d> roundConeOutline(const cv::Point2d& a, double ra, const cv::Point2d& b,
                                          double rb, int pointsPerArc) {
  constexpr double kPi = std::numbers::pi;
  const int n = std::max(pointsPerArc, 2);
  std::vector<cv::Point2d> out;
  const cv::Point2d d = b - a;
  const double len = std::hypot(d.x, d.y);
  // One circle contains the other: the hull is the larger circle.
  if (len <= std::fabs(ra - rb) + 1e-9) {
    appendArc(out, ra >= rb ? a : b, std::max(ra, rb), 0, 2 * kPi, 2 * n);
    out.pop_back();  // the closing point repeats the first
    return out;
  }
  // The side lines touch both circles where the outward normal is at +-beta from the axis
  // direction phi; sin(beta - pi/2) = (ra - rb) / len.
  const double phi = std::atan2(d.y, d.x);
  const double sinA = (ra - rb) / len;
  const double beta = std::atan2(std::sqrt(1 - sinA * sinA), sinA);
  appendArc(out, a, ra, phi + beta, phi + 2 * kPi - beta, n);  // round end at a, back side
  appendArc(out, b, rb, phi - beta, phi + beta, n);            // round end at b, front side
  return out;
}

void drawHandOverlay(cv::Mat& image, const HandModel& model, const HandState& s,
                     const PinholeView& view, const OverlayStyle& style) {
  drawWith(image, model, s, pinholeProjector(view), style);
}

void drawHandOverlay(cv::Mat& image, const HandModel& model, const HandState& s,
                     const StereoCamera& camera, int view, const OverlayStyle& style) {
  drawWith(image, model, s, distortedProjector(camera, view), style);
}

cv::Mat sideBySide(const cv::Mat& left, const cv::Mat& right) {
  if (left.empty() || right.empty()) throw std::invalid_argument("sideBySide: empty image");
  const cv::Mat l = toBgr(left);
  cv::Mat r = toBgr(right);
  if (r.rows != l.rows) {
    const int w = static_cast<int>(std::lround(1.0 * r.cols * l.rows / r.rows));
    cv::resize(r, r, cv::Size(std::max(w, 1), l.rows));
  }
  cv::Mat out;
  cv::hconcat(l, r, out);
  return out;
}

OverlayWriter::OverlayWriter(const std::string& path, double fps, cv::Size frameSize)
    : path_(path), fps_(fps) {
  if (path_.empty()) throw Error("overlay output: empty path");
  if (!(fps_ > 0)) throwFileError(path_, "", "overlay frame rate must be positive");
  const std::string ext = lowerExtension(path_);
  if (ext == ".mp4" || ext == ".avi") {
    video_ = true;
    fourcc_ = ext == ".mp4" ? cv::VideoWriter::fourcc('m', 'p', '4', 'v')
                            : cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
    if (!frameSize.empty()) openVideo(frameSize);
    return;
  }
  // Another container would silently become a folder named like a video; refuse it.
  for (const char* v : {".mkv", ".mov", ".webm", ".m4v", ".wmv", ".mpg", ".mpeg", ".gif"})
    if (ext == v)
      throwFileError(path_, "", "unsupported video type '" + ext +
                                    "' (use .mp4, .avi, or a folder for PNG frames)");
  std::error_code ec;
  std::filesystem::create_directories(path_, ec);
  if (!std::filesystem::is_directory(path_))
    throwFileError(path_, "", "cannot create the overlay frame folder" +
                                  (ec ? " (" + ec.message() + ")" : std::string()));
}

void OverlayWriter::openVideo(cv::Size size) {
  size_ = size;
  try {
    writer_.open(path_, fourcc_, fps_, size_, true);
  } catch (const cv::Exception& e) {
    throwFileError(path_, "", "cannot open the overlay video for writing (" + e.err + ")");
  }
  if (!writer_.isOpened())
    throwFileError(path_, "", "cannot open the overlay video for writing (check the folder "
                              "exists and the codec is available)");
}

void OverlayWriter::write(const cv::Mat& image) {
  if (image.empty()) throw std::invalid_argument("OverlayWriter: empty frame");
  const cv::Mat bgr = toBgr(image);
  if (size_.empty()) size_ = bgr.size();
  if (bgr.size() != size_)
    throwFileError(path_, "", "frame " + std::to_string(count_) + " is " +
                                  std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                                  ", the first was " + std::to_string(size_.width) + "x" +
                                  std::to_string(size_.height));
  if (video_) {
    if (!writer_.isOpened()) openVideo(size_);
    writer_.write(bgr);
  } else {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", count_);
    const std::string file = (std::filesystem::path(path_) / name).string();
    if (!cv::imwrite(file, bgr)) throwFileError(file, "", "cannot write overlay frame");
  }
  ++count_;
}

bool displayAvailable(const char* display, const char* waylandDisplay) {
  return (display && *display) || (waylandDisplay && *waylandDisplay);
}

bool displayAvailableFromEnvironment() {
  return displayAvailable(std::getenv("DISPLAY"), std::getenv("WAYLAND_DISPLAY"));
}

LiveWindow::LiveWindow(std::string title, std::ostream& log, bool hasDisplay)
    : title_(std::move(title)), log_(&log), active_(true) {
  // Without a display, highgui's backend would end the process when it first opens a window.
  if (!hasDisplay) disable("no display (DISPLAY and WAYLAND_DISPLAY are unset)");
}

LiveWindow::LiveWindow(std::string title)
    : LiveWindow(std::move(title), std::cerr, displayAvailableFromEnvironment()) {}

void LiveWindow::disable(const std::string& why) {
  active_ = false;
  *log_ << "--show: " << why << "; not showing frames\n";
}

bool LiveWindow::show(const cv::Mat& bgr) {
  const int key = showAndKey(bgr);
  return key != 27 && key != 'q';
}

int LiveWindow::showAndKey(const cv::Mat& bgr) {
  if (!active_ || bgr.empty()) return -1;
  try {
    cv::imshow(title_, bgr);
    const int key = cv::waitKey(1);
    return key < 0 ? -1 : key & 0xff;
  } catch (const cv::Exception& e) {
    disable("cannot open a window (" + e.err + ")");
    return -1;
  }
}

}  // namespace handtrack
