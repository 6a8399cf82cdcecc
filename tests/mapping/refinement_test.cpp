// The refinement beyond the paper (mapping/refinement.hpp): ICP's samples and its estimate, and
// motion compensation.

#include "mapping/refinement.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "mapping/segmentation.hpp"

namespace zenea::mapping {
namespace {

/// Plane-frame samples of a straight corridor, walls at y = +-6 m, as icp_points gives them: one
/// centroid per 0.25 m cell, so on a grid fixed to the sensor whatever the sensor's position.
/// Plus a few poles, which are where the scene is.
std::vector<Eigen::Vector2d> corridor_samples(double sensor_x_m) {
  std::vector<Eigen::Vector2d> samples;
  for (double x = -30.0; x <= 30.0; x += 0.25) {
    samples.emplace_back(x + 0.125, 6.0);
    samples.emplace_back(x + 0.125, -6.0);
  }
  for (const double pole_x : {-17.3, -8.1, 3.7, 11.9, 22.4}) {
    for (const double pole_y : {-3.1, 2.6}) samples.emplace_back(pole_x - sensor_x_m, pole_y);
  }
  return samples;
}

TEST(Icp, RecoversTheMotionAlongACorridorWhoseWallSamplesSitOnTheSensorGrid) {
  // Point-to-point matches along the walls would read zero motion (the samples did not move);
  // point-to-line leaves the walls the lateral and yaw, and the poles give the step.
  const double step_m = 0.37;
  const auto previous = corridor_samples(0.0);
  const auto current = corridor_samples(step_m);
  IcpConfig config;
  config.min_correspondences = 10;
  const IcpResult result = refine_icp(previous, current, Transform2d{0.2, 0.05, 0.01}, config);
  ASSERT_TRUE(result.ok) << result.failure;
  EXPECT_NEAR(result.T_previous_current.x_m, step_m, 0.01);
  EXPECT_NEAR(result.T_previous_current.y_m, 0.0, 0.01);
  EXPECT_NEAR(result.T_previous_current.yaw_rad, 0.0, 1e-3);
  EXPECT_LT(result.rms_m, 0.02);
}

TEST(Icp, FromSeedsKeepsTheSeedThatConverges) {
  // The first seed is 6 m off (no correspondence within 1 m: ICP fails), the second converges.
  const double step_m = 0.37;
  IcpConfig config;
  config.min_correspondences = 10;
  const IcpResult result =
      refine_icp_from_seeds(corridor_samples(0.0), corridor_samples(step_m),
                            {Transform2d{6.0, 3.0, 0.0}, Transform2d{0.2, 0.0, 0.0}}, config);
  ASSERT_TRUE(result.ok) << result.failure;
  EXPECT_NEAR(result.T_previous_current.x_m, step_m, 0.01);
  EXPECT_FALSE(
      refine_icp_from_seeds(corridor_samples(0.0), corridor_samples(step_m), {}, config).ok);
}

TEST(Icp, TooFewSamplesAreFlaggedAndKeepTheGuess) {
  const Transform2d guess{0.4, 0.0, 0.0};
  const IcpResult result = refine_icp({{1.0, 2.0}}, {{1.0, 2.0}}, guess, {});
  EXPECT_FALSE(result.ok);
  EXPECT_FALSE(result.failure.empty());
  EXPECT_EQ(result.T_previous_current.x_m, guess.x_m);
}

TEST(IcpPoints, KeepOnlyCellsWithVerticalStructureAndNoOwnVehicle) {
  // A laser's ring 0.5 m above the plane (a far ring under a slightly tilted plane estimate), a
  // pole 1-3 m high at (10, 0), and the same pole's points labelled as the own vehicle at (0, 2).
  sensor::Revolution revolution;
  std::vector<std::uint8_t> labels;
  const auto add = [&](double x, double y, double z, std::uint8_t label) {
    revolution.points.push_back({float(x), float(y), float(z), 10.0f});
    labels.push_back(label);
  };
  for (int k = 0; k < 720; ++k) {
    const double azimuth = 2.0 * M_PI * k / 720.0;
    add(25.0 * std::cos(azimuth), 25.0 * std::sin(azimuth), 0.5, kOtherLabel);
  }
  for (double z = 1.0; z <= 3.0; z += 0.1) {
    add(10.05, 0.05, z, kOtherLabel);
    add(0.05, 2.05, z, kOwnVehicleLabel);
  }
  const auto samples = icp_points(revolution, labels, Eigen::Isometry3d::Identity(), IcpConfig{});
  ASSERT_EQ(samples.size(), 1u);
  EXPECT_NEAR(samples[0].x(), 10.05, 1e-6);
  EXPECT_NEAR(samples[0].y(), 0.05, 1e-6);
}

TEST(Deskew, PointsOfAMovingSensorLandWhereTheReferencePoseSeesThem) {
  // Plane frame: the sensor 1.73 m above the ground, tilted 3 deg, moving 5 m/s forward while
  // turning 20 deg/s: T_plane_sensor(t) = M(t) * T_plane_sensor(0), M(t) = velocity * t.
  Eigen::Isometry3d T_plane_sensor = Eigen::Isometry3d::Identity();
  T_plane_sensor.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T_plane_sensor.translation() = Eigen::Vector3d(0.0, 0.0, 1.73);
  const Transform2d velocity{5.0, 0.3, 20.0 * M_PI / 180.0};
  const double start_s = 100.0;

  sensor::Revolution revolution;
  std::vector<Eigen::Vector3d> expected;  // in the sensor frame at start_s
  for (int k = 0; k < 360; ++k) {
    const double t = 0.1 * k / 360.0;
    const double azimuth = 2.0 * M_PI * k / 360.0;
    const Eigen::Vector3d world(12.0 * std::cos(azimuth), 12.0 * std::sin(azimuth), 0.5);
    const Transform2d M{velocity.x_m * t, velocity.y_m * t, velocity.yaw_rad * t};
    const Eigen::Isometry3d T_plane_sensor_t = M.to_isometry3d() * T_plane_sensor;
    const Eigen::Vector3d measured = T_plane_sensor_t.inverse() * world;
    sensor::Point point;
    point.x_m = float(measured.x());
    point.y_m = float(measured.y());
    point.z_m = float(measured.z());
    point.stamp_s = start_s + t;
    revolution.points.push_back(point);
    expected.push_back(T_plane_sensor.inverse() * world);
  }
  deskew(revolution, T_plane_sensor, velocity, start_s);
  double worst_m = 0.0;
  for (std::size_t k = 0; k < expected.size(); ++k) {
    const auto& p = revolution.points[k];
    worst_m = std::max(worst_m, (Eigen::Vector3d(p.x_m, p.y_m, p.z_m) - expected[k]).norm());
  }
  EXPECT_LT(worst_m, 1e-5);  // float coordinates
}

}  // namespace
}  // namespace zenea::mapping
