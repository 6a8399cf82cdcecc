#include "mapping/ground_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>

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

// The returns the car's own body hides (a box about the sensor), removed.
sensor::Revolution without_returns_near_the_car(sensor::Revolution revolution, double half_length_m,
                                                double half_width_m) {
  std::erase_if(revolution.points, [&](const sensor::Point& p) {
    return std::abs(p.x_m) < half_length_m && std::abs(p.y_m) < half_width_m;
  });
  return revolution;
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
  // The wheels at the sensor's foot: the plane the car stands on is the surface's tangent there.
  GroundModelConfig at_the_foot;
  at_the_foot.wheels = {0.0, 0.0, 0.0, 0.0};
  const GroundModel model = estimate_ground_model(revolution, at_the_foot);
  ASSERT_TRUE(model.valid) << model.failure;
  const PlaneError error = error_against(model.under_vehicle, Eigen::Vector3d::UnitZ(), 1.73);
  std::cout << "hill: normal error " << error.normal_deg << " deg, height error "
            << 1e3 * error.height_m << " mm\n";
  // The curvature (1/100 m) bends a plane fitted on the returns around the car below the car's
  // foot (by ~5 cm: its band keeps the nearer ones): the curved surface's tangent at the foot
  // is the plane the car stands on.
  EXPECT_LT(error.normal_deg, 0.05);
  EXPECT_LT(std::abs(error.height_m), 0.005);
  GroundModelConfig flat = at_the_foot;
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

// A ramp one lane wide (3.2 m) with the road 5 m below it, the car's body hiding the ramp within
// 9 m ahead and behind: the returns of the ramp are two strips 0.9 m RMS across (the simulated
// interchange's ramp down from its deck, where a fit that wanted 1 m lost the plane and the
// bootstrap then took a slope beside the ramp, 12 deg off, for 70 revolutions).
TEST(GroundModel, ANarrowRampSeenOnlyAheadAndBehindKeepsItsPlane) {
  test::SyntheticScene scene;
  scene.boxes = {{{-60.0, -1.6, 4.5}, {60.0, 1.6, 5.0}, 90.0f}};
  Eigen::Isometry3d on = Eigen::Isometry3d::Identity();
  on.translation() = Eigen::Vector3d(0.0, 0.0, 5.0 + 1.73);
  const sensor::Revolution revolution =
      without_returns_near_the_car(revolution_over(scene, on), 9.0, 2.0);
  GroundPlane prior = plane_from_normal(
      Eigen::AngleAxisd(0.3 * kDeg, Eigen::Vector3d::UnitX()) * Eigen::Vector3d::UnitZ(), 1.76);
  const GroundModel model = estimate_ground_model(revolution, {}, {}, &prior);
  ASSERT_TRUE(model.valid) << model.failure;
  EXPECT_TRUE(model.from_prior);
  const PlaneError error = error_against(model.under_vehicle, Eigen::Vector3d::UnitZ(), 1.73);
  EXPECT_LT(error.normal_deg, 0.05);
  EXPECT_LT(std::abs(error.height_m), 0.005);
}

// A crest across the road (radius 60 m, the hills' sharpest 64 m) with the terrain beside the
// road falling away (a 3 deg bank beyond 3.5 m), and the car's own body hiding the road within 9 m
// ahead and behind it, as on the simulated hills: the returns around the car are the banks and the
// road beyond 9 m. The ground memory remembers the road the car drove towards and gives the plane
// under its wheels.
TEST(GroundMemory, GivesThePlaneUnderTheWheelsOnACrest) {
  constexpr double kCrestRadiusM = 60.0;
  const auto road = [](double x) { return -x * x / (2.0 * kCrestRadiusM); };
  test::SyntheticScene scene;
  scene.terrain = [&](double x, double y) {
    return road(x) - std::tan(3.0 * kDeg) * std::max(0.0, std::abs(y) - 3.5);
  };
  // The sensor 1.73 m above the road along its normal at x; the truth is the simulator's
  // (docs/vehicle.md): the plane through the four wheels' contact points (WheelFootprint's
  // defaults: centred 0.35 m ahead of the sensor, 2.7 m by 1.55 m) with their mean normal.
  const auto pose_at_x = [&](double x) {
    const Eigen::Vector3d n = Eigen::Vector3d(x / kCrestRadiusM, 0.0, 1.0).normalized();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), n).matrix();
    T.translation() = Eigen::Vector3d(x, 0.0, road(x)) + 1.73 * n;
    return T;
  };
  GroundMemory memory;
  // The car comes from where it knew its plane (the first revolution's prior is the truth).
  const Eigen::Isometry3d T_start = pose_at_x(-12.0);
  GroundPlane prior = plane_from_normal(
      T_start.linear().transpose() * Eigen::Vector3d(-12.0 / kCrestRadiusM, 0.0, 1.0).normalized(),
      1.73);
  GroundModel remembered, fitted;
  for (int step = 0; step <= 8; ++step) {
    const double x = -12.0 + 1.5 * step;
    test::SyntheticSensor sensor;
    sensor.T_world_sensor = pose_at_x(x);
    sensor.noise_m = 0.03;
    sensor.azimuth_step_deg = 0.35;
    const sensor::Revolution revolution =
        without_returns_near_the_car(test::make_revolution(scene, sensor), 9.0, 3.5);
    const double stamp_s = 0.1 * step;
    const GroundPlane from_memory = memory.plane_under(sensor.T_world_sensor, prior, stamp_s);
    remembered = estimate_ground_model(revolution, {}, {}, &prior, &from_memory);
    fitted = estimate_ground_model(revolution, {}, {}, &prior);
    ASSERT_TRUE(remembered.valid) << remembered.failure;
    memory.add(remembered.vehicle_returns, sensor.T_world_sensor, stamp_s);
    prior = remembered.under_vehicle;
  }
  EXPECT_TRUE(remembered.remembered);
  const Eigen::Isometry3d T = pose_at_x(0.0);
  const WheelFootprint wheels;
  Eigen::Vector3d mean_normal = Eigen::Vector3d::Zero(), mean_contact = Eigen::Vector3d::Zero();
  for (const double along : {-0.5 * wheels.wheelbase_m, 0.5 * wheels.wheelbase_m}) {
    const double x = wheels.center_x_m + along;  // both wheels of an axle: the road is level across
    mean_normal += Eigen::Vector3d(x / kCrestRadiusM, 0.0, 1.0).normalized();
    mean_contact += Eigen::Vector3d(x, 0.0, road(x));
  }
  mean_normal.normalize();
  mean_contact /= 2.0;
  const Eigen::Vector3d n_true = T.linear().transpose() * mean_normal;
  const double h_true = mean_normal.dot(T.translation() - mean_contact);
  const PlaneError with_memory = error_against(remembered.under_vehicle, n_true, h_true);
  const PlaneError without = error_against(fitted.under_vehicle, n_true, h_true);
  std::cout << "crest: with the ground memory " << with_memory.normal_deg << " deg, "
            << 1e3 * with_memory.height_m << " mm; the fit alone " << without.normal_deg << " deg, "
            << 1e3 * without.height_m << " mm\n";
  EXPECT_LT(with_memory.normal_deg, 0.05);
  EXPECT_LT(std::abs(with_memory.height_m), 0.005);
  EXPECT_GT(std::abs(without.height_m), 0.02);  // the surface through the banks sits 5 cm off
}

