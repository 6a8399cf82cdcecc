#pragma once
// `zenea eval-trajectory`: an estimated trajectory (the mapper's trajectory_kitti.txt or
// trajectory_tum.txt) against a ground-truth pose file, for real recordings where no simulator
// truth exists. KITTI odometry ground truth gives the left camera's poses; with the sequence's
// calib.txt the truth is moved into the velodyne frame the mapper estimates:
// T_velo_i = Tr^-1 * P_i * Tr (KITTI odometry devkit, readme.txt). Protocol: docs/evaluation.md.

#include <Eigen/Geometry>
#include <filesystem>
#include <optional>
#include <string>

#include "sensor_model/trajectory.hpp"
#include "tools/evaluation/metrics.hpp"

namespace zenea::evaluation {

struct TrajectoryEvaluationConfig {
  std::filesystem::path estimate;     // KITTI (12 numbers a line) or TUM (8), detected
  std::filesystem::path truth;        // KITTI or TUM, detected
  std::filesystem::path truth_times;  // KITTI times.txt (one stamp a line), optional
  std::filesystem::path kitti_calib;  // calib.txt with the "Tr:" line, optional
  std::size_t truth_offset = 0;       // truth pose index of the estimate's first pose
  void validate() const;
};

/// How the two trajectories were put side by side.
enum class PoseMatching { kByIndex, kByStamp };

struct TrajectoryEvaluation {
  TrajectoryEvaluationConfig config;
  PoseMatching matching = PoseMatching::kByIndex;
  bool truth_in_velodyne_frame = false;  // Tr applied
  std::size_t truth_poses_in_file = 0;
  sensor::Trajectory estimate;  // as read (stamps replaced by the truth's when by index)
  sensor::Trajectory truth;     // in the estimate's frame, the matched span
  TrajectoryErrors errors;
};

/// Reads both files and measures; InputError names the file and what does not match.
TrajectoryEvaluation evaluate_trajectory(const TrajectoryEvaluationConfig& config);

/// trajectory_report.md, trajectory_report.json, trajectories.png and error_vs_distance.png.
void write_trajectory_report(const TrajectoryEvaluation& evaluation,
                             const std::filesystem::path& out_dir);

/// The short table printed at the end of the command.
std::string trajectory_headline(const TrajectoryEvaluation& evaluation);

/// T_cam0_velo from a KITTI calib.txt ("Tr: " followed by the 12 numbers of the 3x4 matrix).
Eigen::Isometry3d read_kitti_velo_to_cam(const std::filesystem::path& calib_txt);

}  // namespace zenea::evaluation
