#pragma once
// The evaluation of a simulated run (`zenea eval RUN_DIR`): maps the capture with each method,
// exactly as `zenea map` would, and measures every recovered quantity against the simulator's
// ground truth. It lives in tools/ because it is the one place that may see both the mapper and
// the simulator (the mapper itself never does). Protocols: docs/evaluation.md.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "mapping/evaluation_metrics.hpp"
#include "mapping/mapper.hpp"

namespace zenea::cli {

struct EvaluationMethod {
  std::string name;  // used in file names and tables
  std::string description;
  mapping::MapperConfig mapper;
};

/// The paper's pipeline as written, and the robust plane + ICP refinement + motion compensation.
std::vector<EvaluationMethod> default_evaluation_methods();

struct EvaluationConfig {
  std::vector<EvaluationMethod> methods = default_evaluation_methods();
  double ground_search_radius_m = 15.0;     // true ground height: median of ground hits this near
  double surface_max_distance_m = 5.0;      // 3D map distances are capped (and counted) there
  std::size_t max_surface_points = 200000;  // 3D map points measured (even stride subsample)
  double global_occupied_fraction = 0.5;    // a global cell is occupied if M_BI = 1 this often
  void validate() const;
};

struct MethodEvaluation {
  std::string name;
  std::string description;
  std::size_t revolutions = 0;
  std::size_t plane_failures = 0;
  std::size_t registration_failures = 0;
  std::vector<double> plane_angle_error_deg;  // per revolution with a valid plane
  std::vector<double> plane_height_error_m;
  mapping::Summary plane_angle_deg;
  mapping::Summary plane_height_abs_m;
  mapping::BinaryScores segmentation;  // positive = ground
  mapping::BinaryScores local_grids;   // positive = occupied, summed over revolutions
  mapping::BinaryScores global_grid;
  mapping::TrajectoryErrors trajectory;
  sensor::Trajectory estimated_in_truth_frame;  // first-pose aligned
  mapping::Summary map_to_surface_m;
  std::size_t map_points = 0;
  std::size_t map_points_beyond_cap = 0;
  cv::Mat global_overlay;  // global M_BI cells: TP green, FP red, FN blue, true free grey
  std::vector<Eigen::Vector2d> occupied_world_xy;  // global occupied cells, truth frame
  double mapping_s = 0.0;                          // wall time of the mapper alone
  std::filesystem::path map_dir;
};

struct RunEvaluation {
  std::filesystem::path run_dir;
  std::string scenario_name;
  std::size_t packets = 0;
  std::size_t revolutions = 0;
  std::vector<double> true_height_m;          // per revolution (of the first method's revolutions)
  std::vector<double> true_tilt_deg;          // normal's angle from the sensor's z axis
  std::vector<double> acquisition_spacing_m;  // true distance between consecutive revolutions
  sensor::Trajectory truth;
  std::vector<MethodEvaluation> methods;
};

using EvaluationProgress = std::function<void(const std::string& stage, double fraction)>;

/// Reads RUN_DIR (capture.pcap, ground_truth.bin, trajectory_sensor.txt, occupancy.yaml,
/// manifest.json as `zenea simulate` writes them), maps it with every method (writing each
/// method's maps into RUN_DIR/map-<method>/) and measures. Throws InputError naming the file
/// when an input is missing or the inputs do not match each other.
RunEvaluation evaluate_run(const std::filesystem::path& run_dir, const EvaluationConfig& config,
                           const EvaluationProgress& progress = {});

/// report.md, report.json and the PNG plots into `out_dir` (atomically, file by file).
void write_report(const RunEvaluation& evaluation, const std::filesystem::path& out_dir);

/// The short table of headline figures printed at the end of `zenea eval`.
std::string headline_table(const RunEvaluation& evaluation);

}  // namespace zenea::cli

namespace zenea::cli {
/// docs/accuracy.md: one table of every figure, for every scenario and method, from the
/// report.json files of `zenea eval` (the command that made them is named in the text).
std::string accuracy_markdown(const std::vector<std::filesystem::path>& report_jsons,
                              const std::string& command);
}  // namespace zenea::cli
