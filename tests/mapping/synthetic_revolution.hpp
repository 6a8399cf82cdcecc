#pragma once
// Synthetic HDL-64E-like revolutions for the mapping tests: a ground plane z = 0 (or a terrain
// z = f(x, y)) in a world frame, axis-aligned boxes and vertical poles on it, a sensor at a known
// pose, 64 rings with HDL-64E-like elevations (+2 deg to -24.9 deg), uniform range noise from a
// fixed seed. Exact ray casting (slab test for boxes, quadratic for poles, a terrain to 1 mm),
// no simulator involved.

#include <Eigen/Geometry>
#include <functional>
#include <vector>

#include "sensor_model/point.hpp"

namespace zenea::test {

struct SyntheticBox {
  Eigen::Vector3d min_m, max_m;
  float intensity = 200.0f;
};
struct SyntheticPole {
  Eigen::Vector2d center_m;
  double radius_m = 0.1;
  double height_m = 3.0;
  float intensity = 230.0f;
};

struct SyntheticScene {
  bool ground = true;
  // When set, the ground is z = terrain(x, y) instead of z = 0 (slopes up to 45 deg; boxes and
  // poles still stand on z = 0).
  std::function<double(double x_m, double y_m)> terrain;
  float ground_intensity = 40.0f;
  std::vector<SyntheticBox> boxes;
  std::vector<SyntheticPole> poles;
};

struct SyntheticSensor {
  // T_world_sensor: the sensor's pose over the ground z = 0.
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  double azimuth_step_deg = 0.17;  // HDL-64E at 10 Hz
  double max_range_m = 80.0;
  double noise_m = 0.05;  // uniform in [-noise, +noise] on the range
  unsigned seed = 7;
  bool with_rings = true;  // false: laser/ring unknown, like KITTI scans
  // Motion during the revolution: a constant velocity in the sensor frame, T_world_sensor
  // being the pose at the revolution's middle. With period_s > 0 the firings are stamped
  // evenly over [start_stamp_s, start_stamp_s + period_s) and the revolution's start and end
  // stamps are set; with 0 every firing is 1e-4 s after the previous one from 0, and the
  // revolution carries no start or end stamp.
  Eigen::Vector3d linear_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_radps = Eigen::Vector3d::Zero();
  double period_s = 0.0;
  double start_stamp_s = 0.0;
};

/// The HDL-64E's 64 elevations, lowest first: lower block -24.9 .. -8.87 deg, upper block
/// -8.33 .. +2 deg (1/3 deg apart), close to the S2 calibration.
std::vector<double> hdl64e_elevations_deg();

/// Pose of a sensor at height h over the ground whose upward normal in the sensor frame is
/// n_sensor (the sensor's x axis projected on the ground points along the world's x).
Eigen::Isometry3d sensor_pose_over_ground(const Eigen::Vector3d& n_sensor, double h_m,
                                          double x_m = 0.0, double y_m = 0.0, double yaw_rad = 0.0);

namespace detail {
/// The ray parameter t > 0 of the first hit of o + t d on the box or the pole, -1 on a miss.
double ray_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const SyntheticBox& b);
double ray_pole(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const SyntheticPole& p);
/// The ray parameter of the first crossing of o + t d (unit d) below z = terrain(x, y) within
/// max_t, to 1 mm; -1 if none.
double ray_terrain(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                   const std::function<double(double, double)>& terrain, double max_t);
}  // namespace detail

/// One revolution of `sensor` in `scene`, cast exactly, with the sensor's range noise.
sensor::Revolution make_revolution(const SyntheticScene& scene, const SyntheticSensor& sensor);

/// The pose at `tau_s` after the middle of the revolution of a sensor moving as `sensor` says.
Eigen::Isometry3d pose_at(const SyntheticSensor& sensor, double tau_s);

/// A plaza-like scene: boxes (cars, kiosks), walls and poles around the origin.
SyntheticScene plaza_scene();

}  // namespace zenea::test
