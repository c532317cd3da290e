#include "handtrack/cues/palm_detector.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <opencv2/calib3d.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "depthwise_convolution.hpp"
#include "handtrack/common/errors.hpp"

namespace handtrack {
namespace {

// The network's input side and its SSD anchors, as MediaPipe's palm_detection_cpu graph
// configures them: strides 8, 16, 16, 16 on a 192x192 input, two anchors a layer of fixed
// size, centres offset by half a cell; layers of one stride share their grid.
constexpr int kInput = 192;
constexpr int kValues = 18;  // box cx cy w h, then 7 keypoints x y

struct Anchor {
  float x, y;  // centre, as a share of the input
};

std::vector<Anchor> makeAnchors() {
  std::vector<Anchor> anchors;
  const struct { int stride, perCell; } grids[] = {{8, 2}, {16, 6}};
  for (const auto& g : grids) {
    const int cells = (kInput + g.stride - 1) / g.stride;
    for (int y = 0; y < cells; ++y)
      for (int x = 0; x < cells; ++x)
        for (int a = 0; a < g.perCell; ++a)
          anchors.push_back({(x + 0.5f) / cells, (y + 0.5f) / cells});
  }
  return anchors;  // 24*24*2 + 12*12*6 = 2016
}

double iou(const cv::Rect2d& a, const cv::Rect2d& b) {
  const double inter = (a & b).area();
  const double uni = a.area() + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

// MediaPipe's weighted non-maximum suppression: each cluster of overlapping detections
// becomes their score-weighted mean, with the best one's score.
std::vector<PalmObservation> weightedSuppression(std::vector<PalmObservation> all, float iouMin,
                                                 int maxPalms) {
  std::sort(all.begin(), all.end(),
            [](const PalmObservation& a, const PalmObservation& b) { return a.score > b.score; });
  std::vector<PalmObservation> out;
  std::vector<char> used(all.size(), 0);
  for (size_t i = 0; i < all.size() && static_cast<int>(out.size()) < maxPalms; ++i) {
    if (used[i]) continue;
    PalmObservation mean;
    mean.score = all[i].score;
    double wsum = 0, x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    for (auto& k : mean.keypoints) k.setZero();
    for (size_t j = i; j < all.size(); ++j) {
      if (used[j] || iou(all[i].box, all[j].box) < iouMin) continue;
      used[j] = 1;
      const double w = all[j].score;
      wsum += w;
      x0 += w * all[j].box.x;
      y0 += w * all[j].box.y;
      x1 += w * all[j].box.br().x;
      y1 += w * all[j].box.br().y;
      for (int k = 0; k < kPalmKeypoints; ++k) mean.keypoints[k] += w * all[j].keypoints[k];
    }
    mean.box = cv::Rect2d(cv::Point2d(x0 / wsum, y0 / wsum), cv::Point2d(x1 / wsum, y1 / wsum));
    for (auto& k : mean.keypoints) k /= wsum;
    out.push_back(mean);
  }
  return out;
}

}  // namespace

struct PalmDetector::Net {
  cv::dnn::Net net;
  std::vector<std::string> outputs;
  std::vector<Anchor> anchors = makeAnchors();
  cv::Mat square, input, rgb, blob;
  int fastLayers = 0;
};

PalmDetector::PalmDetector(const std::string& onnxPath, PalmDetectorParams params)
    : net_(std::make_unique<Net>()), path_(onnxPath), params_(params) {
  if (!std::filesystem::is_regular_file(onnxPath))
    throw Error("palm detector " + onnxPath + ": no such file");
  std::optional<FastDepthwiseScope> fast;
  if (params.fastDepthwise) fast.emplace();
  try {
    net_->net = cv::dnn::readNetFromONNX(onnxPath);
  } catch (const cv::Exception& e) {
    throw Error("palm detector " + onnxPath + ": not a network OpenCV can load (" + e.msg + ")");
  }
  if (net_->net.empty()) throw Error("palm detector " + onnxPath + ": the network is empty");
  net_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  net_->outputs = net_->net.getUnconnectedOutLayersNames();
  // Every layer made while the scope lives (getLayer makes it), so the network keeps them.
  for (const std::string& name : net_->net.getLayerNames())
    if (isFastDepthwise(*net_->net.getLayer(net_->net.getLayerId(name)))) ++net_->fastLayers;
  if (net_->outputs.size() != 2)
    throw Error("palm detector " + onnxPath + ": expected 2 outputs (boxes, scores), got " +
                std::to_string(net_->outputs.size()));
}

PalmDetector::~PalmDetector() = default;
int PalmDetector::fastDepthwiseLayers() const { return net_->fastLayers; }
PalmDetector::PalmDetector(PalmDetector&&) noexcept = default;
PalmDetector& PalmDetector::operator=(PalmDetector&&) noexcept = default;

std::vector<PalmObservation> PalmDetector::detect(const cv::Mat& frameBgr) {
  const int type = frameBgr.type();
  if (frameBgr.empty() || (type != CV_8UC3 && type != CV_8UC1 && type != CV_8UC4))
    throw Error("palm detector: the frame must be 8-bit BGR, grey or BGRA");
  Net& n = *net_;
  // Padded to a square, centred, as MediaPipe letterboxes its input.
  const int side = std::max(frameBgr.cols, frameBgr.rows);
  const int padX = (side - frameBgr.cols) / 2, padY = (side - frameBgr.rows) / 2;
  n.square.create(side, side, CV_8UC3);
  n.square.setTo(cv::Scalar::all(0));
  cv::Mat inside = n.square(cv::Rect(padX, padY, frameBgr.cols, frameBgr.rows));
  if (type == CV_8UC3) frameBgr.copyTo(inside);
  else cv::cvtColor(frameBgr, inside, type == CV_8UC1 ? cv::COLOR_GRAY2BGR : cv::COLOR_BGRA2BGR);
  cv::resize(n.square, n.input, cv::Size(kInput, kInput), 0, 0, cv::INTER_AREA);
  cv::cvtColor(n.input, n.rgb, cv::COLOR_BGR2RGB);
  n.rgb.convertTo(n.blob, CV_32F, 1.0 / 255.0);
  const int shape[] = {1, kInput, kInput, 3};  // NHWC: the converted TFLite graph's layout
  n.net.setInput(cv::Mat(4, shape, CV_32F, n.blob.data));
  std::vector<cv::Mat> outs;
  n.net.forward(outs, n.outputs);
  const auto values = [](const cv::Mat& m) { return m.size[m.dims - 1]; };
  const cv::Mat& boxes = values(outs[0]) == kValues ? outs[0] : outs[1];
  const cv::Mat& scores = values(outs[0]) == kValues ? outs[1] : outs[0];
  const size_t count = n.anchors.size();
  if (boxes.total() != count * kValues || scores.total() != count)
    throw Error("palm detector " + path_ + ": outputs are not 2016 anchors of 18 values and a score");

  const float* b = boxes.ptr<float>();
  const float* s = scores.ptr<float>();
  // The score's logit, clipped as MediaPipe clips it, against the threshold's.
  const float minLogit = std::log(params_.minScore / (1.f - params_.minScore));
  const double scale = static_cast<double>(side) / kInput;
  std::vector<PalmObservation> found;
  for (size_t i = 0; i < count; ++i) {
    const float logit = std::clamp(s[i], -100.f, 100.f);
    if (logit < minLogit) continue;
    const float* v = b + i * kValues;
    const Anchor& a = n.anchors[i];
    // Network pixels relative to the anchor, to frame pixels.
    const auto toFrame = [&](float dx, float dy) {
      return Eigen::Vector2d((a.x * kInput + dx) * scale - padX, (a.y * kInput + dy) * scale - padY);
    };
    PalmObservation o;
    o.score = 1.f / (1.f + std::exp(-logit));
    const Eigen::Vector2d c = toFrame(v[0], v[1]);
    const double w = v[2] * scale, h = v[3] * scale;
    o.box = cv::Rect2d(c.x() - w / 2, c.y() - h / 2, w, h);
    for (int k = 0; k < kPalmKeypoints; ++k) o.keypoints[k] = toFrame(v[4 + 2 * k], v[5 + 2 * k]);
    found.push_back(o);
  }
  return weightedSuppression(std::move(found), params_.suppressionIou, params_.maxPalms);
}

PalmObservation undistortPalm(const PalmObservation& raw, const StereoCamera& camera, int view,
                              const PinholeView& to) {
  std::vector<cv::Point2d> points;
  for (const auto& k : raw.keypoints) points.emplace_back(k.x(), k.y());
  points.emplace_back(raw.box.tl());
  points.emplace_back(raw.box.br());
  const CameraIntrinsics& in = camera.intrinsics(view);
  const cv::Matx33d P(to.fx, 0, to.cx, 0, to.fy, to.cy, 0, 0, 1);
  std::vector<cv::Point2d> out;
  cv::undistortPoints(points, out, in.K, in.distortion, cv::noArray(), P);
  PalmObservation o = raw;
  for (int k = 0; k < kPalmKeypoints; ++k) o.keypoints[k] = {out[k].x, out[k].y};
  o.box = cv::Rect2d(out[kPalmKeypoints], out[kPalmKeypoints + 1]);
  return o;
}

std::string defaultPalmModelPath() {
  namespace fs = std::filesystem;
  const char* name = "palm_detection/palm_detection_full.onnx";
  for (const fs::path& dir : {fs::path(HANDTRACK_MODEL_DIR), fs::path(HANDTRACK_INSTALL_MODEL_DIR)}) {
    std::error_code ec;
    if (fs::is_regular_file(dir / name, ec)) return (dir / name).string();
  }
  return {};
}

}  // namespace handtrack
