// `zenea eval-trajectory` on the real KITTI odometry ground truth of sequence 00 (camera poses):
// the velodyne-camera calibration is applied, the metrics see what was done to an estimate, and
// inputs that do not fit give clear errors.

#include "tools/evaluation/trajectory_evaluation.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "sensor_model/trajectory.hpp"
#include "tests/test_support.hpp"

namespace zenea::evaluation {
namespace {

// Tr (velodyne -> cam0) of KITTI odometry sequences 00-02, from the sequence's calib.txt as
// quoted in ../shared/data/kitti_odometry_poses/README.md.
constexpr const char* kTrLine =
    "Tr: 4.276802385584e-04 -9.999672484946e-01 -8.084491683471e-03 -1.198459927713e-02 "
    "-7.210626507497e-03 8.081198471645e-03 -9.999413164504e-01 -5.403984729748e-02 "
    "9.999738645903e-01 4.859485810390e-04 -7.206933692422e-03 -2.921968648686e-01";

std::filesystem::path truth_poses() {
  return test::shared_data("kitti_odometry_poses/KITTI_00_gt_poses.txt");
}
std::filesystem::path truth_times() {
  return test::shared_data("kitti_odometry_poses/KITTI_00_times.txt");
}

std::filesystem::path write_calib(const std::filesystem::path& dir) {
  const auto path = dir / "calib.txt";
  std::ofstream(path) << "P0: 7.188560000000e+02 0 6.071928000000e+02 0 0 7.188560000000e+02 "
                         "1.852157000000e+02 0 0 0 1 0\n"
                      << kTrLine << "\n";
  return path;
}

std::vector<double> sequence_stamps() {
  std::ifstream in(truth_times());
  std::vector<double> stamps;
  for (double stamp = 0.0; in >> stamp;) stamps.push_back(stamp);
  return stamps;
}

/// The first `count` truth poses seen from the velodyne (Tr^-1 P Tr) at the sequence's stamps,
/// with `scale` applied to every position: what a mapper with that scale error would estimate.
sensor::Trajectory velodyne_estimate(std::size_t count, double scale) {
  std::istringstream tr_fields(std::string(kTrLine).substr(3));
  Eigen::Isometry3d T_cam_velo = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) tr_fields >> T_cam_velo.matrix()(r, c);
  const auto camera = sensor::read_kitti_poses(truth_poses(), sequence_stamps());
  sensor::Trajectory estimate;
  for (std::size_t i = 0; i < count; ++i) {
    Eigen::Isometry3d T = T_cam_velo.inverse() * camera.poses()[i].T_world_sensor * T_cam_velo;
    T.translation() *= scale;
    estimate.append({camera.poses()[i].stamp_s, T});
  }
  return estimate;
}

TrajectoryEvaluationConfig config_for(const std::filesystem::path& estimate,
                                      const std::filesystem::path& dir) {
  TrajectoryEvaluationConfig config;
  config.estimate = estimate;
  config.truth = truth_poses();
  config.kitti_calib = write_calib(dir);
  return config;
}

TEST(EvalTrajectory, CalibrationPutsTheTruthInTheVelodyneFrame) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_odometry_poses");
  const auto dir = test::scratch_dir();
  sensor::write_kitti_poses(velodyne_estimate(50, 1.0), dir / "estimate.txt");
  const auto evaluation = evaluate_trajectory(config_for(dir / "estimate.txt", dir));
  // The car drives forward at the start of sequence 00 (0.86 m per frame, README): forward is the
  // camera's +z but the velodyne's +x.
  const Eigen::Vector3d step = evaluation.truth.poses()[1].T_world_sensor.translation();
  EXPECT_NEAR(step.x(), 0.86, 0.05);
  EXPECT_LT(std::abs(step.y()), 0.06);
  EXPECT_LT(std::abs(step.z()), 0.06);
  EXPECT_TRUE(evaluation.truth_in_velodyne_frame);
  EXPECT_EQ(evaluation.matching, PoseMatching::kByIndex);
}

TEST(EvalTrajectory, ExactEstimateHasNoErrorAndWithoutCalibrationAGreatOne) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_odometry_poses");
  const auto dir = test::scratch_dir();
  sensor::write_kitti_poses(velodyne_estimate(300, 1.0), dir / "estimate.txt");
  auto config = config_for(dir / "estimate.txt", dir);
  const auto exact = evaluate_trajectory(config);
  // The file's 6-7 significant digits leave its rotations orthonormal to ~1e-6 only.
  EXPECT_LT(exact.errors.ate_unaligned_m.max, 1e-4);
  EXPECT_LT(exact.errors.rpe_rotation_deg.max, 1e-4);
  EXPECT_GT(exact.errors.path_length_m, 200.0);

  config.kitti_calib.clear();  // camera truth against a velodyne estimate: the frames disagree
  const auto uncalibrated = evaluate_trajectory(config);
  EXPECT_GT(uncalibrated.errors.ate_first_pose_m.rmse, 10.0);
}

