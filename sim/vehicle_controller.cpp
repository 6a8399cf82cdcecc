#include "sim/vehicle_controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace zenea::sim {
namespace {
constexpr double kInfinity = std::numeric_limits<double>::infinity();
// project() walks the window in steps no longer than this, so that it visits every segment.
constexpr double kProjectionStepM = 0.05;
}  // namespace

PathGeometry::PathGeometry(const DrivePath& path, const ControllerConfig& controller)
    : closed_(path.closed), crawl_speed_mps_(controller.crawl_speed_mps) {
  points_ = path.points_m;
  speeds_ = path.speeds_mps;
  if (path.closed) {
    points_.push_back(points_.front());
    speeds_.push_back(speeds_.front());
  }
  arc_m_.assign(points_.size(), 0.0);
  for (std::size_t i = 1; i < points_.size(); ++i)
    arc_m_[i] = arc_m_[i - 1] + (points_[i] - points_[i - 1]).norm();
  // Curvature limit at each inner vertex: turning angle over the shorter adjacent segment.
  limit_mps_ = speeds_;
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const bool inner = i > 0 && i + 1 < points_.size();
    if (!inner && !path.closed) continue;
    const std::size_t prev = i > 0 ? i - 1 : points_.size() - 2;
    const std::size_t next = i + 1 < points_.size() ? i + 1 : 1;
    const Eigen::Vector2d a = points_[i] - points_[prev];
    const Eigen::Vector2d b = points_[next] - points_[i];
    if (a.norm() < 1e-9 || b.norm() < 1e-9) continue;
    const double turn = std::abs(std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b)));
    const double curvature =
        turn / std::max(controller.curvature_min_segment_m, std::min(a.norm(), b.norm()));
    if (curvature > 1e-6)
      limit_mps_[i] =
          std::min(limit_mps_[i], std::sqrt(controller.max_lateral_accel_mps2 / curvature));
  }
}

double PathGeometry::fold(double s_m) const {
  if (!closed_) return std::clamp(s_m, 0.0, length_m());
  const double lap = std::fmod(s_m, length_m());
  return lap < 0 ? lap + length_m() : lap;
}

std::size_t PathGeometry::segment_at(double s_folded_m) const {
  const auto it = std::upper_bound(arc_m_.begin(), arc_m_.end(), s_folded_m);
  const auto i = static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, it - arc_m_.begin() - 1));
  return std::min(i, points_.size() - 2);
}

Eigen::Vector2d PathGeometry::point_at(double s_m) const {
  const double f = fold(s_m);
  const std::size_t i = segment_at(f);
  const double length = arc_m_[i + 1] - arc_m_[i];
  const double t = length > 0 ? (f - arc_m_[i]) / length : 0.0;
  return points_[i] + t * (points_[i + 1] - points_[i]);
}

double PathGeometry::heading_at(double s_m) const {
  const std::size_t i = segment_at(fold(s_m));
  const Eigen::Vector2d d = points_[i + 1] - points_[i];
  return std::atan2(d.y(), d.x());
}

std::pair<double, double> PathGeometry::project(const Eigen::Vector2d& p, double s_from_m,
                                                double s_to_m) const {
  double best_s = s_from_m, best_d = kInfinity;
  // Per segment projection over the window (segments are visited in unfolded order).
  double s = s_from_m;
  while (s <= s_to_m) {
    const double f = fold(s);
    const std::size_t i = segment_at(f);
    const double lap_start = closed_ ? s - f : 0.0;  // an open path is one lap from 0
    const Eigen::Vector2d a = points_[i], b = points_[i + 1];
    const Eigen::Vector2d ab = b - a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const double cand_s = lap_start + arc_m_[i] + t * std::sqrt(len2);
    const double d = (a + t * ab - p).norm();
    if (cand_s >= s_from_m - 1e-9 && cand_s <= s_to_m + 1e-9 && d < best_d) {
      best_d = d;
      best_s = cand_s;
    }
    const double next = lap_start + arc_m_[i + 1];
    s = std::max(next, s + kProjectionStepM) + 1e-9;
    if (!closed_ && next >= length_m()) break;
  }
  return {best_s, best_d};
}

