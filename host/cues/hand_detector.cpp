#include "handtrack/cues/hand_detector.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace handtrack {
namespace {

// Share of the distance-transform peak above which a pixel counts as palm core.
constexpr double kPalmPlateau = 0.8;

BlobObservation observeBlob(const cv::Mat1b& blob, int pixels) {
  // The palm is the widest part of a hand: where the blob's distance transform peaks. The
  // peak is flat across a palm, so its arg max jumps with small changes of outline and
  // differs between the two views; the centroid of the plateau near the peak does not.
  cv::Mat1f dist;
  cv::distanceTransform(blob, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  double maxVal = 0;
  cv::minMaxLoc(dist, nullptr, &maxVal);
  const cv::Moments core = cv::moments(dist >= kPalmPlateau * maxVal, true);
  BlobObservation o;
  o.x = core.m10 / core.m00;
  o.y = core.m01 / core.m00;
  o.radiusPx = maxVal;
  o.pixels = pixels;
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

}  // namespace

std::vector<BlobObservation> skinBlobs(const ViewCues& cues, int minPixels, int count) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(cues.skin, labels, stats, centroids, 8, CV_32S);
  std::vector<std::pair<int, int>> bySize;  // (area, label)
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area >= minPixels) bySize.emplace_back(area, i);
  }
  std::sort(bySize.rbegin(), bySize.rend());
  if (static_cast<int>(bySize.size()) > count) bySize.resize(static_cast<size_t>(count));
  std::vector<BlobObservation> out;
  for (const auto& [area, label] : bySize) out.push_back(observeBlob(labels == label, area));
  return out;
}

std::optional<BlobObservation> largestSkinBlob(const ViewCues& cues, int minPixels) {
  const auto blobs = skinBlobs(cues, minPixels, 1);
  if (blobs.empty()) return std::nullopt;
  return blobs.front();
}

std::optional<HandDetection> detectHand(const ViewCues& left, const ViewCues& right,
                                        const DetectorParams& p) {
  const auto ls = skinBlobs(left, p.minPixels, p.candidates);
  const auto rs = skinBlobs(right, p.minPixels, p.candidates);
  std::optional<HandDetection> best;
  double bestScore = 0;
  for (const BlobObservation& l : ls) {
    for (const BlobObservation& r : rs) {
      const auto X = triangulate(left.view, {l.x, l.y}, right.view, {r.x, r.y});
      if (!X) continue;
      const Eigen::Vector3d inRight = right.view.R * *X + right.view.t;
      if (X->z() < p.minDepthMm || X->z() > p.maxDepthMm || inRight.z() < p.minDepthMm) continue;
      const auto near = [&](const Eigen::Vector3d& e) { return (e - *X).norm() < p.excludedRadiusMm; };
      if (std::any_of(p.excluded.begin(), p.excluded.end(), near)) continue;
      const double err = std::max((projectPoint(left.view, *X) - Eigen::Vector2d(l.x, l.y)).norm(),
                                  (projectPoint(right.view, *X) - Eigen::Vector2d(r.x, r.y)).norm());
      // The distance-transform peak can wander within the palm, differently in each view:
      // allow for it in proportion to the palm's size.
      const double allowed = std::max(p.maxReprojectionPx, p.palmWanderShare * 0.5 * (l.radiusPx + r.radiusPx));
      if (err > allowed) continue;
      const double radiusMm = 0.5 * (l.radiusPx * X->z() / left.view.fx +
                                     r.radiusPx * inRight.z() / right.view.fx);
      const double sizeMismatch = std::fabs(std::log(radiusMm / p.palmRadiusMm));
      if (sizeMismatch > std::log(2.0)) continue;  // half or twice a palm: not a hand
      // Both cameras see one palm alike; a blob cut by the image border in one view (a face
      // at the edge, say) does not.
      const double viewMismatch = std::fabs(std::log((l.radiusPx * X->z()) / (r.radiusPx * inRight.z())));
      const double score = sizeMismatch + 2.0 * viewMismatch + err / allowed;
      if (!best || score < bestScore) {
        best = HandDetection{*X, l, r, std::nullopt, {}, {}};
        bestScore = score;
      }
    }
  }
  return best;
}

namespace {

// The model's points that the palm detector's keypoints stand for, in PalmKeypoint order:
// wrist, index to little knuckle, thumb base.
constexpr int kModelPalmPoint[kPosePalmPoints] = {0, 5, 9, 13, 17, 1};
// A detected palm this many times the model's wrist-to-knuckle length, or its inverse, is
// not a hand (adult hands differ by about 1.3 either way).
constexpr double kPalmLengthRatio = 1.7;
// Two views' palms are one palm if their keypoints reproject within this share of the palm's
// box (the network's keypoints wander by about a tenth of it) or maxReprojectionPx.
constexpr double kPalmReprojectionShare = 0.2;

std::array<Eigen::Vector3d, kPosePalmPoints> modelPalmPoints(const HandModel& model, const HandState& s) {
  const Keypoints k = model.keypoints(s);
  std::array<Eigen::Vector3d, kPosePalmPoints> out;
  for (int i = 0; i < kPosePalmPoints; ++i) out[i] = k[kModelPalmPoint[i]];
  return out;
}

}  // namespace

