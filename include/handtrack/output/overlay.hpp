// Drawing the estimate over the camera images, for videos and a live window: the outline
// of every model segment as the rating sees it (the 2D hull of two circles), coloured by
// finger, and the 21 keypoints as dots.
#pragma once
#include <iosfwd>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "handtrack/model/hand_model.hpp"
#include "handtrack/camera/stereo_camera.hpp"

namespace handtrack {

struct OverlayStyle {
  bool outlines = true;     // segment outlines (false: keypoint dots only)
  int thickness = 1;        // outline width, pixels
  int keypointRadius = 2;   // 0: no keypoint dots
  bool antialias = true;
};

// BGR colour of a part: palm, thumb, index, middle, ring, little (see hand_model.hpp).
cv::Scalar partColour(int part);

// The outline of one segment: the convex hull of circles (a, ra) and (b, rb), pixels.
std::vector<cv::Point2d> roundConeOutline(const cv::Point2d& a, double ra, const cv::Point2d& b,
                                          double rb, int pointsPerArc = 16);

// Undistorted processing image described by `view` (what the rating sees).
void drawHandOverlay(cv::Mat& image, const HandModel& model, const HandState& s,
                     const PinholeView& view, const OverlayStyle& style = {});
// Full-resolution frame of camera `view` (kLeft / kRight), with the lens distortion.
void drawHandOverlay(cv::Mat& image, const HandModel& model, const HandState& s,
                     const StereoCamera& camera, int view, const OverlayStyle& style = {});

// Left and right next to each other (the right one resized to the left's height, grey
// images turned to BGR).
cv::Mat sideBySide(const cv::Mat& left, const cv::Mat& right);

// Writes overlay frames: a video for PATH.mp4 ('mp4v') or PATH.avi ('MJPG'); any path
// without a video extension is a folder that receives 000000.png, 000001.png, ...
// Throws handtrack::Error naming the file when it cannot be opened or written.
class OverlayWriter {
 public:
  // frameSize given: the video opens now (errors surface at once); otherwise on the first
  // frame. Every frame must have the size of the first.
  OverlayWriter(const std::string& path, double fps, cv::Size frameSize = {});
  void write(const cv::Mat& bgr);
  bool isVideo() const { return video_; }
  int framesWritten() const { return count_; }
  const std::string& path() const { return path_; }

 private:
  void openVideo(cv::Size size);

  std::string path_;
  double fps_;
  bool video_ = false;
  int fourcc_ = 0;
  cv::Size size_;
  cv::VideoWriter writer_;
  int count_ = 0;
};

// Whether a window can be shown at all: DISPLAY (X11) or WAYLAND_DISPLAY set and non-empty.
bool displayAvailable(const char* display, const char* waylandDisplay);
bool displayAvailableFromEnvironment();

// The `--show` window. Without a display it says so once on `log` and then does nothing,
// so a headless run with --show still tracks.
class LiveWindow {
 public:
  LiveWindow(std::string title, std::ostream& log, bool hasDisplay);
  explicit LiveWindow(std::string title);  // std::cerr, displayAvailableFromEnvironment()
  // Shows the frame; returns false once the user pressed Esc or q in the window.
  bool show(const cv::Mat& bgr);
  // Shows the frame; returns the key pressed in the window meanwhile (-1: none, or no window).
  int showAndKey(const cv::Mat& bgr);
  bool active() const { return active_; }

 private:
  void disable(const std::string& why);

  std::string title_;
  std::ostream* log_;
  bool active_;
};

}  // namespace handtrack
