#include "sim/mount.hpp"

#include <gtest/gtest.h>

#include "sensor_model/errors.hpp"
#include "tests/sim/analytic_scenes.hpp"

namespace zenea::sim {
namespace {

using test::flat_ground;

TEST(Mount, LevelMountPutsTheSensorAtItsHeight) {
  MountConfig mount;
  const auto T = mount_transform(mount);
  EXPECT_NEAR(T.translation().z(), mount.height_m, 1e-12);
  EXPECT_TRUE(T.linear().isApprox(Eigen::Matrix3d::Identity()));
}

TEST(Mount, TiltPutsTheUpAxisAtTheRequestedAngleAndAzimuth) {
  MountConfig mount;
  mount.tilt_deg = 18.82;
  mount.tilt_azimuth_deg = 130.7;
  mount.yaw_deg = 25.0;  // yaw about the vehicle's up axis leaves the normal in place
  const Eigen::Vector3d up_sensor =
      mount_transform(mount).linear().transpose() * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(std::acos(up_sensor.z()) * 180 / M_PI, 18.82, 1e-9);
  EXPECT_NEAR(std::atan2(-up_sensor.y(), up_sensor.x()) * 180 / M_PI, 130.7, 1e-9);
}

// The paper's configuration measured in the simulated geometry: the car drives, brakes, stops
// and settles on its suspension; from the sensor pose of the stop, a ray down to the scene's
// ground gives h and phi_0.
TEST(Mount, PaperConfigurationHoldsInTheSimulatedGeometry) {
  const auto scene = flat_ground(200);
  DrivePath path;
  path.points_m = {{0, 0}, {30, 0}};
  path.speeds_mps = {3.0, 3.0};
  path.stops_at_m = {10.0};
  path.dwell_s = 0.2;
  const auto result = drive(scenes::drivable_triangles(scene), path, {}, {}, {});
  ASSERT_EQ(result.stops.size(), 1u);
  MountConfig mount;
  mount.height_m = 1.745;
  mount.tilt_deg = 18.82;
  mount.tilt_azimuth_deg = 130.7;
  const auto stop = result.stops.front();
  const auto T_world_sensor =
      result.vehicle.interpolate((stop.start_s + stop.end_s) / 2) * mount_transform(mount);
  const EmbreeScene embree(scene);
  const auto plane = plane_under_sensor(embree, T_world_sensor);
  ASSERT_TRUE(plane.has_value());
  EXPECT_NEAR(plane->height_m, 1.745, 0.002);
  EXPECT_NEAR(plane->normal_angle_deg, 18.82, 0.02);
  EXPECT_NEAR(plane->normal_azimuth_deg, 130.7, 0.1);
}

TEST(Mount, BodyMeshIsAClosedBoxOfTheChassis) {
  const VehicleConfig vehicle;
  const auto body = vehicle_body_scene(vehicle);
  ASSERT_EQ(body.meshes.size(), 1u);
  EXPECT_EQ(body.meshes[0].triangles.size(), 12u);
  EXPECT_EQ(body.objects[0].semantic, scenes::SemanticClass::kVehicle);
}

TEST(Mount, RejectsOutOfRangeTilt) {
  MountConfig mount;
  mount.tilt_deg = 75;
  EXPECT_THROW(mount.validate(), ConfigError);
}

}  // namespace
}  // namespace zenea::sim
