// Where stereo frames come from: a sequence folder (DESIGN.md layout), two videos or image
// patterns, one side-by-side video, or two live cameras. Unreadable frames are reported,
// not fatal, until too many come in a row.
#pragma once
#include <memory>
#include <optional>
#include <vector>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <string>

namespace handtrack {

struct StereoFrame {
  int index = 0;  // frame number in the source
  cv::Mat left, right;
};

enum class ReadStatus { kFrame, kSkipped, kEnd };

class StereoSource {
 public:
  virtual ~StereoSource() = default;
  // kFrame: `out` holds a pair. kSkipped: frame `out.index` could not be read (the caller
  // warns and counts). kEnd: no more frames. Throws handtrack::Error for fatal problems.
  virtual ReadStatus read(StereoFrame& out) = 0;
  virtual std::string describe() const = 0;
  // Total frames when known (files), else -1 (live cameras).
  virtual int frameCount() const { return -1; }
  // Why the last read() gave kSkipped, naming the camera or file at fault ("" if unknown).
  virtual std::string problem() const { return {}; }
};

// The width and height a PNG, JPEG or BMP file's header states, read before decoding so
// that a file claiming a huge image is refused instead of allocated (OpenCV would try);
// nullopt when the bytes are none of those or the header is cut short.
std::optional<cv::Size> statedImageSize(const std::vector<unsigned char>& bytes);
// The largest image a frame or a calibration image may be (either side, and in all).
inline constexpr int kMaxImageSide = 16384;
inline constexpr long long kMaxImagePixels = 64LL << 20;
bool plausibleImageSize(cv::Size s);

std::unique_ptr<StereoSource> openSequenceDir(const std::string& dir);
// Two videos, or two image patterns such as "left/%06d.png" (cv::VideoCapture syntax).
std::unique_ptr<StereoSource> openVideoPair(const std::string& left, const std::string& right);
// One video whose frames hold the left view in their left half.
std::unique_ptr<StereoSource> openSideBySide(const std::string& video);
std::unique_ptr<StereoSource> openCameraPair(int left, int right);

// Reads frame k+1 on a thread of its own while the caller works on frame k, so decoding
// overlaps the rating instead of adding to it. Frames, skips, the end and errors arrive in
// the order `inner` gives them; an error is raised by the read() that would have met it.
// A positive `timeoutMs` bounds the wait for a frame (live cameras, whose driver may block
// for good when a camera is unplugged): read() then throws handtrack::Error naming the
// source, and the stuck read is abandoned on its thread instead of being waited for.
std::unique_ptr<StereoSource> readAhead(std::unique_ptr<StereoSource> inner, int timeoutMs = 0);

}  // namespace handtrack
