#include "tools/evaluation/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "mapping/occupancy_raster.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::evaluation {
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

/// A grid of `rows` x `cols` cells, all `value` (mapping::Occupancy).
cv::Mat grid(int rows, int cols, std::uint8_t value) {
  return cv::Mat(rows, cols, CV_8U, cv::Scalar(value));
}

TEST(ScoreGrid, AWallSeenFromOneSideIsScoredOnTheCellsTheTruthKnows) {
  // A wall along row 5 (columns 2..7), seen from below: the rows below are free, the rows
  // behind it (above in the picture) unknown. The estimate marks the wall, one cell of the
  // free ground, and fills the unseen side with obstacles: the unseen side is not scored.
  cv::Mat truth = grid(10, 10, mapping::kUnknown);
  truth(cv::Rect(0, 6, 10, 4)).setTo(mapping::kFree);
  truth(cv::Rect(2, 5, 6, 1)).setTo(mapping::kOccupied);
  cv::Mat estimate = grid(10, 10, mapping::kFree);
  estimate(cv::Rect(0, 0, 10, 5)).setTo(mapping::kOccupied);  // behind the wall: not scored
  estimate(cv::Rect(2, 5, 6, 1)).setTo(mapping::kOccupied);
  estimate.at<std::uint8_t>(8, 8) = mapping::kOccupied;  // one false obstacle on free ground
  const auto scores = score_grid(estimate, truth);
  EXPECT_EQ(scores.exact.true_positives, 6u);
  EXPECT_EQ(scores.exact.false_positives, 1u);
  EXPECT_EQ(scores.exact.false_negatives, 0u);
  EXPECT_EQ(scores.exact.true_negatives, 4u * 10u - 1u);
  EXPECT_DOUBLE_EQ(scores.exact.iou(), 6.0 / 7.0);
}

TEST(ScoreGrid, AnEstimatedUnknownOnAKnownObstacleIsMissed) {
  cv::Mat truth = grid(4, 4, mapping::kFree);
  truth.at<std::uint8_t>(1, 1) = mapping::kOccupied;
  cv::Mat estimate = grid(4, 4, mapping::kUnknown);  // the estimate abstains everywhere
  const auto scores = score_grid(estimate, truth);
  EXPECT_EQ(scores.exact.false_negatives, 1u);
  EXPECT_EQ(scores.exact.true_negatives, 15u);
  EXPECT_DOUBLE_EQ(scores.exact.iou(), 0.0);
}

TEST(ScoreGrid, OneCellOfToleranceForgivesAShiftByOneCellOnly) {
  cv::Mat truth = grid(10, 10, mapping::kFree);
  truth(cv::Rect(2, 4, 4, 1)).setTo(mapping::kOccupied);  // 4 cells in row 4
  cv::Mat shifted_one = grid(10, 10, mapping::kFree);
  shifted_one(cv::Rect(2, 5, 4, 1)).setTo(mapping::kOccupied);  // one row off
  const auto one = score_grid(shifted_one, truth);
  EXPECT_EQ(one.exact.true_positives, 0u);
  EXPECT_DOUBLE_EQ(one.exact.iou(), 0.0);
  EXPECT_EQ(one.estimated_matched, 4u);
  EXPECT_EQ(one.true_matched, 4u);
  EXPECT_DOUBLE_EQ(one.tolerant_iou(), 1.0);
  cv::Mat shifted_two = grid(10, 10, mapping::kFree);
  shifted_two(cv::Rect(2, 6, 4, 1)).setTo(mapping::kOccupied);  // two rows off
  const auto two = score_grid(shifted_two, truth);
  EXPECT_EQ(two.estimated_matched, 0u);
  EXPECT_DOUBLE_EQ(two.tolerant_iou(), 0.0);
  // Half the cells found, every estimate right: recall 1/2, precision 1, F1 2/3, IoU 1/2.
  cv::Mat half = grid(10, 10, mapping::kFree);
  half(cv::Rect(2, 3, 2, 1)).setTo(mapping::kOccupied);
  const auto h = score_grid(half, truth);
  EXPECT_DOUBLE_EQ(h.tolerant_precision(), 1.0);
  EXPECT_DOUBLE_EQ(h.tolerant_recall(), 3.0 / 4.0);  // the third cell is within one of them
  EXPECT_NEAR(h.tolerant_iou(), h.tolerant_f1() / (2.0 - h.tolerant_f1()), 1e-12);
  EXPECT_THROW(score_grid(grid(3, 3, 0), truth), std::invalid_argument);
}

TEST(Coverage, CountsTheFootprintInTheCellsTheMapSaw) {
  // A building's whole footprint (4 x 4 cells), of which the map saw the front row only and
  // marks it: a quarter of the footprint it saw is all it saw, coverage 4 / 4 over the seen
  // cells; the interior the map never saw does not count against it.
  cv::Mat footprint = grid(8, 8, mapping::kFree);
  footprint(cv::Rect(2, 2, 4, 4)).setTo(mapping::kOccupied);
  cv::Mat estimate = grid(8, 8, mapping::kUnknown);
  estimate(cv::Rect(0, 5, 8, 3)).setTo(mapping::kFree);
  estimate(cv::Rect(2, 5, 4, 1)).setTo(mapping::kOccupied);
  EXPECT_EQ(coverage(estimate, footprint).footprint_cells, 4u);
  EXPECT_DOUBLE_EQ(coverage(estimate, footprint).fraction(), 1.0);
  estimate(cv::Rect(0, 0, 8, 5)).setTo(mapping::kFree);  // it saw the interior, and missed it
  EXPECT_DOUBLE_EQ(coverage(estimate, footprint).fraction(), 4.0 / 16.0);
}

TEST(FailureFlags, StepErrorsAreTheDisplacementAtTheLever) {
  // The estimate misses 0.1 m of step 3 and turns 0.01 rad too much at step 6.
  sensor::Trajectory truth = straight_line(10, 1.0), estimate;
  double x = 0.0, yaw = 0.0;
  for (int i = 0; i < 10; ++i) {
    if (i > 0) x += i == 3 ? 0.9 : 1.0;
    if (i == 6) yaw += 0.01;
    estimate.append(planar_pose(i, x, 0.0, yaw));
  }
  const auto errors = step_displacement_errors_m(estimate, truth, 20.0);
  ASSERT_EQ(errors.size(), 10u);
  EXPECT_DOUBLE_EQ(errors[0], 0.0);
  EXPECT_NEAR(errors[3], 0.1, 1e-9);
  EXPECT_NEAR(errors[6], 20.0 * 0.01, 1e-9);
  EXPECT_NEAR(errors[7], 0.01 * 1.0, 1e-6);  // the heading error turns the next step a little
  // Revolutions 3 and 6 flagged; the limit of 0.15 m makes 6 wrong, 3 not: one of each.
  std::vector<bool> flagged(10, false);
  flagged[3] = flagged[6] = true;
  const auto scores = score_failure_flags(flagged, errors, {0.15, 20.0});
  EXPECT_EQ(scores.true_positives, 1u);
  EXPECT_EQ(scores.false_positives, 1u);
  EXPECT_EQ(scores.false_negatives, 0u);
  EXPECT_EQ(scores.true_negatives, 7u);
  EXPECT_THROW(score_failure_flags({true}, errors, {}), InputError);
}

}  // namespace
}  // namespace zenea::evaluation
