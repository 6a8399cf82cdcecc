#include "mapping/ground_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "mapping/kitti_scan.hpp"
#include "mapping/paper_plane.hpp"
#include "mapping/segmentation.hpp"
#include "sensor_model/errors.hpp"
#include "tests/mapping/mapping_test_support.hpp"
#include "tests/mapping/synthetic_revolution.hpp"

namespace zenea::mapping {
namespace {

using test::kDeg;

using test::angle_between;
using test::kPaperHeight;
using test::kPaperPhi;
using test::kPaperTheta;

// A street like the plaza's: a road 7 m wide, raised pavements (+0.15 m) 3.5 m wide either side,
// then grass (+0.20 m), a kerb top (+0.25 m) along each pavement, parked cars and walls. The
// road holds a minority of the ground returns.
test::SyntheticScene street_with_levels() {
  test::SyntheticScene scene;
  scene.boxes = {
      {{-80.0, 3.5, -1.0}, {80.0, 7.0, 0.15}, 60.0f},     // left pavement
      {{-80.0, -7.0, -1.0}, {80.0, -3.5, 0.15}, 60.0f},   // right pavement
      {{-80.0, 3.5, -1.0}, {80.0, 3.7, 0.25}, 80.0f},     // left kerb top
      {{-80.0, -3.7, -1.0}, {80.0, -3.5, 0.25}, 80.0f},   // right kerb top
      {{-80.0, 7.0, -1.0}, {80.0, 40.0, 0.20}, 30.0f},    // grass on the left
      {{-80.0, -40.0, -1.0}, {80.0, -7.0, 0.20}, 30.0f},  // and on the right
      {{6.0, -3.2, 0.0}, {10.5, -1.4, 1.5}, 180.0f},      // a parked car ahead right
      {{-12.0, 1.5, 0.0}, {-7.5, 3.3, 1.6}, 150.0f},      // one behind left
      {{-60.0, 20.0, 0.20}, {60.0, 21.0, 6.0}, 100.0f},   // building walls
      {{-60.0, -21.0, 0.20}, {60.0, -20.0, 6.0}, 100.0f},
  };
  return scene;
}

sensor::Revolution revolution_over(const test::SyntheticScene& scene, const Eigen::Isometry3d& T,
                                   unsigned seed = 7) {
  test::SyntheticSensor sensor;
  sensor.T_world_sensor = T;
  sensor.noise_m = 0.03;  // uniform: sd 1.7 cm, the simulator's range noise
  sensor.seed = seed;
  return test::make_revolution(scene, sensor);
}

struct PlaneError {
  double normal_deg, height_m;
};

PlaneError error_against(const GroundPlane& plane, const Eigen::Vector3d& normal_sensor,
                         double height_m) {
  return {angle_between(plane.normal_sensor, normal_sensor) / kDeg, plane.height_m - height_m};
}

TEST(GroundModel, StandsOnTheRoadBetweenRaisedPavementsAndGrass) {
  for (const double tilt_deg : {0.0, 1.5, 18.82}) {
    const Eigen::Vector3d n_true = normal_from_spherical(kPaperTheta, tilt_deg * kDeg);
    const sensor::Revolution revolution =
        revolution_over(street_with_levels(), test::sensor_pose_over_ground(n_true, kPaperHeight));
    const GroundModel model = estimate_ground_model(revolution, {});
    ASSERT_TRUE(model.valid) << model.failure;
    EXPECT_FALSE(model.from_prior);
    const PlaneError error = error_against(model.under_vehicle, n_true, kPaperHeight);
    // Thousands of road returns within 12 m, sd 1.7 cm along the beam (under 0.7 cm vertically
    // at these grazing angles): the plane to a few hundredths of a degree and a millimetre; the
    // pavement 15 cm up must not pull it (the paper's profile fit is 2 cm high here).
    EXPECT_LT(error.normal_deg, 0.05) << "tilt " << tilt_deg;
    EXPECT_LT(std::abs(error.height_m), 0.005) << "tilt " << tilt_deg;
    std::cout << "ground model, tilt " << tilt_deg << " deg: normal error " << error.normal_deg
              << " deg, height error " << 1e3 * error.height_m << " mm, support "
              << model.under_vehicle.support << "\n";

    // Seeded by the previous revolution's plane (a few centimetres and a few tenths of a degree
    // off, as after a bump), it converges on the same road.
    GroundPlane prior = model.under_vehicle;
    prior.normal_sensor =
        (Eigen::AngleAxisd(0.4 * kDeg, Eigen::Vector3d::UnitY()) * prior.normal_sensor)
            .normalized();
    prior.height_m += 0.04;
    const GroundModel seeded = estimate_ground_model(revolution, {}, {}, &prior);
    ASSERT_TRUE(seeded.valid) << seeded.failure;
    EXPECT_TRUE(seeded.from_prior);
    const PlaneError seeded_error = error_against(seeded.under_vehicle, n_true, kPaperHeight);
    EXPECT_LT(seeded_error.normal_deg, 0.05) << "tilt " << tilt_deg;
    EXPECT_LT(std::abs(seeded_error.height_m), 0.005) << "tilt " << tilt_deg;
  }
}

// The regions follow the levels: pavements, kerb tops and grass are ground, the cars and walls
// are not.
TEST(GroundModel, SegmentsEveryLevelAsGroundAndObstaclesAsNot) {
  const test::SyntheticScene scene = street_with_levels();
  const Eigen::Isometry3d T = test::sensor_pose_over_ground(Eigen::Vector3d::UnitZ(), 1.73);
  const sensor::Revolution revolution = revolution_over(scene, T);
  const GroundModel model = estimate_ground_model(revolution, {});
  ASSERT_TRUE(model.valid) << model.failure;
  const SegmentationConfig config;
  const auto labels = segment_ground(revolution, model, config);
  const auto one_plane = segment_ground(revolution, model.under_vehicle, config);
  int ground_missed = 0, plane_missed = 0, ground = 0, obstacle_as_ground = 0, obstacles = 0;
  for (std::size_t k = 0; k < labels.size(); ++k) {
    const sensor::Point& p = revolution.points[k];
    const Eigen::Vector3d w = T * Eigen::Vector3d(p.x_m, p.y_m, p.z_m);
    const double range = std::hypot(p.x_m, p.y_m);
    if (range < 4.0 || range > 45.0) continue;  // the regions' span
    const bool on_a_level = w.z() < 0.30;       // road, pavement, kerb top, grass (+ noise)
    const bool high = w.z() > 0.50;             // cars, walls
    if (on_a_level) {
      ++ground;
      ground_missed += labels[k] != kGroundLabel;
      plane_missed += one_plane[k] != kGroundLabel;
    } else if (high) {
      ++obstacles;
      obstacle_as_ground += labels[k] == kGroundLabel;
    }
  }
  std::cout << "ground returns labelled other: " << ground_missed << " (one plane: " << plane_missed
            << ") of " << ground << ", obstacle returns labelled ground: " << obstacle_as_ground
            << " of " << obstacles << "\n";
  // One plane (the road's) misses the grass (+0.20) and the kerb tops (+0.25) at the default
  // 0.2 m threshold; the regions on them have their own planes. Regions straddling a kerb
  // still miss a little; a wall's foot region may sit a little high (measured: 1.7 % / 15.6 %
  // missed, 10 of 27,718 obstacle returns).
  EXPECT_LT(ground_missed, 0.03 * ground);
  EXPECT_LT(5 * ground_missed, plane_missed);
  EXPECT_LT(obstacle_as_ground, 0.001 * obstacles);
}

// A hill road: the car on a 12 deg slope that steepens to 20 deg ahead and levels off behind.
// The plane under the vehicle is the slope's tangent there; the regions follow the hill, so the
// slope ahead is ground, not an obstacle, which one plane cannot do.
TEST(GroundModel, FollowsAHillRegionByRegion) {
  const auto terrain = [](double x, double y) {
    // Slope 12 deg at x = 0, curving: dz/dx = tan(12 deg) + x / 100 (20 deg at x = 15 m,
    // level 21 m behind).
    (void)y;
    return std::tan(12.0 * kDeg) * x + 0.005 * x * x;
  };
  test::SyntheticScene scene;
  scene.terrain = terrain;
  // The car stands on the slope: its normal at the origin, the sensor 1.73 m along it.
  const Eigen::Vector3d n_world = Eigen::Vector3d(-std::tan(12.0 * kDeg), 0.0, 1.0).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), n_world).matrix();
  T.translation() = 1.73 * n_world;
  const sensor::Revolution revolution = revolution_over(scene, T);
  const GroundModel model = estimate_ground_model(revolution, {});
  ASSERT_TRUE(model.valid) << model.failure;
  const PlaneError error = error_against(model.under_vehicle, Eigen::Vector3d::UnitZ(), 1.73);
  std::cout << "hill: normal error " << error.normal_deg << " deg, height error "
            << 1e3 * error.height_m << " mm\n";
  // The curvature (1/100 m) bends a plane fitted on the returns around the car below the car's
  // foot (by ~5 cm: its band keeps the nearer ones): the curved surface's tangent at the foot
  // is the plane the car stands on.
  EXPECT_LT(error.normal_deg, 0.05);
  EXPECT_LT(std::abs(error.height_m), 0.005);
  GroundModelConfig flat;
  flat.curved_vehicle_ground = false;
  const PlaneError flat_error = error_against(estimate_ground_model(revolution, flat).under_vehicle,
                                              Eigen::Vector3d::UnitZ(), 1.73);
  std::cout << "hill, a plane through the near returns: normal error " << flat_error.normal_deg
            << " deg, height error " << 1e3 * flat_error.height_m << " mm\n";
  EXPECT_GT(std::abs(flat_error.height_m), 0.02);