// The hills' steepest climb (z = A cos(2 pi x / 80 m), a 20 % grade at its inflection), where the
// road's bend changes fastest: remembered exactly, the wheels' mean slope differs from the slope
// at their centre by the cubic term's 3 g l^2 (0.064 deg); a quadratic through a 2 m disc about
// the centre held 2 g of it (0.037 deg off), through the footprint sqrt(6) l long all of it.
TEST(GroundMemory, TakesTheRoadsChangingBendIntoThePlaneOfTheWheels) {
  const double k = 2.0 * std::numbers::pi / 80.0, amplitude_m = 0.2 / k;
  const auto road = [&](double x) { return amplitude_m * std::cos(k * x); };
  const auto road_normal = [&](double x) {
    return Eigen::Vector3d(amplitude_m * k * std::sin(k * x), 0.0, 1.0).normalized();
  };
  const WheelFootprint wheels;
  const double center_x = -20.0;  // the inflection
  const double sensor_x = center_x - wheels.center_x_m * std::cos(std::atan(0.2));
  Eigen::Isometry3d T_frame_sensor = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d n_sensor_foot = road_normal(sensor_x);
  T_frame_sensor.linear() =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), n_sensor_foot).matrix();
  T_frame_sensor.translation() =
      Eigen::Vector3d(sensor_x, 0.0, road(sensor_x)) + 1.73 * n_sensor_foot;
  std::vector<Eigen::Vector3f> ground_sensor;
  for (double x = center_x - 5.0; x <= center_x + 5.0; x += 0.1)
    for (double y = -3.0; y <= 3.0; y += 0.1)
      ground_sensor.push_back(
          (T_frame_sensor.inverse() * Eigen::Vector3d(x, y, road(x))).cast<float>());
  GroundMemory memory;
  memory.add(ground_sensor, T_frame_sensor, 0.0);
  // The truth as the memory places the wheels: the centre's x +- l, the road level across.
  const double l = 0.5 * wheels.wheelbase_m;
  const Eigen::Vector3d n_true =
      T_frame_sensor.linear().transpose() *
      (road_normal(center_x - l) + road_normal(center_x + l)).normalized();
  const GroundPlane plane =
      memory.plane_under(T_frame_sensor, plane_from_normal(Eigen::Vector3d::UnitZ(), 1.73), 0.0);
  ASSERT_TRUE(plane.valid) << plane.failure;
  const double error_deg = angle_between(plane.normal_sensor, n_true) / kDeg;
  std::cout << "the climb's inflection: the memory's plane " << error_deg
            << " deg from the wheels'\n";
  EXPECT_LT(error_deg, 0.005);
}

