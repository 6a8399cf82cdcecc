#pragma once
// The metrics of the evaluation, one function each: pure functions of an estimate and a truth
// (ground plane, ground segmentation, occupancy grids, coverage, trajectories, failure flags).
// What each truth is and why: docs/evaluation.md. The truths themselves are built in
// tools/evaluation/observable_truth.hpp, the scene-surface distance in sim/surface_distance.hpp.

#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "sensor_model/trajectory.hpp"

namespace zenea::evaluation {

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

/// Occupancy grids: an estimate and a truth on the same cells, CV_8U, each cell a
/// mapping::Occupancy (kFree 0, kOccupied 1, kUnknown 2). Positive = occupied.
struct GridScores {
  /// Cell by cell, on the cells the truth knows; an estimated unknown counts as not occupied
  /// (abstaining is no way to score).
  BinaryScores exact;
  /// With a one-cell tolerance: an estimated occupied cell is right when the truth has an
  /// occupied cell within one cell of it (8-neighbourhood), a true occupied cell is found when
  /// the estimate has one within one cell of it. Precision and recall are those two shares;
  /// F1 from them and IoU = F1 / (2 - F1), which is the exact IoU when the tolerance is 0.
  std::uint64_t estimated_occupied = 0, estimated_matched = 0;
  std::uint64_t true_occupied = 0, true_matched = 0;
  double tolerant_precision() const;
  double tolerant_recall() const;
  double tolerant_f1() const;
  double tolerant_iou() const;
  GridScores& operator+=(const GridScores& other);
};
/// Throws std::invalid_argument when the grids differ in size or type.
GridScores score_grid(const cv::Mat& estimated, const cv::Mat& truth);

/// Coverage of the scene's obstacle footprint: of the cells the estimate knows (seen, free or
/// occupied) where `footprint` (every obstacle surface in a height window, seen or not: the
/// simulator's occupancy raster resampled onto the estimate's cells) is occupied, the share the
/// estimate marks occupied. Hidden faces and building interiors keep it well below 1 for any
/// mapper; it says how much of the scene a map holds, not how right it is.
struct Coverage {
  std::uint64_t footprint_cells = 0;  // footprint occupied, estimate known
  std::uint64_t covered_cells = 0;    // ... and the estimate occupied
  double fraction() const;
  Coverage& operator+=(const Coverage& other);
};
Coverage coverage(const cv::Mat& estimated, const cv::Mat& footprint);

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

/// Failure detection: the mapper's per-revolution health flags against the truth's error of the
/// step that placed each revolution. A step is wrong when its error moves a point `lever_m` from
/// the sensor by more than `max_displacement_m` (translation error + lever x rotation error):
/// by default one grid cell (0.2 m) at half the local map's reach (20 m), the error that smears
/// the maps. Positive = flagged (health other than "ok") / wrong.
struct StepErrorLimit {
  double max_displacement_m = 0.2;
  double lever_m = 20.0;
  void validate() const;  // both > 0; ConfigError naming the field
};
/// Per revolution i >= 1 of `estimated` (matched by stamp against `truth`): the displacement
/// the error of the step i-1 -> i causes at the lever (element 0 is 0: the first revolution has
/// no step).
std::vector<double> step_displacement_errors_m(const sensor::Trajectory& estimated,
                                               const sensor::Trajectory& truth, double lever_m);
/// `flagged[i]` against `step_error_m[i] > limit.max_displacement_m`, over revolutions 1..n-1.
/// Throws InputError when the sizes differ.
BinaryScores score_failure_flags(const std::vector<bool>& flagged,
                                 const std::vector<double>& step_error_m,
                                 const StepErrorLimit& limit);

}  // namespace zenea::evaluation
