#include "handtrack/model/hand_state.hpp"

namespace handtrack {
namespace {
constexpr std::array<std::string_view, kStateDim> kNames = {
    "tx", "ty", "tz", "rx", "ry", "rz",
    "index_flex", "index_abd", "middle_flex", "middle_abd",
    "ring_flex", "ring_abd", "little_flex", "little_abd",
    "thumb_cmc_abd", "thumb_cmc_flex", "thumb_mcp_flex"};
}  // namespace

Eigen::Quaterniond handRotation(const HandState& s) {
  const Eigen::Vector3d rv(s[kRx], s[kRy], s[kRz]);
  const double a = rv.norm();
  return a < 1e-12 ? Eigen::Quaterniond::Identity() : Eigen::Quaterniond(Eigen::AngleAxisd(a, rv / a));
}

void setHandRotation(HandState& s, const Eigen::Quaterniond& q) {
  const Eigen::AngleAxisd aa(q.normalized());
  const Eigen::Vector3d rv = aa.angle() * aa.axis();
  s[kRx] = rv.x(), s[kRy] = rv.y(), s[kRz] = rv.z();
}

std::string_view stateName(int i) { return kNames.at(static_cast<size_t>(i)); }

std::optional<int> stateIndexOf(std::string_view name) {
  for (int i = 0; i < kStateDim; ++i)
    if (kNames[static_cast<size_t>(i)] == name) return i;
  return std::nullopt;
}

}  // namespace handtrack
