#pragma once
// Accuracy metrics of the mapper against ground truth: ground plane, ground segmentation,
// occupancy grids and trajectories. Pure functions of estimates and truths; the file formats and
// the report live in tools/ (zenea eval), the scene-surface distance in sim/.

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "sensor_model/trajectory.hpp"

namespace zenea::mapping {

/// Median, 95th percentile (nearest rank) and maximum of a sample; all 0 with count 0.
struct Summary {
  std::size_t count = 0;
  double mean = 0.0;
  double rmse = 0.0;
  double median = 0.0;
  double p95 = 0.0;
  double max = 0.0;
};
Summary summarize(std::vector<double> values);

/// Angle between two plane normals in degrees (sign of the normals ignored) and height error.
struct PlaneError {
  double normal_angle_deg = 0.0;
  double height_error_m = 0.0;  // estimated minus true
};
PlaneError plane_error(const Eigen::Vector3d& normal_estimated, double height_estimated_m,
                       const Eigen::Vector3d& normal_true, double height_true_m);

/// Binary classification counts and the derived scores (0 when undefined).
struct BinaryScores {
  std::uint64_t true_positives = 0;
  std::uint64_t false_positives = 0;
  std::uint64_t false_negatives = 0;
  std::uint64_t true_negatives = 0;
  double precision() const;
  double recall() const;
  double f1() const;
  double iou() const;
  BinaryScores& operator+=(const BinaryScores& other);
};
/// Element-wise comparison of two equally long label vectors (non-zero = positive).
BinaryScores compare_labels(const std::vector<std::uint8_t>& estimated,
                            const std::vector<std::uint8_t>& truth);

/// Trajectory errors of `estimated` against `truth`, matched by stamp (truth interpolated at
/// each estimated stamp; estimated stamps outside the truth's span are an InputError).
struct TrajectoryErrors {
  Summary ate_unaligned_m;    // translation error, both trajectories as given
  Summary ate_first_pose_m;   // after mapping the estimate's first pose onto the truth's
  Summary ate_best_fit_m;     // after the least-squares rigid alignment (Umeyama, no scale)
  Summary rpe_translation_m;  // per consecutive step
  Summary rpe_rotation_deg;   // per consecutive step
  // Estimated over true step length, per step whose true length exceeds kScaleMinStep_m: the
  // registration's scale error (1 = none; 0.8 = it reads 80 % of the motion). 0 if no step is
  // that long.
  Summary step_scale;
  static constexpr double kScaleMinStep_m = 0.2;
  double drift_translation_percent = 0.0;  // KITTI-style, averaged over the segment lengths
  double drift_rotation_deg_per_100m = 0.0;
  std::vector<double> segment_lengths_m;     // those used for the drift
  double path_length_m = 0.0;                // of the truth, over the matched stamps
  std::vector<double> distance_travelled_m;  // per matched pose, along the truth
  std::vector<double> error_first_pose_m;    // per matched pose, first-pose aligned
};
/// `segment_lengths_m` empty chooses KITTI's 100..800 m where they fit, else fractions (10 %,
/// 20 %, ..., 50 %) of the path length; none (drift 0, no lengths) on a path under 10 m.
TrajectoryErrors trajectory_errors(const sensor::Trajectory& estimated,
                                   const sensor::Trajectory& truth,
                                   std::vector<double> segment_lengths_m = {});

}  // namespace zenea::mapping
