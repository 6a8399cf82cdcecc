#pragma once
// The evaluation of a simulated run (`zenea eval RUN_DIR`): maps the capture with each method,
// exactly as `zenea map` would, runs the oracle beside them (tools/evaluation/oracle.hpp), and
// measures every recovered quantity against the simulator's ground truth, in one pass over the
// capture and its truth. Definitions: docs/evaluation.md.

#include <Eigen/Geometry>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "mapping/mapper.hpp"
#include "tools/evaluation/metrics.hpp"
#include "tools/evaluation/observable_truth.hpp"

namespace zenea::evaluation {

struct EvaluationMethod {
  std::string name;  // used in file names and tables
  std::string description;
  mapping::MapperConfig mapper;
};

/// `paper`: the paper's pipeline as written; `refined`: the regional ground model (the plane
/// the car stands on, mapping/ground_model.hpp) and the 6-DoF scan-to-map odometry.
std::vector<EvaluationMethod> default_evaluation_methods();

/// The default methods, then `robust`: the robust plane (one plane per revolution,
/// mapping/robust_plane.hpp) and the 6-DoF odometry, for comparison. `zenea eval --method NAME`
/// picks.
std::vector<EvaluationMethod> available_evaluation_methods();

struct EvaluationConfig {
  std::vector<EvaluationMethod> methods = default_evaluation_methods();
  OccupancyTruthConfig occupancy;           // the obstacle window of the truth (M_BI's)
  double ground_search_radius_m = 15.0;     // last-resort true plane: ground hits this near
  double surface_max_distance_m = 5.0;      // 3D map distances are capped (and counted) there
  std::size_t max_surface_points = 200000;  // 3D map points measured (even stride subsample)
  // A global cell is occupied when this many revolutions put M_BI = 1 on it: the union of the
  // local maps, as the paper fuses them ("overlapping revolutions fill the gaps"; eq. 2's tau
  // already filters noise). A share of the revolutions that saw it would count every far
  // revolution with fewer than tau returns there as a vote for free.
  int global_min_obstacle_revolutions = 1;
  StepErrorLimit step_error;  // a step this wrong should have been flagged
  void validate() const;
};

/// Grid figures of one map: exact and one-cell-tolerant scores on the truth's known cells.
struct GridEvaluation {
  GridScores scores;
  Coverage coverage;  // the global map only
};

/// What the oracle reaches: the ceiling beside each figure.
struct CeilingEvaluation {
  BinaryScores segmentation;  // the mapper's segmentation with the true plane
  GridEvaluation local_grids;
  GridEvaluation global_grid;
  Summary map_to_surface_m;  // the 3D map at the true poses
  std::size_t map_points = 0;
  std::size_t map_points_beyond_cap = 0;
  cv::Mat global_overlay;
};

struct MethodEvaluation {
  std::string name;
  std::string description;
  std::size_t revolutions = 0;
  std::size_t plane_failures = 0;
  std::size_t registration_failures = 0;
  std::vector<double> plane_angle_error_deg;  // per revolution with a valid plane
  std::vector<double> plane_height_error_m;
  Summary plane_angle_deg;
  Summary plane_height_abs_m;
  BinaryScores segmentation;   // positive = ground
  GridEvaluation local_grids;  // positive = occupied, summed over revolutions
  GridEvaluation global_grid;
  TrajectoryErrors trajectory;
  sensor::Trajectory estimated_in_truth_frame;  // first-pose aligned
  Summary map_to_surface_m;
  std::size_t map_points = 0;
  std::size_t map_points_beyond_cap = 0;
  // Failure detection: summary.json's health flags against the truth's step errors.
  BinaryScores failure_flags;
  std::map<std::string, std::size_t> health_counts;  // "ok", "degenerate", "failed"
  std::vector<double> step_error_m;                  // per revolution (0 for the first)
  cv::Mat global_overlay;  // global M_BI cells: TP green, FP red, FN blue, true free grey
  std::vector<Eigen::Vector2d> occupied_world_xy;  // global occupied cells, truth frame
  Eigen::Isometry3d T_world_map = Eigen::Isometry3d::Identity();           // the 2D maps' frame
  Eigen::Isometry3d T_world_first_sensor = Eigen::Isometry3d::Identity();  // 3D map, trajectory
  double mapping_s = 0.0;  // wall time of the mapper alone
  std::filesystem::path map_dir;
};

/// Wall time of the evaluation's parts (steady clock), seconds.
struct EvaluationTimes {
  double inputs_s = 0.0;   // reading the run, building the scene
  double pass_s = 0.0;     // the pass over the capture: decoding, truth, mappers, oracle
  double mapping_s = 0.0;  // ... of which the mappers
  double surface_s = 0.0;  // 3D map distances
  double outputs_s = 0.0;  // the maps written
  double total_s = 0.0;
};

struct RunEvaluation {
  std::filesystem::path run_dir;
  std::filesystem::path out_dir;
  std::string scenario_name;
  std::size_t packets = 0;
  std::size_t revolutions = 0;
  std::vector<double> true_height_m;          // per revolution with a true plane
  std::vector<double> true_tilt_deg;          // the plane normal's angle from the sensor's z
  std::vector<double> acquisition_spacing_m;  // true distance between consecutive revolutions
  sensor::Trajectory truth;
  std::vector<MethodEvaluation> methods;
  CeilingEvaluation ceiling;
  EvaluationTimes times;
};

using EvaluationProgress = std::function<void(const std::string& stage, double fraction)>;

/// Reads RUN_DIR (capture.pcap, ground_truth.bin, trajectory_sensor.txt, occupancy.yaml,
/// calibration.yaml, manifest.json as `zenea simulate` writes them, ground_under_vehicle.txt
/// when there), maps it with every method, writing each method's maps into
/// OUT_DIR/map-<method>/ (with T_world_map.yaml), and measures. RUN_DIR is only read. Throws
/// InputError naming the file when an input is missing or the inputs do not match each other.
RunEvaluation evaluate_run(const std::filesystem::path& run_dir,
                           const std::filesystem::path& out_dir, const EvaluationConfig& config,
                           const EvaluationProgress& progress = {});

/// T_world_map.yaml: the mapper's frames in the truth's world frame, so that map.yaml overlays
/// the run's occupancy.yaml and map.ply the scene.
void write_truth_frames(const MethodEvaluation& method, const std::filesystem::path& path);

}  // namespace zenea::evaluation
