#include "handtrack/hand_detector.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace handtrack {
namespace {

cv::Matx34d projection(const PinholeView& v) {
  const cv::Matx33d K(v.fx, 0, v.cx, 0, v.fy, v.cy, 0, 0, 1);
  cv::Matx34d Rt;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) Rt(i, j) = v.R(i, j);
    Rt(i, 3) = v.t[i];
  }
  return K * Rt;
}

}  // namespace

std::optional<BlobObservation> largestSkinBlob(const ViewCues& cues, int minPixels) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(cues.skin, labels, stats, centroids, 8, CV_32S);
  int best = 0, bestArea = 0;
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area > bestArea) best = i, bestArea = area;
  }
  if (best == 0 || bestArea < minPixels) return std::nullopt;
  cv::Mat1b blob = labels == best;
  // The palm is the widest part of a hand: the blob's distance-transform peak.
  cv::Mat1f dist;
  cv::distanceTransform(blob, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  double maxVal = 0;
  cv::Point maxLoc;
  cv::minMaxLoc(dist, nullptr, &maxVal, nullptr, &maxLoc);
  BlobObservation o;
  o.x = maxLoc.x;
  o.y = maxLoc.y;
  o.radiusPx = maxVal;
  o.pixels = bestArea;
  // Fingers: the mean direction to blob pixels well outside the palm circle, counting only
  // the image's upper half-plane around the palm (an arm usually enters from below).
  double sx = 0, sy = 0;
  const double reach2 = 1.6 * 1.6 * maxVal * maxVal;
  for (int y = 0; y < blob.rows; ++y)
    for (int x = 0; x < blob.cols; ++x) {
      if (!blob(y, x)) continue;
      const double dx = x - o.x, dy = y - o.y;
      if (dx * dx + dy * dy > reach2 && dy < 0.3 * std::fabs(dx)) sx += dx, sy += dy;
    }
  o.fingerAngle = (sx == 0 && sy == 0) ? -M_PI / 2 : std::atan2(sy, sx);
  return o;
}

std::optional<HandDetection> detectHand(const ViewCues& left, const ViewCues& right, int minPixels) {
  const auto l = largestSkinBlob(left, minPixels);
  const auto r = largestSkinBlob(right, minPixels);
  if (!l || !r) return std::nullopt;
  cv::Mat pts4;
  const cv::Mat pl = (cv::Mat_<double>(2, 1) << l->x, l->y), pr = (cv::Mat_<double>(2, 1) << r->x, r->y);
  cv::triangulatePoints(cv::Mat(projection(left.view)), cv::Mat(projection(right.view)), pl, pr, pts4);
  const double w = pts4.at<double>(3);
  if (std::fabs(w) < 1e-12) return std::nullopt;
  HandDetection d;
  d.palmCentre = Eigen::Vector3d(pts4.at<double>(0), pts4.at<double>(1), pts4.at<double>(2)) / w;
  if (!(d.palmCentre.z() > 0)) return std::nullopt;  // blobs that do not correspond
  d.left = *l;
  d.right = *r;
  return d;
}

Eigen::Vector3d palmCentreInHand(const HandModel& model) {
  // Halfway between the wrist and the middle finger's knuckle.
  const auto& g = model.geometry();
  Eigen::Vector3d c = 0.5 * g.fingers[1].mcp * g.scale;
  if (model.side() == HandSide::kLeft) c.x() = -c.x();
  return c;
}

HandState initialState(const HandModel& model, const HandDetection& d, double palmDepthMm) {
  // In-plane rotation that turns the model's fingers (-y) toward the observed direction.
  const double rz = d.left.fingerAngle + M_PI / 2;
  HandState s = model.openHand(Eigen::Vector3d::Zero());
  s[kRz] = rz;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d centre = d.palmCentre + Eigen::Vector3d(0, 0, palmDepthMm);
  s.head<3>() = centre - R * palmCentreInHand(model);
  return model.limits().clamp(s);
}

}  // namespace handtrack
