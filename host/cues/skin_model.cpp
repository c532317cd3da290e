#include "handtrack/cues/skin_model.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "handtrack/rating/z_buffer.hpp"

namespace handtrack {
namespace {

// Chromaticity bins per axis: 1/64 of r and of g, finer than skin's spread over people and
// light (about 0.1 in r) and coarse enough that a few thousand pixels fill its bins.
constexpr int kBins = 64;
constexpr int kCells = kBins * kBins;
// A colour is skin where the skin density reaches the background's times this: equal
// densities count as skin, so a hand-coloured object takes the hand's colour away only where
// it fills twice the hand's share of its histogram.
constexpr float kDensityRatio = 0.5f;
// And where the skin histogram holds at least this share of its mass in the (smoothed) bin,
// so that the odd stray pixel under the silhouette does not make a colour skin.
constexpr float kMinSkinDensity = 0.0005f;

// 1 / (B + G + R) for every sum of three 8-bit channels.
const std::array<float, 766>& reciprocalSums() {
  static const std::array<float, 766> t = [] {
    std::array<float, 766> r{};
    for (int s = 1; s < 766; ++s) r[static_cast<size_t>(s)] = static_cast<float>(kBins) / static_cast<float>(s);
    return r;
  }();
  return t;
}

// The chromaticity bin of one BGR pixel.
int chromaBin(const cv::Vec3b& p) {
  const float k = reciprocalSums()[static_cast<size_t>(p[0] + p[1] + p[2])];
  const int r = std::min(kBins - 1, static_cast<int>(static_cast<float>(p[2]) * k));
  const int g = std::min(kBins - 1, static_cast<int>(static_cast<float>(p[1]) * k));
  return r * kBins + g;
}

bool valueInRange(const cv::Vec3b& p, const SkinThresholds& t) {
  const int v = std::max({p[0], p[1], p[2]});
  return v >= t.valLo && v <= t.valHi;
}

// The normalised chromaticity histogram of the masked pixels whose value is in range; empty
// when fewer than `minCount` are.
std::vector<float> histogram(const cv::Mat& bgr, const cv::Mat1b& mask, const SkinThresholds& t,
                             int minCount) {
  std::vector<float> h(kCells, 0.f);
  int n = 0;
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* p = bgr.ptr<cv::Vec3b>(y);
    const uchar* m = mask.ptr<uchar>(y);
    for (int x = 0; x < bgr.cols; ++x)
      if (m[x] && valueInRange(p[x], t)) {
        h[static_cast<size_t>(chromaBin(p[x]))] += 1.f;
        ++n;
      }
  }
  if (n < minCount) return {};
  for (float& v : h) v /= static_cast<float>(n);
  return h;
}

// A 3x3 box average over the bins: nearby chromaticities, which shading noise and a few
// more frames would fill, count as seen.
std::vector<float> smoothed(const std::vector<float>& h) {
  std::vector<float> out(kCells, 0.f);
  for (int r = 0; r < kBins; ++r)
    for (int g = 0; g < kBins; ++g) {
      float sum = 0;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dg = -1; dg <= 1; ++dg) {
          const int rr = r + dr, gg = g + dg;
          if (rr >= 0 && rr < kBins && gg >= 0 && gg < kBins) sum += h[static_cast<size_t>(rr * kBins + gg)];
        }
      out[static_cast<size_t>(r * kBins + g)] = sum / 9.f;
    }
  return out;
}

void blend(std::vector<float>& model, const std::vector<float>& sample, double rate) {
  if (model.empty()) {
    model = sample;
    return;
  }
  const float a = static_cast<float>(rate);
  for (size_t i = 0; i < model.size(); ++i) model[i] += a * (sample[i] - model[i]);
}

bool hueInRange(int h, const SkinThresholds& t) {
  // hueLo > hueHi: the range wraps through red, where skin hue lies.
  return t.hueLo <= t.hueHi ? (h >= t.hueLo && h <= t.hueHi) : (h >= t.hueLo || h <= t.hueHi);
}

}  // namespace

SkinModel::SkinModel(const SkinThresholds& prior) : prior_(prior) {}

