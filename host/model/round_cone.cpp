#include "handtrack/model/round_cone.hpp"

namespace handtrack {

double roundConeDistance3D(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                           const Eigen::Vector3d& b, double ra, double rb) {
  const Eigen::Vector3d ab = b - a;
  const double len = ab.norm();
  const Eigen::Vector3d q = p - a;
  if (len <= std::fabs(ra - rb) + 1e-9) {
    return ra >= rb ? q.norm() - ra : (p - b).norm() - rb;
  }
  const Eigen::Vector3d e = ab / len;
  const double u = q.dot(e);
  const double v = (q - u * e).norm();
  const double sinA = (ra - rb) / len;
  const double cosA = std::sqrt(1.0 - sinA * sinA);
  const double side = u * cosA - v * sinA;
  if (side < 0.0) return std::sqrt(u * u + v * v) - ra;
  if (side > len * cosA) return std::sqrt((u - len) * (u - len) + v * v) - rb;
  return u * sinA + v * cosA - ra;
}

}  // namespace handtrack