std::optional<HandDetection> detectPalm(const PinholeView& left, const std::vector<PalmObservation>& ls,
                                        const PinholeView& right, const std::vector<PalmObservation>& rs,
                                        const DetectorParams& p, const HandModel& model) {
  const auto rest = modelPalmPoints(model, model.openHand(Eigen::Vector3d::Zero()));
  const double palmLength = (rest[kPalmMiddleMcp] - rest[kPalmWrist]).norm();
  std::optional<HandDetection> best;
  double bestScore = 0;
  for (const PalmObservation& l : ls) {
    for (const PalmObservation& r : rs) {
      std::array<Eigen::Vector3d, kPosePalmPoints> X;
      double err = 0;
      bool ok = true;
      for (int k = 0; k < kPosePalmPoints && ok; ++k) {
        const auto x = triangulate(left, l.keypoints[k], right, r.keypoints[k]);
        if (!x || x->z() < p.minDepthMm || x->z() > p.maxDepthMm ||
            (right.R * *x + right.t).z() < p.minDepthMm) {
          ok = false;
          break;
        }
        X[k] = *x;
        err = std::max({err, (projectPoint(left, *x) - l.keypoints[k]).norm(),
                        (projectPoint(right, *x) - r.keypoints[k]).norm()});
      }
      if (!ok) continue;
      const double boxPx = 0.5 * (std::sqrt(l.box.area()) + std::sqrt(r.box.area()));
      const double allowed = std::max(p.maxReprojectionPx, kPalmReprojectionShare * boxPx);
      const double ratio = (X[kPalmMiddleMcp] - X[kPalmWrist]).norm() / palmLength;
      if (err > allowed) continue;
      if (std::fabs(std::log(ratio)) > std::log(kPalmLengthRatio)) continue;
      const Eigen::Vector3d centre = 0.5 * (X[kPalmWrist] + X[kPalmMiddleMcp]);
      // Places refused for a blob that met no edges are not passed over here: what refuses
      // a face is that it is no palm, and a palm found again is the hand, tried again.
      const double score = l.score * r.score * (1.0 - 0.5 * err / allowed);
      if (best && score <= bestScore) continue;
      bestScore = score;
      const auto observe = [&](const PinholeView& v, const PalmObservation& o) {
        BlobObservation b;
        const Eigen::Vector2d c = projectPoint(v, centre);
        const Eigen::Vector2d d = o.keypoints[kPalmMiddleMcp] - o.keypoints[kPalmWrist];
        b.x = c.x();
        b.y = c.y();
        b.radiusPx = 0.5 * std::sqrt(o.box.area());
        b.fingerAngle = std::atan2(d.y(), d.x());
        return b;
      };
      best = HandDetection{centre, observe(left, l), observe(right, r), X, l, r};
    }
  }
  return best;
}

double palmPointsDistance(const HandDetection& d, const Keypoints& k) {
  double sum = 0;
  for (int i = 0; i <= kPalmLittleMcp; ++i) sum += ((*d.palmPoints)[i] - k[kModelPalmPoint[i]]).norm();
  return sum / (kPalmLittleMcp + 1);
}

Eigen::Vector3d palmCentreInHand(const HandModel& model) {
  // Halfway between the wrist and the middle finger's knuckle.
  const auto& g = model.geometry();
  Eigen::Vector3d c = 0.5 * g.fingers[1].mcp * g.scale;
  if (model.side() == HandSide::kLeft) c.x() = -c.x();
  return c;
}

double palmRadiusMm(const HandModel& model) {
  const auto& f = model.geometry().fingers;
  const double width = (f[0].mcp - f[3].mcp).norm() + f[0].palmRadii[1] + f[3].palmRadii[1];
  return 0.5 * width * model.geometry().scale;
}

HandState initialState(const HandModel& model, const HandDetection& d, double palmDepthMm) {
  if (d.palmPoints) {
    // The open hand's palm points moved onto the detected ones (least squares, no scale),
    // then pushed palmDepthMm away from the cameras: the keypoints lie on the skin.
    HandState s = model.openHand(Eigen::Vector3d::Zero());
    const auto rest = modelPalmPoints(model, s);
    Eigen::Matrix<double, 3, kPosePalmPoints> from, to;
    for (int i = 0; i < kPosePalmPoints; ++i) {
      from.col(i) = rest[i];
      to.col(i) = (*d.palmPoints)[i];
    }
    const Eigen::Matrix4d T = Eigen::umeyama(from, to, false);  // the open hand has no rotation
    const Eigen::AngleAxisd aa(Eigen::Matrix3d(T.topLeftCorner<3, 3>()));
    s.segment<3>(kRx) = aa.angle() * aa.axis();
    s.head<3>() = T.topRightCorner<3, 1>() + palmDepthMm * d.palmCentre.normalized();
    return model.limits().clamp(s);
  }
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
