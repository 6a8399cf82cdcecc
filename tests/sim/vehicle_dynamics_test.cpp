#include "sim/vehicle_dynamics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "sensor_model/errors.hpp"
#include "tests/sim/analytic_scenes.hpp"

namespace zenea::sim {
namespace {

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
  const auto result = drive(scene, rounded_loop(5.0), {}, {}, limits);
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
  const auto result = drive(scene, path, {}, controller, {});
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
  const auto a = drive(scene, rounded_loop(4.0), {}, {}, limits);
  const auto b = drive(scene, rounded_loop(4.0), {}, {}, limits);
  ASSERT_EQ(a.vehicle.size(), b.vehicle.size());
  for (std::size_t i = 0; i < a.vehicle.size(); ++i)
    ASSERT_TRUE(a.vehicle.poses()[i].T_world_sensor.matrix() ==
                b.vehicle.poses()[i].T_world_sensor.matrix())
        << i;
}

TEST(VehicleDynamics, StopAndGoStopsAtEveryStation) {
  const auto scene = flat_ground(200);
  auto path = rounded_loop(3.0);
  for (double s = 0.0; s < 20.0; s += 2.0) path.stops_at_m.push_back(s);
  path.dwell_s = 0.2;
  DriveLimits limits;
  limits.acquisitions = 6;
  const auto result = drive(scene, path, {}, {}, limits);
  ASSERT_EQ(result.stops.size(), 6u);
  for (std::size_t i = 1; i < result.stops.size(); ++i) {
    const double gap = (result.stops[i].T_world_vehicle.translation() -
                        result.stops[i - 1].T_world_vehicle.translation())
                           .norm();
    EXPECT_NEAR(gap, 2.0, 0.3) << i;
  }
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
  EXPECT_THROW(drive(scene, path, {}, {}, {}), InputError);
}

}  // namespace
}  // namespace zenea::sim
