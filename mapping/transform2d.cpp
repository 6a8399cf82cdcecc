#include "mapping/transform2d.hpp"

#include <cmath>
#include <numbers>

namespace zenea::mapping {

double wrap_angle_rad(double angle_rad) {
  double wrapped = std::remainder(angle_rad, 2.0 * std::numbers::pi);
  if (wrapped <= -std::numbers::pi) wrapped += 2.0 * std::numbers::pi;
  return wrapped;
}

Eigen::Matrix3d Transform2d::matrix() const {
  // eq. (6) with θz = -yaw_rad.
  const double c = std::cos(yaw_rad);
  const double s = std::sin(yaw_rad);
  Eigen::Matrix3d M;
  M << c, -s, x_m, s, c, y_m, 0.0, 0.0, 1.0;
  return M;
}

Transform2d Transform2d::from_matrix(const Eigen::Matrix3d& M) {
  return {M(0, 2), M(1, 2), wrap_angle_rad(std::atan2(M(1, 0), M(0, 0)))};
}

Eigen::Vector2d Transform2d::apply(const Eigen::Vector2d& p) const {
  const double c = std::cos(yaw_rad);
  const double s = std::sin(yaw_rad);
  return {c * p.x() - s * p.y() + x_m, s * p.x() + c * p.y() + y_m};
}

Transform2d Transform2d::operator*(const Transform2d& other) const {
  const Eigen::Vector2d t = apply({other.x_m, other.y_m});
  return {t.x(), t.y(), wrap_angle_rad(yaw_rad + other.yaw_rad)};
}

Transform2d Transform2d::inverse() const {
  const double c = std::cos(yaw_rad);
  const double s = std::sin(yaw_rad);
  return {-(c * x_m + s * y_m), -(-s * x_m + c * y_m), wrap_angle_rad(-yaw_rad)};
}

Eigen::Isometry3d Transform2d::to_isometry3d() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x_m, y_m, 0.0);
  return T;
}

bool Transform2d::is_finite() const {
  return std::isfinite(x_m) && std::isfinite(y_m) && std::isfinite(yaw_rad);
}

}  // namespace zenea::mapping
