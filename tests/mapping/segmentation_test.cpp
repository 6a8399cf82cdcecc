#include "mapping/segmentation.hpp"

#include <gtest/gtest.h>

#include "sensor_model/errors.hpp"
#include "tests/mapping/mapping_test_support.hpp"
#include "tests/mapping/synthetic_revolution.hpp"

namespace zenea::mapping {
namespace {

using test::kDeg;

TEST(Segmentation, LabelsTheGroundAndOnlyTheGroundOnASyntheticPlaza) {
  test::SyntheticSensor sensor;
  const Eigen::Vector3d n = normal_from_spherical(130.7 * kDeg, 18.82 * kDeg);
  sensor.T_world_sensor = test::sensor_pose_over_ground(n, 1.745);
  test::SyntheticScene scene = test::plaza_scene();
  scene.ground_intensity = 1.0f;  // a tag: no obstacle has this intensity
  const sensor::Revolution revolution = test::make_revolution(scene, sensor);
  GroundPlane plane;  // the true plane
  plane.valid = true;
  plane.normal_sensor = n;
  plane.height_m = 1.745;
  SegmentationConfig config;
  const std::vector<std::uint8_t> labels = segment_ground(revolution, plane, config);
  ASSERT_EQ(labels.size(), revolution.points.size());
  std::size_t ground = 0, obstacles = 0, obstacles_on_ground = 0;
  for (std::size_t k = 0; k < labels.size(); ++k) {
    const sensor::Point& p = revolution.points[k];
    const double height_m = (sensor.T_world_sensor * Eigen::Vector3d(p.x_m, p.y_m, p.z_m)).z();
    if (p.intensity == 1.0f) {
      // Range noise +-5 cm moves a ground return at most 5 cm off the plane (< 20 cm).
      EXPECT_EQ(labels[k], kGroundLabel) << "ground point " << k << " at " << height_m;
      ++ground;
      continue;
    }
    ++obstacles;
    if (labels[k] == kGroundLabel) {
      // An obstacle return is ground only at an obstacle's foot, within the threshold.
      EXPECT_LE(height_m, config.ground_threshold_m + 0.05) << "obstacle point " << k;
      ++obstacles_on_ground;
    }
  }
  EXPECT_GT(ground, 50000u);
  EXPECT_GT(obstacles, 10000u);
  EXPECT_GT(obstacles_on_ground, 0u);  // the boxes' and walls' feet: a distance test can't tell
}

TEST(Segmentation, ThresholdIsOnTheSignedDistance) {
  sensor::Revolution revolution;
  for (const float z : {-2.25f, -2.1f, -2.0f, -1.9f, -1.75f, 0.0f}) {
    sensor::Point p;
    p.x_m = 5.0f;
    p.z_m = z;
    revolution.points.push_back(p);
  }
  GroundPlane plane;  // z = -2 in the sensor frame
  plane.valid = true;
  plane.height_m = 2.0;
  const std::vector<std::uint8_t> labels = segment_ground(revolution, plane, {});
  const std::vector<std::uint8_t> expected = {kOtherLabel,  kGroundLabel, kGroundLabel,
                                              kGroundLabel, kOtherLabel,  kOtherLabel};
  EXPECT_EQ(labels, expected);
}

TEST(Segmentation, InvalidPlaneLabelsEverythingOther) {
  sensor::Revolution revolution;
  revolution.points.resize(10);
  for (auto& p : revolution.points) p.x_m = 5.0f;  // beyond the own vehicle
  GroundPlane plane;
  plane.valid = false;
  EXPECT_EQ(segment_ground(revolution, plane, {}), std::vector<std::uint8_t>(10, kOtherLabel));
}

TEST(Segmentation, ReturnsOffThePlaneNearTheSensorAreTheOwnVehicle) {
  // A roof 0.28 m below the head, points 1.4-2.9 m away; the ground 2 m below at 2.5 m (a tilted
  // head sees it that near); a pole at 3.5 m.
  sensor::Revolution revolution;
  const auto add = [&](float x, float z) { revolution.points.push_back({x, 0.0f, z, 10.0f}); };
  add(1.4f, -0.28f);
  add(2.9f, -0.28f);
  add(1.5f, -2.0f);
  add(3.5f, -0.28f);
  GroundPlane plane;  // z = -2 in the sensor frame
  plane.valid = true;
  plane.height_m = 2.0;
  SegmentationConfig config;
  const std::vector<std::uint8_t> expected = {kOwnVehicleLabel, kOwnVehicleLabel, kGroundLabel,
                                              kOtherLabel};
  EXPECT_EQ(segment_ground(revolution, plane, config), expected);
  config.own_vehicle_range_m = 0.0;  // a head that sees no vehicle
  EXPECT_EQ(segment_ground(revolution, plane, config),
            (std::vector<std::uint8_t>{kOtherLabel, kOtherLabel, kGroundLabel, kOtherLabel}));
}

TEST(Segmentation, ConfigValidation) {
  SegmentationConfig config;
  config.ground_threshold_m = 0.0;
  EXPECT_THROW(segment_ground({}, GroundPlane{}, config), ConfigError);
  config = {};
  config.own_vehicle_range_m = -1.0;
  EXPECT_THROW(segment_ground({}, GroundPlane{}, config), ConfigError);
}

}  // namespace
}  // namespace zenea::mapping
