#include "handtrack/filter/stereo_depth_check.hpp"

#include <opencv2/imgproc.hpp>

#include "handtrack/rating/z_buffer.hpp"

namespace handtrack {
namespace {

struct ViewCentroids {
  Eigen::Vector2d model, skin;
};

std::optional<ViewCentroids> centroids(const Segments& segs, const ViewCues& v, double margin) {
  const int w = v.skin.cols, h = v.skin.rows;
  ZBuffer zb;
  rasterise(projectSegments(segs, v.view), w, h, ZBufferParams{}, zb);
  if (zb.roi.area() == 0) return std::nullopt;
  // The skin near the silhouette: within a band of `margin` of its size around it, so
  // that a forearm, a face or skin-coloured clutter joined to the hand's blob count only
  // where they meet the hand.
  const int band = std::max(1, static_cast<int>(margin * std::max(zb.roi.width, zb.roi.height)));
  // (Within the silhouette's box widened by the band: the work follows the hand's size.)
  const cv::Rect box = cv::Rect(zb.roi.x - band, zb.roi.y - band, zb.roi.width + 2 * band,
                                zb.roi.height + 2 * band) & cv::Rect(0, 0, w, h);
  cv::Mat1b model(box.size(), uchar(0));
  model(zb.roi - box.tl()).setTo(255, zb.label != kNothing);  // label covers roi only
  const cv::Moments mm = cv::moments(model, true);
  if (mm.m00 <= 0) return std::nullopt;
  // Distance to the silhouette (a round band, as a dilation by a disc, for a fraction of
  // its cost; a square band took in the corners' clutter).
  cv::Mat1f dist;
  cv::distanceTransform(~model, dist, cv::DIST_L2, cv::DIST_MASK_3);
  cv::Mat1b near = (dist <= static_cast<float>(band)) & v.skin(box);
  const cv::Moments sm = cv::moments(near, true);
  if (sm.m00 <= 0) return std::nullopt;
  const Eigen::Vector2d origin(box.x, box.y);
  return ViewCentroids{origin + Eigen::Vector2d(mm.m10 / mm.m00, mm.m01 / mm.m00),
                       origin + Eigen::Vector2d(sm.m10 / sm.m00, sm.m01 / sm.m00)};
}

}  // namespace

std::optional<StereoDepthGap> stereoDepthGap(const Segments& segs, const ViewCues& left,
                                             const ViewCues& right, double margin) {
  const auto l = centroids(segs, left, margin), r = centroids(segs, right, margin);
  if (!l || !r) return std::nullopt;
  const auto skin = triangulate(left.view, l->skin, right.view, r->skin);
  const auto model = triangulate(left.view, l->model, right.view, r->model);
  if (!skin || !model) return std::nullopt;
  return StereoDepthGap{skin->z(), model->z()};
}

}  // namespace handtrack
