#include "handtrack/synth/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <cstdio>
#include <random>

#include "handtrack/common/errors.hpp"
#include "handtrack/model/round_cone.hpp"

namespace handtrack {
namespace {

constexpr int kMaxSteps = 96;
constexpr double kHitMm = 0.02;

// Skin albedos (BGR) from light to dark; a seed picks a point between two neighbours.
const cv::Vec3f kSkinTones[] = {{0.62f, 0.71f, 0.90f}, {0.47f, 0.60f, 0.82f},
                                {0.33f, 0.47f, 0.70f}, {0.22f, 0.34f, 0.54f},
                                {0.13f, 0.21f, 0.36f}};

cv::Vec3f drawSkinTone(std::mt19937_64& rng) {
  std::uniform_real_distribution<float> u(0.f, 4.f);
  const float x = u(rng);
  const int i = std::min(static_cast<int>(x), 3);
  const float f = x - static_cast<float>(i);
  return kSkinTones[i] * (1.f - f) + kSkinTones[i + 1] * f;
}

cv::Mat3b makeBackground(cv::Size size, Background kind, std::mt19937_64& rng) {
  std::uniform_int_distribution<int> byte(0, 255);
  if (kind == Background::kPlain) {
    // A muted, not skin-coloured wall with a soft vertical gradient.
    const cv::Vec3b top(static_cast<uchar>(90 + byte(rng) % 60), static_cast<uchar>(80 + byte(rng) % 40),
                        static_cast<uchar>(40 + byte(rng) % 30));
    cv::Mat3b bg(size);
    for (int y = 0; y < size.height; ++y)
      bg.row(y).setTo(top * (0.75 + 0.25 * y / size.height));
    return bg;
  }
  // Clutter: overlapping rectangles, ellipses and lines of random colours and sizes, then a
  // light blur so edges look optical. Colours are unconstrained: some may be skin-like.
  cv::Mat3b bg(size, cv::Vec3b(static_cast<uchar>(byte(rng)), static_cast<uchar>(byte(rng)),
                               static_cast<uchar>(byte(rng))));
  std::uniform_int_distribution<int> px(0, size.width), py(0, size.height), sz(8, 120);
  for (int i = 0; i < 90; ++i) {
    const cv::Scalar c(byte(rng), byte(rng), byte(rng));
    const cv::Point p(px(rng), py(rng));
    switch (i % 3) {
      case 0: cv::rectangle(bg, p, p + cv::Point(sz(rng), sz(rng)), c, cv::FILLED); break;
      case 1: cv::ellipse(bg, p, cv::Size(sz(rng) / 2, sz(rng) / 2), byte(rng), 0, 360, c, cv::FILLED); break;
      default: cv::line(bg, p, cv::Point(px(rng), py(rng)), c, 1 + byte(rng) % 6); break;
    }
  }
  cv::GaussianBlur(bg, bg, cv::Size(3, 3), 0.8);
  return bg;
}

// Skin-hued panels over the background: wood, cardboard and beige (hue 18-40 deg, saturation
// 0.25-0.65, value 0.45-0.9), 40-200 px a side, each with a faint grain.
void drawSkinObjects(cv::Mat3b& bg, int count, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> hue(9, 20), sat(64, 166), val(115, 230);
  std::uniform_int_distribution<int> px(0, bg.cols), py(0, bg.rows), sz(40, 200);
  for (int i = 0; i < count; ++i) {
    // One draw a statement: the order of a call's arguments is the compiler's to choose.
    const uchar hsvHue = cv::saturate_cast<uchar>(hue(rng));
    const uchar hsvSat = cv::saturate_cast<uchar>(sat(rng));
    const uchar hsvVal = cv::saturate_cast<uchar>(val(rng));
    const int left = px(rng), top = py(rng);
    const int width = sz(rng), height = sz(rng);
    cv::Mat3b bgr;
    cv::cvtColor(cv::Mat3b(1, 1, cv::Vec3b(hsvHue, hsvSat, hsvVal)), bgr, cv::COLOR_HSV2BGR);
    const cv::Vec3b c = bgr(0, 0);
    const cv::Rect box = cv::Rect(left, top, width, height) & cv::Rect(0, 0, bg.cols, bg.rows);
    for (int y = box.y; y < box.y + box.height; ++y) {
      const double grain = 0.92 + 0.08 * std::sin(0.35 * y + i);  // wood-like bands
      for (int x = box.x; x < box.x + box.width; ++x) bg(y, x) = c * grain;
    }
  }
}

// The background is one plane, kBackgroundMm in front of the left camera, so both views see
// the same scene with the right disparity. `texture` is that plane as the left camera sees
// it, over a canvas widened by `margin` pixels on each side.
constexpr double kBackgroundMm = 1500.0;

cv::Mat3b viewBackground(const cv::Mat3b& texture, int margin, const StereoCamera& cam, int view,
                         const cv::Mat3f& rays) {
  const cv::Matx33d K = cam.intrinsics(kLeft).K;
  const cv::Matx33d Rt = view == kLeft ? cv::Matx33d::eye() : cam.R().t();
  const cv::Vec3d C = view == kLeft ? cv::Vec3d(0, 0, 0) : -(Rt * cam.T());
  cv::Mat1f mx(rays.size()), my(rays.size());
  for (int y = 0; y < rays.rows; ++y)
    for (int x = 0; x < rays.cols; ++x) {
      const cv::Vec3f r = rays(y, x);
      const cv::Vec3d d = Rt * cv::Vec3d(r[0], r[1], r[2]);
      const double s = (kBackgroundMm - C[2]) / d[2];
      const cv::Vec3d X = C + s * d;
      mx(y, x) = static_cast<float>(K(0, 0) * X[0] / kBackgroundMm + K(0, 2) + margin);
      my(y, x) = static_cast<float>(K(1, 1) * X[1] / kBackgroundMm + K(1, 2) + margin);
    }
  cv::Mat3b out;
  cv::remap(texture, out, mx, my, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return out;
}

// Unit ray of every pixel of one camera, lens distortion included.
cv::Mat3f makeRays(const CameraIntrinsics& in, cv::Size size) {
  std::vector<cv::Point2f> pix;
  pix.reserve(static_cast<size_t>(size.area()));
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) pix.emplace_back(static_cast<float>(x), static_cast<float>(y));
  std::vector<cv::Point2f> norm;
  cv::undistortPoints(pix, norm, cv::Mat(in.K), in.distortion);
  cv::Mat3f rays(size);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const cv::Point2f& n = norm[static_cast<size_t>(y * size.width + x)];
      const cv::Vec3f d(n.x, n.y, 1.f);
      rays(y, x) = d / static_cast<float>(cv::norm(d));
    }
  return rays;
}

struct ViewSegment {
  Eigen::Vector3d a, b;
  double ra, rb;
};

double sceneDistance(const std::vector<ViewSegment>& segs, const Eigen::Vector3d& p) {
  double d = std::numeric_limits<double>::infinity();
  for (const ViewSegment& s : segs) d = std::min(d, roundConeDistance3D(p, s.a, s.b, s.ra, s.rb));
  return d;
}

// Skin of albedo `skin` (BGR, 0..1) with surface normal `n`, seen along the unit ray `dir`
// (both in the camera's frame): light from the camera side, above and to the left, some
// ambient for the shadowed side, a weak highlight.
cv::Vec3b shadedSkin(const cv::Vec3f& skin, const Eigen::Vector3d& n, const Eigen::Vector3d& dir) {
  static const Eigen::Vector3d toLight = Eigen::Vector3d(-0.4, -0.6, -0.7).normalized();
  const double diffuse = std::max(0.0, n.dot(toLight));
  const Eigen::Vector3d halfway = (toLight - dir).normalized();
  const double specular = 0.10 * std::pow(std::max(0.0, n.dot(halfway)), 24.0);
  const double shade = 0.30 + 0.70 * diffuse;
  cv::Vec3b c;
  for (int ch = 0; ch < 3; ++ch) c[ch] = cv::saturate_cast<uchar>(255.0 * (skin[ch] * shade + specular));
  return c;
}

}  // namespace

