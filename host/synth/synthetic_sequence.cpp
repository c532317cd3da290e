#include "handtrack/synth/synthetic_sequence.hpp"

#include <cmath>
#include <Eigen/Geometry>
#include <filesystem>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>

#include "handtrack/common/errors.hpp"
#include "handtrack/synth/motion.hpp"
#include "handtrack/camera/sequence_io.hpp"

namespace handtrack {

namespace {

// Each camera of the synthetic rigs: 640x480, f = 525 px, no lens distortion.
constexpr int kSyntheticWidth = 640, kSyntheticHeight = 480;
CameraIntrinsics syntheticIntrinsics() {
  CameraIntrinsics in;
  in.K = cv::Matx33d(525, 0, 319.5, 0, 525, 239.5, 0, 0, 1);
  in.distortion = cv::Mat::zeros(1, 5, CV_64F);
  return in;
}

}  // namespace

StereoCamera defaultSyntheticCamera() {
  const CameraIntrinsics in = syntheticIntrinsics();
  return StereoCamera::fromParts({kSyntheticWidth, kSyntheticHeight}, in, in, cv::Matx33d::eye(), cv::Vec3d(-90, 0, 0));
}

StereoCamera convergingSyntheticCamera(double degrees) {
  if (!(degrees >= 0 && degrees < 120))
    throw Error("--converge: the angle between the cameras must be 0 to 120 degrees (got " + std::to_string(degrees) + ")");
  if (degrees == 0) return defaultSyntheticCamera();
  constexpr double kFixationMm = 450;
  const double a = degrees * 3.14159265358979 / 180.0;
  // The right camera at C, its axis toward the point (0, 0, 450): turned by `a` about y.
  const Eigen::Vector3d C(kFixationMm * std::sin(a), 0, kFixationMm * (1 - std::cos(a)));
  const Eigen::Matrix3d R = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d T = -R * C;  // x_right = R x_left + T
  cv::Matx33d Rcv;
  cv::Vec3d Tcv;
  cv::eigen2cv(R, Rcv);
  cv::eigen2cv(T, Tcv);
  const CameraIntrinsics in = syntheticIntrinsics();
  return StereoCamera::fromParts({kSyntheticWidth, kSyntheticHeight}, in, in, Rcv, Tcv);
}

namespace {

// The state turned by `rad` about the left camera's z axis: position and orientation alike.
HandState rolled(const HandState& s, double rad) {
  if (rad == 0) return s;
  const Eigen::AngleAxisd turn(rad, Eigen::Vector3d::UnitZ());
  HandState out = s;
  out.segment<3>(kTx) = turn * s.segment<3>(kTx);
  setHandRotation(out, Eigen::Quaterniond(turn) * handRotation(s));
  return out;
}

void writeImage(const std::string& path, const cv::Mat& img) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception& e) {
    throw Error(path + ": cannot write image (" + e.err + ")");
  }
  if (!ok) throw Error(path + ": cannot write image");
}

cv::Mat depthToMm16(const cv::Mat1f& depth) {
  cv::Mat1w out(depth.size(), 0);
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x)
      if (std::isfinite(depth(y, x))) out(y, x) = cv::saturate_cast<uint16_t>(depth(y, x));
  return out;
}

bool handAbsent(const SynthOptions& o, int frame) {
  return o.absentFirst >= 0 && frame >= o.absentFirst && frame <= o.absentLast;
}

}  // namespace

Segment forearmSegment(const Keypoints& kp, const Forearm& f, double scale, int frame) {
  // The hand's frame from its keypoints: y from the middle knuckle to the wrist, x across the
  // knuckles, n their normal (for a right hand the palm side's opposite).
  const Eigen::Vector3d wrist = kp[0];
  const Eigen::Vector3d y = (wrist - kp[9]).normalized();
  const Eigen::Vector3d across = kp[5] - kp[17];
  const Eigen::Vector3d x = (across - across.dot(y) * y).normalized();
  const Eigen::Vector3d n = x.cross(y);
  const double t = static_cast<double>(frame);
  const double flex = f.flexRad * std::sin(2 * M_PI * t / 90.0);
  const double dev = f.deviationRad * std::sin(2 * M_PI * t / 130.0 + 1.0);
  const Eigen::Vector3d d = (y + std::tan(flex) * n + std::tan(dev) * x).normalized();
  // Starts a little inside the wrist, so hand and forearm join without a gap.
  return {wrist - 4.0 * scale * d, wrist + f.lengthMm * scale * d, f.wristRadiusMm * scale,
          f.elbowRadiusMm * scale, -1};
}

