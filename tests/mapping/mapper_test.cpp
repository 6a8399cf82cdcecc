#include "mapping/mapper.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "tests/mapping/mapping_test_support.hpp"
#include "tests/mapping/synthetic_revolution.hpp"

namespace zenea::mapping {
namespace {

using test::degrees;
using test::kitti_scans;

const std::vector<sensor::Revolution>& scans() {
  static const auto loaded = kitti_scans();
  return loaded;
}

std::vector<RevolutionResult> run(const MapperConfig& config) {
  Mapper mapper(config);
  for (const auto& scan : scans()) mapper.add(scan);
  return mapper.results();
}

void print(const std::string& name, const std::vector<RevolutionResult>& results) {
  for (const auto& r : results) {
    std::cout << name << " rev " << r.index << " h=" << r.plane.height_m
              << " corners=" << r.registration.corners_current
              << " matches=" << r.registration.matches << " inliers=" << r.registration.inliers
              << " rms=" << r.registration.rms_m << " step=(" << r.T_reference_current.x_m << ", "
              << r.T_reference_current.y_m << ", " << degrees(r.T_reference_current.yaw_rad)
              << " deg) icp_rms=" << r.icp.rms_m << " map=(" << r.T_map_plane.x_m << ", "
              << r.T_map_plane.y_m << ", " << degrees(r.T_map_plane.yaw_rad) << ") " << r.failure
              << " t=" << r.times.total_s * 1e3 << " ms plane " << r.times.plane_s * 1e3 << " seg "
              << r.times.segmentation_s * 1e3 << " grids " << r.times.grids_s * 1e3 << " reg "
              << r.times.registration_s * 1e3 << " icp " << r.times.refinement_s * 1e3 << " glob "
              << r.times.global_map_s * 1e3 << "\n";
  }
}

MapperConfig robust_config(RefineMethod refine = RefineMethod::kNone) {
  MapperConfig config;
  config.plane.method = PlaneMethod::kRobust;
  config.refine = refine;
  return config;
}

// The six KITTI scans are consecutive frames of a car driving straight ahead at ~7.5 m/s
// (10 Hz): point-to-plane ICP between neighbours converges (data README). No ground truth
// exists for them, so the test checks what is known: every step registers, the motion is
// forward, small and steady, and two independent estimators (Harris + RANSAC on M_INT, ICP on
// the non-ground points) agree.
TEST(MapperKitti, HarrisRegistrationChainsFiveForwardSteps) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto results = run(robust_config());
  print("harris", results);
  ASSERT_EQ(results.size(), 6u);
  EXPECT_TRUE(results[0].first);
  EXPECT_TRUE(results[0].in_global_map);
  for (std::size_t k = 1; k < results.size(); ++k) {
    const auto& r = results[k];
    ASSERT_TRUE(r.registration.ok) << k << ": " << r.registration.failure;
    EXPECT_TRUE(r.failure.empty()) << r.failure;
    EXPECT_TRUE(r.in_global_map);
    EXPECT_GE(r.registration.inliers, 30) << k;
    EXPECT_GT(r.T_reference_current.x_m, 0.5) << k;
    EXPECT_LT(r.T_reference_current.x_m, 1.0) << k;
    EXPECT_LT(std::abs(r.T_reference_current.y_m), 0.1) << k;
    EXPECT_LT(std::abs(degrees(r.T_reference_current.yaw_rad)), 1.0) << k;
  }
  const auto& last = results.back();
  std::cout << "chained motion over 5 steps (Harris): x " << last.T_map_plane.x_m << " m, y "
            << last.T_map_plane.y_m << " m, yaw " << degrees(last.T_map_plane.yaw_rad) << " deg\n";
  EXPECT_NEAR(last.T_map_plane.x_m, 3.8, 0.5);
  EXPECT_TRUE(last.T_world_sensor.matrix().allFinite());
}

TEST(MapperKitti, IcpRefinementAgreesWithTheHarrisEstimate) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto harris = run(robust_config());
  const auto icp = run(robust_config(RefineMethod::kIcp));
  print("icp", icp);
  for (std::size_t k = 1; k < icp.size(); ++k) {
    ASSERT_TRUE(icp[k].icp.ok) << k << ": " << icp[k].icp.failure;
    EXPECT_LT(icp[k].icp.rms_m, 0.2) << k;
    const auto& a = harris[k].T_reference_current;
    const auto& b = icp[k].T_reference_current;
    // Harris corners sit on 0.2 m cells and RANSAC accepts 0.4 m residuals: agreement to
    // 0.15 m and 0.5 degrees is what the two independent estimates can show.
    EXPECT_LT(std::hypot(a.x_m - b.x_m, a.y_m - b.y_m), 0.15) << k;
    EXPECT_LT(std::abs(degrees(wrap_angle_rad(a.yaw_rad - b.yaw_rad))), 0.5) << k;
  }
  const auto& last = icp.back();
  std::cout << "chained motion over 5 steps (ICP): x " << last.T_map_plane.x_m << " m, y "
            << last.T_map_plane.y_m << " m, yaw " << degrees(last.T_map_plane.yaw_rad) << " deg\n";
}

