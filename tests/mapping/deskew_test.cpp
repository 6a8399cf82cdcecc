// Motion compensation point by point (mapping/deskew.hpp): the SE(3) exponential and
// logarithm, the points' times (stamped or from the azimuth), and deskewed revolutions whose
// points land on the scene's surfaces as seen from the revolution's middle.

#include "mapping/deskew.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/mapping/mapping_test_support.hpp"
#include "tests/mapping/synthetic_revolution.hpp"

namespace zenea::mapping {
namespace {

using test::kDeg;

TEST(Se3, ExponentialAndLogarithmAreInverse) {
  Eigen::Matrix<double, 6, 1> twist;
  twist << 1.2, -0.4, 0.3, 0.2, -0.1, 0.9;
  const Eigen::Isometry3d T = se3_exp(twist);
  EXPECT_TRUE(se3_log(T).isApprox(twist, 1e-12));
  // A pure rotation about z by 90 deg with a forward velocity drives a quarter circle.
  twist << 1.0, 0.0, 0.0, 0.0, 0.0, std::numbers::pi / 2;
  const Eigen::Vector3d end = se3_exp(twist).translation();
  EXPECT_NEAR(end.x(), 2.0 / std::numbers::pi, 1e-12);
  EXPECT_NEAR(end.y(), 2.0 / std::numbers::pi, 1e-12);
}

TEST(SensorVelocity, BetweenTwoPosesReproducesTheSecond) {
  const Eigen::Isometry3d a = test::sensor_pose_over_ground({0.02, -0.01, 1.0}, 1.7, 3.0, 1.0, 0.4);
  const Eigen::Isometry3d b = test::sensor_pose_over_ground({0.0, 0.03, 1.0}, 1.8, 3.9, 1.3, 0.47);
  const SensorVelocity v = SensorVelocity::between(a, b, 0.1);
  EXPECT_TRUE((a * v.motion_over(0.1)).isApprox(b, 1e-12));
  // Half the time, half the twist: twice the half-way motion is the whole.
  const Eigen::Isometry3d half = v.motion_over(0.05);
  EXPECT_TRUE((a * half * half).isApprox(b, 1e-12));
}

TEST(PointTimes, FromTheStampsOrFromTheAzimuth) {
  sensor::Revolution stamped;
  stamped.start_stamp_s = 10.0;
  stamped.end_stamp_s = 10.1;
  stamped.points.resize(2);
  stamped.points[0].stamp_s = 10.0;
  stamped.points[1].stamp_s = 10.08;
  EXPECT_TRUE(has_point_times(stamped));
  const auto offsets = point_time_offsets(stamped, 10.05, 0.1);
  EXPECT_NEAR(offsets[0], -0.05, 1e-6);
  EXPECT_NEAR(offsets[1], 0.03, 1e-6);

  // Without stamps (KITTI): facing backwards left is the start, forward the middle, right
  // three quarters through (the head turns clockwise).
  sensor::Revolution kitti;
  for (const auto& [x, y] : std::vector<std::pair<float, float>>{
           {-10.0f, 1e-4f}, {0.0f, 10.0f}, {10.0f, 0.0f}, {0.0f, -10.0f}}) {
    sensor::Point p;
    p.x_m = x;
    p.y_m = y;
    kitti.points.push_back(p);
  }
  EXPECT_FALSE(has_point_times(kitti));
  const auto from_azimuth = point_time_offsets(kitti, 123.0, 0.1);
  EXPECT_NEAR(from_azimuth[0], -0.05, 1e-6);
  EXPECT_NEAR(from_azimuth[1], -0.025, 1e-6);
  EXPECT_NEAR(from_azimuth[2], 0.0, 1e-6);
  EXPECT_NEAR(from_azimuth[3], 0.025, 1e-6);
}

/// The largest distance of the revolution's points, placed with T_world_sensor, to the
/// synthetic plaza's surfaces (ground z = 0 and the boxes), over points with range in [5, 40].
double largest_surface_distance(const sensor::Revolution& revolution,
                                const Eigen::Isometry3d& T_world_sensor,
                                const test::SyntheticScene& scene) {
  double largest = 0.0;
  for (const auto& point : revolution.points) {
    const Eigen::Vector3d p_sensor(point.x_m, point.y_m, point.z_m);
    if (p_sensor.norm() < 5.0 || p_sensor.norm() > 40.0) continue;
    const Eigen::Vector3d p = T_world_sensor * p_sensor;
    double d = std::abs(p.z());
    for (const auto& box : scene.boxes) {
      const Eigen::Vector3d outside =
          (box.min_m - p).cwiseMax(p - box.max_m).cwiseMax(Eigen::Vector3d::Zero());
      const Eigen::Vector3d inside = (p - box.min_m).cwiseMin(box.max_m - p);
      d = std::min(d, outside.isZero() ? inside.minCoeff() : outside.norm());
    }
    for (const auto& pole : scene.poles) {
      const double radial = std::abs((p.head<2>() - pole.center_m).norm() - pole.radius_m);
      if (p.z() <= pole.height_m) d = std::min(d, radial);
    }
    largest = std::max(largest, d);
  }
  return largest;
}

class DeskewOfAMovingRevolution : public ::testing::TestWithParam<bool> {};

TEST_P(DeskewOfAMovingRevolution, PutsEveryPointOnTheSurfaceSeenFromTheMiddle) {
  const bool stamped = GetParam();
  const auto scene = test::plaza_scene();
  test::SyntheticSensor sensor;
  sensor.T_world_sensor = test::sensor_pose_over_ground({0.0, 0.0, 1.0}, 1.73, 0.5, -1.0, 0.2);
  sensor.noise_m = 0.0;
  sensor.azimuth_step_deg = 0.4;
  sensor.period_s = 0.1;
  sensor.start_stamp_s = 1000.0;
  sensor.linear_mps = {8.0, 0.5, 0.1};        // 8 m/s forward
  sensor.angular_radps = {0.02, -0.03, 0.6};  // turning left at 34 deg/s
  sensor::Revolution revolution = test::make_revolution(scene, sensor);
  const double middle_s = 0.5 * (revolution.start_stamp_s + revolution.end_stamp_s);
  if (!stamped) revolution.start_stamp_s = revolution.end_stamp_s = 0.0;  // KITTI-like

  // Undeskewed, the points are up to ~0.4 m (8 m/s over half a turn) off the surfaces.
  EXPECT_GT(largest_surface_distance(revolution, sensor.T_world_sensor, scene), 0.2);
  deskew(revolution, {sensor.linear_mps, sensor.angular_radps}, stamped ? middle_s : 0.0, 0.1);
  // Exact for stamps; from the azimuth each firing's time is off by up to a firing step.
  EXPECT_LT(largest_surface_distance(revolution, sensor.T_world_sensor, scene),
            stamped ? 1e-4 : 0.02);
}

INSTANTIATE_TEST_SUITE_P(StampedOrNot, DeskewOfAMovingRevolution, ::testing::Bool(),
                         [](const auto& test_info) {
                           return test_info.param ? "Stamped" : "FromAzimuth";
                         });

TEST(Deskew, AtRestChangesNothing) {
  test::SyntheticSensor sensor;
  sensor.period_s = 0.1;
  sensor::Revolution revolution = test::make_revolution(test::plaza_scene(), sensor);
  const auto before = revolution.points;
  deskew(revolution, SensorVelocity{}, 0.05, 0.1);
  for (std::size_t i = 0; i < before.size(); ++i)
    ASSERT_EQ(revolution.points[i].x_m, before[i].x_m);
}

}  // namespace
}  // namespace zenea::mapping
