#pragma once
// The route follower of the simulated car, without the physics: the path as arc-length
// segments with planned speed limits (PathGeometry), the controller as a pure function of the
// vehicle's state and the route (drive_command: pure pursuit steering, PI speed control with the
// feed-forward of the speed profile and of gravity along the slope), and the stop scheduler that
// decides when the car drives, holds still at a stop-and-go station or is done. The stepping loop
// (sim/vehicle_dynamics.cpp) joins them to Bullet. Model and figures: docs/vehicle.md.

#include <Eigen/Geometry>
#include <cstddef>
#include <numbers>
#include <utility>
#include <vector>

#include "sim/vehicle_dynamics.hpp"

namespace zenea::sim {

inline constexpr double kGravity_mps2 = 9.81;
inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;

/// The path as arc-length-parameterised segments with a planned speed limit per vertex (the
/// route's speed, limited by the curvature: v^2 kappa <= max_lateral_accel_mps2).
class PathGeometry {
 public:
  PathGeometry(const DrivePath& path, const ControllerConfig& controller);

  double length_m() const { return arc_m_.back(); }  // one lap
  bool closed() const { return closed_; }
  /// Arc length `s_m` folded onto one lap (clamped to the path when it is open).
  double fold(double s_m) const;
  Eigen::Vector2d point_at(double s_m) const;
  double heading_at(double s_m) const;  // rad, counter-clockwise from world x
  /// Nearest point to `p` with arc length in [s_from_m, s_to_m] (unfolded): {s, distance}.
  std::pair<double, double> project(const Eigen::Vector2d& p, double s_from_m, double s_to_m) const;
  /// Speed allowed at unfolded arc length `s_m` so that every vertex limit within `horizon_m`
  /// ahead can be met decelerating at `decel_mps2` (v^2 = v_i^2 + 2 a d).
  double allowed_speed(double s_m, double decel_mps2, double horizon_m) const;

 private:
  std::size_t segment_at(double s_folded_m) const;

  bool closed_;
  double crawl_speed_mps_;
  std::vector<Eigen::Vector2d> points_;
  std::vector<double> speeds_, arc_m_, limit_mps_;
};

/// What the controller knows of the car at one physics step.
struct VehicleState {
  Eigen::Isometry3d T_world_vehicle = Eigen::Isometry3d::Identity();
  double speed_mps = 0.0;                                          // along the vehicle's x axis
  Eigen::Vector3d ground_normal_world = Eigen::Vector3d::UnitZ();  // the ground it stands on
  double progress_m = 0.0;  // the rear axle's arc length along the route (unfolded)
};

/// The controller's memory between steps: the PI speed loop's integral.
struct ControllerState {
  double speed_error_integral = 0.0;  // (m/s) s
};

/// Forces and steering for one physics step (forces in newtons, totals over the wheels).
struct ControlCommand {
  double engine_force_n = 0.0;  // rear-wheel drive
  double brake_force_n = 0.0;   // four-wheel brakes
  double steer_rad = 0.0;       // front wheels, + left
};

struct ControlStep {
  ControlCommand command;
  ControllerState next;
};

/// Gravity's acceleration along the ground in the car's heading (m/s^2; negative uphill):
/// g . f, f the vehicle's x axis projected on the plane of `ground_normal_world`.
double gravity_along_heading_mps2(const Eigen::Isometry3d& T_world_vehicle,
                                  const Eigen::Vector3d& ground_normal_world);
/// The grade of the ground in the car's heading, rise over horizontal run (0.2 = 20 %).
double grade_along_heading(const Eigen::Isometry3d& T_world_vehicle,
                           const Eigen::Vector3d& ground_normal_world);

/// One step of the route follower while driving towards the stop (or route end) at unfolded arc
/// length `stop_at_m`: pure pursuit on the rear axle, PI speed control on the target speed (the
/// route's, the curvature's and a braking curve into the stop) with the feed-forward of the
/// speed profile (v dv/ds) and of gravity along the slope, so that the car holds its speed up
/// and down hills. A pure function of its arguments.
ControlStep drive_command(const VehicleState& state, const ControllerState& memory,
                          double stop_at_m, const PathGeometry& path,
                          const ControllerConfig& controller, const VehicleConfig& vehicle,
                          double dt_s);

/// Decides, step by step, whether the car drives, holds still or is done: the initial settle,
/// the stop-and-go stations (settle, then the acquisition window of `dwell_s`), the laps, the
/// end of an open route and the acquisition limit. Records the acquisitions as StopEvents.
class StopScheduler {
 public:
  StopScheduler(const DrivePath& path, const PathGeometry& geometry,
                const ControllerConfig& controller, const DriveLimits& limits);

  enum class Phase { kDrive, kHold, kDone };
  struct Decision {
    Phase phase = Phase::kHold;
    double stop_at_m = 0.0;         // kDrive: where to brake to (unfolded arc length)
    bool reset_controller = false;  // the car leaves a hold: start the PI loop afresh
  };

  /// The decision for the step at `stamp_s` with the car at `progress_m` along the route.
  Decision update(double stamp_s, double progress_m, double speed_mps,
                  const Eigen::Isometry3d& T_world_vehicle);
  /// Closes an acquisition still open when the drive ends early (at `stamp_s`).
  void finish(double stamp_s);
  Phase phase() const { return phase_; }  // as decided by the last update
  bool done() const { return phase_ == Phase::kDone; }
  const std::vector<StopEvent>& stops() const { return stops_; }

 private:
  double stop_arc(std::size_t k) const;  // unfolded arc length of the k-th stop (inf: none)

  const DrivePath& path_;
  const PathGeometry& geometry_;
  const ControllerConfig& controller_;
  const DriveLimits& limits_;
  double end_m_;                // unfolded arc length where the run ends (inf: laps unlimited)
  Phase phase_ = Phase::kHold;  // settle on the suspension before moving
  double hold_since_s_ = 0.0;
  bool hold_is_stop_ = false;
  bool acquiring_ = false;
  std::size_t next_stop_ = 0;  // index into the unfolded stop sequence
  std::vector<StopEvent> stops_;
};

}  // namespace zenea::sim