double PathGeometry::allowed_speed(double s_m, double decel_mps2, double horizon_m) const {
  // The waypoint speeds hold when passing them, linear in between; a crawl floor keeps a
  // zero-speed waypoint (an open route's end) from stalling the car before it (the braking
  // curve into the end of the route brings it to rest).
  const double f = fold(s_m);
  const std::size_t k = segment_at(f);
  const double length = arc_m_[k + 1] - arc_m_[k];
  const double t = length > 0 ? std::clamp((f - arc_m_[k]) / length, 0.0, 1.0) : 0.0;
  double v = std::max(crawl_speed_mps_, speeds_[k] + t * (speeds_[k + 1] - speeds_[k]));
  const double lap_start = s_m - fold(s_m);
  for (int lap = 0; lap < 2; ++lap) {
    const double base = lap_start + lap * length_m();
    for (std::size_t i = 0; i < points_.size(); ++i) {
      const double d = base + arc_m_[i] - s_m;
      if (d < 0 || d > horizon_m) continue;
      const double limit = std::max(crawl_speed_mps_, limit_mps_[i]);
      v = std::min(v, std::sqrt(limit * limit + 2 * decel_mps2 * d));
    }
    if (!closed_) break;
  }
  return v;
}

double gravity_along_heading_mps2(const Eigen::Isometry3d& T_world_vehicle,
                                  const Eigen::Vector3d& ground_normal_world) {
  const Eigen::Vector3d& n = ground_normal_world;
  const Eigen::Vector3d forward = T_world_vehicle.linear().col(0);
  const Eigen::Vector3d along = forward - forward.dot(n) * n;  // in the ground's plane
  const double length = along.norm();
  return length > 0 ? -kGravity_mps2 * along.z() / length : 0.0;
}

double grade_along_heading(const Eigen::Isometry3d& T_world_vehicle,
                           const Eigen::Vector3d& ground_normal_world) {
  const double sin_slope =
      -gravity_along_heading_mps2(T_world_vehicle, ground_normal_world) / kGravity_mps2;
  const double cos_slope = std::sqrt(std::max(0.0, 1.0 - sin_slope * sin_slope));
  return cos_slope > 0 ? sin_slope / cos_slope : std::copysign(kInfinity, sin_slope);
}

ControlStep drive_command(const VehicleState& state, const ControllerState& memory,
                          double stop_at_m, const PathGeometry& path,
                          const ControllerConfig& controller, const VehicleConfig& vehicle,
                          double dt_s) {
  ControlStep out;
  out.next = memory;
  const double s = state.progress_m;
  const double speed = state.speed_mps;
  const double to_stop = stop_at_m - s;
  // Target speed: route and curvature limits, and a braking curve into the next stop, planned
  // below the deceleration limit so the loop keeps a margin to catch up.
  const double plan_decel = controller.stop_plan_decel_share * controller.max_decel_mps2;
  auto target_at = [&](double s_m) {
    const double v = path.allowed_speed(s_m, plan_decel, controller.speed_plan_horizon_m);
    return std::min(
        v, std::sqrt(2 * plan_decel * std::max(0.0, stop_at_m - s_m - controller.stop_margin_m)));
  };
  const double target = target_at(s);
  // Feed-forward: the acceleration that riding the speed profile needs, v dv/ds.
  const double preview = controller.feedforward_preview_m;
  const double feedforward = std::max(0.0, speed) * (target_at(s + preview) - target) / preview;

  // PI speed control (anti-windup: integrate only when not saturated).
  const double error = target - speed;
  double accel =
      feedforward + controller.speed_kp * error + controller.speed_ki * memory.speed_error_integral;
  const double saturated = std::clamp(accel, -controller.max_decel_mps2, controller.max_accel_mps2);
  if (saturated == accel) out.next.speed_error_integral += error * dt_s;
  accel = saturated;
  if (to_stop < controller.stop_margin_m) accel = -controller.max_decel_mps2;  // at the station
  // What the wheels must add to gravity along the slope (0 on level ground).
  const double wheel_accel =
      accel - gravity_along_heading_mps2(state.T_world_vehicle, state.ground_normal_world);
  if (wheel_accel >= 0)
    out.command.engine_force_n =
        std::min(vehicle.max_engine_force_n, vehicle.mass_kg * wheel_accel);
  else
    out.command.brake_force_n = std::min(vehicle.max_brake_force_n, vehicle.mass_kg * -wheel_accel);

  // Pure pursuit on the rear axle: curvature 2 sin(alpha) / L to the lookahead point.
  const double lookahead =
      std::max(controller.lookahead_min_m, controller.lookahead_time_s * std::abs(speed));
  const Eigen::Vector2d goal = path.point_at(s + lookahead);
  const Eigen::Isometry3d& T = state.T_world_vehicle;
  const Eigen::Vector3d goal_vehicle =
      T.inverse() * Eigen::Vector3d(goal.x(), goal.y(), T.translation().z());
  const double distance =
      std::max(controller.min_pursuit_distance_m, goal_vehicle.head<2>().norm());
  const double alpha = std::atan2(goal_vehicle.y(), goal_vehicle.x());
  const double max_steer = vehicle.max_steer_deg / kDegPerRad;
  out.command.steer_rad = std::clamp(
      std::atan(2.0 * vehicle.wheelbase_m * std::sin(alpha) / distance), -max_steer, max_steer);
  return out;
}