// A dome like the hills' crests (radius 64 m along and across the road) with the car's body
// hiding the ground within 12 m ahead and behind and 4 m beside it, as on the simulated hills:
// every return near the car lies where the surface has bent away from the plane under it. Driving
// over it, each revolution seeded by the last one's surface moved by the car's motion stays on the
// surface; seeded by the last plane alone, the band about that plane holds almost nothing of it
// and the fit slides onto a patch of the slope beside the road.
TEST(GroundModel, ADomeSeededByTheLastSurfaceStaysUnderTheWheels) {
  constexpr double kRadiusM = 64.0;
  test::SyntheticScene scene;
  scene.terrain = [](double x, double y) { return -(x * x + y * y) / (2.0 * kRadiusM); };
  const auto normal_at = [](double x, double y) {
    return Eigen::Vector3d(x / kRadiusM, y / kRadiusM, 1.0).normalized();
  };
  const auto pose_at_x = [&](double x) {
    const Eigen::Vector3d n = normal_at(x, 0.0);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), n).matrix();
    T.translation() = Eigen::Vector3d(x, 0.0, scene.terrain(x, 0.0)) + 1.73 * n;
    return T;
  };
  // The truth: the plane through the four wheels' contact points with their mean normal.
  const WheelFootprint wheels;
  const auto truth_at_x = [&](double x) {
    Eigen::Vector3d normal = Eigen::Vector3d::Zero(), contact = Eigen::Vector3d::Zero();
    for (const double along : {-0.5 * wheels.wheelbase_m, 0.5 * wheels.wheelbase_m}) {
      for (const double across : {-0.5 * wheels.track_m, 0.5 * wheels.track_m}) {
        const double wx = x + wheels.center_x_m + along;
        normal += normal_at(wx, across);
        contact += Eigen::Vector3d(wx, across, scene.terrain(wx, across));
      }
    }
    normal.normalize();
    contact /= 4.0;
    const Eigen::Isometry3d T = pose_at_x(x);
    return std::pair{Eigen::Vector3d(T.linear().transpose() * normal),
                     normal.dot(T.translation() - contact)};
  };
  const auto [n_start, h_start] = truth_at_x(-8.0);
  // The car comes from where it knew the surface under it (its bend -1 / (2 R) both ways).
  GroundSurface with_surface{plane_from_normal(n_start, h_start), {}};
  GroundSurface plane_only = with_surface;
  with_surface.coefficients << 0.0, 0.0, 0.0, -0.5 / kRadiusM, 0.0, -0.5 / kRadiusM, 0.0;
  PlaneError surface_error{}, plane_error{};
  double worst_surface_deg = 0.0, worst_surface_m = 0.0;
  int plane_found = 0;  // revolutions the plane-seeded fit found the plane within 0.1 deg
  for (int step = 1; step <= 16; ++step) {
    const double x = -8.0 + 0.5 * step;
    test::SyntheticSensor sensor;
    sensor.T_world_sensor = pose_at_x(x);
    sensor.noise_m = 0.03;
    sensor.azimuth_step_deg = 0.35;
    sensor.seed = static_cast<unsigned>(step);
    const sensor::Revolution revolution =
        without_returns_near_the_car(test::make_revolution(scene, sensor), 12.0, 4.0);
    const Eigen::Isometry3d T_old_new = pose_at_x(x - 0.5).inverse() * sensor.T_world_sensor;
    const GroundSurface surface_prior = moved(with_surface, T_old_new);
    const GroundPlane plane_prior = moved(plane_only, T_old_new).plane;
    const GroundModel seeded =
        estimate_ground_model(revolution, {}, {}, nullptr, nullptr, &surface_prior);
    const GroundModel by_plane = estimate_ground_model(revolution, {}, {}, &plane_prior);
    ASSERT_TRUE(seeded.valid) << seeded.failure;
    with_surface = seeded.surface;
    const auto [n_true, h_true] = truth_at_x(x);
    surface_error = error_against(seeded.under_vehicle, n_true, h_true);
    if (by_plane.valid) {
      plane_only = {by_plane.under_vehicle, {}};
      plane_error = error_against(plane_only.plane, n_true, h_true);
    }
    plane_found += by_plane.valid && plane_error.normal_deg < 0.1 ? 1 : 0;
    worst_surface_deg = std::max(worst_surface_deg, surface_error.normal_deg);
    worst_surface_m = std::max(worst_surface_m, std::abs(surface_error.height_m));
  }
  std::cout << "dome: seeded by the last surface, worst " << worst_surface_deg << " deg, "
            << 1e3 * worst_surface_m
            << " mm; seeded by the last plane, the plane within 0.1 deg in " << plane_found
            << " of 16 revolutions\n";
  EXPECT_LT(worst_surface_deg, 0.1);
  EXPECT_LT(worst_surface_m, 0.005);
  EXPECT_EQ(plane_found, 0);
}

