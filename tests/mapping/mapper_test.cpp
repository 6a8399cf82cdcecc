#include "mapping/mapper.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "tests/mapping/mapping_test_support.hpp"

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
  // Undeskewed, a revolution's points are measured on average at its middle; deskewed, they
  // are moved there. Either way the pose belongs to that time.
  Mapper mapper(robust_config());
  sensor::Revolution revolution = scans()[0];
  revolution.start_stamp_s = 100.0;
  revolution.end_stamp_s = 100.1;
  EXPECT_DOUBLE_EQ(mapper.add(revolution).stamp_s, 100.05);
}

TEST(MapperDegenerate, TooFewCornersFallBackToThePrediction) {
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

}  // namespace
}  // namespace zenea::mapping