void SkinModel::classify(const cv::Mat& bgr, const cv::Mat& hsv, cv::Mat1b& mask) const {
  mask.create(bgr.size());
  for (int y = 0; y < bgr.rows; ++y) {
    uchar* o = mask.ptr<uchar>(y);
    if (learnt_) {
      const cv::Vec3b* p = bgr.ptr<cv::Vec3b>(y);
      for (int x = 0; x < bgr.cols; ++x)
        o[x] = valueInRange(p[x], prior_) && table_[static_cast<size_t>(chromaBin(p[x]))];
      continue;
    }
    const cv::Vec3b* in = hsv.ptr<cv::Vec3b>(y);
    const SkinThresholds& t = prior_;
    for (int x = 0; x < hsv.cols; ++x) {
      const int h = in[x][0], s = in[x][1], v = in[x][2];
      o[x] = hueInRange(h, t) && s >= t.satLo && s <= t.satHi && v >= t.valLo && v <= t.valHi;
    }
  }
}

void SkinModel::learn(const cv::Mat& bgr, const cv::Mat1b& skin, const cv::Mat1b& background,
                      double rate) {
  const std::vector<float> s = histogram(bgr, skin, prior_, kMinSamples);
  const std::vector<float> b = histogram(bgr, background, prior_, 1);
  if (s.empty()) return;
  blend(skin_, s, rate);
  if (!b.empty()) blend(background_, b, rate);
  if (background_.empty()) background_.assign(kCells, 0.f);
  learnt_ = true;
  buildTable();
}

void SkinModel::buildTable() {
  const std::vector<float> s = smoothed(skin_), b = smoothed(background_);
  table_.assign(kCells, 0);
  for (size_t i = 0; i < table_.size(); ++i)
    table_[i] = s[i] >= kMinSkinDensity && s[i] >= kDensityRatio * b[i];
}

cv::Mat1b handSilhouette(const Segments& segs, const PinholeView& view) {
  ZBuffer z;
  rasterise(projectSegments(segs, view), view.width, view.height, ZBufferParams{}, z);
  cv::Mat1b out(view.height, view.width, uchar{0});
  if (!z.roi.empty()) out(z.roi).setTo(1, z.segment != kNoSegment);
  return out;
}

SkinSample silhouetteSample(const cv::Mat1b& silhouette, int margin) {
  SkinSample s;
  const auto disc = [](int r) {
    return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
  };
  cv::erode(silhouette, s.skin, disc(2));
  cv::dilate(silhouette, s.background, disc(std::max(1, margin)));
  s.background = s.background == 0;
  return s;
}

SkinSample palmSample(const PalmObservation& palm, cv::Size size) {
  // Wrist, four knuckles, thumb base and thumb knuckle: their hull is palm (or back of the
  // hand); its middle two thirds hold no background even where a keypoint is a little off.
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& k : palm.keypoints) c += k;
  c /= static_cast<double>(palm.keypoints.size());
  std::vector<cv::Point> pts, hull;
  for (const Eigen::Vector2d& k : palm.keypoints) {
    const Eigen::Vector2d p = c + (2.0 / 3.0) * (k - c);
    pts.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
  }
  cv::convexHull(pts, hull);
  SkinSample s{cv::Mat1b(size, uchar{0}), cv::Mat1b(size, uchar{1})};
  cv::fillConvexPoly(s.skin, hull, cv::Scalar(1));
  // A fist's knuckles close in on its wrist; the middle quarter of its box is skin too.
  const cv::Point2d centre = (palm.box.tl() + palm.box.br()) * 0.5;
  const cv::Point2d half(palm.box.width / 4, palm.box.height / 4);
  cv::rectangle(s.skin, cv::Rect(cv::Point(centre - half), cv::Point(centre + half)), cv::Scalar(1), cv::FILLED);
  cv::circle(s.background, cv::Point(static_cast<int>(centre.x), static_cast<int>(centre.y)),
             static_cast<int>(std::lround(1.5 * palm.box.width)), cv::Scalar(0), cv::FILLED);
  return s;
}

}  // namespace handtrack