// The hills' road profile along the heading, z = A cos(2 pi x / 80 m) with 20 % grades, from
// its crest down to the steepest grade, the car's body hiding the ground within 12 m ahead and
// behind and 4 m beside it. Past the crest the returns lie 9-12 m ahead, where the road falls
// more steeply, and behind, where it falls less: its bend changes along the heading (the cubic
// term), and a quadratic surface took that into its slope at the car (0.25-0.3 deg on the
// simulated hills' descents).
TEST(GroundModel, ARoadFromACrestIntoItsDescentKeepsItsSlopeAtTheWheels) {
  constexpr double kAmplitudeM = 0.20 * 80.0 / (2.0 * std::numbers::pi);
  constexpr double kWavenumber = 2.0 * std::numbers::pi / 80.0;
  test::SyntheticScene scene;
  scene.terrain = [](double x, double) { return kAmplitudeM * std::cos(kWavenumber * x); };
  const auto normal_at = [](double x) {
    return Eigen::Vector3d(kAmplitudeM * kWavenumber * std::sin(kWavenumber * x), 0.0, 1.0)
        .normalized();
  };
  const auto pose_at_x = [&](double x) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), normal_at(x)).matrix();
    T.translation() = Eigen::Vector3d(x, 0.0, scene.terrain(x, 0.0)) + 1.73 * normal_at(x);
    return T;
  };
  const WheelFootprint wheels;
  const auto truth_at_x = [&](double x) {  // the wheels' mean normal, through their contacts
    Eigen::Vector3d normal = Eigen::Vector3d::Zero(), contact = Eigen::Vector3d::Zero();
    for (const double along : {-0.5 * wheels.wheelbase_m, 0.5 * wheels.wheelbase_m}) {
      const double wx = x + wheels.center_x_m + along;
      normal += normal_at(wx);
      contact += Eigen::Vector3d(wx, 0.0, scene.terrain(wx, 0.0));
    }
    normal.normalize();
    contact /= 2.0;
    const Eigen::Isometry3d T = pose_at_x(x);
    return std::pair{Eigen::Vector3d(T.linear().transpose() * normal),
                     normal.dot(T.translation() - contact)};
  };
  // The car comes over the crest knowing the surface under it there.
  const auto [n_start, h_start] = truth_at_x(0.0);
  GroundSurface surface{plane_from_normal(n_start, h_start), {}};
  surface.coefficients(3) = -0.5 * kAmplitudeM * kWavenumber * kWavenumber;
  double worst_deg = 0.0, worst_m = 0.0;
  constexpr double kStepM = 1.5;
  for (int step = 1; step <= 12; ++step) {
    const double x = kStepM * step;
    test::SyntheticSensor sensor;
    sensor.T_world_sensor = pose_at_x(x);
    sensor.noise_m = 0.02;
    sensor.azimuth_step_deg = 0.35;
    sensor.seed = static_cast<unsigned>(step);
    const sensor::Revolution revolution =
        without_returns_near_the_car(test::make_revolution(scene, sensor), 12.0, 4.0);
    const GroundSurface prior =
        moved(surface, pose_at_x(x - kStepM).inverse() * sensor.T_world_sensor);
    const GroundModel model = estimate_ground_model(revolution, {}, {}, nullptr, nullptr, &prior);
    ASSERT_TRUE(model.valid) << model.failure;
    surface = model.surface;
    const auto [n_true, h_true] = truth_at_x(x);
    const PlaneError error = error_against(model.under_vehicle, n_true, h_true);
    worst_deg = std::max(worst_deg, error.normal_deg);
    worst_m = std::max(worst_m, std::abs(error.height_m));
  }
  std::cout << "crest into its descent: worst " << worst_deg << " deg, " << 1e3 * worst_m
            << " mm over 18 m\n";
  EXPECT_LT(worst_deg, 0.05);
  EXPECT_LT(worst_m, 0.005);
}