Background parseBackground(const std::string& name) {
  if (name == "plain") return Background::kPlain;
  if (name == "clutter") return Background::kClutter;
  throw Error("--background: expected 'plain' or 'clutter', got '" + name + "'");
}

cv::Vec3f parseWhiteBalance(const std::string& text) {
  cv::Vec3f g;
  char c1 = 0, c2 = 0, extra = 0;
  const int n = std::sscanf(text.c_str(), "%f%c%f%c%f%c", &g[0], &c1, &g[1], &c2, &g[2], &extra);
  if (n != 5 || c1 != ',' || c2 != ',' || !(g[0] > 0 && g[1] > 0 && g[2] > 0 && g[0] <= 4 && g[1] <= 4 && g[2] <= 4))
    throw Error("--white-balance: expected three gains B,G,R between 0 and 4, got '" + text + "'");
  return g;
}

Renderer::Renderer(const StereoCamera& camera, const RenderOptions& options)
    : camera_(camera), options_(options) {
  std::mt19937_64 rng(options.seed);
  skin_ = drawSkinTone(rng);
  if (options.skinValue > 0) skin_ *= static_cast<float>(options.skinValue) / std::max({skin_[0], skin_[1], skin_[2]});
  const int margin = camera.imageSize().width / 4;
  cv::Mat3b texture = makeBackground(
      camera.imageSize() + cv::Size(2 * margin, 2 * margin), options.background, rng);
  // Their own generator: the seed's plain or cluttered scene stays the same beneath them.
  std::mt19937_64 objectRng(options.seed * 7919 + 17);
  drawSkinObjects(texture, options.skinObjects, objectRng);
  for (int v = 0; v < 2; ++v) {
    rays_[v] = makeRays(camera.intrinsics(v), camera.imageSize());
    background_[v] = viewBackground(texture, margin, camera, v, rays_[v]);
  }
}

