#include "handtrack/output/robot_hand.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/core.hpp>

#include "handtrack/common/errors.hpp"
#include "handtrack/common/text_files.hpp"

namespace handtrack {
namespace {

constexpr const char* kFixedSource = "thumb_fixed";
const std::vector<std::string> kJointKeys = {"name",    "source",  "gain",       "offset_deg",
                                             "min_deg", "max_deg", "coupled_to", "coupling_ratio"};

std::string validSources() {
  std::string s = kFixedSource;
  for (int i = kIndexFlex; i < kStateDim; ++i) s += ", " + std::string(stateName(i));
  return s;
}

// Reading helpers: each names the file and the full key path on failure.
struct Reader {
  std::string source;

  bool has(const cv::FileNode& parent, const std::string& key) const {
    const cv::FileNode n = parent[key];
    return !n.empty() && !n.isNone();
  }
  cv::FileNode need(const cv::FileNode& parent, const std::string& key,
                    const std::string& path) const {
    if (!has(parent, key)) throwFileError(source, path, "missing");
    return parent[key];
  }
  double number(const cv::FileNode& n, const std::string& path) const {
    if (!n.isReal() && !n.isInt()) throwFileError(source, path, "not a number");
    const double v = static_cast<double>(n);
    if (!std::isfinite(v)) throwFileError(source, path, "not a finite number");
    return v;
  }
  std::string text(const cv::FileNode& n, const std::string& path) const {
    if (!n.isString()) throwFileError(source, path, "not a string");
    const std::string s = static_cast<std::string>(n);
    if (s.empty()) throwFileError(source, path, "empty");
    return s;
  }
};

// A typo such as "gian" would otherwise silently fall back to the default gain.
void rejectUnknownKeys(const Reader& r, const cv::FileNode& n, const std::string& path) {
  for (const std::string& k : n.keys())
    if (std::find(kJointKeys.begin(), kJointKeys.end(), k) == kJointKeys.end())
      throwFileError(r.source, path + "." + k, "not a robot-joint key (expected one of name, "
                                               "source, gain, offset_deg, min_deg, max_deg, "
                                               "coupled_to, coupling_ratio)");
}

int findJoint(const std::vector<RobotJoint>& joints, const std::string& name) {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

void readSource(const Reader& r, const cv::FileNode& n, const std::string& p, RobotJoint& j) {
  const std::string src = r.text(n["source"], p + ".source");
  if (src == kFixedSource) {
    j.kind = RobotJoint::Kind::kFixed;
  } else {
    const std::optional<int> idx = stateIndexOf(src);
    // Translations (mm) and the rotation vector are not joint angles of any finger.
    if (!idx || *idx < kIndexFlex)
      throwFileError(r.source, p + ".source",
                     "unknown source '" + src + "' (expected " + validSources() + ")");
    j.kind = RobotJoint::Kind::kState;
    j.source = *idx;
  }
  if (r.has(n, "gain")) j.gain = r.number(n["gain"], p + ".gain");
  if (r.has(n, "offset_deg")) j.offsetDeg = r.number(n["offset_deg"], p + ".offset_deg");
}

void readCoupling(const Reader& r, const cv::FileNode& n, const std::string& p,
                  const std::vector<RobotJoint>& earlier, RobotJoint& j) {
  if (r.has(n, "source"))
    throwFileError(r.source, p + ".coupled_to",
                   "a joint follows either a source or coupled_to, not both");
  for (const char* k : {"gain", "offset_deg"})
    if (r.has(n, k))
      throwFileError(r.source, p + "." + k,
                     "not used by a coupled joint (its value is coupling_ratio times "
                     "the joint it is coupled to)");
  const std::string to = r.text(n["coupled_to"], p + ".coupled_to");
  j.kind = RobotJoint::Kind::kCoupled;
  j.coupledTo = findJoint(earlier, to);
  // Requiring an earlier joint keeps evaluation one pass and rules out coupling cycles.
  if (j.coupledTo < 0)
    throwFileError(r.source, p + ".coupled_to",
                   "unknown joint '" + to + "' (it must be listed before " + j.name + ")");
  j.couplingRatio = r.number(r.need(n, "coupling_ratio", p + ".coupling_ratio"),
                             p + ".coupling_ratio");
}

RobotJoint readJoint(const Reader& r, const cv::FileNode& n, int index,
                     const std::vector<RobotJoint>& earlier) {
  const std::string at = "joints[" + std::to_string(index) + "]";
  if (!n.isMap()) throwFileError(r.source, at, "expected a map of joint keys");
  RobotJoint j;
  j.name = r.text(r.need(n, "name", at + ".name"), at + ".name");
  const std::string p = "joints." + j.name;
  if (findJoint(earlier, j.name) >= 0)
    throwFileError(r.source, p + ".name", "duplicate joint name '" + j.name + "'");
  rejectUnknownKeys(r, n, p);
  if (r.has(n, "coupled_to")) readCoupling(r, n, p, earlier, j);
  else if (r.has(n, "source")) readSource(r, n, p, j);
  else throwFileError(r.source, p + ".source", "missing (or give coupled_to)");
  j.minDeg = r.number(r.need(n, "min_deg", p + ".min_deg"), p + ".min_deg");
  j.maxDeg = r.number(r.need(n, "max_deg", p + ".max_deg"), p + ".max_deg");
  if (!(j.minDeg < j.maxDeg))
    throwFileError(r.source, p + ".min_deg",
                   "min_deg " + std::to_string(j.minDeg) + " is not below max_deg " +
                       std::to_string(j.maxDeg));
  return j;
}

}  // namespace

RobotHand RobotHand::fromYaml(const std::string& text, const std::string& source) {
  return namingSource(source, [&] { return parse(text, source); });
}

RobotHand RobotHand::parse(const std::string& text, const std::string& source) {
  const cv::FileStorage fs = openYamlText(text, source, "robot-hand file");
  const Reader r{source};
  const cv::FileNode root = fs.root();
  RobotHand hand;
  hand.name_ = r.text(r.need(root, "name", "name"), "name");
  const cv::FileNode joints = r.need(root, "joints", "joints");
  if (!joints.isSeq() || joints.size() == 0)
    throwFileError(source, "joints", "expected a non-empty list of joints");
  for (int i = 0; i < static_cast<int>(joints.size()); ++i)
    hand.joints_.push_back(readJoint(r, joints[i], i, hand.joints_));
  return hand;
}

RobotHand RobotHand::load(const std::string& path) {
  return fromYaml(readTextFile(path, "robot-hand file"), path);
}

std::vector<std::string> RobotHand::jointNames() const {
  std::vector<std::string> names;
  names.reserve(joints_.size());
  for (const RobotJoint& j : joints_) names.push_back(j.name);
  return names;
}

std::vector<double> RobotHand::anglesDeg(const HandState& s) const {
  constexpr double kDeg = 180.0 / std::numbers::pi;
  std::vector<double> out;
  out.reserve(joints_.size());
  for (const RobotJoint& j : joints_) {
    double v = j.offsetDeg;
    if (j.kind == RobotJoint::Kind::kState) v = j.gain * kDeg * s[j.source] + j.offsetDeg;
    // A coupled joint follows where its driver actually is, i.e. after that one's clamp.
    if (j.kind == RobotJoint::Kind::kCoupled)
      v = j.couplingRatio * out[static_cast<size_t>(j.coupledTo)];
    out.push_back(std::clamp(v, j.minDeg, j.maxDeg));
  }
  return out;
}

}  // namespace handtrack
