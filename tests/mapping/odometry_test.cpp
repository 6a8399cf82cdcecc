// The 6-DoF scan-to-map odometry (mapping/odometry.hpp) on synthetic drives whose every pose is
// known: accuracy where the geometry constrains the motion, the directions flagged where it
// does not (a corridor, an open field), gaps and clock jumps, and the same poses at any number
// of threads.

#include "mapping/odometry.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>

#include "sensor_model/errors.hpp"
#include "tests/mapping/mapping_test_support.hpp"
#include "tests/mapping/reference_icp.hpp"
#include "tests/mapping/synthetic_revolution.hpp"

namespace zenea::mapping {
namespace {

using test::kDeg;

constexpr double kPeriod = 0.1;

/// A drive of `revolutions` revolutions through `scene` at `speed_mps`, turning at
/// `yaw_rate_radps`, each revolution timed (and moving) as the HDL-64E's.
struct Drive {
  std::vector<sensor::Revolution> revolutions;
  std::vector<Eigen::Isometry3d> T_world_sensor;  // at each revolution's middle
  std::vector<double> stamps_s;
};

/// A leg of a drive: `revolutions` revolutions through `scene`, turning at `yaw_rate_radps`,
/// the speed rising by `acceleration_mps2` from one revolution to the next.
struct Leg {
  const test::SyntheticScene& scene;
  int revolutions;
  double yaw_rate_radps;
  double acceleration_mps2 = 0.0;
};

/// A drive of legs one after the other at `speed_mps`, each revolution timed (and moving) as
/// the HDL-64E's.
Drive drive(const std::vector<Leg>& legs, double speed_mps, double start_stamp_s = 100.0) {
  Drive result;
  test::SyntheticSensor sensor;
  sensor.T_world_sensor = test::sensor_pose_over_ground({0.0, 0.0, 1.0}, 1.73, -10.0, 0.3, 0.0);
  sensor.azimuth_step_deg = 0.2;
  sensor.noise_m = 0.03;  // uniform: sigma 1.7 cm, the HDL-64E's
  sensor.period_s = kPeriod;
  sensor.linear_mps = {speed_mps, 0.0, 0.0};
  int k = 0;
  for (const Leg& leg : legs) {
    sensor.angular_radps = {0.0, 0.0, leg.yaw_rate_radps};
    for (int n = 0; n < leg.revolutions; ++n, ++k) {
      if (n > 0) sensor.linear_mps.x() += leg.acceleration_mps2 * kPeriod;
      sensor.start_stamp_s = start_stamp_s + k * kPeriod;
      sensor.seed = 100 + unsigned(k);
      result.revolutions.push_back(test::make_revolution(leg.scene, sensor));
      result.T_world_sensor.push_back(sensor.T_world_sensor);
      const auto& r = result.revolutions.back();
      result.stamps_s.push_back(0.5 * (r.start_stamp_s + r.end_stamp_s));
      sensor.T_world_sensor = test::pose_at(sensor, kPeriod);
    }
  }
  return result;
}

/// A drive of `revolutions` revolutions through `scene` at `speed_mps`, turning at
/// `yaw_rate_radps`.
Drive drive(const test::SyntheticScene& scene, int revolutions, double speed_mps,
            double yaw_rate_radps, double start_stamp_s = 100.0) {
  return drive({{scene, revolutions, yaw_rate_radps}}, speed_mps, start_stamp_s);
}

/// The true T_first_k against the estimated one: translation and rotation errors.
struct PoseError {
  double translation_m;
  double rotation_deg;
};
PoseError error_of(const Drive& truth, std::size_t k, const Eigen::Isometry3d& estimated) {
  const Eigen::Isometry3d T_true = truth.T_world_sensor.front().inverse() * truth.T_world_sensor[k];
  const Eigen::Isometry3d delta = T_true.inverse() * estimated;
  return {delta.translation().norm(), Eigen::AngleAxisd(delta.rotation()).angle() / kDeg};
}

bool has_direction(const OdometryResult& result, const std::string& name) {
  for (const auto& direction : result.degenerate)
    if (direction.name() == name) return true;
  return false;
}

/// A street of facades with doors, kiosks and parked cars: every direction constrained.
test::SyntheticScene town() {
  auto scene = test::plaza_scene();
  scene.boxes.push_back({{-40.0, -14.0, 0.0}, {40.0, -13.0, 8.0}, 110.0f});  // facades
  scene.boxes.push_back({{-40.0, 13.0, 0.0}, {40.0, 14.0, 8.0}, 110.0f});
  for (double x = -35.0; x < 40.0; x += 9.0) {
    scene.boxes.push_back({{x, -13.0, 0.0}, {x + 1.2, -12.0, 2.5}, 160.0f});  // porches
    scene.boxes.push_back({{x + 4.0, 12.0, 0.0}, {x + 5.0, 13.0, 3.0}, 160.0f});
  }
  return scene;
}

TEST(Odometry, FollowsADriveThroughATownToMillimetres) {
  const Drive truth = drive(town(), 30, 6.0, 0.15);  // 18 m, turning 26 deg
  LidarOdometry odometry;
  for (std::size_t k = 0; k < truth.revolutions.size(); ++k) {
    auto revolution = truth.revolutions[k];
    const OdometryResult result = odometry.add(revolution, truth.stamps_s[k], kPeriod);
    ASSERT_TRUE(result.registered) << k << ": " << result.failure;
    EXPECT_TRUE(result.degenerate.empty()) << k << ": " << result.degenerate.front().name();
    const PoseError error = error_of(truth, k, result.T_world_sensor);
    EXPECT_LT(error.translation_m, 0.02) << k;
    EXPECT_LT(error.rotation_deg, 0.05) << k;
  }
}

TEST(Odometry, FlagsTheTranslationAlongACorridorAndKeepsThePredictionThere) {
  test::SyntheticScene corridor;
  corridor.boxes = {{{-300.0, 4.0, 0.0}, {300.0, 4.3, 3.0}, 120.0f},
                    {{-300.0, -4.3, 0.0}, {300.0, -4.0, 3.0}, 120.0f}};
  const Drive truth = drive(corridor, 15, 5.0, 0.0);
  LidarOdometry odometry;
  int flagged = 0;
  for (std::size_t k = 0; k < truth.revolutions.size(); ++k) {
    auto revolution = truth.revolutions[k];
    const OdometryResult result = odometry.add(revolution, truth.stamps_s[k], kPeriod);
    if (result.first) continue;
    ASSERT_TRUE(result.registered) << k << ": " << result.failure;
    EXPECT_EQ(result.degenerate.size(), 1u)
        << k << ": the weakest direction holds " << result.constraint_points[0] << " points";
    EXPECT_EQ(result.degenerate.front().name(), "x");
    EXPECT_FALSE(result.degenerate.front().rotation);
    flagged += 1;
    // Across the corridor, up and in attitude the walls and the ground hold the pose.
    const Eigen::Isometry3d T_true =
        truth.T_world_sensor.front().inverse() * truth.T_world_sensor[k];
    EXPECT_NEAR(result.T_world_sensor.translation().y(), T_true.translation().y(), 0.01) << k;
    EXPECT_NEAR(result.T_world_sensor.translation().z(), T_true.translation().z(), 0.01) << k;
  }
  EXPECT_EQ(flagged, 14);
}

TEST(Odometry, FlagsBothHorizontalTranslationsAndTheYawOnAnOpenField) {
  test::SyntheticScene field;  // the ground alone
  const Drive truth = drive(field, 6, 5.0, 0.0);
  LidarOdometry odometry;
  for (std::size_t k = 0; k < truth.revolutions.size(); ++k) {
    auto revolution = truth.revolutions[k];
    const OdometryResult result = odometry.add(revolution, truth.stamps_s[k], kPeriod);
    if (result.first) continue;
    ASSERT_TRUE(result.registered) << k << ": " << result.failure;
    EXPECT_EQ(result.degenerate.size(), 3u) << k;
    EXPECT_TRUE(has_direction(result, "x") && has_direction(result, "y") &&
                has_direction(result, "yaw"))
        << k;
    EXPECT_NEAR(result.T_world_sensor.translation().z(), 0.0, 0.01) << k;
  }
}

// A car still speeding up (1 m/s^2) as it enters a tunnel: along the axis the pose keeps the
// velocity of the last steps before the portal (the displacement over the last three of the run
// of steps that held the axis: 0.19 m/s slow, 0.19 m behind a second in), not the median of the
// last ten steps' velocities, which lags such a car by half a second (0.51 m/s: 0.51 m). The
// walls and the buttresses' faces lie off the 1 m voxels' faces, and the buttresses are deep
// enough for a voxel of their side faces alone: 0.5 m pillars on the voxel grid held the axis
// only through where they sat on it.
TEST(Odometry, ATunnelEnteredSpeedingUpKeepsTheSpeedAtThePortal) {
  test::SyntheticScene tunnel;
  tunnel.boxes = {{{-300.0, 4.35, 0.0}, {300.0, 4.65, 3.0}, 120.0f},
                  {{-300.0, -4.65, 0.0}, {300.0, -4.35, 3.0}, 120.0f}};
  test::SyntheticScene approach = tunnel;  // buttresses along the walls hold the axis
  for (double x = -29.7; x < 60.0; x += 7.0)
    for (const double side : {-1.0, 1.0})
      approach.boxes.push_back(
          {{x, side > 0 ? 2.65 : -4.35, 0.0}, {x + 2.2, side > 0 ? 4.35 : -2.65, 3.0}, 160.0f});
  const int approach_revolutions = 15;
  const Drive truth = drive({{approach, approach_revolutions, 0.0, 1.0}, {tunnel, 10, 0.0}}, 3.0);
  LidarOdometry odometry;
  for (std::size_t k = 0; k < truth.revolutions.size(); ++k) {
    auto revolution = truth.revolutions[k];
    const OdometryResult result = odometry.add(revolution, truth.stamps_s[k], kPeriod);
    ASSERT_TRUE(result.registered) << k << ": " << result.failure;
    const bool inside = int(k) >= approach_revolutions;
    EXPECT_EQ(has_direction(result, "x"), inside) << k;
    const Eigen::Isometry3d T_true =
        truth.T_world_sensor.front().inverse() * truth.T_world_sensor[k];
    EXPECT_NEAR(result.T_world_sensor.translation().x(), T_true.translation().x(),
                inside ? 0.3 : 0.05)
        << k;
  }
}

// Where the geometry holds the turn but not the translations (a field's few posts), the pose
// keeps the translation of the last steps that held it and the turn of the last step that held
// the turn: a car that finished a corner in a town and drives on straight where only the posts
// are left (revolutions of the scene without the town) is not turned by the corner.
TEST(Odometry, AStraightWhereOnlyTheTranslationsAreFreeKeepsItsOwnTurn) {
  test::SyntheticScene field;
  for (const Eigen::Vector2d& post : {Eigen::Vector2d(25.0, 18.0), Eigen::Vector2d(-15.0, -22.0),
                                      Eigen::Vector2d(30.0, -20.0), Eigen::Vector2d(-20.0, 16.0)})
    field.poles.push_back({post, 0.08, 2.0, 200.0f});
  test::SyntheticScene town_and_field = town();
  town_and_field.poles.insert(town_and_field.poles.end(), field.poles.begin(), field.poles.end());
  const Drive truth =
      drive({{town_and_field, 8, 0.2}, {town_and_field, 2, 0.0}, {field, 17, 0.0}}, 5.0);
  LidarOdometry odometry;
  int translations_free = 0;
  for (std::size_t k = 0; k < truth.revolutions.size(); ++k) {
    auto revolution = truth.revolutions[k];
    const OdometryResult result = odometry.add(revolution, truth.stamps_s[k], kPeriod);
    ASSERT_TRUE(result.registered) << k << ": " << result.failure;
    if (has_direction(result, "x") || has_direction(result, "y")) ++translations_free;
    // The corner's turn (0.2 rad/s) held from the town turned the straight by 1.4 deg.
    EXPECT_LT(error_of(truth, k, result.T_world_sensor).rotation_deg, 1.0) << k;
  }
  EXPECT_EQ(translations_free, 17);
}

TEST(Odometry, NeverExtrapolatesAcrossAClockJump) {
  // The sensor clock jumps 600 s between revolutions 9 and 10 while the car drives on.
  Drive truth = drive(town(), 20, 6.0, 0.1);
  for (std::size_t k = 10; k < truth.revolutions.size(); ++k) {
    truth.stamps_s[k] += 600.0;
    for (auto& point : truth.revolutions[k].points) point.stamp_s += 600.0;
    truth.revolutions[k].start_stamp_s += 600.0;
    truth.revolutions[k].end_stamp_s += 600.0;
  }
  LidarOdometry odometry;
  for (std::size_t k = 0; k < truth.revolutions.size(); ++k) {
    auto revolution = truth.revolutions[k];
    const OdometryResult result =
        odometry.add(revolution, truth.stamps_s[k], kPeriod, /*new_segment=*/k == 10);
    ASSERT_TRUE(result.registered) << k << ": " << result.failure;
    if (k == 10) {
      EXPECT_TRUE(result.new_segment);
      // The prediction is the last pose, not 600 s of driving.
      EXPECT_LT(error_of(truth, k - 1, result.T_world_predicted).translation_m, 0.05);
    }
    EXPECT_LT(error_of(truth, k, result.T_world_sensor).translation_m, 0.03) << k;
  }
}

TEST(Odometry, RegistersStopAndGoAcquisitionsTurningInACorner) {
  // Two revolutions at rest per stop, stops 2.5 m apart, the heading turning 20 deg between the
  // third and the fourth stop.
  const auto scene = town();
  test::SyntheticSensor sensor;
  sensor.azimuth_step_deg = 0.2;
  sensor.noise_m = 0.03;
  sensor.period_s = kPeriod;
  Drive truth;
  Eigen::Isometry3d pose = test::sensor_pose_over_ground({0.0, 0.0, 1.0}, 1.73, -15.0, 0.0, 0.0);
  for (int stop = 0; stop < 6; ++stop) {
    for (int r = 0; r < 2; ++r) {
      sensor.T_world_sensor = pose;
      sensor.start_stamp_s = 100.0 + 3.0 * stop + kPeriod * r;
      sensor.seed = 10 * stop + r;
      truth.revolutions.push_back(test::make_revolution(scene, sensor));
      truth.T_world_sensor.push_back(pose);
      truth.stamps_s.push_back(sensor.start_stamp_s + 0.5 * kPeriod);
    }
    const double turn = stop == 2 ? 20.0 * kDeg : 0.0;
    Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
    step.translation() = Eigen::Vector3d(2.5, 0.0, 0.0);
    step.linear() = Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    pose = pose * step;
  }
  LidarOdometry odometry;
  for (std::size_t k = 0; k < truth.revolutions.size(); ++k) {
    auto revolution = truth.revolutions[k];
    const OdometryResult result = odometry.add(revolution, truth.stamps_s[k], kPeriod);
    ASSERT_TRUE(result.registered) << k << ": " << result.failure;
    EXPECT_EQ(result.across_gap, k > 0 && k % 2 == 0) << k;
    const PoseError error = error_of(truth, k, result.T_world_sensor);
    EXPECT_LT(error.translation_m, 0.03) << k;
    EXPECT_LT(error.rotation_deg, 0.1) << k;
  }
}

TEST(Odometry, GivesTheSamePosesAtAnyThreadCount) {
  const Drive truth = drive(town(), 8, 6.0, 0.2);
  const auto run = [&](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    LidarOdometry odometry;
    std::vector<Eigen::Isometry3d> poses;
    for (std::size_t k = 0; k < truth.revolutions.size(); ++k) {
      auto revolution = truth.revolutions[k];
      poses.push_back(odometry.add(revolution, truth.stamps_s[k], kPeriod).T_world_sensor);
    }
    return poses;
  };
  const auto one = run(1);
  const auto two = run(2);
  for (std::size_t k = 0; k < one.size(); ++k)
    EXPECT_EQ(one[k].matrix(), two[k].matrix()) << k;  // bit for bit
}

TEST(Odometry, TooFewCorrespondencesFailWithTheReasonAndThePredictedPose) {
  const Drive truth = drive(town(), 3, 6.0, 0.0);
  LidarOdometry odometry;
  auto first = truth.revolutions[0];
  odometry.add(first, truth.stamps_s[0], kPeriod);
  sensor::Revolution empty;  // e.g. every return lost
  empty.start_stamp_s = truth.revolutions[1].start_stamp_s;
  empty.end_stamp_s = truth.revolutions[1].end_stamp_s;
  const OdometryResult result = odometry.add(empty, truth.stamps_s[1], kPeriod);
  EXPECT_FALSE(result.registered);
  EXPECT_NE(result.failure.find("correspondences"), std::string::npos) << result.failure;
  EXPECT_TRUE(result.T_world_sensor.isApprox(result.T_world_predicted));
}

// The six real KITTI HDL-64E scans (no per-point times: deskewed from the azimuth; no ground
// truth exists for them): the chained motion over the five steps against an independent
// point-to-plane ICP written in the test (tests/mapping/reference_icp.hpp).
TEST(OdometryKitti, ChainedMotionAgreesWithAnIndependentPointToPlaneIcp) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto scans = test::kitti_scans();
  LidarOdometry odometry{OdometryConfig{}};
  Eigen::Isometry3d T_odometry = Eigen::Isometry3d::Identity();
  for (std::size_t k = 0; k < scans.size(); ++k) {
    auto revolution = scans[k];
    const OdometryResult result = odometry.add(revolution, kPeriod * double(k), kPeriod);
    ASSERT_TRUE(result.registered) << k << ": " << result.failure;
    EXPECT_TRUE(result.degenerate.empty()) << k << ": " << result.degenerate.front().name();
    T_odometry = result.T_world_sensor;
  }
  // The reference registers each scan onto the first directly (chaining scan-to-scan
  // registrations adds up their small biases), from the previous result advanced by its step.
  Eigen::Isometry3d T_reference = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
  for (std::size_t k = 1; k < scans.size(); ++k) {
    const Eigen::Isometry3d T = test::reference_icp(scans[0], scans[k], T_reference * step);
    step = T_reference.inverse() * T;
    T_reference = T;
  }
  const Eigen::Vector3d t = T_odometry.translation(), t_reference = T_reference.translation();
  const double rotation_deg =
      Eigen::AngleAxisd(T_reference.linear().transpose() * T_odometry.linear()).angle() / kDeg;
  RecordProperty("translation_difference_percent",
                 std::to_string(100.0 * (t - t_reference).norm() / t_reference.norm()));
  RecordProperty("rotation_difference_deg", std::to_string(rotation_deg));
  EXPECT_GT(t_reference.x(), 3.0);  // the car drives ahead at ~7.5 m/s
  EXPECT_LT((t - t_reference).norm() / t_reference.norm(), 0.01)
      << "odometry " << t.transpose() << " m, reference " << t_reference.transpose() << " m";
  EXPECT_LT(rotation_deg, 0.1);
}

TEST(OdometryConfig, RejectsNonsense) {
  OdometryConfig config;
  config.max_range_m = 1.0;
  EXPECT_THROW(config.validate(), ConfigError);
  config = {};
  config.map.voxel_size_m = 0.0;
  EXPECT_THROW(LidarOdometry{config}, ConfigError);
  config = {};
  config.gap_screen_iterations = config.max_iterations + 1;
  EXPECT_THROW(config.validate(), ConfigError);
}

}  // namespace
}  // namespace zenea::mapping