RenderedView Renderer::render(const Segments& segs, int view, int frame,
                              const std::vector<Segment>& body) const {
  std::vector<Segment> skin(segs.begin(), segs.end());
  skin.insert(skin.end(), body.begin(), body.end());
  return renderScene(skin, view, frame);
}

RenderedView Renderer::renderWithoutHand(int view, int frame) const {
  return renderScene({}, view, frame);
}

RenderedView Renderer::renderScene(const std::vector<Segment>& skin, int view, int frame) const {
  const cv::Size size = camera_.imageSize();
  RenderedView out{background_[view].clone(),
                   cv::Mat1f(size, std::numeric_limits<float>::infinity())};
  if (!skin.empty()) drawSkin(skin, view, out);
  if (options_.distractor) drawDistractor(view, out);
  if (options_.whiteBalance != cv::Vec3f(1.f, 1.f, 1.f))
    cv::multiply(out.colour, cv::Scalar(options_.whiteBalance[0], options_.whiteBalance[1], options_.whiteBalance[2]),
                 out.colour);
  if (options_.noiseSigma > 0) {
    // Noise depends on (seed, view, frame) only, so a frame renders the same in any order.
    cv::Mat noise(size, CV_32FC3);
    cv::RNG rng(options_.seed * 1000003ULL + static_cast<uint64_t>(frame) * 2 + static_cast<uint64_t>(view));
    rng.fill(noise, cv::RNG::NORMAL, 0.0, options_.noiseSigma);
    cv::Mat noisy;
    out.colour.convertTo(noisy, CV_32FC3);
    noisy += noise;
    noisy.convertTo(out.colour, CV_8UC3);
  }
  return out;
}