TEST(MapperKitti, PaperPlaneRunsEndToEnd) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto results = run(MapperConfig{});
  print("paper", results);
  ASSERT_EQ(results.size(), 6u);
  for (const auto& r : results) {
    EXPECT_TRUE(r.T_world_sensor.matrix().allFinite());
    EXPECT_GT(r.times.total_s, 0.0);
    EXPECT_GT(r.times.plane_s, 0.0);
  }
}

TEST(MapperDegenerate, EmptyAndPlanelessRevolutionsAreFlaggedWithFinitePoses) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  Mapper mapper(robust_config());
  mapper.add(scans()[0]);
  sensor::Revolution empty;
  empty.index = 1;
  const auto& flagged = mapper.add(empty);
  EXPECT_FALSE(flagged.failure.empty());
  EXPECT_NE(flagged.failure.find("no ground plane"), std::string::npos) << flagged.failure;
  EXPECT_FALSE(flagged.in_global_map);
  EXPECT_TRUE(flagged.T_world_sensor.matrix().allFinite());
  // All points on one side and far above any ground: no plane either.
  sensor::Revolution wall;
  wall.index = 2;
  for (int k = 0; k < 2000; ++k) {
    wall.points.push_back({10.0f, float(k % 50) * 0.1f, float(k / 50) * 0.1f, 50.0f});
  }
  const auto& one_side = mapper.add(wall);
  EXPECT_FALSE(one_side.failure.empty());
  EXPECT_TRUE(one_side.T_world_sensor.matrix().allFinite());
  // The next real scan registers against the last mapped one (scan 0, two steps back).
  sensor::Revolution next = scans()[2];
  next.index = 3;
  const auto& recovered = mapper.add(next);
  EXPECT_TRUE(recovered.registration.ok) << recovered.registration.failure;
  EXPECT_GT(recovered.T_reference_current.x_m, 1.0);
  EXPECT_EQ(mapper.global_map().revolutions(), 2);
  EXPECT_EQ(mapper.trajectory().size(), 4u);
}

TEST(Mapper, APoseIsStampedAtItsRevolutionsMiddle) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  // Undeskewed, a revolution's points are measured on average at its middle; deskewed, they
  // are moved there. Either way the pose belongs to that time.
  Mapper mapper(robust_config());
  sensor::Revolution revolution = scans()[0];
  revolution.start_stamp_s = 100.0;
  revolution.end_stamp_s = 100.1;
  EXPECT_DOUBLE_EQ(mapper.add(revolution).stamp_s, 100.05);
}

TEST(Mapper, KeepsTheLastRevolutionsSegmentation) {
  // The evaluation scores the labels the mapper used instead of segmenting again, with either
  // registration.
  test::SyntheticSensor sensor;
  sensor.T_world_sensor.translation() = Eigen::Vector3d(0.0, 0.0, 1.73);
  const sensor::Revolution revolution = test::make_revolution(test::plaza_scene(), sensor);
  for (const auto method : {RegistrationMethod::kHarris, RegistrationMethod::kOdometry}) {
    MapperConfig config = robust_config();
    config.method = method;
    Mapper mapper(config);
    const auto& result = mapper.add(revolution);
    ASSERT_TRUE(result.plane.valid);
    const auto& labels = mapper.last_labels();
    ASSERT_EQ(labels.size(), revolution.points.size());
    EXPECT_EQ(std::count(labels.begin(), labels.end(), kGroundLabel), result.ground_points);
    EXPECT_GT(result.ground_points, 1000);
    if (method == RegistrationMethod::kHarris) {  // the odometry segments the deskewed points
      EXPECT_EQ(labels, segment_ground(revolution, result.plane, config.segmentation));
    }
  }
}

TEST(MapperDegenerate, TooFewCornersFallBackToThePrediction) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  MapperConfig config = robust_config();
  config.registration.min_inliers = 100000;  // no pair of real maps can satisfy this
  Mapper mapper(config);
  mapper.add(scans()[0]);
  const auto& second = mapper.add(scans()[1]);
  EXPECT_FALSE(second.registration.ok);
  EXPECT_FALSE(second.registered);
  EXPECT_NE(second.failure.find("registration failed"), std::string::npos) << second.failure;
  EXPECT_TRUE(second.T_world_sensor.matrix().allFinite());
  EXPECT_FALSE(second.in_global_map);
}