StopScheduler::StopScheduler(const DrivePath& path, const PathGeometry& geometry,
                             const ControllerConfig& controller, const DriveLimits& limits)
    : path_(path), geometry_(geometry), controller_(controller), limits_(limits) {
  const std::size_t laps = path.closed ? limits.laps : 1;
  end_m_ = path.closed ? (laps == 0 ? kInfinity : static_cast<double>(laps) * geometry.length_m())
                       : geometry.length_m();
  // A stop at the very start is acquired during the initial settle.
  hold_is_stop_ = stop_arc(0) < controller.stop_capture_radius_m;
}

double StopScheduler::stop_arc(std::size_t k) const {
  const std::size_t per_lap = path_.stops_at_m.size();
  if (per_lap == 0) return kInfinity;
  if (!path_.closed && k >= per_lap) return kInfinity;
  const double lap = static_cast<double>(k / per_lap);
  return lap * (path_.closed ? geometry_.length_m() : 0.0) + path_.stops_at_m[k % per_lap];
}

StopScheduler::Decision StopScheduler::update(double stamp_s, double progress_m, double speed_mps,
                                              const Eigen::Isometry3d& T_world_vehicle) {
  if (phase_ == Phase::kDone) return {Phase::kDone};
  if (phase_ == Phase::kHold) {
    const double held_s = stamp_s - hold_since_s_;
    if (hold_is_stop_ && !acquiring_ && held_s >= controller_.settle_time_s) {
      acquiring_ = true;
      stops_.push_back({stops_.size(), stamp_s, stamp_s, T_world_vehicle});
    }
    const double release_s = controller_.settle_time_s + (hold_is_stop_ ? path_.dwell_s : 0.0);
    if (held_s < release_s) return {Phase::kHold};
    if (acquiring_) {
      stops_.back().end_s = stamp_s;
      acquiring_ = false;
      ++next_stop_;
      if (limits_.acquisitions > 0 && stops_.size() >= limits_.acquisitions) {
        phase_ = Phase::kDone;
        return {Phase::kDone};
      }
    }
    // This step still brakes; the car drives (or the run ends) from the next one.
    phase_ = progress_m >= end_m_ - controller_.route_end_margin_m ? Phase::kDone : Phase::kDrive;
    return {Phase::kHold, 0.0, true};
  }
  // Stops already passed (e.g. beyond a skipped window) are dropped.
  while (stop_arc(next_stop_) < progress_m - controller_.stop_passed_m) ++next_stop_;
  const double stop_at_m = std::min(stop_arc(next_stop_), end_m_);
  if (stop_at_m - progress_m < controller_.stop_capture_radius_m &&
      std::abs(speed_mps) < controller_.stopped_speed_mps) {
    if (stop_arc(next_stop_) > end_m_ + 1e-6) {  // the end of the route, not a stop
      phase_ = Phase::kDone;
      return {Phase::kDone};
    }
    phase_ = Phase::kHold;
    hold_since_s_ = stamp_s;
    hold_is_stop_ = true;
    return {Phase::kHold};
  }
  return {Phase::kDrive, stop_at_m};
}

void StopScheduler::finish(double stamp_s) {
  if (acquiring_) stops_.back().end_s = stamp_s;
  acquiring_ = false;
}

}  // namespace zenea::sim
