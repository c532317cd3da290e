#include "handtrack/cues/stereo_matching.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "handtrack/common/errors.hpp"

namespace handtrack {
namespace {

bool sameView(const PinholeView& a, const PinholeView& b) {
  return a.fx == b.fx && a.fy == b.fy && a.cx == b.cx && a.cy == b.cy && a.width == b.width &&
         a.height == b.height && a.R == b.R && a.t == b.t;
}

cv::Matx33d intrinsics(const PinholeView& v) { return {v.fx, 0, v.cx, 0, v.fy, v.cy, 0, 0, 1}; }

// The part of `img` under `r`, zero where r leaves the image (a view where it does not).
void padded(const cv::Mat& img, const cv::Rect& r, cv::Mat& out) {
  const cv::Rect in = r & cv::Rect(0, 0, img.cols, img.rows);
  if (in == r) {
    out = img(r);
    return;
  }
  out.create(r.size(), img.type());
  out.setTo(0);
  if (in.area() > 0) img(in).copyTo(out(cv::Rect(in.x - r.x, in.y - r.y, in.width, in.height)));
}

// The most the two cameras may be turned from each other and matched, degrees: side-by-side
// pairs, toed in a little as one put together by hand is. Toed in further, the rectified
// match is biased (8 degrees: the true pose's surface 4 mm off the stereo depth, 1.8 side by
// side) and rates no better than no depth cue (16 degrees: 6.74 mm, 9 frames invalid, against
// 6.80, none; 30: 5.48-7.58 against 5.34), and past about 60 the rectified images stretch the
// hand over several times its pixels, its disparities past the image's width (perf/RESULTS.md).
constexpr double kMaxConvergenceDeg = 4.0;

}  // namespace

std::optional<DepthWindow> handWindow(const Keypoints& keypoints, const PinholeView& left,
                                      const StereoMatchParams& p) {
  double x0 = 1e18, x1 = -1e18, y0 = 1e18, y1 = -1e18, z0 = 1e18, z1 = -1e18;
  for (const Eigen::Vector3d& k : keypoints) {
    const Eigen::Vector3d c = left.R * k + left.t;
    if (c.z() <= 1.0) return std::nullopt;
    x0 = std::min(x0, left.fx * c.x() / c.z() + left.cx), x1 = std::max(x1, left.fx * c.x() / c.z() + left.cx);
    y0 = std::min(y0, left.fy * c.y() / c.z() + left.cy), y1 = std::max(y1, left.fy * c.y() / c.z() + left.cy);
    z0 = std::min(z0, c.z()), z1 = std::max(z1, c.z());
  }
  const double padX = 0.15 * (x1 - x0) + p.marginPx, padY = 0.15 * (y1 - y0) + p.marginPx;
  const cv::Rect image(0, 0, left.width, left.height);
  const cv::Rect box = cv::Rect(cv::Point(static_cast<int>(std::floor(x0 - padX)), static_cast<int>(std::floor(y0 - padY))),
                                cv::Point(static_cast<int>(std::ceil(x1 + padX)) + 1, static_cast<int>(std::ceil(y1 + padY)) + 1)) &
                       image;
  if (box.area() == 0) return std::nullopt;
  return DepthWindow{box, std::max(1.0, z0 - p.marginMm), z1 + p.marginMm};
}

StereoMatcher::StereoMatcher(const StereoMatchParams& p) : params_(p) {
  if (p.blockSize < 1 || p.blockSize % 2 == 0)
    throw Error("stereo matching: block size must be odd and positive, got " + std::to_string(p.blockSize));
  if (p.stride < 1) throw Error("stereo matching: stride must be at least 1, got " + std::to_string(p.stride));
}

void StereoMatcher::rectify(const PinholeView& left, const PinholeView& right) {
  if (sameView(left, left_) && sameView(right, right_) && !rectX_.empty()) return;
  const cv::Size size(left.width, left.height);
  // The right camera relative to the left: x_r = R x_l + T.
  const Eigen::Matrix3d R = right.R * left.R.transpose();
  const Eigen::Vector3d T = right.t - R * left.t;
  cv::Matx33d Rcv;
  cv::Vec3d Tcv;
  cv::eigen2cv(R, Rcv);
  cv::eigen2cv(T, Tcv);
  if (!(T.norm() > 1e-6))
    throw Error("stereo matching: the two cameras stand at one place (the calibration's T is (" +
                std::to_string(T.x()) + ", " + std::to_string(T.y()) + ", " + std::to_string(T.z()) +
                ") mm); set rating.weight_depth: 0 for this rig");
  const double apart = Eigen::AngleAxisd(R).angle() * 180.0 / 3.14159265358979;
  if (apart > kMaxConvergenceDeg)
    throw Error("stereo matching: the cameras are turned " + std::to_string(std::lround(apart)) +
                " degrees from each other; the depth cue matches side-by-side pairs, turned by at most " +
                std::to_string(std::lround(kMaxConvergenceDeg)) + "; set rating.weight_depth: 0 for this rig");
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(intrinsics(left), cv::noArray(), intrinsics(right), cv::noArray(), size, Rcv, Tcv, R1, R2, P1,
                    P2, Q, cv::CALIB_ZERO_DISPARITY, 0);
  // Block matching runs along the rows, with the match in the second image to the left. A
  // rig whose baseline is mostly vertical is rectified along the columns, and one whose
  // "right" camera stands to the left or above is matched mirrored: the rectified images
  // are transposed and flipped into that form, and the disparity's sign turned back.
  const double tx = P2.at<double>(0, 3), ty = P2.at<double>(1, 3);
  vertical_ = std::fabs(ty) > std::fabs(tx);
  mirrored_ = (vertical_ ? ty : tx) > 0;
  cv::initUndistortRectifyMap(intrinsics(left), cv::noArray(), R1, P1, size, CV_16SC2, leftMap1_, leftMap2_);
  cv::initUndistortRectifyMap(intrinsics(right), cv::noArray(), R2, P2, size, CV_16SC2, rightMap1_, rightMap2_);
  q23_ = Q.at<double>(2, 3), q32_ = Q.at<double>(3, 2), q33_ = Q.at<double>(3, 3);
  // Each left pixel's ray in the rectified frame: where it is seen there, and how its depth
  // along the left axis relates to the rectified one (rectification only turns the camera).
  const cv::Matx33d Kinv = intrinsics(left).inv();
  const cv::Matx33d R1m(R1);
  const double fr = P1.at<double>(0, 0), cxr = P1.at<double>(0, 2), fyr = P1.at<double>(1, 1), cyr = P1.at<double>(1, 2);
  const int matchedWidth = matchedSize(size).width;
  rectX_.create(size), rectY_.create(size), depthScale_.create(size);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const cv::Vec3d d = R1m * (Kinv * cv::Vec3d(x, y, 1.0));
      double u = fr * d[0] / d[2] + cxr, v = fyr * d[1] / d[2] + cyr;
      if (vertical_) std::swap(u, v);
      if (mirrored_) u = matchedWidth - 1 - u;
      rectX_(y, x) = static_cast<float>(u);
      rectY_(y, x) = static_cast<float>(v);
      depthScale_(y, x) = static_cast<float>(1.0 / d[2]);
    }
  left_ = left, right_ = right;
}

