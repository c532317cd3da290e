// Synthetic stereo frames of the hand model (paper V.B): each pixel's camera ray is traced
// against the model's truncated cones, giving per-pixel depth and a shaded skin colour over
// a plain or cluttered background, with optional sensor noise.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "handtrack/model/hand_model.hpp"
#include "handtrack/camera/stereo_camera.hpp"

namespace handtrack {

enum class Background { kPlain, kClutter };

// A skin-coloured object that stays in view: an ellipsoid the size of a face, in the hand's
// skin tone and lighting, behind the hand and to one side (`synth --distractor`). It tests
// that the detector and `valid` do not take any skin blob for the hand.
struct Distractor {
  Eigen::Vector3d centre{-260.0, -90.0, 800.0};  // left camera frame, mm
  Eigen::Vector3d semiAxes{70.0, 95.0, 75.0};     // mm, along the camera's axes
};

struct RenderOptions {
  Background background = Background::kPlain;
  double noiseSigma = 0.0;  // Gaussian sensor noise, grey levels (0..255)
  uint64_t seed = 1;        // skin tone, background and noise all follow from it
  std::optional<Distractor> distractor;  // none by default
  // Wood, cardboard and beige panels (hue 18-40 deg, the skin box's hues) in the background
  // (`synth --skin-objects N`): real rooms hold skin-coloured things.
  int skinObjects = 0;
  // The camera's white balance, gains on B, G, R of the whole image (`synth --white-balance`):
  // ordinary indoor light without correction is about 0.75, 1, 1.2.
  cv::Vec3f whiteBalance{1.f, 1.f, 1.f};
  // The skin's HSV value (its brightest channel, 0..1) instead of the seed's tone
  // (`synth --skin-value 0.35`: dark skin); 0 keeps the seed's.
  double skinValue = 0.0;
};

struct RenderedView {
  cv::Mat3b colour;  // BGR
  cv::Mat1f depth;   // mm along the camera's z axis; +inf where no hand
};

class Renderer {
 public:
  Renderer(const StereoCamera& camera, const RenderOptions& options);

  // `body`: more cones drawn with the hand in its skin (a forearm, say), not part of it.
  RenderedView render(const Segments& segs, int view, int frame,
                      const std::vector<Segment>& body = {}) const;
  // The scene as it is when the hand has left the view: background and distractor only.
  RenderedView renderWithoutHand(int view, int frame) const;

  // The skin albedo drawn for this seed (BGR, 0..1): light to dark skin tones.
  cv::Vec3f skinTone() const { return skin_; }

 private:
  StereoCamera camera_;
  RenderOptions options_;
  cv::Vec3f skin_;
  cv::Mat3b background_[2];
  cv::Mat3f rays_[2];  // unit ray direction of each pixel, in that camera's frame

  RenderedView renderScene(const std::vector<Segment>& skin, int view, int frame) const;
  void drawSkin(const std::vector<Segment>& segs, int view, RenderedView& out) const;
  void drawDistractor(int view, RenderedView& out) const;
};

// Parses "plain" / "clutter"; throws handtrack::Error otherwise.
Background parseBackground(const std::string& name);
// Parses `--white-balance B,G,R` (three gains in (0, 4]); throws handtrack::Error otherwise.
cv::Vec3f parseWhiteBalance(const std::string& text);

}  // namespace handtrack
