#pragma once
// A ground plane in the sensor frame, what every plane estimator returns (paper section 1.1:
// mapping/paper_plane.hpp; beyond the paper: mapping/robust_plane.hpp, mapping/ground_model.hpp).
//
// Frames and angles (sensor frame = ROS velodyne frame: x forward, y left, z up, metres):
// - A return p = (x, y, z) has range r = |p|, azimuth theta = atan2(y, x) and, in the vertical
//   plane at theta, the angle phi_i = atan2(rho, -z) from the sensor's -z axis (the nadir),
//   rho = hypot(x, y). So phi_i = 90 deg + elevation: 65.1 deg for the HDL-64E's lowest beam
//   (-24.9 deg), 92 deg for its highest (+2 deg). With this choice eq. (1)'s row
//   [-1, r cos phi_i, r sin phi_i] is exactly [-1, -z, rho] and the eq. reads
//   r_i cos(phi_i - phi_0) = h: the projection of the return on the in-plane unit normal
//   (cos phi_0, sin phi_0) equals the plane's distance.
// - The paper's normal is the vector h from the LIDAR to the foot of its perpendicular on the
//   plane (figure 3). (theta, phi) are its spherical coordinates: theta its azimuth, phi its
//   angle from the sensor's -z axis, which equals the angle of the upward unit normal from +z.
//   The upward unit normal is therefore (-sin phi cos theta, -sin phi sin theta, cos phi).
//   phi >= 0 always (a negative phi_0 at bin theta is the same plane seen at theta + 180 deg).
// - Plane: normal_sensor . p + height_m = 0 for points on it; the signed distance
//   normal_sensor . p + height_m is positive above the ground (on the sensor's side).

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

namespace zenea::mapping {

inline constexpr double kRadiansPerDegree = std::numbers::pi / 180.0;

/// atan2 to |error| <= 1e-5 rad (Abramowitz & Stegun 4.4.49 on [0, 1], then the octants), in
/// [-pi, pi]: the paper plane's bins (0.5 deg) and the ground model's sectors need far less, and
/// libm's atan2 was a third of the paper method's time.
inline double fast_atan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double largest = std::max(ax, ay);
  if (!(largest > 0.0)) return 0.0;
  const double t = std::min(ax, ay) / largest;
  const double t2 = t * t;
  double a =
      t * (0.9998660 + t2 * (-0.3302995 + t2 * (0.1801410 + t2 * (-0.0851330 + t2 * 0.0208351))));
  if (ay > ax) a = std::numbers::pi / 2.0 - a;
  if (x < 0.0) a = std::numbers::pi - a;
  return y < 0.0 ? -a : a;
}

/// Config validation: throws ConfigError "<config>.<field> = <value>: must be <range>" unless ok.
void require_field(const char* config, bool ok, const char* field, double value, const char* range);

/// Which returns and which planes every estimator considers at all.
struct PlaneLimits {
  double min_range_m = 2.5;    // the car's own body and the blind zone under the head
  double max_range_m = 60.0;   // the paper's working range
  double max_tilt_deg = 45.0;  // a plane tilted more from the sensor's z axis is a wall
  void validate() const;       // throws ConfigError naming the field and the allowed range
};

/// One azimuth bin of the paper's method (figure 4 plots sigma1, phi, h against theta).
struct PlaneProfileSample {
  double theta_rad = 0.0;  // bin centre
  bool valid = false;      // enough inlier rows and |phi_0| <= max_tilt
  int rows = 0;            // inlier rows in A
  double sigma1 = 0.0;     // smallest singular value of A
  double score = 0.0;      // what is minimised: sigma1, or sigma1 / sqrt(rows) (config)
  double phi_rad = 0.0;    // phi_0 of x (signed, in this bin's vertical plane)
  double h_m = 0.0;        // h of x
};

struct GroundPlane {
  bool valid = false;
  std::string failure;                           // why not valid; empty when valid
  Eigen::Vector3d normal_sensor{0.0, 0.0, 1.0};  // unit, pointing up (to the sensor's side)
  double height_m = 0.0;                         // sensor's distance to the plane
  double theta_rad = 0.0;  // azimuth of the paper's normal (sensor -> plane), see above
  double phi_rad = 0.0;    // its angle from -z = upward normal's angle from +z, >= 0
  double residual = 0.0;   // paper, minimum sigma: sigma1 at the minimum; profile fit: RMS of
                           // the inlier bins' H about the plane's (m); robust and ground
                           // model: RMS distance of the inliers (m)
  int support = 0;         // paper: rows at the minimum / rows of the inlier bins; others: inliers
  std::vector<PlaneProfileSample> profile;  // paper only: every azimuth bin

  /// normal . p + h: positive above the plane.
  double signed_distance(const Eigen::Vector3d& p_sensor) const {
    return normal_sensor.dot(p_sensor) + height_m;
  }
};

/// Unit upward normal from the paper's spherical coordinates (see the header comment).
Eigen::Vector3d normal_from_spherical(double theta_rad, double phi_rad);

/// A valid plane n . p + height_m = 0 (n the upward unit normal) with its spherical
/// coordinates filled in.
GroundPlane plane_from_normal(const Eigen::Vector3d& normal_sensor, double height_m);

/// The plane frame (the ground frame of docs/mapping-plane-and-grids.md): Z' = the plane's upward
/// normal, X' = the sensor's x axis projected on the plane (so consecutive revolutions share
/// the sensor's yaw convention), Y' = Z' x X', origin = the sensor's foot on the plane:
/// p_plane = T p_sensor, ground points at z' ~ 0, the sensor at (0, 0, h). Throws
/// std::invalid_argument if the normal is the sensor's x axis.
Eigen::Isometry3d plane_from_sensor(const GroundPlane& plane);

/// valid = false with `failure` as the reason.
GroundPlane invalid_plane(std::string failure);

}  // namespace zenea::mapping