void StereoMatcher::match(const cv::Mat& leftBgr, const cv::Mat& rightBgr, ViewCues& left, const ViewCues& right,
                          const DepthWindow& window) {
  const cv::Size size = left.skin.size();
  if (leftBgr.size() != size || rightBgr.size() != size || right.skin.size() != size)
    throw Error("stereo matching: the two views' images differ in size (" + std::to_string(leftBgr.cols) + "x" +
                std::to_string(leftBgr.rows) + ", " + std::to_string(rightBgr.cols) + "x" +
                std::to_string(rightBgr.rows) + ", skin " + std::to_string(size.width) + "x" +
                std::to_string(size.height) + ")");
  rectify(left.view, right.view);
  left.depth.release();
  const cv::Rect box = window.box & cv::Rect(0, 0, size.width, size.height);
  if (box.area() == 0 || !(window.farMm > window.nearMm) || !(window.nearMm > 0)) return;
  // The disparities of the depth range (Q: depth = q23 / (q32 d + q33)), as matched (a
  // mirrored pair's disparities have the other sign).
  const double sign = mirrored_ ? -1.0 : 1.0;
  const auto disparityAt = [&](double z) { return sign * (q23_ / z - q33_) / q32_; };
  const double dFar = disparityAt(window.farMm), dNear = disparityAt(window.nearMm);
  const int dLo = std::max(0, static_cast<int>(std::floor(std::min(dFar, dNear))));
  const int dHi = static_cast<int>(std::ceil(std::max(dFar, dNear)));
  // A range behind the rectified pair, or wider than its images (a depth range seen so
  // obliquely): nothing worth matching.
  const cv::Size matchedImage = matchedSize(size);
  if (dHi < dLo || dHi - dLo > matchedImage.width) return;
  const int count = std::max(16, (dHi - dLo + 16) / 16 * 16);
  // The box in rectified pixels, and the columns its matches may lie in.
  float u0 = 1e9f, u1 = -1e9f, v0 = 1e9f, v1 = -1e9f;
  for (const cv::Point& c : {box.tl(), cv::Point(box.x + box.width - 1, box.y), cv::Point(box.x, box.y + box.height - 1),
                             cv::Point(box.x + box.width - 1, box.y + box.height - 1)}) {
    u0 = std::min(u0, rectX_(c)), u1 = std::max(u1, rectX_(c));
    v0 = std::min(v0, rectY_(c)), v1 = std::max(v1, rectY_(c));
  }
  const int half = params_.blockSize / 2;
  // The box's rectified columns with room for the block and the search before them, rows
  // within the image. Where the image has not that room (a hand near its left edge, a
  // converging pair's large disparities), the right image is taken moved by just enough of
  // the least disparity, SGBM searching from what is left of it, and zeros fill the rest.
  const int rowLo = std::max(0, static_cast<int>(std::floor(v0)) - half - 1);
  const int rowHi = std::min(matchedImage.height, static_cast<int>(std::ceil(v1)) + half + 2);
  const int reach = static_cast<int>(std::floor(u0)) - dLo - count - half;  // where it would start
  const int shift = std::clamp(-reach, 0, dLo);
  const int colLo = reach + shift;
  const int colHi = std::min(matchedImage.width, static_cast<int>(std::ceil(u1)) + half + 2);
  // SGBM leaves its crop's first least-plus-count columns unmatched.
  if (rowHi - rowLo <= params_.blockSize || colHi - colLo <= dLo - shift + count) return;
  const cv::Rect crop(colLo, rowLo, colHi - colLo, rowHi - rowLo);
  left.depth.create(size);
  left.depth.setTo(std::numeric_limits<float>::quiet_NaN());
  cv::cvtColor(leftBgr, greyL_, cv::COLOR_BGR2GRAY);
  cv::cvtColor(rightBgr, greyR_, cv::COLOR_BGR2GRAY);
  cv::remap(greyL_, rectL_, leftMap1_, leftMap2_, cv::INTER_LINEAR);
  cv::remap(greyR_, rectR_, rightMap1_, rightMap2_, cv::INTER_LINEAR);
  for (cv::Mat* m : {&rectL_, &rectR_}) {
    if (vertical_) cv::transpose(*m, *m);
    if (mirrored_) cv::flip(*m, *m, 1);
  }
  padded(rectL_, crop, cropL_);
  padded(rectR_, crop - cv::Point(shift, 0), cropR_);
  const int dMin = dLo - shift;  // searched from here in the crops
  const int b = params_.blockSize;
  const cv::Ptr<cv::StereoSGBM> sgbm =
      cv::StereoSGBM::create(dMin, count, b, 8 * b * b, 32 * b * b, 1, 0, params_.uniqueness, 0, 0, cv::StereoSGBM::MODE_SGBM);
  sgbm->compute(cropL_, cropR_, disparity_);
  int matched = 0;
  const int stride = params_.stride;
  const int yFirst = (box.y + stride - 1) / stride * stride, xFirst = (box.x + stride - 1) / stride * stride;
  for (int y = yFirst; y < box.y + box.height; y += stride) {
    const uchar* skin = left.skin.ptr<uchar>(y);
    for (int x = xFirst; x < box.x + box.width; x += stride) {
      if (!skin[x]) continue;
      const int u = static_cast<int>(std::lround(rectX_(y, x))) - crop.x, v = static_cast<int>(std::lround(rectY_(y, x))) - crop.y;
      if (u < 0 || v < 0 || u >= crop.width || v >= crop.height) continue;
      const short d16 = disparity_.at<short>(v, u);
      if (d16 < 16 * dMin) continue;  // not matched (SGBM marks it below the range)
      const double z = q23_ / (q32_ * sign * (shift + d16 / 16.0) + q33_);
      left.depth(y, x) = static_cast<float>(z * depthScale_(y, x));
      ++matched;
    }
  }
  // Nothing matched: no depth cue this frame, rather than one every particle fails alike.
  if (matched == 0) left.depth.release();
}

}  // namespace handtrack
