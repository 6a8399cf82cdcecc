#include "sensor_model/trajectory.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::sensor {
namespace {

StampedPose pose_at(double stamp_s, double x_m, double yaw_rad) {
  StampedPose pose;
  pose.stamp_s = stamp_s;
  pose.T_world_sensor =
      Eigen::Translation3d(x_m, 0, 0) * Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ());
  return pose;
}

TEST(Trajectory, InterpolatesTranslationLinearlyAndRotationBySlerp) {
  const Trajectory trajectory({pose_at(0.0, 0.0, 0.0), pose_at(1.0, 2.0, 1.0)});
  const Eigen::Isometry3d T = trajectory.interpolate(0.25);
  EXPECT_NEAR(T.translation().x(), 0.5, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(T.rotation()).angle(), 0.25, 1e-12);
  EXPECT_NEAR(trajectory.interpolate(-1.0).translation().x(), 0.0, 1e-12);
  EXPECT_NEAR(trajectory.interpolate(5.0).translation().x(), 2.0, 1e-12);
}

TEST(Trajectory, RejectsStampsThatDoNotIncrease) {
  Trajectory trajectory({pose_at(1.0, 0.0, 0.0)});
  EXPECT_THROW(trajectory.append(pose_at(1.0, 1.0, 0.0)), ConfigError);
}

TEST(Trajectory, KittiAndTumFilesRoundTrip) {
  const auto dir = test::scratch_dir();
  const Trajectory trajectory({pose_at(0.5, 1.0, 0.3), pose_at(0.6, 1.5, -0.2)});
  write_kitti_poses(trajectory, dir / "poses.txt");
  write_tum_poses(trajectory, dir / "poses.tum");
  const auto kitti = read_kitti_poses(dir / "poses.txt", {0.5, 0.6});
  const auto tum = read_tum_poses(dir / "poses.tum");
  ASSERT_EQ(kitti.size(), 2u);
  ASSERT_EQ(tum.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_TRUE(
        kitti.poses()[i].T_world_sensor.isApprox(trajectory.poses()[i].T_world_sensor, 1e-9));
    EXPECT_TRUE(tum.poses()[i].T_world_sensor.isApprox(trajectory.poses()[i].T_world_sensor, 1e-9));
    EXPECT_DOUBLE_EQ(tum.poses()[i].stamp_s, trajectory.poses()[i].stamp_s);
  }
}

TEST(VehicleTrajectory, GivesTheMountedSensorsTrajectoryAndRoundTripsThroughTum) {
  VehicleTrajectory vehicle;
  vehicle.append({0.0, Eigen::Isometry3d(Eigen::Translation3d(1.0, 0.0, 0.0))});
  vehicle.append({1.0, Eigen::Translation3d(3.0, 0.0, 0.0) *
                           Eigen::AngleAxisd(0.5 * M_PI, Eigen::Vector3d::UnitZ())});
  EXPECT_THROW(vehicle.append({1.0, Eigen::Isometry3d::Identity()}), ConfigError);
  EXPECT_NEAR(vehicle.interpolate(0.5).translation().x(), 2.0, 1e-12);

  // A head 1 m ahead of the rear axle and 1.7 m up: at the second pose (turned 90 deg left)
  // it is 1 m to the left of the vehicle's origin in the world.
  const Eigen::Isometry3d T_vehicle_sensor(Eigen::Translation3d(1.0, 0.0, 1.7));
  const Trajectory sensor = vehicle.sensor_trajectory(T_vehicle_sensor);
  ASSERT_EQ(sensor.size(), 2u);
  EXPECT_DOUBLE_EQ(sensor.poses()[1].stamp_s, 1.0);
  EXPECT_TRUE(sensor.poses()[1].T_world_sensor.translation().isApprox(
      Eigen::Vector3d(3.0, 1.0, 1.7), 1e-12));

  const auto path = test::scratch_dir() / "vehicle.tum";
  write_tum_poses(vehicle, path);
  const VehicleTrajectory read = read_tum_vehicle_poses(path);
  ASSERT_EQ(read.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_TRUE(read.poses()[i].T_world_vehicle.isApprox(vehicle.poses()[i].T_world_vehicle, 1e-9));
  }
}

TEST(Trajectory, ReadsTheRealKittiGroundTruth) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_odometry_poses");
  const auto trajectory =
      read_kitti_poses(test::shared_data("kitti_odometry_poses/KITTI_00_gt_poses.txt"));
  EXPECT_EQ(trajectory.size(), 4541u);
  EXPECT_NEAR(trajectory.poses()[1].T_world_sensor.translation().z(), 0.8587, 1e-3);
}

TEST(Trajectory, MalformedFileNamesFileAndLine) {
  const auto dir = test::scratch_dir();
  std::ofstream(dir / "bad.txt") << "1 0 0 0 0 1 0 0 0 0 1 0\n1 2 three\n";
  try {
    read_kitti_poses(dir / "bad.txt");
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.txt:2: expected 12 numbers"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace zenea::sensor