TEST(EvalTrajectory, ScaleErrorShowsAsDriftProportionalToIt) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_odometry_poses");
  // A scale error s moves each segment's end by (s - 1) times the segment's chord, which is at
  // most its path length: the drift is linear in s - 1 and at most (s - 1) x 100 %.
  const auto dir = test::scratch_dir();
  const auto drift = [&](double scale) {
    sensor::write_kitti_poses(velodyne_estimate(2000, scale), dir / "estimate.txt");
    const auto evaluation = evaluate_trajectory(config_for(dir / "estimate.txt", dir));
    EXPECT_EQ(evaluation.errors.segment_lengths_m.size(), 8u);  // KITTI's 100..800 m fit
    EXPECT_LT(evaluation.errors.drift_rotation_deg_per_100m, 1e-4);
    return evaluation.errors.drift_translation_percent;
  };
  const double two_percent = drift(1.02);
  EXPECT_GT(two_percent, 1.0);
  EXPECT_LE(two_percent, 2.0);
  EXPECT_NEAR(drift(1.04), 2.0 * two_percent, 1e-3);
}

TEST(EvalTrajectory, TumEstimateIsMatchedByTimestampWithTheSequenceTimes) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_odometry_poses");
  const auto dir = test::scratch_dir();
  sensor::write_tum_poses(velodyne_estimate(100, 1.0), dir / "estimate.txt");
  auto config = config_for(dir / "estimate.txt", dir);
  config.truth_times = truth_times();
  const auto evaluation = evaluate_trajectory(config);
  EXPECT_EQ(evaluation.matching, PoseMatching::kByStamp);
  EXPECT_LT(evaluation.errors.ate_unaligned_m.max, 1e-4);
}

TEST(EvalTrajectory, OffsetMatchesASubsequence) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_odometry_poses");
  const auto dir = test::scratch_dir();
  const auto full = velodyne_estimate(120, 1.0);
  sensor::Trajectory tail;  // poses 20.. of the sequence, re-based on pose 20 as a mapper would
  const Eigen::Isometry3d base_inverse = full.poses()[20].T_world_sensor.inverse();
  for (std::size_t i = 20; i < full.size(); ++i)
    tail.append({full.poses()[i].stamp_s, base_inverse * full.poses()[i].T_world_sensor});
  sensor::write_kitti_poses(tail, dir / "estimate.txt");
  auto config = config_for(dir / "estimate.txt", dir);
  config.truth_offset = 20;
  EXPECT_LT(evaluate_trajectory(config).errors.ate_first_pose_m.max, 1e-4);
  config.truth_offset = 0;  // misaligned by 20 frames: ~17 m off
  EXPECT_GT(evaluate_trajectory(config).errors.ate_first_pose_m.max, 5.0);
}

TEST(EvalTrajectoryCommand, WritesTheReportAndPlots) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_odometry_poses");
  const auto dir = test::scratch_dir();
  sensor::write_kitti_poses(velodyne_estimate(200, 1.0), dir / "estimate.txt");
  const auto result =
      test::run_cli("eval-trajectory '" + (dir / "estimate.txt").string() + "' --truth '" +
                    truth_poses().string() + "' --calib '" + write_calib(dir).string() + "' -o '" +
                    (dir / "report").string() + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find("ATE first-pose aligned: rmse 0.000 m"), std::string::npos)
      << result.output;
  for (const char* file : {"trajectory_report.md", "trajectory_report.json", "trajectories.png",
                           "error_vs_distance.png"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "report" / file)) << file;
  }
}

TEST(EvalTrajectoryCommand, InputsThatDoNotFitAreNamed) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_odometry_poses");
  const auto dir = test::scratch_dir();
  sensor::write_kitti_poses(velodyne_estimate(30, 1.0), dir / "estimate.txt");
  sensor::write_kitti_poses(velodyne_estimate(10, 1.0), dir / "short_truth.txt");
  const auto estimate = "'" + (dir / "estimate.txt").string() + "'";

  auto result = test::run_cli("eval-trajectory " + estimate + " --truth '" +
                              (dir / "short_truth.txt").string() + "' -o '" + dir.string() + "'");
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_NE(result.output.find("differ in length"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("short_truth.txt"), std::string::npos) << result.output;

  std::ofstream(dir / "no_tr.txt") << "P0: 1 0 0 0 0 1 0 0 0 0 1 0\n";
  result =
      test::run_cli("eval-trajectory " + estimate + " --truth '" + truth_poses().string() +
                    "' --calib '" + (dir / "no_tr.txt").string() + "' -o '" + dir.string() + "'");
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_NE(result.output.find("no_tr.txt: no \"Tr:\" line"), std::string::npos) << result.output;

  sensor::write_tum_poses(velodyne_estimate(30, 1.0), dir / "estimate_tum.txt");
  result = test::run_cli("eval-trajectory '" + (dir / "estimate_tum.txt").string() + "' --truth '" +
                         truth_poses().string() + "' -o '" + dir.string() + "'");
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_NE(result.output.find("--truth-times"), std::string::npos) << result.output;

  std::ofstream(dir / "broken.txt") << "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0\n";
  result = test::run_cli("eval-trajectory " + estimate + " --truth '" +
                         (dir / "broken.txt").string() + "' -o '" + dir.string() + "'");
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_NE(result.output.find("broken.txt:2: expected 12 numbers"), std::string::npos)
      << result.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "trajectory_report.md"));
}

}  // namespace
}  // namespace zenea::evaluation