// Stop-and-go, as in the paper's acquisitions: the car rests for two revolutions at each stop
// and drives 2.5 m between stops, 4 s apart, in the synthetic plaza.
sensor::Revolution revolution_at_stop(double x_m, double y_m, double yaw_deg, double start_s,
                                      unsigned seed) {
  test::SyntheticSensor sensor;
  sensor.T_world_sensor = test::sensor_pose_over_ground(Eigen::Vector3d::UnitZ(), 1.75, x_m, y_m,
                                                        yaw_deg * std::numbers::pi / 180.0);
  sensor.seed = seed;
  static const test::SyntheticScene scene = test::plaza_scene();
  sensor::Revolution revolution = test::make_revolution(scene, sensor);
  for (auto& point : revolution.points) point.stamp_s += start_s;
  revolution.start_stamp_s = start_s;
  revolution.end_stamp_s = start_s + 0.1;
  return revolution;
}

struct Stop {
  double x_m, y_m, yaw_deg;
};

std::vector<RevolutionResult> map_stops(const MapperConfig& config,
                                        const std::vector<Stop>& stops) {
  Mapper mapper(config);
  unsigned seed = 1;
  for (std::size_t k = 0; k < stops.size(); ++k)
    for (int r = 0; r < 2; ++r)
      mapper.add(revolution_at_stop(stops[k].x_m, stops[k].y_m, stops[k].yaw_deg,
                                    4.0 * static_cast<double>(k) + 0.1 * r, seed++));
  return mapper.results();
}

TEST(MapperStopAndGo, TheStepAcrossAGapIsPredictedFromTheLastGap) {
  // At rest the velocity is zero; predicting the next stop from it would put the corner
  // search 2.5 m off. (ICP registers the synthetic plaza's steps: its M_INT has too few corners
  // for Harris.)
  const auto results = map_stops(robust_config(RefineMethod::kIcp),
                                 {{0.0, 0.0, 0.0}, {2.5, 0.0, 0.0}, {5.0, 0.0, 0.0}});
  ASSERT_EQ(results.size(), 6u);
  const RevolutionResult& first_at_third_stop = results[4];
  EXPECT_NEAR(first_at_third_stop.T_reference_predicted.x_m, 2.5, 0.2);
  EXPECT_NEAR(first_at_third_stop.T_reference_predicted.y_m, 0.0, 0.2);
  // The second revolution at a stop is predicted at rest.
  EXPECT_NEAR(results[5].T_reference_predicted.x_m, 0.0, 0.05);
  for (const auto& result : results) EXPECT_TRUE(result.registered) << result.failure;
}

TEST(MapperStopAndGo, IcpFindsATurnBetweenTwoStops) {
  // A corner between two stops: 30 deg of heading the last gap's step did not have (ICP from the
  // prediction alone loses it in this scene; the paper_zenea corners turn up to 26 deg).
  const double heading = 10.0 * std::numbers::pi / 180.0;
  const auto results = map_stops(robust_config(RefineMethod::kIcp),
                                 {{0.0, 0.0, 0.0},
                                  {2.5, 0.0, 0.0},
                                  {2.5 + 2.5 * std::cos(heading), 2.5 * std::sin(heading), 30.0}});
  ASSERT_EQ(results.size(), 6u);
  const RevolutionResult& after_turn = results[4];
  ASSERT_TRUE(after_turn.registered) << after_turn.failure;
  EXPECT_NEAR(degrees(after_turn.T_reference_current.yaw_rad), 30.0, 0.5);
  EXPECT_NEAR(after_turn.T_reference_current.x_m, 2.5 * std::cos(heading), 0.1);
  EXPECT_NEAR(after_turn.T_reference_current.y_m, 2.5 * std::sin(heading), 0.1);
}

// Finding 3: the sensor clock jumps 600 s between two revolutions (revolution assembly marks the
// second sensor::Revolution::segment_start). The step across it is registered from the
// reference's pose, not predicted from 600 s of the last velocity (5 m/s: 3 km), and the
// velocity is not learnt from it.
TEST(MapperClockJump, TheRevolutionAfterAJumpIsRegisteredNotExtrapolated) {
  Mapper mapper(robust_config(RefineMethod::kIcp));
  unsigned seed = 1;
  for (int k = 0; k < 5; ++k) mapper.add(revolution_at_stop(0.5 * k, 0.0, 0.0, 0.1 * k, seed++));
  sensor::Revolution after_jump = revolution_at_stop(2.5, 0.0, 0.0, 600.5, seed++);
  after_jump.segment_start = true;
  const RevolutionResult after = mapper.add(after_jump);
  EXPECT_NEAR(after.T_reference_predicted.x_m, 0.0, 1e-12);
  ASSERT_TRUE(after.registered) << after.failure;
  EXPECT_NEAR(after.T_map_plane.x_m, 2.5, 0.1);
  EXPECT_NEAR(after.T_map_plane.y_m, 0.0, 0.1);
  const RevolutionResult next = mapper.add(revolution_at_stop(3.0, 0.0, 0.0, 600.6, seed++));
  EXPECT_NEAR(next.T_reference_predicted.x_m, 0.5, 0.05);  // the velocity from before the jump
  EXPECT_NEAR(next.T_map_plane.x_m, 3.0, 0.1);
}
}  // namespace
}  // namespace zenea::mapping
