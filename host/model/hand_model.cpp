#include "handtrack/model/hand_model.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>

#include "handtrack/common/errors.hpp"
#include "handtrack/common/text_files.hpp"
#include "handtrack_embedded.hpp"

namespace handtrack {
namespace {

constexpr std::array<const char*, kNumFingers> kFingerNames = {"index", "middle", "ring",
                                                                "little"};
constexpr std::array<const char*, kNumThumbDof> kThumbLimitKeys = {
    "cmc_abd_limits", "cmc_flex_limits", "mcp_flex_limits"};

// Reading helpers: each names the source and the full key path on failure.
struct Reader {
  std::string source;

  cv::FileNode need(const cv::FileNode& parent, const std::string& key,
                    const std::string& path) const {
    cv::FileNode n = parent[key];
    if (n.empty() || n.isNone()) throwFileError(source, path, "missing");
    return n;
  }
  double number(const cv::FileNode& n, const std::string& path) const {
    if (!n.isReal() && !n.isInt()) throwFileError(source, path, "not a number");
    const double v = static_cast<double>(n);
    if (!std::isfinite(v)) throwFileError(source, path, "not a finite number");
    return v;
  }
  template <size_t N>
  std::array<double, N> numbers(const cv::FileNode& n, const std::string& path) const {
    if (!n.isSeq() || n.size() != N)
      throwFileError(source, path, "expected a list of " + std::to_string(N) + " numbers");
    std::array<double, N> out{};
    for (size_t i = 0; i < N; ++i)
      out[i] = number(n[static_cast<int>(i)], path + "[" + std::to_string(i) + "]");
    return out;
  }
  Eigen::Vector3d vec3(const cv::FileNode& n, const std::string& path) const {
    const auto a = numbers<3>(n, path);
    return {a[0], a[1], a[2]};
  }
};

void requirePositive(const std::string& source, const std::string& key, double v) {
  if (!(v > 0)) throwFileError(source, key, "must be positive (got " + std::to_string(v) + ")");
}

void requireOrdered(const std::string& source, const std::string& key, double lo, double hi) {
  if (!(lo < hi))
    throwFileError(source, key,
                   "lower limit " + std::to_string(lo) + " is not below upper limit " +
                       std::to_string(hi));
}

// A cone whose radii differ by more than its length is a sphere, not a segment.
void requireCone(const std::string& source, const std::string& key, double len, double r0,
                 double r1) {
  if (!(len > std::fabs(r0 - r1)))
    throwFileError(source, key, "segment shorter than the difference of its radii");
}

void validate(const HandGeometry& g, const std::string& source) {
  requirePositive(source, "scale", g.scale);
  for (int i = 0; i < 3; ++i)
    requireOrdered(source, "translation_lo/translation_hi", g.translationLo[i],
                   g.translationHi[i]);
  requirePositive(source, "rotation_limit", g.rotationLimit);
  for (int f = 0; f < kNumFingers; ++f) {
    const FingerGeometry& fg = g.fingers[static_cast<size_t>(f)];
    const std::string k = std::string("fingers.") + kFingerNames[static_cast<size_t>(f)];
    for (size_t i = 0; i < 3; ++i) requirePositive(source, k + ".lengths", fg.lengths[i]);
    for (size_t i = 0; i < 4; ++i) requirePositive(source, k + ".radii", fg.radii[i]);
    for (size_t i = 0; i < 2; ++i) requirePositive(source, k + ".palm_radii", fg.palmRadii[i]);
    for (size_t i = 0; i < 3; ++i)
      requireCone(source, k + ".lengths", fg.lengths[i], fg.radii[i], fg.radii[i + 1]);
    requireCone(source, k + ".palm_base", (fg.mcp - fg.palmBase).norm(), fg.palmRadii[0],
                fg.palmRadii[1]);
    requireOrdered(source, k + ".flex_limits", fg.flexLo, fg.flexHi);
    requireOrdered(source, k + ".abd_limits", fg.abdLo, fg.abdHi);
    if (fg.restFlex < fg.flexLo || fg.restFlex > fg.flexHi)
      throwFileError(source, k + ".rest_flex", "outside flex_limits");
  }
  for (size_t i = 0; i < 4; ++i) requirePositive(source, "thumb.radii", g.thumb.radii[i]);
  for (size_t i = 0; i < 3; ++i)
    requireCone(source, "thumb.points", (g.thumb.points[i + 1] - g.thumb.points[i]).norm(),
                g.thumb.radii[i], g.thumb.radii[i + 1]);
  const ThumbGeometry& th = g.thumb;
  for (size_t i = 0; i < kNumThumbDof; ++i) {
    const std::string k = std::string("thumb.") + kThumbLimitKeys[i];
    requireOrdered(source, k, th.lo[i], th.hi[i]);
    if (th.rest[i] < th.lo[i] || th.rest[i] > th.hi[i])
      throwFileError(source, "thumb.rest", "outside " + k);
  }
  if (!(th.ipRatio >= 0 && th.ipRatio <= 3))
    throwFileError(source, "thumb.ip_ratio", "must lie in [0, 3]");
  const Eigen::Vector3d q = (th.points[2] - th.points[1]).normalized();
  const Eigen::Vector3d m = (th.points[1] - th.points[0]).normalized();
  if (!(q.cross(th.flexToward).norm() > 0.1 * th.flexToward.norm()))
    throwFileError(source, "thumb.flex_toward", "zero or along the thumb's proximal phalanx");
  if (!(std::hypot(m.x(), m.y()) > 0.1))
    throwFileError(source, "thumb.points", "the metacarpal (CMC to MCP) stands off the palm plane");
}

HandGeometry parse(const std::string& text, const std::string& source) {
  const cv::FileStorage fs = openYamlText(text, source, "hand file");
  const Reader r{source};
  const cv::FileNode root = fs.root();
  HandGeometry g;

  const std::string side = static_cast<std::string>(r.need(root, "side", "side"));
  if (side == "right") g.side = HandSide::kRight;
  else if (side == "left") g.side = HandSide::kLeft;
  else throwFileError(source, "side", "must be 'right' or 'left' (got '" + side + "')");
  g.scale = r.number(r.need(root, "scale", "scale"), "scale");
  if (!root["size_fitted"].empty()) g.sizeFitted = r.number(root["size_fitted"], "size_fitted") != 0;
  if (const cv::FileNode sh = root["shape"]; !sh.empty()) {
    HandShape& f = g.shape;
    f.fingerLength = r.number(r.need(sh, "finger_length", "shape.finger_length"), "shape.finger_length");
    f.palmWidth = r.number(r.need(sh, "palm_width", "shape.palm_width"), "shape.palm_width");
    // Files of two factors: the finger factor also scaled the thumb, the palm kept its length.
    f.palmLength = sh["palm_length"].empty() ? 1.0 : r.number(sh["palm_length"], "shape.palm_length");
    f.thumbLength = sh["thumb_length"].empty() ? f.fingerLength : r.number(sh["thumb_length"], "shape.thumb_length");
    if (!sh["fitted"].empty()) g.shapeFitted = r.number(sh["fitted"], "shape.fitted") != 0;
    requirePositive(source, "shape.finger_length", f.fingerLength);
    requirePositive(source, "shape.palm_width", f.palmWidth);
    requirePositive(source, "shape.palm_length", f.palmLength);
    requirePositive(source, "shape.thumb_length", f.thumbLength);
  }
  g.translationLo = r.vec3(r.need(root, "translation_lo", "translation_lo"), "translation_lo");
  g.translationHi = r.vec3(r.need(root, "translation_hi", "translation_hi"), "translation_hi");
  g.rotationLimit = r.number(r.need(root, "rotation_limit", "rotation_limit"), "rotation_limit");

  const cv::FileNode fingers = r.need(root, "fingers", "fingers");
  if (!fingers.isSeq() || fingers.size() != kNumFingers)
    throwFileError(source, "fingers", "expected 4 fingers: index, middle, ring, little");
  for (int f = 0; f < kNumFingers; ++f) {
    const cv::FileNode n = fingers[f];
    const std::string name = kFingerNames[static_cast<size_t>(f)];
    const std::string k = "fingers[" + std::to_string(f) + "]";
    if (static_cast<std::string>(n["name"]) != name)
      throwFileError(source, k + ".name", "expected '" + name + "' in this position");
    FingerGeometry& fg = g.fingers[static_cast<size_t>(f)];
    const std::string p = "fingers." + name;
    fg.mcp = r.vec3(r.need(n, "mcp", p + ".mcp"), p + ".mcp");
    fg.palmBase = r.vec3(r.need(n, "palm_base", p + ".palm_base"), p + ".palm_base");
    fg.palmRadii = r.numbers<2>(r.need(n, "palm_radii", p + ".palm_radii"), p + ".palm_radii");
    fg.splay = r.number(r.need(n, "splay", p + ".splay"), p + ".splay");
    fg.lengths = r.numbers<3>(r.need(n, "lengths", p + ".lengths"), p + ".lengths");
    fg.radii = r.numbers<4>(r.need(n, "radii", p + ".radii"), p + ".radii");
    fg.restFlex = r.number(r.need(n, "rest_flex", p + ".rest_flex"), p + ".rest_flex");
    const auto flex = r.numbers<2>(r.need(n, "flex_limits", p + ".flex_limits"), p + ".flex_limits");
    const auto abd = r.numbers<2>(r.need(n, "abd_limits", p + ".abd_limits"), p + ".abd_limits");
    fg.flexLo = flex[0];
    fg.flexHi = flex[1];
    fg.abdLo = abd[0];
    fg.abdHi = abd[1];
  }
  const cv::FileNode thumb = r.need(root, "thumb", "thumb");
  const cv::FileNode points = r.need(thumb, "points", "thumb.points");
  if (!points.isSeq() || points.size() != 4)
    throwFileError(source, "thumb.points", "expected 4 points: CMC, MCP, IP, tip");
  for (int i = 0; i < 4; ++i)
    g.thumb.points[static_cast<size_t>(i)] =
        r.vec3(points[i], "thumb.points[" + std::to_string(i) + "]");
  g.thumb.radii = r.numbers<4>(r.need(thumb, "radii", "thumb.radii"), "thumb.radii");
  // The thumb's joints: optional, so hand files written before the thumb moved still load
  // (with the embedded defaults' joints, tracked).
  auto has = [&](const char* key) { return !thumb[key].empty() && !thumb[key].isNone(); };
  if (has("mode")) {
    const std::string mode = static_cast<std::string>(thumb["mode"]);
    if (mode == "tracked") g.thumb.tracked = true;
    else if (mode == "fixed") g.thumb.tracked = false;
    else throwFileError(source, "thumb.mode", "must be 'tracked' or 'fixed' (got '" + mode + "')");
  }
  if (has("rest")) g.thumb.rest = r.numbers<kNumThumbDof>(thumb["rest"], "thumb.rest");
  for (size_t i = 0; i < kNumThumbDof; ++i) {
    if (!has(kThumbLimitKeys[i])) continue;
    const auto lim = r.numbers<2>(thumb[kThumbLimitKeys[i]], std::string("thumb.") + kThumbLimitKeys[i]);
    g.thumb.lo[i] = lim[0];
    g.thumb.hi[i] = lim[1];
  }
  if (has("ip_ratio")) g.thumb.ipRatio = r.number(thumb["ip_ratio"], "thumb.ip_ratio");
  if (has("flex_toward")) g.thumb.flexToward = r.vec3(thumb["flex_toward"], "thumb.flex_toward");
  validate(g, source);
  return g;
}

JointLimits makeLimits(const HandGeometry& g) {
  JointLimits l;
  for (int i = 0; i < 3; ++i) {
    l.lo[i] = g.translationLo[i];
    l.hi[i] = g.translationHi[i];
    l.lo[3 + i] = -g.rotationLimit;
    l.hi[3 + i] = g.rotationLimit;
  }
  for (int f = 0; f < kNumFingers; ++f) {
    const FingerGeometry& fg = g.fingers[static_cast<size_t>(f)];
    l.lo[flexIndex(f)] = fg.flexLo;
    l.hi[flexIndex(f)] = fg.flexHi;
    l.lo[abdIndex(f)] = fg.abdLo;
    l.hi[abdIndex(f)] = fg.abdHi;
  }
  // A fixed thumb is held at rest by limits that meet there: every clamp puts it back.
  for (size_t i = 0; i < kNumThumbDof; ++i) {
    const int d = kThumbCmcAbd + static_cast<int>(i);
    l.lo[d] = g.thumb.tracked ? g.thumb.lo[i] : g.thumb.rest[i];
    l.hi[d] = g.thumb.tracked ? g.thumb.hi[i] : g.thumb.rest[i];
  }
  return l;
}

ThumbAxes makeThumbAxes(const ThumbGeometry& th) {
  ThumbAxes a;
  const Eigen::Vector3d m = th.points[1] - th.points[0];
  const Eigen::Vector3d palmward(0.0, 0.0, -1.0);
  // Turning about m x palmward moves m toward the palm's front; about -z, toward -x.
  a.cmcAbd = m.cross(palmward).normalized();
  a.cmcFlex = Eigen::Vector3d(0.0, 0.0, -1.0);
  a.mcpFlex = (th.points[2] - th.points[1]).cross(th.flexToward).normalized();
  return a;
}

// v turned about the unit axis a by the angle of sine sn and cosine c (Rodrigues), in the
// operations and order of fk_project.cl's rotateAbout.
void rotateAbout(const double a[3], double sn, double c, double v[3]) {
  const double d = a[0] * v[0] + a[1] * v[1] + a[2] * v[2];
  const double x[3] = {a[1] * v[2] - a[2] * v[1], a[2] * v[0] - a[0] * v[2],
                       a[0] * v[1] - a[1] * v[0]};
  for (int i = 0; i < 3; ++i) v[i] = v[i] * c + x[i] * sn + a[i] * (d * (1.0 - c));
}

// The `count` vectors from v turned about `axis` by `angle`.
void rotateAll(const Eigen::Vector3d& axis, double angle, double (*v)[3], int count) {
  const double a[3] = {axis.x(), axis.y(), axis.z()};
  const double sn = std::sin(angle), c = std::cos(angle);
  for (int j = 0; j < count; ++j) rotateAbout(a, sn, c, v[j]);
}

}  // namespace

HandModel::HandModel(const HandGeometry& g)
    : g_(g), limits_(makeLimits(g)), thumbAxes_(makeThumbAxes(g.thumb)) {
  validate(g_, "<hand geometry>");
}

HandModel HandModel::defaultModel() {
  return fromYaml(std::string(embedded::hand_default_yml), "<embedded hand_default.yml>");
}

HandModel HandModel::fromYaml(const std::string& text, const std::string& source) {
  return namingSource(source, [&] { return HandModel(parse(text, source)); });
}

HandModel HandModel::load(const std::string& path) {
  return fromYaml(readTextFile(path, "hand file"), path);
}

std::string HandModel::toYaml() const {
  cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  auto vec3 = [&](const char* key, const Eigen::Vector3d& v) {
    fs << key << "[:" << v.x() << v.y() << v.z() << "]";
  };
  auto numbers = [&](const char* key, const auto& a) {
    fs << key << "[:";
    for (double x : a) fs << x;
    fs << "]";
  };
  fs << "side" << (g_.side == HandSide::kLeft ? "left" : "right");
  fs << "scale" << g_.scale;
  fs << "size_fitted" << (g_.sizeFitted ? 1 : 0);
  fs << "shape" << "{" << "finger_length" << g_.shape.fingerLength << "palm_width" << g_.shape.palmWidth
     << "palm_length" << g_.shape.palmLength << "thumb_length" << g_.shape.thumbLength << "fitted"
     << (g_.shapeFitted ? 1 : 0) << "}";
  vec3("translation_lo", g_.translationLo);
  vec3("translation_hi", g_.translationHi);
  fs << "rotation_limit" << g_.rotationLimit;
  fs << "fingers" << "[";
  for (int f = 0; f < kNumFingers; ++f) {
    const FingerGeometry& fg = g_.fingers[static_cast<size_t>(f)];
    fs << "{" << "name" << kFingerNames[static_cast<size_t>(f)];
    vec3("mcp", fg.mcp);
    vec3("palm_base", fg.palmBase);
    numbers("palm_radii", fg.palmRadii);
    fs << "splay" << fg.splay;
    numbers("lengths", fg.lengths);
    numbers("radii", fg.radii);
    fs << "rest_flex" << fg.restFlex;
    numbers("flex_limits", std::array<double, 2>{fg.flexLo, fg.flexHi});
    numbers("abd_limits", std::array<double, 2>{fg.abdLo, fg.abdHi});
    fs << "}";
  }
  fs << "]";
  fs << "thumb" << "{" << "points" << "[";
  for (const Eigen::Vector3d& p : g_.thumb.points) fs << "[:" << p.x() << p.y() << p.z() << "]";
  fs << "]";
  numbers("radii", g_.thumb.radii);
  fs << "mode" << (g_.thumb.tracked ? "tracked" : "fixed");
  numbers("rest", g_.thumb.rest);
  for (size_t i = 0; i < kNumThumbDof; ++i)
    numbers(kThumbLimitKeys[i], std::array<double, 2>{g_.thumb.lo[i], g_.thumb.hi[i]});
  fs << "ip_ratio" << g_.thumb.ipRatio;
  vec3("flex_toward", g_.thumb.flexToward);
  fs << "}";
  return fs.releaseAndGetString();
}

HandModel HandModel::withSide(HandSide side) const {
  HandGeometry g = g_;
  g.side = side;
  return HandModel(g);
}

HandModel HandModel::withScale(double scale) const {
  HandGeometry g = g_;
  g.scale = scale;
  if (!(scale > 0)) throw Error("hand scale must be positive (got " + std::to_string(scale) + ")");
  return HandModel(g);
}

HandModel HandModel::withShape(const HandShape& shape) const {
  const HandShape& was = g_.shape;
  if (!(shape.fingerLength > 0) || !(shape.palmWidth > 0) || !(shape.palmLength > 0) || !(shape.thumbLength > 0))
    throw Error("hand shape factors must be positive (got finger length " + std::to_string(shape.fingerLength) +
                ", palm width " + std::to_string(shape.palmWidth) + ", palm length " +
                std::to_string(shape.palmLength) + ", thumb length " + std::to_string(shape.thumbLength) + ")");
  HandGeometry g = g_;
  const double l = shape.fingerLength / was.fingerLength, w = shape.palmWidth / was.palmWidth;
  const double pl = shape.palmLength / was.palmLength, t = shape.thumbLength / was.thumbLength;
  // Widths across the palm are measured from the middle finger's line, lengths along it
  // from the wrist.
  const double mid = g_.fingers[1].mcp.x();
  for (FingerGeometry& f : g.fingers) {
    for (double& len : f.lengths) len *= l;
    f.mcp.x() = mid + w * (f.mcp.x() - mid);
    f.palmBase.x() = mid + w * (f.palmBase.x() - mid);
    f.mcp.y() *= pl;
    f.palmBase.y() *= pl;
  }
  // The thumb's base moves with the palm's edge; its bones scale with the thumb factor.
  const std::array<Eigen::Vector3d, 4>& before = g_.thumb.points;
  std::array<Eigen::Vector3d, 4>& p = g.thumb.points;
  p[0].x() = mid + w * (before[0].x() - mid);
  p[0].y() *= pl;
  for (size_t j = 1; j < 4; ++j) p[j] = p[j - 1] + t * (before[j] - before[j - 1]);
  g.shape = shape;
  return HandModel(g);
}

HandModel HandModel::withThumbTracked(bool tracked) const {
  HandGeometry g = g_;
  g.thumb.tracked = tracked;
  return HandModel(g);
}

Eigen::Matrix3d HandModel::orientation(const HandState& s) const {
  const Eigen::Vector3d rv(s[kRx], s[kRy], s[kRz]);
  const double angle = rv.norm();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  if (angle > 1e-12) R = Eigen::AngleAxisd(angle, rv / angle).toRotationMatrix();
  if (g_.side == HandSide::kLeft) R.col(0) = -R.col(0);  // R * diag(-1, 1, 1)
  return R;
}

// Hand-frame joint positions of finger f: MCP, PIP, DIP, tip (unscaled).
// Flexion bends MCP by theta, PIP by theta and DIP by 2/3 theta (paper IV.B), all about the
// finger's lateral axis, curling from its palm-plane direction toward the palm (-z).
void HandModel::fingerPoints(const HandState& s, int f, std::array<Eigen::Vector3d, 4>& p) const {
  const FingerGeometry& fg = g_.fingers[static_cast<size_t>(f)];
  const double psi = fg.splay + s[abdIndex(f)];
  const double theta = s[flexIndex(f)];
  const Eigen::Vector3d d(std::sin(psi), -std::cos(psi), 0.0);
  const Eigen::Vector3d palmward(0.0, 0.0, -1.0);
  const std::array<double, 3> bend = {theta, 2.0 * theta, theta * 8.0 / 3.0};
  p[0] = fg.mcp;
  for (size_t k = 0; k < 3; ++k)
    p[k + 1] = p[k] + fg.lengths[k] * (std::cos(bend[k]) * d + std::sin(bend[k]) * palmward);
}

// Hand-frame thumb points CMC, MCP, IP, tip (unscaled), in the operations and order of
// fk_project.cl's thumbPoints. At the zero angles they are `points` exactly.
void HandModel::thumbPoints(const HandState& s, std::array<Eigen::Vector3d, 4>& p) const {
  const ThumbGeometry& th = g_.thumb;
  const double abd = s[kThumbCmcAbd], flex = s[kThumbCmcFlex], mcp = s[kThumbMcpFlex];
  p = th.points;
  if (abd == 0.0 && flex == 0.0 && mcp == 0.0) return;
  double v[3][3];
  for (size_t j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) v[j][i] = th.points[j + 1][i] - th.points[j][i];
  if (mcp != 0.0) {
    rotateAll(thumbAxes_.mcpFlex, mcp, v + 1, 1);
    rotateAll(thumbAxes_.mcpFlex, (1.0 + th.ipRatio) * mcp, v + 2, 1);  // MCP and IP bends
  }
  if (abd != 0.0) rotateAll(thumbAxes_.cmcAbd, abd, v, 3);
  if (flex != 0.0) rotateAll(thumbAxes_.cmcFlex, flex, v, 3);
  for (size_t j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) p[j + 1][i] = p[j][i] + v[j][i];
}

Segments HandModel::segments(const HandState& s, double size) const {
  const Eigen::Matrix3d R = orientation(s);
  const Eigen::Vector3d t(s[kTx], s[kTy], s[kTz]);
  const double k = g_.scale * size;
  auto cam = [&](const Eigen::Vector3d& local) -> Eigen::Vector3d { return R * (k * local) + t; };
  Segments segs;
  for (int f = 0; f < kNumFingers; ++f) {
    const FingerGeometry& fg = g_.fingers[static_cast<size_t>(f)];
    segs[static_cast<size_t>(f)] = {cam(fg.palmBase), cam(fg.mcp), k * fg.palmRadii[0],
                                    k * fg.palmRadii[1], kPartPalm};
  }
  std::array<Eigen::Vector3d, 4> th;
  thumbPoints(s, th);
  for (size_t i = 0; i < 3; ++i)
    segs[4 + i] = {cam(th[i]), cam(th[i + 1]), k * g_.thumb.radii[i], k * g_.thumb.radii[i + 1],
                   kPartThumb};
  for (int f = 0; f < kNumFingers; ++f) {
    std::array<Eigen::Vector3d, 4> p;
    fingerPoints(s, f, p);
    const FingerGeometry& fg = g_.fingers[static_cast<size_t>(f)];
    for (size_t j = 0; j < 3; ++j)
      segs[static_cast<size_t>(fingerSegment(f, static_cast<int>(j)))] = {
          cam(p[j]), cam(p[j + 1]), k * fg.radii[j], k * fg.radii[j + 1], fingerPart(f)};
  }
  return segs;
}

Keypoints HandModel::keypoints(const HandState& s, double size) const {
  const Eigen::Matrix3d R = orientation(s);
  const Eigen::Vector3d t(s[kTx], s[kTy], s[kTz]);
  const double k = g_.scale * size;
  Keypoints kp;
  kp[0] = t;
  std::array<Eigen::Vector3d, 4> th;
  thumbPoints(s, th);
  for (size_t i = 0; i < 4; ++i) kp[1 + i] = R * (k * th[i]) + t;
  for (int f = 0; f < kNumFingers; ++f) {
    std::array<Eigen::Vector3d, 4> p;
    fingerPoints(s, f, p);
    for (size_t j = 0; j < 4; ++j) kp[static_cast<size_t>(5 + 4 * f) + j] = R * (k * p[j]) + t;
  }
  return kp;
}

HandState HandModel::openHand(const Eigen::Vector3d& wrist) const {
  HandState s = HandState::Zero();
  s.head<3>() = wrist;
  for (int f = 0; f < kNumFingers; ++f) s[flexIndex(f)] = g_.fingers[static_cast<size_t>(f)].restFlex;
  for (int i = 0; i < kNumThumbDof; ++i) s[kThumbCmcAbd + i] = g_.thumb.rest[static_cast<size_t>(i)];
  return s;
}

}  // namespace handtrack