// The hills' straights across: the car's lane on a crosswise crest (radius 64 m), its road a
// slab 3 cm above the terrain, 7.5 m wide with the lane 1.75 m right of its middle; the car's
// body hides the ground within 9 m ahead and behind and 4 m beside it. Near the car the returns
// are then the terrain beside the road and, on the left only, the far lane's strip 4-5.5 m out:
// one surface through both lay between them and leaned towards the far lane (the simulated
// hills' fits 0.06 deg in roll and 3 cm below the road where the ground memory had no cells).
TEST(GroundModel, ARoadSlabAboveTheTerrainBesideItKeepsItsLevelAndRoll) {
  constexpr double kRadiusM = 64.0, kSlabM = 0.03;
  test::SyntheticScene scene;
  scene.terrain = [](double, double y) {
    const bool on_road = y > -2.0 && y < 5.5;
    return -y * y / (2.0 * kRadiusM) + (on_road ? kSlabM : 0.0);
  };
  // The wheels' plane: level (the crest's line under the lane), through their contacts.
  const WheelFootprint wheels;
  const double contact_z = scene.terrain(0.0, 0.5 * wheels.track_m);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0.0, 0.0, scene.terrain(0.0, 0.0) + 1.73);
  const Eigen::Vector3d n_true = Eigen::Vector3d::UnitZ();
  const double h_true = T.translation().z() - contact_z;
  // The last revolution's surface about the car: the road's plane under the wheels, its bend
  // across the crest.
  GroundSurface prior{plane_from_normal(n_true, h_true), {}};
  prior.coefficients(5) = -0.5 / kRadiusM;
  double worst_deg = 0.0, worst_m = 0.0;
  for (const unsigned seed : {1u, 2u, 3u}) {
    test::SyntheticSensor sensor;
    sensor.T_world_sensor = T;
    sensor.noise_m = 0.03;  // uniform: sd 1.7 cm, the simulator's range noise
    sensor.azimuth_step_deg = 0.35;
    sensor.seed = seed;
    const sensor::Revolution revolution =
        without_returns_near_the_car(test::make_revolution(scene, sensor), 9.0, 4.0);
    const GroundModel model = estimate_ground_model(revolution, {}, {}, nullptr, nullptr, &prior);
    ASSERT_TRUE(model.valid) << model.failure;
    const PlaneError error = error_against(model.under_vehicle, n_true, h_true);
    worst_deg = std::max(worst_deg, error.normal_deg);
    worst_m = std::max(worst_m, std::abs(error.height_m));
  }
  std::cout << "road slab over the terrain: worst " << worst_deg << " deg, " << 1e3 * worst_m
            << " mm\n";
  // One surface through both levels: 0.055 deg and 13 mm.
  EXPECT_LT(worst_deg, 0.03);
  EXPECT_LT(worst_m, 0.005);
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