  SegmentationConfig config;
  const auto regional = segment_ground(revolution, model, config);
  const auto one_plane = segment_ground(revolution, model.under_vehicle, config);
  int ground = 0, regional_missed = 0, plane_missed = 0;
  for (std::size_t k = 0; k < regional.size(); ++k) {
    const sensor::Point& p = revolution.points[k];
    const Eigen::Vector3d w = T * Eigen::Vector3d(p.x_m, p.y_m, p.z_m);
    if (std::hypot(p.x_m, p.y_m) > 45.0) continue;
    if (std::abs(w.z() - terrain(w.x(), w.y())) > 0.05) continue;  // not ground
    ++ground;
    regional_missed += regional[k] != kGroundLabel;
    plane_missed += one_plane[k] != kGroundLabel;
  }
  std::cout << "hill: ground labelled other, regional " << regional_missed << ", one plane "
            << plane_missed << " of " << ground << "\n";
  EXPECT_LT(regional_missed, 0.03 * ground);
  EXPECT_GT(plane_missed, 5 * regional_missed);
}

// A bridge deck 5 m above the road: driving under it, the ground is the road below (the deck's
// underside is above the head); driving on it, the road 5 m below beyond its edge is not the
// ground the car is on.
TEST(GroundModel, UnderAndOnABridgeDeckTheGroundIsTheLevelTheCarIsOn) {
  test::SyntheticScene scene;
  scene.boxes = {{{-8.0, -60.0, 4.5}, {8.0, 60.0, 5.0}, 90.0f}};  // a deck across the road
  // Under it.
  const Eigen::Isometry3d under = test::sensor_pose_over_ground(Eigen::Vector3d::UnitZ(), 1.73);
  const GroundModel below = estimate_ground_model(revolution_over(scene, under), {});
  ASSERT_TRUE(below.valid) << below.failure;
  EXPECT_LT(std::abs(below.under_vehicle.height_m - 1.73), 0.005);
  // On it (driving along it, y): the deck is 16 m wide, the road beyond its edges 5 m down.
  Eigen::Isometry3d on = Eigen::Isometry3d::Identity();
  on.linear() = Eigen::AngleAxisd(0.5 * std::numbers::pi, Eigen::Vector3d::UnitZ()).matrix();
  on.translation() = Eigen::Vector3d(0.0, 0.0, 5.0 + 1.73);
  const sensor::Revolution on_deck = revolution_over(scene, on);
  const GroundModel top = estimate_ground_model(on_deck, {});
  ASSERT_TRUE(top.valid) << top.failure;
  EXPECT_LT(std::abs(top.under_vehicle.height_m - 1.73), 0.005);
  EXPECT_LT(angle_between(top.under_vehicle.normal_sensor, Eigen::Vector3d::UnitZ()), 0.05 * kDeg);
  // No region beyond the deck's edge drops to the road below.
  for (const RegionPlane& region : top.regions)
    EXPECT_GT(region.offset_m, -1.0) << "a region on the road below the deck";
}

