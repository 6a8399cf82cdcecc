#pragma once
// The simulated car: a Bullet btRaycastVehicle (box chassis with mass and inertia, four
// ray-cast wheels with spring-damper suspension and tyre friction) on a static triangle mesh of
// the scene's drivable ground, stepped at a fixed rate with fixed substeps so a run is
// deterministic. The route follower (sim/vehicle_controller.hpp: pure-pursuit steering, PI speed
// control with gravity's feed-forward on slopes, the stop scheduler) follows a DrivePath,
// stopping and dwelling at its stop stations (stop-and-go acquisitions). A car that stalls or
// leaves the route ends the drive with a DriveError naming the place (docs/vehicle.md).
//
// Frames: world z up. The vehicle frame (ROS base_link) has x forward, y left, z up, its origin
// on the ground below the centre of the rear axle when the car stands at rest on flat ground
// (suspension sagged); it moves rigidly with the chassis, so it pitches and rolls with it.

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "scenes/scene.hpp"
#include "sensor_model/errors.hpp"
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
  double ground_clearance_m = 0.25;  // the chassis box's underside above the ground at rest
  double start_drop_m = 0.02;        // the car is placed this far above the ground at the start
  void validate() const;             // throws ConfigError naming the field and its allowed range
};

/// Route follower (sim/vehicle_controller.hpp): pure pursuit on the rear axle, PI speed with
/// braking, the stop scheduler, and the checks that end a drive the car cannot follow.
struct ControllerConfig {
  double lookahead_min_m = 2.5;
  double lookahead_time_s = 0.6;         // lookahead = max(min, time * speed)
  double min_pursuit_distance_m = 0.5;   // floor of the distance to the lookahead point
  double speed_kp = 2.0;                 // (m/s^2) per (m/s) of speed error
  double speed_ki = 0.4;                 // (m/s^2) per (m/s * s)
  double max_accel_mps2 = 1.5;           // on top of what holding the speed on the slope needs
  double max_decel_mps2 = 2.0;           // also the planned deceleration into a stop
  double max_lateral_accel_mps2 = 2.0;   // curvature speed limit
  double curvature_min_segment_m = 0.5;  // curvature = turn angle / max(this, shorter segment)
  double crawl_speed_mps = 0.5;          // slowest target speed between stops
  double speed_plan_horizon_m = 40.0;    // vertex speed limits looked ahead for
  double feedforward_preview_m = 0.2;    // v dv/ds measured over this distance ahead
  // Stops: the braking curve into a station is planned at this share of max_decel_mps2, so the
  // speed loop has a margin to catch up; it aims stop_margin_m short of the station.
  double stop_plan_decel_share = 0.7;
  double stop_margin_m = 0.05;
  double stop_capture_radius_m = 0.3;  // the car holds when this near a station ...
  double stopped_speed_mps = 0.15;     // ... and slower than this
  double stop_passed_m = 1.0;          // a station this far behind the car is skipped
  double settle_time_s = 1.0;          // at a stop, before the acquisition starts
  double route_end_margin_m = 0.5;     // a hold this near the route's end ends the run
  // Where the rear axle is on the route: the nearest point in this window about the progress.
  double progress_window_back_m = 2.0;
  double progress_window_ahead_m = 10.0;
  double moving_speed_mps = 0.2;  // cross-track statistics count steps faster than this
  // A drive the car cannot follow ends with a DriveError: off the route (rear axle farther than
  // max_cross_track_m from it for longer than max_off_route_s) or stalled (less than
  // stall_progress_m of progress along the route in stall_time_s while it should drive).
  double max_cross_track_m = 1.0;
  double max_off_route_s = 1.0;
  double stall_time_s = 3.0;
  double stall_progress_m = 0.2;
  // Before the drive, a route is refused where it is steeper than the car climbs (or descends)
  // keeping this acceleration in reserve (climbable_grades).
  double climb_reserve_mps2 = 0.5;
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

/// What a stall or a departure from the route does: end the drive with a DriveError, or end it
/// there and report the failure in DriveResult::failure (the scenario then warns).
enum class DriveFailurePolicy : std::uint8_t { kError, kWarning };

struct DriveLimits {
  double duration_s = 0.0;       // 0 = no limit
  std::size_t acquisitions = 0;  // stop after this many stops (0 = no limit)
  std::size_t laps = 1;          // closed paths: laps before the run ends (0 = until a limit)
  DriveFailurePolicy on_failure = DriveFailurePolicy::kError;
};

struct DriveStatistics {
  double cross_track_rms_m = 0.0;  // rear-axle distance to the path, while driving
  double cross_track_max_m = 0.0;
  double max_abs_pitch_deg = 0.0;  // chassis pitch to the world horizontal
  double max_abs_roll_deg = 0.0;
  double max_speed_mps = 0.0;
  double max_abs_grade = 0.0;  // of the ground in the heading, rise over run (0.2 = 20 %)
  std::size_t steps = 0;
  std::size_t steps_off_surface = 0;  // steps with any wheel not touching the drivable mesh
  double distance_m = 0.0;
};

/// The plane n . p = offset_m (world frame, n unit and pointing up) the car stands on: n is the
/// normalised mean of the ground's normals at the wheels' contact points, offset_m the mean of
/// n . contact point (docs/ground-truth-format.md, ground_under_vehicle.txt). A contact point is
/// where the ray from a wheel's suspension hardpoint along the chassis' down axis meets the
/// drivable ground.
struct GroundPlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset_m = 0.0;
};

