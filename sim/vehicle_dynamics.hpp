#pragma once
// The simulated car: a Bullet btRaycastVehicle (box chassis with mass and inertia, four
// ray-cast wheels with spring-damper suspension and tyre friction) on a static triangle mesh of
// the scene's drivable surfaces, stepped at a fixed rate with fixed substeps so a run is
// deterministic. A pure-pursuit steering and PI speed controller follows a DrivePath, stopping
// and dwelling at its stop stations (stop-and-go acquisitions).
//
// Frames: world z up. The vehicle frame (ROS base_link) has x forward, y left, z up, its origin
// on the ground below the centre of the rear axle when the car stands at rest on flat ground
// (suspension sagged); it moves rigidly with the chassis, so it pitches and rolls with it.

#include <Eigen/Geometry>
#include <cstddef>
#include <functional>
#include <vector>

#include "scenes/scene.hpp"
#include "sensor_model/trajectory.hpp"

namespace zenea::sim {

/// Physical parameters of the car (a mid-size estate car carrying a roof sensor).
struct VehicleConfig {
  double mass_kg = 1500.0;
  Eigen::Vector3d chassis_size_m{4.5, 1.8, 1.2};  // box for the inertia and the collision shape
  double centre_of_mass_height_m = 0.55;          // above the ground at rest (nominal)
  double wheelbase_m = 2.7;
  double track_m = 1.55;
  double wheel_radius_m = 0.32;
  double suspension_rest_length_m = 0.30;         // unloaded spring length
  double suspension_travel_m = 0.20;              // maximum compression/extension from rest
  double suspension_stiffness_n_per_m = 30000.0;  // per wheel
  double suspension_compression_damping_ns_per_m = 4500.0;  // per wheel
  double suspension_relaxation_damping_ns_per_m = 6000.0;   // per wheel
  double tyre_friction = 1.0;          // Coulomb coefficient (dry asphalt ~0.9-1.0)
  double roll_influence = 0.5;         // Bullet's lever factor of side forces (1 = physical)
  double max_engine_force_n = 6000.0;  // total, rear-wheel drive
  double max_brake_force_n = 12000.0;  // total, four wheels
  double max_steer_deg = 35.0;
  double physics_rate_hz = 240.0;
  void validate() const;  // throws ConfigError naming the field and its allowed range
};

/// Route follower: pure pursuit on the rear axle, PI speed with braking.
struct ControllerConfig {
  double lookahead_min_m = 2.5;
  double lookahead_time_s = 0.6;  // lookahead = max(min, time * speed)
  double speed_kp = 2.0;          // (m/s^2) per (m/s) of speed error
  double speed_ki = 0.4;          // (m/s^2) per (m/s * s)
  double max_accel_mps2 = 1.5;
  double max_decel_mps2 = 2.0;          // also the planned deceleration into a stop
  double max_lateral_accel_mps2 = 2.0;  // curvature speed limit
  double settle_time_s = 1.0;           // at a stop, before the acquisition starts
  void validate() const;
};

/// A path the controller follows, in world xy: a polyline with a target speed per vertex.
struct DrivePath {
  std::vector<Eigen::Vector2d> points_m;
  std::vector<double> speeds_mps;  // one per point: target speed passing it, linear between
  bool closed = false;
  /// Stop stations as arc lengths along the path (increasing), each with its dwell.
  std::vector<double> stops_at_m;
  double dwell_s = 0.0;
  void validate() const;
};

/// A stop: the car held still from `start_s` (after settling) to `end_s` = one acquisition.
struct StopEvent {
  std::size_t index = 0;
  double start_s = 0.0;
  double end_s = 0.0;
  Eigen::Isometry3d T_world_vehicle = Eigen::Isometry3d::Identity();  // at start_s
};

struct DriveLimits {
  double duration_s = 0.0;       // 0 = no limit
  std::size_t acquisitions = 0;  // stop after this many stops (0 = no limit)
  std::size_t laps = 1;          // closed paths: laps before the run ends (0 = until a limit)
};

struct DriveStatistics {
  double cross_track_rms_m = 0.0;  // rear-axle distance to the path, while driving
  double cross_track_max_m = 0.0;
  double max_abs_pitch_deg = 0.0;  // chassis pitch to the world horizontal
  double max_abs_roll_deg = 0.0;
  double max_speed_mps = 0.0;
  std::size_t steps = 0;
  std::size_t steps_off_surface = 0;  // steps with any wheel not touching the drivable mesh
  double distance_m = 0.0;
};

struct DriveResult {
  sensor::Trajectory vehicle;  // T_world_vehicle at the physics rate
  std::vector<StopEvent> stops;
  std::vector<double> speed_mps;      // per pose of `vehicle`
  std::vector<double> pitch_deg;      // per pose, + nose down
  std::vector<double> cross_track_m;  // per pose
  DriveStatistics statistics;
  double rest_height_m = 0.0;  // chassis centre of mass above flat ground at rest (simulated)
};

/// Drives the car along `path` over the drivable triangles of `scene`. The car starts at rest at
/// the first point, heading along the first segment; the run ends when the path (or the laps)
/// end, or a limit in `limits` is reached. Throws ConfigError on a bad configuration and
/// InputError if the scene has no drivable surface under the start.
DriveResult drive(const scenes::Scene& scene, const DrivePath& path, const VehicleConfig& vehicle,
                  const ControllerConfig& controller, const DriveLimits& limits,
                  const std::function<void(double stamp_s)>& progress = {});

/// Height of the chassis centre of mass above a flat plane once the car has settled on its
/// suspension (simulated, not from the spring formula): the vehicle frame sits this far below it.
double settled_rest_height_m(const VehicleConfig& vehicle);

}  // namespace zenea::sim
