#pragma once
// The sensor mount: the extrinsic T_vehicle_sensor from a height above the ground and a tilt,
// the car's body as a mesh for the ray caster (it shadows the beams that hit it), and the check
// of the mount against the SIMULATED geometry: the ground plane seen from the sensor, in the
// paper's terms (h, the plane's distance; phi_0, its normal's angle to the sensor's z axis; the
// normal's azimuth - paper section 2.1, eq. (1)).
//
// Frames: vehicle frame as in sim/vehicle_dynamics.hpp (x forward, y left, z up, origin on the
// ground under the rear axle at rest); sensor frame ROS (x forward, y left, z up).

#include <Eigen/Geometry>
#include <optional>

#include "scenes/scene.hpp"
#include "sim/embree_scene.hpp"
#include "sim/vehicle_dynamics.hpp"

namespace zenea::sim {

struct MountConfig {
  double x_m = 1.0;        // sensor origin ahead of the rear axle (vehicle x)
  double y_m = 0.0;        // ... to the left (vehicle y)
  double height_m = 1.73;  // above the ground, car at rest on flat ground (KITTI: 1.73 m)
  double tilt_deg = 0.0;   // angle between the sensor's z axis and the vehicle's up axis
  /// Azimuth of the ground's normal in the sensor frame, counted as the HDL-64E counts its
  /// rotational position: clockwise from the sensor's x (forward) axis seen from above. 180 =
  /// the sensor leans forward (pitched down towards the front).
  double tilt_azimuth_deg = 180.0;
  double yaw_deg = 0.0;   // sensor about the vehicle's up axis, counter-clockwise
  void validate() const;  // throws ConfigError naming the field and its range
};

/// T_vehicle_sensor: origin at (x_m, y_m, height_m); rotation the smallest one that puts the
/// vehicle's up axis at tilt_deg from the sensor's z axis, at tilt_azimuth_deg, then the yaw.
Eigen::Isometry3d mount_transform(const MountConfig& mount);

/// The car's body in the vehicle frame: the chassis box at rest
/// (VehicleConfig::ground_clearance_m), one object of class vehicle, material "car_paint".
scenes::Scene vehicle_body_scene(const VehicleConfig& vehicle);

/// The ground plane as the sensor sees it (paper's eq. (1) quantities).
struct SensorPlane {
  double height_m = 0.0;            // perpendicular distance sensor origin -> plane (h)
  double normal_angle_deg = 0.0;    // plane normal to sensor z (phi_0)
  double normal_azimuth_deg = 0.0;  // normal's azimuth, clockwise from sensor x (theta)
  std::uint32_t object = kNoIndex;  // scene object hit under the sensor
};

/// Casts straight down (world -z) from the sensor origin and measures the surface it hits;
/// nothing if there is no surface below.
std::optional<SensorPlane> plane_under_sensor(const EmbreeScene& scene,
                                              const Eigen::Isometry3d& T_world_sensor);

}  // namespace zenea::sim