/// Why a drive ended before its route did.
struct DriveFailure {
  enum class Kind : std::uint8_t { kStalled, kLeftRoute };
  Kind kind = Kind::kStalled;
  double stamp_s = 0.0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // rear axle, world
  double progress_m = 0.0;                               // along the route
  double grade = 0.0;  // of the ground in the heading there (0.2 = 20 %)
  double cross_track_m = 0.0;
  std::string message;  // where, the grade met, and the limit to raise
};

/// A drive the car could not follow (DriveFailurePolicy::kError); the message is
/// DriveFailure::message. A ConfigError: the fix is in the scenario.
class DriveError : public ConfigError {
 public:
  explicit DriveError(const DriveFailure& failure)
      : ConfigError(failure.message), failure_(failure) {}
  const DriveFailure& failure() const { return failure_; }

 private:
  DriveFailure failure_;
};

struct DriveResult {
  sensor::VehicleTrajectory vehicle;  // at the physics rate
  std::vector<StopEvent> stops;
  std::vector<double> speed_mps;      // per pose of `vehicle`
  std::vector<double> pitch_deg;      // per pose, + nose down
  std::vector<double> cross_track_m;  // per pose
  std::vector<GroundPlane> ground;    // per pose: the plane the car stands on
  DriveStatistics statistics;
  double rest_height_m = 0.0;  // chassis centre of mass above flat ground at rest (simulated)
  std::optional<DriveFailure> failure;  // DriveFailurePolicy::kWarning only
};

/// Drives the car along `path` over `drivable_ground` (world-frame triangles, e.g.
/// scenes::drivable_triangles). The car starts at rest at the first point, heading along the
/// first segment and lying on the ground there; the run ends when the path (or the laps) end, or
/// a limit in `limits` is reached. Throws ConfigError on a bad configuration, InputError if there
/// is no drivable ground (or none under the start), and DriveError when the car stalls or leaves
/// the route (unless limits.on_failure says kWarning).
DriveResult drive(const std::vector<scenes::WorldTriangle>& drivable_ground, const DrivePath& path,
                  const VehicleConfig& vehicle, const ControllerConfig& controller,
                  const DriveLimits& limits,
                  const std::function<void(double stamp_s)>& progress = {});

/// The steepest grades (rise over run) the car drives at constant speed with
/// `climb_reserve_mps2` to spare: uphill the engine (m g sin theta + m a <= max_engine_force_n)
/// and the rear tyres' grip (rear axle load of a car whose centre of mass is midway between the
/// axles, m g (cos theta / 2 + sin theta h / L), times tyre_friction); downhill the brakes and
/// four tyres' grip (tan theta <= tyre_friction).
struct ClimbLimits {
  double uphill_grade = 0.0;
  double downhill_grade = 0.0;
  bool uphill_engine_bound = true;  // the engine limits the climb, not the tyres
};
ClimbLimits climbable_grades(const VehicleConfig& vehicle, const ControllerConfig& controller);
/// The engine force the car needs to hold its speed up `grade` with the reserve to spare.
double engine_force_for_grade_n(const VehicleConfig& vehicle, const ControllerConfig& controller,
                                double grade);

/// Height of the chassis centre of mass above a flat plane once the car has settled on its
/// suspension (simulated, not from the spring formula): the vehicle frame sits this far below it.
double settled_rest_height_m(const VehicleConfig& vehicle);

}  // namespace zenea::sim
