// Synthetic stereo frames of the hand model (paper V.B): each pixel's camera ray is traced
// against the model's truncated cones, giving per-pixel depth and a shaded skin colour over
// a plain or cluttered background, with optional sensor noise.
#pragma once
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

#include "handtrack/hand_model.hpp"
#include "handtrack/stereo_camera.hpp"

namespace handtrack {

enum class Background { kPlain, kClutter };

struct RenderOptions {
  Background background = Background::kPlain;
  double noiseSigma = 0.0;  // Gaussian sensor noise, grey levels (0..255)
  uint64_t seed = 1;        // skin tone, background and noise all follow from it
};

struct RenderedView {
  cv::Mat3b colour;  // BGR
  cv::Mat1f depth;   // mm along the camera's z axis; +inf where no hand
};

class Renderer {
 public:
  Renderer(const StereoCamera& camera, const RenderOptions& options);

  RenderedView render(const Segments& segs, int view, int frame) const;

  // The skin albedo drawn for this seed (BGR, 0..1): light to dark skin tones.
  cv::Vec3f skinTone() const { return skin_; }

 private:
  StereoCamera camera_;
  RenderOptions options_;
  cv::Vec3f skin_;
  cv::Mat3b background_[2];
  cv::Mat3f rays_[2];  // unit ray direction of each pixel, in that camera's frame
};

// Parses "plain" / "clutter"; throws handtrack::Error otherwise.
Background parseBackground(const std::string& name);

}  // namespace handtrack
