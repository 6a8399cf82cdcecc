#include "sim/vehicle_dynamics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "sensor_model/errors.hpp"
#include "tests/sim/analytic_scenes.hpp"

namespace zenea::sim {
namespace {

using scenes::drivable_triangles;
using test::flat_ground;

/// A rounded rectangle loop (corner radius 6 m), sampled every ~1 m, counter-clockwise.
DrivePath rounded_loop(double speed_mps) {
  DrivePath path;
  const double a = 20.0, b = 12.0, r = 6.0;
  const Eigen::Vector2d centres[4] = {
      {a - r, -b + r}, {a - r, b - r}, {-a + r, b - r}, {-a + r, -b + r}};
  for (int corner = 0; corner < 4; ++corner) {
    const double start = -std::numbers::pi / 2 + corner * std::numbers::pi / 2;
    for (int k = 0; k <= 9; ++k) {
      const double angle = start + k * (std::numbers::pi / 2) / 9;
      path.points_m.push_back(centres[corner] +
                              r * Eigen::Vector2d(std::cos(angle), std::sin(angle)));
    }
    // Straight to the next corner in 2 m steps.
    const Eigen::Vector2d from = path.points_m.back();
    const double next_start = start + std::numbers::pi / 2;
    const Eigen::Vector2d to =
        centres[(corner + 1) % 4] + r * Eigen::Vector2d(std::cos(next_start), std::sin(next_start));
    const int n = static_cast<int>((to - from).norm() / 2.0);
    for (int k = 1; k < n; ++k) path.points_m.push_back(from + (to - from) * k / n);
  }
  path.speeds_mps.assign(path.points_m.size(), speed_mps);
  path.closed = true;
  return path;
}

TEST(VehicleDynamics, SettlesOnItsSuspensionBelowTheUnloadedHeight) {
  const VehicleConfig config;
  const double rest = settled_rest_height_m(config);
  // Nominal centre of mass height once sagged: the hardpoints are placed for it.
  EXPECT_NEAR(rest, config.centre_of_mass_height_m, 0.01);
  VehicleConfig soft = config;
  soft.suspension_stiffness_n_per_m = 20000;
  EXPECT_LT(settled_rest_height_m(soft), rest);  // more sag with softer springs
}

TEST(VehicleDynamics, FollowsALoopWithinThirtyCentimetres) {
  const auto scene = flat_ground(200);
  DriveLimits limits;
  limits.laps = 1;
  const auto result = drive(drivable_triangles(scene), rounded_loop(5.0), {}, {}, limits);
  const auto& stats = result.statistics;
  std::printf("cross-track rms %.3f m, max %.3f m, max roll %.2f deg, max pitch %.2f deg\n",
              stats.cross_track_rms_m, stats.cross_track_max_m, stats.max_abs_roll_deg,
              stats.max_abs_pitch_deg);
  EXPECT_LT(stats.cross_track_max_m, 0.3);
  EXPECT_LT(stats.cross_track_rms_m, 0.15);
  EXPECT_EQ(stats.steps_off_surface, 0u);
  EXPECT_GT(stats.max_speed_mps, 4.5);
  EXPECT_LT(stats.max_speed_mps, 5.5);
  // Rolls in the turns (6 m radius at the curvature-limited speed).
  EXPECT_GT(stats.max_abs_roll_deg, 0.2);
  // One lap of the loop: 2 * (2a + 2b) - (8 - 2 pi) r.
  EXPECT_NEAR(stats.distance_m, 4 * 32.0 - (8 - 2 * std::numbers::pi) * 6.0, 1.5);
}

TEST(VehicleDynamics, PitchesNoseDownWhenBrakingToAStop) {
  const auto scene = flat_ground(200);
  DrivePath path;
  path.points_m = {{0, 0}, {40, 0}};
  path.speeds_mps = {5.0, 5.0};
  path.stops_at_m = {30.0};
  path.dwell_s = 1.0;
  ControllerConfig controller;
  const auto result = drive(drivable_triangles(scene), path, {}, controller, {});
  ASSERT_EQ(result.stops.size(), 1u);
  const auto& stop = result.stops.front();
  // Stopped where asked (rear axle within 0.3 m of the station), held for the dwell.
  EXPECT_NEAR(stop.T_world_vehicle.translation().x(), 30.0, 0.3);
  EXPECT_NEAR(stop.end_s - stop.start_s, path.dwell_s, 0.01);
  // Braking phase: deceleration of max_decel over the last metres before the station.
  double max_pitch_braking = 0.0, max_pitch_cruise = 0.0;
  const auto& poses = result.vehicle.poses();
  for (std::size_t i = 1; i < poses.size(); ++i) {
    const double accel = (result.speed_mps[i] - result.speed_mps[i - 1]) * 240.0;
    if (accel < -1.0) max_pitch_braking = std::max(max_pitch_braking, result.pitch_deg[i]);
    if (std::abs(accel) < 0.05 && result.speed_mps[i] > 4.8)
      max_pitch_cruise = std::max(max_pitch_cruise, std::abs(result.pitch_deg[i]));
  }
  EXPECT_GT(max_pitch_braking, 0.2);  // nose down by load transfer onto the front springs
  EXPECT_LT(max_pitch_cruise, 0.1);
  // At the acquisition the car has settled back to level.
  const auto at_stop = result.vehicle.interpolate(stop.start_s + 0.5);
  EXPECT_LT(std::abs(at_stop.linear()(2, 0)), std::sin(0.02 * std::numbers::pi / 180));
}

TEST(VehicleDynamics, SameInputsGiveTheSameTrajectory) {
  const auto scene = flat_ground(200);
  DriveLimits limits;
  limits.duration_s = 8.0;
  const auto a = drive(drivable_triangles(scene), rounded_loop(4.0), {}, {}, limits);
  const auto b = drive(drivable_triangles(scene), rounded_loop(4.0), {}, {}, limits);
  ASSERT_EQ(a.vehicle.size(), b.vehicle.size());
  for (std::size_t i = 0; i < a.vehicle.size(); ++i)
    ASSERT_TRUE(a.vehicle.poses()[i].T_world_vehicle.matrix() ==
                b.vehicle.poses()[i].T_world_vehicle.matrix())
        << i;
}

TEST(VehicleDynamics, StopAndGoStopsAtEveryStation) {
  const auto scene = flat_ground(200);
  auto path = rounded_loop(3.0);
  for (double s = 0.0; s < 20.0; s += 2.0) path.stops_at_m.push_back(s);
  path.dwell_s = 0.2;
  DriveLimits limits;
  limits.acquisitions = 6;
  const auto result = drive(drivable_triangles(scene), path, {}, {}, limits);
  ASSERT_EQ(result.stops.size(), 6u);
  for (std::size_t i = 1; i < result.stops.size(); ++i) {
    const double gap = (result.stops[i].T_world_vehicle.translation() -
                        result.stops[i - 1].T_world_vehicle.translation())
                           .norm();
    EXPECT_NEAR(gap, 2.0, 0.3) << i;
  }
}

/// A plane rising at `grade` (rise over run) along the direction `heading_rad`, through the
/// origin, `size_m` square: z = grade * (x cos h + y sin h).
std::vector<scenes::WorldTriangle> inclined_ground(double grade, double heading_rad,
                                                   double size_m = 400) {
  const Eigen::Vector2d along(std::cos(heading_rad), std::sin(heading_rad));
  const auto at = [&](double x, double y) {
    return Eigen::Vector3d(x, y, grade * along.dot(Eigen::Vector2d(x, y)));
  };
  const double h = size_m / 2;
  return {{at(-h, -h), at(h, -h), at(h, h)}, {at(-h, -h), at(h, h), at(-h, h)}};
}

/// A straight route of `length_m` along `heading_rad` from the origin at `speed_mps`.
DrivePath straight(double length_m, double heading_rad, double speed_mps) {
  DrivePath path;
  const Eigen::Vector2d along(std::cos(heading_rad), std::sin(heading_rad));
  for (double s = 0; s <= length_m + 1e-9; s += 10) path.points_m.push_back(s * along);
  path.speeds_mps.assign(path.points_m.size(), speed_mps);
  return path;
}

/// Mean and extremes of the speed between two arc lengths of the driven path.
struct SpeedSpan {
  double mean_mps = 0, min_mps = 1e9, max_mps = 0;
};
SpeedSpan speed_between(const DriveResult& result, const Eigen::Vector2d& along, double from_m,
                        double to_m) {
  SpeedSpan span;
  std::size_t n = 0;
  for (std::size_t i = 0; i < result.vehicle.size(); ++i) {
    const double s = along.dot(result.vehicle.poses()[i].T_world_vehicle.translation().head<2>());
    if (s < from_m || s > to_m) continue;
    span.mean_mps += result.speed_mps[i];
    span.min_mps = std::min(span.min_mps, result.speed_mps[i]);
    span.max_mps = std::max(span.max_mps, result.speed_mps[i]);
    ++n;
  }
  span.mean_mps /= static_cast<double>(std::max<std::size_t>(n, 1));
  return span;
}

// Acceptance (issue 20): the default car holds 5 m/s up (and down) a 20 % grade.
TEST(VehicleDynamics, HoldsFiveMetresPerSecondUpAndDownATwentyPercentGrade) {
  const double heading = 0.4;
  const Eigen::Vector2d along(std::cos(heading), std::sin(heading));
  for (const double grade : {0.2, -0.2}) {
    const auto result =
        drive(inclined_ground(grade, heading), straight(120, heading, 5.0), {}, {}, {});
    EXPECT_FALSE(result.failure);
    const auto span = speed_between(result, along, 40, 90);
    std::printf(
        "grade %+.0f %%: speed over 40..90 m mean %.3f, min %.3f, max %.3f m/s, max "
        "grade met %.1f %%\n",
        100 * grade, span.mean_mps, span.min_mps, span.max_mps,
        100 * result.statistics.max_abs_grade);
    EXPECT_NEAR(span.mean_mps, 5.0, 0.05) << grade;
    EXPECT_GT(span.min_mps, 4.8) << grade;
    EXPECT_LT(span.max_mps, 5.2) << grade;
    EXPECT_NEAR(result.statistics.max_abs_grade, 0.2, 0.01);
    EXPECT_EQ(result.statistics.steps_off_surface, 0u);
  }
}

// The ground under the vehicle on a slope, computed by hand: z = g (x cos h + y sin h) is the
// plane n . p = 0 with n = (-g cos h, -g sin h, 1) / sqrt(1 + g^2).
TEST(VehicleDynamics, GroundUnderTheVehicleIsTheSlopeItStandsOn) {
  const double grade = 0.2, heading = 0.4;
  const Eigen::Vector3d n =
      Eigen::Vector3d(-grade * std::cos(heading), -grade * std::sin(heading), 1).normalized();
  DriveLimits limits;
  limits.duration_s = 6.0;
  const auto result =
      drive(inclined_ground(grade, heading), straight(60, heading, 3.0), {}, {}, limits);
  ASSERT_EQ(result.ground.size(), result.vehicle.size());
  double worst_angle = 0, worst_offset = 0;
  for (const auto& plane : result.ground) {
    worst_angle = std::max(worst_angle, std::acos(std::min(1.0, plane.normal.dot(n))));
    worst_offset = std::max(worst_offset, std::abs(plane.offset_m));
  }
  EXPECT_LT(worst_angle, 1e-6);
  EXPECT_LT(worst_offset, 1e-4);  // the contact points in Bullet's float precision
  // The car lies on the slope from the start: its up axis is the plane's normal.
  const Eigen::Vector3d up0 = result.vehicle.poses().front().T_world_vehicle.linear().col(2);
  EXPECT_LT(std::acos(std::min(1.0, up0.dot(n))), 1e-6);
}

TEST(VehicleDynamics, AGradeTooSteepForTheEngineFailsNamingThePlaceAndTheLimit) {
  const auto ground = inclined_ground(0.5, 0.0);  // 26.6 deg
  try {
    drive(ground, straight(100, 0.0, 5.0), {}, {}, {});
    FAIL() << "the car climbed a 50 % grade";
  } catch (const DriveError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("stalled at ("), std::string::npos) << message;
    EXPECT_NE(message.find("grade of 50.0 %"), std::string::npos) << message;
    EXPECT_NE(message.find("vehicle.max_engine_force_n"), std::string::npos) << message;
    EXPECT_EQ(e.failure().kind, DriveFailure::Kind::kStalled);
  }
  // Raising the documented limits gets it up.
  VehicleConfig strong;
  strong.max_engine_force_n = 12000;
  strong.tyre_friction = 1.6;
  const auto result = drive(ground, straight(100, 0.0, 5.0), strong, {}, {});
  EXPECT_FALSE(result.failure);
  EXPECT_GT(result.vehicle.poses().back().T_world_vehicle.translation().x(), 95);
}

TEST(VehicleDynamics, LeavingTheRouteFailsOrWarnsWhenAsked) {
  // A square corner taken far too fast for the tyres' grip.
  const auto ground = drivable_triangles(flat_ground(400));
  DrivePath path;
  path.points_m = {{0, 0}, {60, 0}, {60, 60}};
  path.speeds_mps = {15, 15, 15};
  ControllerConfig reckless;
  reckless.max_lateral_accel_mps2 = 9.9;
  reckless.max_accel_mps2 = 9.9;
  VehicleConfig slippery;
  slippery.tyre_friction = 0.3;
  try {
    drive(ground, path, slippery, reckless, {});
    FAIL() << "the car followed the corner";
  } catch (const DriveError& e) {
    EXPECT_EQ(e.failure().kind, DriveFailure::Kind::kLeftRoute) << e.what();
    EXPECT_NE(std::string(e.what()).find("left the route at ("), std::string::npos) << e.what();
    EXPECT_NEAR(e.failure().position_m.x(), 60, 15) << e.what();
  }
  DriveLimits warn;
  warn.on_failure = DriveFailurePolicy::kWarning;
  const auto result = drive(ground, path, slippery, reckless, warn);
  ASSERT_TRUE(result.failure);
  EXPECT_EQ(result.failure->kind, DriveFailure::Kind::kLeftRoute);
  EXPECT_NEAR(result.vehicle.poses().back().stamp_s, result.failure->stamp_s, 1e-9);
}

TEST(VehicleDynamics, RejectsBadConfigurationNamingTheField) {
  VehicleConfig config;
  config.mass_kg = -1;
  try {
    config.validate();
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("vehicle.mass_kg"), std::string::npos);
  }
  DrivePath path;
  path.points_m = {{0, 0}};
  path.speeds_mps = {1};
  EXPECT_THROW(path.validate(), ConfigError);
}

TEST(VehicleDynamics, StartOffTheDrivableSurfaceIsAnInputError) {
  const auto scene = flat_ground(10);
  DrivePath path;
  path.points_m = {{50, 50}, {60, 50}};
  path.speeds_mps = {1, 1};
  EXPECT_THROW(drive(drivable_triangles(scene), path, {}, {}, {}), InputError);
}

}  // namespace
}  // namespace zenea::sim