// region_of's table of squared radii gives the ring a search through the edges gives, at the
// edges themselves and just either side, also with rings narrower than the table's bins, and
// each return's region the model keeps for the segmentation is its ground-frame point's.
TEST(GroundModel, RegionOfIsTheRingAndSectorOfASearchThroughTheEdges) {
  const test::SyntheticScene scene = street_with_levels();
  const Eigen::Isometry3d T = test::sensor_pose_over_ground(Eigen::Vector3d::UnitZ(), 1.73);
  const sensor::Revolution revolution = revolution_over(scene, T);
  GroundModelConfig narrow;
  narrow.ring_edges_m = {4.0, 4.001, 4.002, 8.0, 60.0};
  narrow.ring_sectors = {8, 8, 16, 32};
  for (const GroundModelConfig& config : {GroundModelConfig{}, narrow}) {
    const GroundModel model = estimate_ground_model(revolution, config);
    ASSERT_TRUE(model.valid) << model.failure;
    const auto searched = [&](double x_m, double y_m) {
      const double radius2 = x_m * x_m + y_m * y_m;
      const auto& edges = config.ring_edges_m;
      if (!(radius2 >= edges.front() * edges.front() && radius2 < edges.back() * edges.back()))
        return -1;
      std::size_t ring = 0;
      while (radius2 >= edges[ring + 1] * edges[ring + 1]) ++ring;
      double angle = fast_atan2(y_m, x_m);
      if (angle < 0.0) angle += 2.0 * std::numbers::pi;
      const int sectors = config.ring_sectors[ring];
      return model.ring_first_region[ring] +
             std::min(sectors - 1, static_cast<int>(angle * (sectors / (2.0 * std::numbers::pi))));
    };
    int checked = 0;
    for (const double edge_m : config.ring_edges_m) {
      for (const double radius_m :
           {std::nextafter(edge_m, 0.0), edge_m, std::nextafter(edge_m, 100.0), edge_m + 0.0005}) {
        for (int step = 0; step < 360; ++step) {
          const double angle = step * std::numbers::pi / 180.0;
          const double x = radius_m * std::cos(angle), y = radius_m * std::sin(angle);
          ASSERT_EQ(model.region_of(x, y), searched(x, y)) << "r " << radius_m << " at " << step;
          ++checked;
        }
      }
    }
    for (double radius_m = 0.0; radius_m < 70.0; radius_m += 0.01) {
      const double x = radius_m * std::cos(radius_m), y = radius_m * std::sin(radius_m);
      ASSERT_EQ(model.region_of(x, y), searched(x, y)) << "r " << radius_m;
      ++checked;
    }
    EXPECT_GT(checked, 7000);
    ASSERT_EQ(model.return_regions.size(), revolution.points.size());
    for (std::size_t k = 0; k < revolution.points.size(); ++k) {
      const sensor::Point& p = revolution.points[k];
      const Eigen::Vector3d g = model.T_ground_sensor * Eigen::Vector3d(p.x_m, p.y_m, p.z_m);
      ASSERT_EQ(model.return_regions[k], model.region_of(g.x(), g.y())) << "return " << k;
    }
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