void Renderer::drawSkin(const std::vector<Segment>& segs, int view, RenderedView& out) const {
  const cv::Size size = camera_.imageSize();
  // This camera's extrinsics (identity for the left one), as the pinhole view carries them.
  const PinholeView pv = camera_.pinholeView(view, size);
  const Eigen::Matrix3d& R = pv.R;
  const Eigen::Vector3d& t = pv.t;
  // Each segment in this camera's frame, with the image box it can cover (its projected
  // ends widened by 1.5x its largest projected radius); a pixel traces only the segments
  // whose box holds it.
  std::vector<ViewSegment> vs;
  std::vector<cv::Rect> boxes;
  const double f = camera_.intrinsics(view).K(0, 0);
  const cv::Rect image(0, 0, size.width, size.height);
  double minZ = std::numeric_limits<double>::infinity(), maxR = 0;
  for (const Segment& s : segs) {
    const ViewSegment v{R * s.a + t, R * s.b + t, s.ra, s.rb};
    const double z = std::min(v.a.z(), v.b.z());
    if (z < 1.0) continue;  // behind or at the camera: not rendered
    minZ = std::min(minZ, z);
    maxR = std::max({maxR, s.ra, s.rb});
    const std::vector<cv::Point2d> px = camera_.project(view, {s.a, s.b});
    const int margin = static_cast<int>(std::ceil(1.5 * f * std::max(s.ra, s.rb) / z)) + 2;
    cv::Rect box;
    for (const cv::Point2d& p : px)
      box |= cv::Rect(static_cast<int>(std::floor(p.x)) - margin,
                      static_cast<int>(std::floor(p.y)) - margin, 2 * margin + 1, 2 * margin + 1);
    vs.push_back(v);
    boxes.push_back(box & image);
  }
  cv::Rect all;
  for (const cv::Rect& b : boxes) all |= b;
  const double farZ = 3000.0;
  // Rows are independent, so they are traced in parallel; the result does not depend on
  // how rows are split.
  cv::parallel_for_(cv::Range(all.y, all.y + all.height), [&](const cv::Range& rows) {
    std::vector<ViewSegment> near;
    for (int y = rows.start; y < rows.end; ++y) {
      for (int x = all.x; x < all.x + all.width; ++x) {
        near.clear();
        for (size_t i = 0; i < vs.size(); ++i)
          if (boxes[i].contains({x, y})) near.push_back(vs[i]);
        if (near.empty()) continue;
        const cv::Vec3f r = rays_[view](y, x);
        const Eigen::Vector3d dir(r[0], r[1], r[2]);
        double dist = std::max(0.0, minZ - maxR - 5.0);
        bool hit = false;
        for (int step = 0; step < kMaxSteps && dist < farZ; ++step) {
          const double d = sceneDistance(near, dist * dir);
          if (d < kHitMm) { hit = true; break; }
          dist += d;
        }
        if (!hit) continue;
        const Eigen::Vector3d p = dist * dir;
        const double h = 0.05;
        auto grad = [&](const Eigen::Vector3d& e) {
          return sceneDistance(near, p + h * e) - sceneDistance(near, p - h * e);
        };
        const Eigen::Vector3d n = Eigen::Vector3d(grad(Eigen::Vector3d::UnitX()), grad(Eigen::Vector3d::UnitY()),
                                                  grad(Eigen::Vector3d::UnitZ())).normalized();
        out.colour(y, x) = shadedSkin(skin_, n, dir);
        out.depth(y, x) = static_cast<float>(p.z());
      }
    }
  });
}

void Renderer::drawDistractor(int view, RenderedView& out) const {
  const Distractor& d = *options_.distractor;
  const PinholeView pv = camera_.pinholeView(view, camera_.imageSize());
  // The ray s * dir of this camera, in the left camera's frame: o + s * R^T dir, scaled by
  // the semi-axes so that the ellipsoid becomes the unit sphere.
  const Eigen::Matrix3d Rt = pv.R.transpose();
  const Eigen::Vector3d o = -(Rt * pv.t);
  const Eigen::Vector3d u0 = (o - d.centre).cwiseQuotient(d.semiAxes);
  cv::parallel_for_(cv::Range(0, out.colour.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y)
      for (int x = 0; x < out.colour.cols; ++x) {
        const cv::Vec3f r = rays_[view](y, x);
        const Eigen::Vector3d dir(r[0], r[1], r[2]);
        const Eigen::Vector3d u1 = (Rt * dir).cwiseQuotient(d.semiAxes);
        const double a = u1.squaredNorm(), b = 2 * u0.dot(u1), c = u0.squaredNorm() - 1;
        const double disc = b * b - 4 * a * c;
        if (disc < 0) continue;
        const double s = (-b - std::sqrt(disc)) / (2 * a);  // the nearer intersection
        const double z = s * dir.z();
        if (!(s > 0) || !(z < out.depth(y, x))) continue;  // behind the camera or the hand
        const Eigen::Vector3d onSphere = u0 + s * u1;
        const Eigen::Vector3d n = (pv.R * onSphere.cwiseQuotient(d.semiAxes)).normalized();
        out.colour(y, x) = shadedSkin(skin_, n, dir);
      }
  });
}

}  // namespace handtrack
