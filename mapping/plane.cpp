#include "mapping/plane.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {

void require_field(const char* config, bool ok, const char* field, double value,
                   const char* range) {
  if (ok) return;
  std::ostringstream message;
  message << config << '.' << field << " = " << value << ": must be " << range;
  throw ConfigError(message.str());
}

void PlaneLimits::validate() const {
  const auto require = [](bool ok, const char* field, const char* range) {
    require_config(ok, std::string("GroundPlaneConfig.limits.") + field, range);
  };
  require(min_range_m >= 0.0, "min_range_m", ">= 0");
  require(max_range_m > min_range_m, "max_range_m", "> min_range_m");
  require(max_tilt_deg > 0.0 && max_tilt_deg < 90.0, "max_tilt_deg", "in (0, 90)");
}

Eigen::Vector3d normal_from_spherical(double theta_rad, double phi_rad) {
  return {-std::sin(phi_rad) * std::cos(theta_rad), -std::sin(phi_rad) * std::sin(theta_rad),
          std::cos(phi_rad)};
}

GroundPlane plane_from_normal(const Eigen::Vector3d& normal_sensor, double height_m) {
  GroundPlane plane;
  plane.valid = true;
  plane.normal_sensor = normal_sensor;
  plane.height_m = height_m;
  plane.phi_rad = std::acos(std::clamp(plane.normal_sensor.z(), -1.0, 1.0));
  const double theta_rad = std::atan2(-plane.normal_sensor.y(), -plane.normal_sensor.x());
  plane.theta_rad = theta_rad < 0.0 ? theta_rad + 2.0 * std::numbers::pi : theta_rad;
  return plane;
}

GroundPlane invalid_plane(std::string failure) {
  GroundPlane plane;
  plane.failure = std::move(failure);
  return plane;
}

Eigen::Isometry3d plane_from_sensor(const GroundPlane& plane) {
  const Eigen::Vector3d z = plane.normal_sensor.normalized();
  const Eigen::Vector3d x_projected = Eigen::Vector3d::UnitX() - z.x() * z;  // sensor x on plane
  if (!(x_projected.norm() > 1e-6)) {
    throw std::invalid_argument("plane_from_sensor: the plane's normal is the sensor's x axis");
  }
  const Eigen::Vector3d x = x_projected.normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().row(0) = x.transpose();
  T.linear().row(1) = y.transpose();
  T.linear().row(2) = z.transpose();
  T.translation() = Eigen::Vector3d(0.0, 0.0, plane.height_m);  // z' = signed distance
  return T;
}

}  // namespace zenea::mapping