TEST(GroundModel, KittiScansStandAtTheSensorHeight) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  for (const sensor::Revolution& scan : test::kitti_scans()) {
    const GroundModel model = estimate_ground_model(scan, {});
    ASSERT_TRUE(model.valid) << model.failure;
    std::cout << "KITTI ground model h " << model.under_vehicle.height_m << " m, phi "
              << model.under_vehicle.phi_rad / kDeg << " deg, support "
              << model.under_vehicle.support << "\n";
    EXPECT_NEAR(model.under_vehicle.height_m, 1.73, 0.05);  // KITTI's setup: 1.73 m
    EXPECT_LT(model.under_vehicle.phi_rad, 5.0 * kDeg);
  }
}

TEST(GroundModel, NoGroundGivesAReasonNotNaN) {
  const GroundModel empty = estimate_ground_model(sensor::Revolution{}, {});
  EXPECT_FALSE(empty.valid);
  EXPECT_FALSE(empty.failure.empty());
  EXPECT_TRUE(empty.under_vehicle.normal_sensor.allFinite());
  test::SyntheticScene walls;
  walls.ground = false;
  walls.boxes = {{{10.0, -30.0, -5.0}, {11.0, 30.0, 5.0}, 100.0f}};
  const GroundModel no_floor =
      estimate_ground_model(revolution_over(walls, Eigen::Isometry3d::Identity()), {});
  EXPECT_FALSE(no_floor.valid);
  EXPECT_FALSE(no_floor.failure.empty());
}

TEST(GroundModelConfig, ValidateNamesTheField) {
  GroundModelConfig config;
  config.ring_sectors.pop_back();
  try {
    config.validate();
    FAIL() << "no ConfigError";
  } catch (const ConfigError& error) {
    EXPECT_NE(std::string(error.what()).find("ring_sectors"), std::string::npos) << error.what();
  }
  config = {};
  config.min_band_m = 1.0;  // above prior_band_m
  EXPECT_THROW(config.validate(), ConfigError);
  EXPECT_NO_THROW(GroundModelConfig{}.validate());
}

}  // namespace
}  // namespace zenea::mapping
