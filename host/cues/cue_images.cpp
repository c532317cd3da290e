#include "handtrack/cues/cue_images.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <string>

#include "handtrack/common/errors.hpp"

namespace handtrack {
namespace {

constexpr int kHueCount = 180;  // OpenCV 8-bit hue: half degrees, 0..179

// Largest 3x3 Sobel magnitude of an 8-bit image: sqrt(2) * 4 * 255 < 1443.
constexpr int kMaxSobelMagnitude = 1443;
// The edge image maps this percentile of its nonzero gradients to 255.
constexpr double kEdgePercentile = 0.99;
// A floor for that reference gradient, in Sobel units (a sharp step of h grey levels gives
// about 4h, so 32 is a faint step of ~8), so that a frame with no real edge in the mask
// does not stretch sensor noise up to 255.
constexpr double kMinEdgeReference = 32.0;

std::string sizeText(cv::Size s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

cv::Mat ellipseKernel(int radius) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
}

// The gradient that the percentile of the masked nonzero magnitudes reaches.
double maskedPercentile(const cv::Mat1f& magnitude, const cv::Mat& mask, double q) {
  std::array<int, kMaxSobelMagnitude + 1> hist{};  // on the stack: no per-frame allocation
  int n = 0;
  for (int y = 0; y < magnitude.rows; ++y) {
    const float* m = magnitude.ptr<float>(y);
    const uchar* k = mask.ptr<uchar>(y);
    for (int x = 0; x < magnitude.cols; ++x) {
      if (!k[x] || m[x] <= 0.f) continue;
      ++hist[std::min(static_cast<int>(m[x]), kMaxSobelMagnitude)];
      ++n;
    }
  }
  if (n == 0) return 0.0;
  const int rank = static_cast<int>(std::ceil(q * n));
  int seen = 0;
  for (int b = 0; b <= kMaxSobelMagnitude; ++b) {
    seen += hist[b];
    if (seen >= rank) return b + 1.0;  // upper edge of the bin
  }
  return kMaxSobelMagnitude;
}

// Phi^e: the magnitude inside the mask, scaled so that `reference` becomes 255 (clipped).
void writeEdgeImage(const cv::Mat1f& magnitude, const cv::Mat& mask, double reference,
                    cv::Mat1b& edge) {
  edge.create(magnitude.size());
  const float scale = static_cast<float>(255.0 / reference);
  for (int y = 0; y < magnitude.rows; ++y) {
    const float* m = magnitude.ptr<float>(y);
    const uchar* k = mask.ptr<uchar>(y);
    uchar* o = edge.ptr<uchar>(y);
    for (int x = 0; x < magnitude.cols; ++x)
      o[x] = k[x] ? cv::saturate_cast<uchar>(m[x] * scale) : uchar{0};
  }
}

int wrapHue(int h) { return (h % kHueCount + kHueCount) % kHueCount; }

// Hue of a region as one angle: the circular mean, in OpenCV hue units.
int circularMeanHue(const cv::Mat& hue) {
  double c = 0, s = 0;
  for (int y = 0; y < hue.rows; ++y)
    for (int x = 0; x < hue.cols; ++x) {
      const double a = hue.at<uchar>(y, x) * (2.0 * std::numbers::pi / kHueCount);
      c += std::cos(a);
      s += std::sin(a);
    }
  const double a = std::atan2(s, c) * kHueCount / (2.0 * std::numbers::pi);
  return wrapHue(static_cast<int>(std::lround(a)));
}

// The lo and hi percentiles of an 8-bit single-channel image.
std::array<int, 2> percentiles(const cv::Mat& channel, double lo, double hi) {
  std::array<int, 256> hist{};
  for (int y = 0; y < channel.rows; ++y)
    for (int x = 0; x < channel.cols; ++x) ++hist[channel.at<uchar>(y, x)];
  const double n = static_cast<double>(channel.total());
  std::array<int, 2> out{0, 255};
  int seen = 0;
  bool foundLo = false;
  for (int b = 0; b < 256; ++b) {
    seen += hist[b];
    if (!foundLo && seen >= lo * n) { out[0] = b; foundLo = true; }
    if (seen >= hi * n) { out[1] = b; break; }
  }
  return out;
}

// Undistorts and scales a frame to the processing resolution as BGR in `small`. Grey and
// BGRA frames are remapped first (remap keeps the channel count) and converted after, at the
// small size. The BGRA case borrows `scratch32f` (a CV_32F buffer of the processing size,
// the same 4 bytes a pixel) so that it needs no buffer of its own; its contents are spent.
// Any supported frame as 8-bit BGR; a BGR frame is used as it is, without a copy.
const cv::Mat& asBgr(const cv::Mat& frame, cv::Mat& scratch) {
  if (frame.type() == CV_8UC3) return frame;
  cv::cvtColor(frame, scratch, frame.channels() == 1 ? cv::COLOR_GRAY2BGR : cv::COLOR_BGRA2BGR);
  return scratch;
}

bool supportedType(const cv::Mat& frame) {
  const int t = frame.type();
  return t == CV_8UC3 || t == CV_8UC1 || t == CV_8UC4;
}

// What is wrong with a frame, or "" if nothing; an empty `expected` accepts any size.
std::string frameProblem(const cv::Mat& frame, cv::Size expected) {
  if (frame.empty()) return "the frame is empty";
  if (!supportedType(frame))
    return "frame must be 8-bit BGR, grey or BGRA, got OpenCV type " + std::to_string(frame.type());
  if (expected != cv::Size() && frame.size() != expected)
    return "frame is " + sizeText(frame.size()) + " but the calibration is for " +
           sizeText(expected);
  return {};
}

}  // namespace

SkinThresholds learnSkinThresholds(const cv::Mat& frameBgr, const cv::Rect& region) {
  const std::string who = "skin sample";
  if (const std::string problem = frameProblem(frameBgr, {}); !problem.empty())
    throw Error(who + ": " + problem);
  const cv::Rect all(0, 0, frameBgr.cols, frameBgr.rows);
  if (region.width <= 0 || region.height <= 0 || (region & all) != region)
    throw Error(who + " " + std::to_string(region.x) + "," + std::to_string(region.y) + "," +
                std::to_string(region.width) + "," + std::to_string(region.height) +
                " must be a non-empty rectangle inside the " + sizeText(frameBgr.size()) +
                " frame");
  cv::Mat bgr;
  if (frameBgr.channels() == 1) cv::cvtColor(frameBgr(region), bgr, cv::COLOR_GRAY2BGR);
  else if (frameBgr.channels() == 4) cv::cvtColor(frameBgr(region), bgr, cv::COLOR_BGRA2BGR);
  else bgr = frameBgr(region);
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::Mat ch[3];
  cv::split(hsv, ch);

  // Hue is an angle and skin sits on the 179/0 seam: rotate the hues so that their circular
  // mean lands mid-range (about +90 for skin), take percentiles there, then rotate back.
  const int shift = 90 - circularMeanHue(ch[0]);
  cv::Mat1b rotated(ch[0].size());
  for (int y = 0; y < rotated.rows; ++y)
    for (int x = 0; x < rotated.cols; ++x)
      rotated(y, x) = static_cast<uchar>(wrapHue(ch[0].at<uchar>(y, x) + shift));

  // The central 96% (robust to a few stray pixels), widened by margins for shading and noise.
  constexpr double kLo = 0.02, kHi = 0.98;
  constexpr int kHueMargin = 5, kSatMargin = 25, kValMargin = 40;
  const auto h = percentiles(rotated, kLo, kHi);
  const auto s = percentiles(ch[1], kLo, kHi);
  const auto v = percentiles(ch[2], kLo, kHi);
  SkinThresholds t;
  const int hLo = h[0] - kHueMargin, hHi = h[1] + kHueMargin;
  if (hHi - hLo >= kHueCount - 1) {
    t.hueLo = 0;
    t.hueHi = kHueCount - 1;
  } else {
    t.hueLo = wrapHue(hLo - shift);
    t.hueHi = wrapHue(hHi - shift);
  }
  t.satLo = std::max(0, s[0] - kSatMargin);
  t.satHi = std::min(255, s[1] + kSatMargin);
  t.valLo = std::max(0, v[0] - kValMargin);
  t.valHi = std::min(255, v[1] + kValMargin);
  return t;
}

CueExtractor::CueExtractor(const StereoCamera& camera, int view, const CueParams& params)
    : index_(view),
      camera_(camera),
      view_(camera.pinholeView(view, params.processing)),
      params_(params),
      fullSize_(camera.imageSize()),
      skinModel_(params.skin) {
  if (params.morphologyRadius < 0 || params.edgeMaskDilation < 0)
    throw Error("cue parameters: morphology radius and edge mask dilation must be >= 0, got " +
                std::to_string(params.morphologyRadius) + " and " +
                std::to_string(params.edgeMaskDilation));
  // Undistort at twice the processing resolution (at most the camera's): the gradient is
  // taken there and then averaged down, so the faint contour of a finger lying over the palm
  // stays where it is instead of being smeared by a gradient of an already downsampled
  // image. Averaging down by exactly two is OpenCV's fast path: a 720x720 webcam frame to
  // 320x240 takes 2.2 ms a view, against 9.3 from the full frame and 7.3 from the largest
  // whole multiple (640x720).
  const cv::Mat& d = camera.intrinsics(view).distortion;
  distorted_ = !d.empty() && cv::countNonZero(d) > 0;
  workSize_ = distorted_ ? cv::Size(std::min(fullSize_.width, 2 * params.processing.width),
                                    std::min(fullSize_.height, 2 * params.processing.height))
                         : fullSize_;
  if (distorted_) camera.undistortMaps(view, workSize_, map1_, map2_);
  if (params.morphologyRadius > 0) openKernel_ = ellipseKernel(params.morphologyRadius);
  if (params.edgeMaskDilation > 0) edgeKernel_ = ellipseKernel(params.edgeMaskDilation);
}

void CueExtractor::extract(const cv::Mat& frameBgr, ViewCues& out) {
  extract(frameBgr, out, params_.processing);
}

void CueExtractor::extract(const cv::Mat& frameBgr, ViewCues& out, cv::Size processing) {
  check(frameBgr, processing);
  undistort(frameBgr, processing, now_);  // into the current buffers: no frame's allocation
  masks(out);
}

void CueExtractor::check(const cv::Mat& frameBgr, cv::Size processing) const {
  // Messages are built only on failure: a good frame costs no string.
  const char* camera = index_ == kLeft ? "left camera" : "right camera";
  if (!supportedType(frameBgr) || frameBgr.size() != fullSize_)
    throw Error(std::string(camera) + ": " + frameProblem(frameBgr, fullSize_));
  if (processing.width > fullSize_.width || processing.height > fullSize_.height || processing.empty())
    throw Error(std::string(camera) + ": processing size " +
                sizeText(processing) + " must be non-empty and at most the frame's " + sizeText(fullSize_));
}

void CueExtractor::prepare(const cv::Mat& frameBgr, cv::Size processing) {
  check(frameBgr, processing);
  undistort(frameBgr, processing, next_);
}

void CueExtractor::undistort(const cv::Mat& frameBgr, cv::Size processing, Images& m) const {
  if (distorted_) cv::remap(asBgr(frameBgr, m.bgr), m.undistortedWork, map1_, map2_, cv::INTER_LINEAR);
  else m.undistortedWork = asBgr(frameBgr, m.bgr);  // no lens distortion: nothing to undo
  cv::resize(m.undistortedWork, m.small, processing, 0, 0, cv::INTER_AREA);
  // The edge filter runs on the grey image; masks() cuts it by the skin mask.
  cv::cvtColor(m.undistortedWork, m.grey, cv::COLOR_BGR2GRAY);
  // A light blur tames sensor noise; a stronger one (sigma 0.8) already moves the faint
  // contour of a curled finger enough for a wrong little-finger pose to out-rate the truth.
  cv::GaussianBlur(m.grey, m.grey, cv::Size(3, 3), 0.5);
  cv::Sobel(m.grey, m.gradX, CV_32F, 1, 0, 3);
  cv::Sobel(m.grey, m.gradY, CV_32F, 0, 1, 3);
  cv::magnitude(m.gradX, m.gradY, m.magnitudeWork);
  cv::resize(m.magnitudeWork, m.magnitude, processing, 0, 0, cv::INTER_AREA);
  m.processing = processing;
}

void CueExtractor::extractPrepared(ViewCues& out) {
  if (next_.processing.empty()) throw Error("cue images: extractPrepared() before prepare()");
  std::swap(now_, next_);
  next_.processing = cv::Size();
  masks(out);
}

void CueExtractor::remask(ViewCues& out) {
  if (now_.small.empty()) throw Error("cue images: remask() before any extract()");
  masks(out);
}

void CueExtractor::masks(ViewCues& out) {
  if (view_.width != now_.processing.width || view_.height != now_.processing.height)
    view_ = camera_.pinholeView(index_, now_.processing);
  out.view = view_;
  if (!skinModel_.learnt()) cv::cvtColor(now_.small, hsv_, cv::COLOR_BGR2HSV);  // the prior's space
  skinModel_.classify(now_.small, hsv_, out.skin);
  if (!openKernel_.empty()) {
    // Opening drops speckle (isolated skin-coloured pixels), closing fills pinholes.
    cv::morphologyEx(out.skin, out.skin, cv::MORPH_OPEN, openKernel_);
    cv::morphologyEx(out.skin, out.skin, cv::MORPH_CLOSE, openKernel_);
  }
  out.skinPixels = cv::countNonZero(out.skin);

  // The gradient is cut by the skin mask, dilated so the hand's own outline (half of it lies
  // just outside the mask) survives.
  if (edgeKernel_.empty()) out.skin.copyTo(dilated_);
  else cv::dilate(out.skin, dilated_, edgeKernel_);

  // Contrast normalisation: a dark hand under dim light has gradients several times weaker
  // than a light one under bright light. Mapping this frame's 99th percentile to 255 keeps
  // the edge cue (eq. 4, relative to MaxIntensity) on the same scale for every skin tone and
  // exposure, while the percentile ignores a few extreme pixels.
  const double reference =
      std::max(maskedPercentile(now_.magnitude, dilated_, kEdgePercentile), kMinEdgeReference);
  writeEdgeImage(now_.magnitude, dilated_, reference, out.edge);
  out.maxIntensity = 255;
  out.sequence = frames_++;
}

void CueExtractor::learnSkin(const SkinSample& sample, double rate) {
  if (sample.skin.size() != now_.small.size() || sample.background.size() != now_.small.size())
    throw Error("skin sample of " + sizeText(sample.skin.size()) + " for a " + sizeText(now_.small.size()) +
                " processing image");
  skinModel_.learn(now_.small, sample.skin, sample.background, rate);
}

}  // namespace handtrack