void parseAbsentRange(const std::string& text, SynthOptions& o) {
  const auto bad = [&] {
    return Error("--absent: expected FIRST-LAST frame numbers with 0 <= FIRST <= LAST, got '" +
                 text + "'");
  };
  const size_t dash = text.find('-');
  if (dash == std::string::npos || dash == 0 || dash + 1 == text.size()) throw bad();
  const std::string a = text.substr(0, dash), b = text.substr(dash + 1);
  const auto digits = [](const std::string& t) {
    return t.size() <= 9 && t.find_first_not_of("0123456789") == std::string::npos;
  };
  if (!digits(a) || !digits(b)) throw bad();
  o.absentFirst = std::stoi(a);
  o.absentLast = std::stoi(b);
  if (o.absentFirst > o.absentLast) throw bad();
}

int writeSyntheticSequence(const SynthOptions& o, const HandModel& model,
                           const StereoCamera& camera) {
  namespace fs = std::filesystem;
  if (o.outDir.empty()) throw Error("--out: an output folder is required");
  if (!(o.render.noiseSigma >= 0))
    throw Error("--noise: must be zero or positive (got " + std::to_string(o.render.noiseSigma) + ")");
  const std::vector<MotionFrame> motion = makeMotion(o.motion, model, o.frames, o.seed);
  std::error_code ec;
  for (const char* sub : {"left", "right"}) {
    fs::create_directories(fs::path(o.outDir) / sub, ec);
    if (ec) throw Error(o.outDir + ": cannot create folder (" + ec.message() + ")");
    if (o.writeDepth) fs::create_directories(fs::path(o.outDir) / "depth" / sub, ec);
  }
  camera.save((fs::path(o.outDir) / "calib.yml").string());
  RenderOptions ro = o.render;
  ro.seed = o.seed;
  const Renderer renderer(camera, ro);
  JsonLinesWriter truth((fs::path(o.outDir) / "truth.jsonl").string());
  for (int i = 0; i < static_cast<int>(motion.size()); ++i) {
    MotionFrame m = motion[static_cast<size_t>(i)];
    m.state = rolled(m.state, o.rollDeg * 3.14159265358979 / 180.0);
    const bool absent = handAbsent(o, i);
    const Segments segs = model.segments(m.state);
    std::vector<Segment> body;
    if (o.forearm)
      body.push_back(forearmSegment(model.keypoints(m.state), *o.forearm, model.geometry().scale, i));
    for (int v = 0; v < 2; ++v) {
      const RenderedView r =
          absent ? renderer.renderWithoutHand(v, i) : renderer.render(segs, v, i, body);
      writeImage(framePath(o.outDir, v, i), r.colour);
      if (o.writeDepth) {
        const fs::path p = fs::path(o.outDir) / "depth" / fs::path(framePath("", v, i));
        writeImage(p.string(), depthToMm16(r.depth));
      }
    }
    FrameRecord rec;
    rec.frame = i;
    rec.timeMs = i * 1000.0 / 30.0;
    rec.state = m.state;
    rec.stateDim = model.stateDim();
    rec.keypoints = model.keypoints(m.state);
    rec.phase = m.phase;
    rec.fromPosture = m.fromPosture;
    rec.toPosture = m.toPosture;
    rec.valid = !absent;  // the hand is out of view: no pose to report
    rec.extra["hand_side"] = model.side() == HandSide::kLeft ? "left" : "right";
    truth.write(toJson(rec));
  }
  return static_cast<int>(motion.size());
}

}  // namespace handtrack
