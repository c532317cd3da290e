// A learned palm detector for finding the hand (initialisation and recovery after a loss):
// MediaPipe's palm-detection network (models/palm_detection/, Apache-2.0) run by OpenCV's
// DNN module on the CPU. It finds a palm however the arm enters the image and tells a palm
// from a forearm, which geometry on a skin blob cannot. The particle filter stays the
// tracker: a palm found here only says where to start it.
#pragma once
#include <Eigen/Core>
#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "handtrack/camera/stereo_camera.hpp"

namespace handtrack {

// The network's seven palm keypoints, in its order.
enum PalmKeypoint { kPalmWrist = 0, kPalmIndexMcp, kPalmMiddleMcp, kPalmRingMcp, kPalmLittleMcp,
                    kPalmThumbCmc, kPalmThumbMcp, kPalmKeypoints };

struct PalmObservation {
  float score = 0;                     // the network's confidence, 0..1
  cv::Rect2d box;                      // the palm's box
  std::array<Eigen::Vector2d, kPalmKeypoints> keypoints;
};

// Both views' palms (kLeft, kRight), in each view's processing pixels.
using StereoPalms = std::array<std::vector<PalmObservation>, 2>;

struct PalmDetectorParams {
  float minScore = 0.5f;        // MediaPipe's own threshold
  float suppressionIou = 0.3f;  // weighted non-maximum suppression, as MediaPipe's graph
  int maxPalms = 4;
  // The network's 5x5 depthwise convolutions by handtrack's own layer (OpenCV 4.6 runs them
  // through its generic convolution, three quarters of the network's time); false: OpenCV's,
  // the tests' oracle.
  bool fastDepthwise = true;
};

class PalmDetector {
 public:
  // Loads the ONNX file; throws handtrack::Error naming it when it is missing or unreadable.
  explicit PalmDetector(const std::string& onnxPath, PalmDetectorParams params = {});
  ~PalmDetector();
  PalmDetector(PalmDetector&&) noexcept;
  PalmDetector& operator=(PalmDetector&&) noexcept;

  // The palms in an 8-bit BGR (or grey, BGRA) frame (any size; padded to a square and scaled to the network's
  // 192x192), best first, in that frame's pixels.
  std::vector<PalmObservation> detect(const cv::Mat& frameBgr);

  const std::string& path() const { return path_; }
  // How many of the network's layers are handtrack's depthwise convolution.
  int fastDepthwiseLayers() const;

 private:
  struct Net;
  std::unique_ptr<Net> net_;
  std::string path_;
  PalmDetectorParams params_;
};

// The palm in another view's pixels: each point of an observation in camera `view`'s raw
// (distorted, full-resolution) frame moved to the undistorted pinhole view `to`.
PalmObservation undistortPalm(const PalmObservation& raw, const StereoCamera& camera, int view,
                              const PinholeView& to);

// Where the default model file lies: the source tree's models/ (HANDTRACK_MODEL_DIR) or an
// installed share/handtrack/models; "" when neither holds it.
std::string defaultPalmModelPath();

}  // namespace handtrack
