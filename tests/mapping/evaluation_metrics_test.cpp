#include "mapping/evaluation_metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {
namespace {

sensor::StampedPose planar_pose(double stamp_s, double x_m, double y_m, double yaw_rad) {
  sensor::StampedPose pose;
  pose.stamp_s = stamp_s;
  pose.T_world_sensor =
      Eigen::Translation3d(x_m, y_m, 0.0) * Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ());
  return pose;
}

sensor::Trajectory straight_line(std::size_t poses, double step_m, double offset_x_m = 0.0) {
  sensor::Trajectory trajectory;
  for (std::size_t i = 0; i < poses; ++i) {
    trajectory.append(planar_pose(static_cast<double>(i),
                                  offset_x_m + step_m * static_cast<double>(i), 0.0, 0.0));
  }
  return trajectory;
}

TEST(Summarize, GivesMedianPercentileAndMax) {
  std::vector<double> values;
  for (int i = 1; i <= 100; ++i) values.push_back(i);
  const auto summary = summarize(values);
  EXPECT_EQ(summary.count, 100u);
  EXPECT_DOUBLE_EQ(summary.median, 50.5);
  EXPECT_DOUBLE_EQ(summary.p95, 95.0);
  EXPECT_DOUBLE_EQ(summary.max, 100.0);
  EXPECT_DOUBLE_EQ(summary.mean, 50.5);
}

TEST(PlaneError, MeasuresAngleBetweenNormalsIgnoringSign) {
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d tilted(std::sin(0.1), 0.0, std::cos(0.1));
  const auto error = plane_error(-tilted, 1.80, up, 1.75);
  EXPECT_NEAR(error.normal_angle_deg, 0.1 * 180.0 / std::numbers::pi, 1e-9);
  EXPECT_NEAR(error.height_error_m, 0.05, 1e-12);
}

TEST(BinaryScores, CountsAndScores) {
  const auto scores = compare_labels({1, 1, 0, 0, 1}, {1, 0, 1, 0, 1});
  EXPECT_EQ(scores.true_positives, 2u);
  EXPECT_EQ(scores.false_positives, 1u);
  EXPECT_EQ(scores.false_negatives, 1u);
  EXPECT_EQ(scores.true_negatives, 1u);
  EXPECT_DOUBLE_EQ(scores.precision(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(scores.recall(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(scores.iou(), 0.5);
  EXPECT_THROW(compare_labels({1}, {1, 0}), InputError);
}

TEST(TrajectoryErrors, PerfectEstimateHasNoError) {
  const auto truth = straight_line(50, 2.0);
  const auto errors = trajectory_errors(truth, truth);
  EXPECT_NEAR(errors.ate_unaligned_m.max, 0.0, 1e-12);
  EXPECT_NEAR(errors.rpe_translation_m.max, 0.0, 1e-12);
  EXPECT_NEAR(errors.drift_translation_percent, 0.0, 1e-9);
  EXPECT_NEAR(errors.path_length_m, 98.0, 1e-9);
}

TEST(TrajectoryErrors, FirstPoseAlignmentRemovesAConstantOffset) {
  const auto errors = trajectory_errors(straight_line(20, 1.0, 5.0), straight_line(20, 1.0));
  EXPECT_NEAR(errors.ate_unaligned_m.median, 5.0, 1e-9);
  EXPECT_NEAR(errors.ate_first_pose_m.max, 0.0, 1e-9);
}

TEST(TrajectoryErrors, BestFitAlignmentRemovesARigidMotion) {
  sensor::Trajectory truth;
  sensor::Trajectory rotated;
  const Eigen::Isometry3d motion =
      Eigen::Translation3d(3, -2, 0) * Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ());
  for (int i = 0; i < 20; ++i) {
    const auto pose = planar_pose(i, i, 0.1 * i * i, 0.05 * i);
    truth.append(pose);
    rotated.append({pose.stamp_s, motion * pose.T_world_sensor});
  }
  const auto errors = trajectory_errors(rotated, truth);
  EXPECT_GT(errors.ate_unaligned_m.max, 1.0);
  EXPECT_NEAR(errors.ate_best_fit_m.max, 0.0, 1e-9);
}

TEST(TrajectoryErrors, ScaleErrorShowsAsTranslationDrift) {
  // The estimate travels 1.1 m per true metre: 10 % translation drift over any segment.
  const auto errors =
      trajectory_errors(straight_line(101, 1.1), straight_line(101, 1.0), {10.0, 50.0});
  EXPECT_NEAR(errors.drift_translation_percent, 10.0, 1e-6);
  EXPECT_NEAR(errors.drift_rotation_deg_per_100m, 0.0, 1e-9);
  EXPECT_NEAR(errors.rpe_translation_m.median, 0.1, 1e-9);
  EXPECT_NEAR(errors.step_scale.median, 1.1, 1e-9);
}

TEST(TrajectoryErrors, StepScaleIsTheShareOfEachStepTheEstimateReads) {
  // A registration that reads 80 % of every 0.5 m step; steps of a stationary start (0.1 m
  // true, shorter than kScaleMinStep_m) are left out.
  sensor::Trajectory truth, estimate;
  double true_x = 0.0;
  for (int i = 0; i < 30; ++i) {
    const double step_m = i < 10 ? 0.1 : 0.5;
    true_x += i == 0 ? 0.0 : step_m;
    truth.append(planar_pose(i, true_x, 0.0, 0.0));
    estimate.append(planar_pose(i, 0.8 * true_x, 0.0, 0.0));
  }
  const auto errors = trajectory_errors(estimate, truth);
  EXPECT_EQ(errors.step_scale.count, 20u);
  EXPECT_NEAR(errors.step_scale.median, 0.8, 1e-9);
  EXPECT_NEAR(errors.step_scale.max, 0.8, 1e-9);
}

TEST(TrajectoryErrors, HeadingErrorShowsAsRotationPerStep) {
  sensor::Trajectory estimate;
  for (int i = 0; i < 10; ++i) estimate.append(planar_pose(i, i, 0.0, 0.01 * i));
  const auto errors = trajectory_errors(estimate, straight_line(10, 1.0));
  EXPECT_NEAR(errors.rpe_rotation_deg.median, 0.01 * 180.0 / std::numbers::pi, 1e-9);
}

TEST(TrajectoryErrors, RejectsStampsThatDoNotOverlap) {
  sensor::Trajectory late;
  late.append(planar_pose(100.0, 0, 0, 0));
  late.append(planar_pose(101.0, 1, 0, 0));
  EXPECT_THROW(trajectory_errors(late, straight_line(10, 1.0)), InputError);
}

}  // namespace
}  // namespace zenea::mapping
