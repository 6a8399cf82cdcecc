#include "tools/evaluation/evaluation.hpp"

#include <tbb/task_group.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <sstream>

#include "mapping/exporters.hpp"
#include "mapping/occupancy_raster.hpp"
#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/revolution.hpp"
#include "tools/evaluation/oracle.hpp"
#include "tools/evaluation/run_inputs.hpp"
#include "tools/evaluation/true_plane.hpp"

namespace zenea::evaluation {

std::vector<EvaluationMethod> default_evaluation_methods() {
  EvaluationMethod paper{
      "paper", "paper: SVD plane per azimuth, Harris registration (as written)", {}};
  paper.mapper.plane.method = mapping::PlaneMethod::kPaper;
  paper.mapper.refine = mapping::RefineMethod::kNone;

  EvaluationMethod refined{"refined",
                           "regional ground model (the plane the car stands on), 6-DoF "
                           "scan-to-map odometry (deskewed, degeneracy flagged)",
                           {}};
  refined.mapper.plane.method = mapping::PlaneMethod::kRegional;
  refined.mapper.method = mapping::RegistrationMethod::kOdometry;
  return {paper, refined};
}

std::vector<EvaluationMethod> available_evaluation_methods() {
  auto methods = default_evaluation_methods();
  EvaluationMethod robust{
      "robust", "robust plane (one plane per revolution), 6-DoF scan-to-map odometry", {}};
  robust.mapper.plane.method = mapping::PlaneMethod::kRobust;
  robust.mapper.method = mapping::RegistrationMethod::kOdometry;
  methods.push_back(robust);
  // The paper's method with the one change that lets it register the corners of a
  // stop-and-go drive (docs/mapping.md, "Named variants of the paper's method").
  EvaluationMethod rotation{
      "paper-rotation",
      "paper, its correlation searching the rotation (+-30 deg in steps of 5; beyond the paper)",
      methods.front().mapper};
  rotation.mapper.registration.rotation_search_deg = 30.0;
  methods.push_back(rotation);
  // And the chain's random walk averaged: each revolution's pose fitted to its matches with the
  // last 8 mapped revolutions at once.
  EvaluationMethod window{"paper-rotation-window",
                          "paper-rotation, each pose fitted to its matches with the last 8 "
                          "mapped revolutions at once (beyond the paper)",
                          rotation.mapper};
  window.mapper.reference_revolutions = 8;
  methods.push_back(window);
  return methods;
}

void EvaluationConfig::validate() const {
  if (methods.empty()) throw ConfigError("evaluation.methods: at least one method is needed");
  for (const auto& method : methods) method.mapper.validate();
  occupancy.validate();
  if (!(ground_search_radius_m > 0.0))
    throw ConfigError("evaluation.ground_search_radius_m: must be > 0");
  if (!(surface_max_distance_m > 0.0))
    throw ConfigError("evaluation.surface_max_distance_m: must be > 0");
  if (max_surface_points == 0) throw ConfigError("evaluation.max_surface_points: must be >= 1");
  if (global_min_obstacle_revolutions < 1)
    throw ConfigError("evaluation.global_min_obstacle_revolutions: must be >= 1");
  step_error.validate();
}

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

/// What the methods and the oracle need of one revolution's truth.
struct RevolutionTruth {
  const sensor::Revolution& revolution;
  const std::vector<TrueReturn>& returns;
  const std::vector<std::uint8_t>& ground;  // per point: the scene's ground class
  const std::vector<ReturnClass>& classes;  // per point, when there is a level
  std::optional<WorldPlane> level;          // the ground under the vehicle
};

/// One method as the pass goes: its mapper, its figures and its map frame's truth.
struct MethodRun {
  const EvaluationMethod* method = nullptr;
  std::unique_ptr<mapping::Mapper> mapper;
  MethodEvaluation result;
  std::optional<Eigen::Isometry3d> T_world_map;  // known from its first mapped revolution
  std::optional<GlobalTruth> global_truth;
  std::vector<std::uint8_t> estimated_ground;  // scratch
};

/// The oracle as the pass goes.
struct OracleRun {
  Oracle oracle;
  GlobalTruth global_truth;
  int tau;
  CeilingEvaluation& ceiling;
  std::vector<std::uint8_t> estimated_ground;  // scratch
};

/// One revolution through a method's mapper, and its figures against the truth.
void step_method(MethodRun& m, const RevolutionTruth& truth, const sensor::Trajectory& poses,
                 const OccupancyTruthConfig& occupancy) {
  const auto start = Clock::now();
  const auto& mapped = m.mapper->add(truth.revolution);
  m.result.mapping_s += seconds_since(start);
  ++m.result.revolutions;
  if (!mapped.plane.valid) ++m.result.plane_failures;
  if (!mapped.first && !mapped.registered) ++m.result.registration_failures;
  // The labels the mapper used (not segmented again).
  const auto& labels = m.mapper->last_labels();
  m.estimated_ground.resize(labels.size());
  for (std::size_t i = 0; i < labels.size(); ++i)
    m.estimated_ground[i] = labels[i] == mapping::kGroundLabel;
  m.result.segmentation += compare_labels(m.estimated_ground, truth.ground);
  if (!truth.level) return;  // no ground under the vehicle: nothing more to measure against

  const Eigen::Isometry3d T_world_sensor = poses.interpolate(mapped.stamp_s);
  if (mapped.plane.valid) {
    const mapping::GroundPlane true_plane = in_sensor_frame(*truth.level, T_world_sensor);
    const auto error = plane_error(mapped.plane.normal_sensor, mapped.plane.height_m,
                                   true_plane.normal_sensor, true_plane.height_m);
    m.result.plane_angle_error_deg.push_back(error.normal_angle_deg);
    m.result.plane_height_error_m.push_back(error.height_error_m);
  }
  // Local M_BI in its own grid, placed with the TRUE pose: this scores the grid itself, not
  // the registration.
  const auto& local = m.mapper->last_local_maps();
  if (!local.valid) return;
  const Eigen::Isometry3d T_world_plane = T_world_sensor * local.T_plane_sensor.inverse();
  const cv::Mat evidence =
      local_evidence(local, T_world_plane.inverse(), truth.returns, truth.classes,
                     occupancy.evidence_for(m.method->mapper.grids.tau));
  m.result.local_grids.scores += score_grid(local.binary, occupancy_of(evidence));
  // The global truth in the method's map frame (first-pose aligned), from its first mapped
  // revolution on.
  if (!m.T_world_map) {  // the map frame is its first revolution with local maps
    const auto& first = m.mapper->results().front();
    const Eigen::Isometry3d T_world_mapper =
        poses.interpolate(first.stamp_s) * first.T_world_sensor.inverse();
    m.T_world_map = T_world_mapper * mapped.T_world_sensor * local.T_plane_sensor.inverse();
    const auto& grids = m.method->mapper.grids;
    m.global_truth.emplace(2.0 * grids.half_extent_m / grids.cells_x, grids.half_extent_m);
  }
  if (m.global_truth)
    m.global_truth->add(evidence, local, projected(m.T_world_map->inverse() * T_world_plane));
}

/// One revolution through the oracle, and its figures: the ceilings.
void step_oracle(OracleRun& o, const RevolutionTruth& truth,
                 const Eigen::Isometry3d& T_world_sensor) {
  o.oracle.add(truth.revolution, truth.returns, truth.classes, T_world_sensor, *truth.level);
  const auto& segmentation = o.oracle.last_segmentation();
  o.estimated_ground.resize(segmentation.size());
  for (std::size_t i = 0; i < segmentation.size(); ++i)
    o.estimated_ground[i] = segmentation[i] == mapping::kGroundLabel;
  o.ceiling.segmentation += compare_labels(o.estimated_ground, truth.ground);
  const auto& maps = o.oracle.last_local_maps();
  const cv::Mat evidence = local_evidence(maps, o.oracle.last_T_world_plane().inverse(),
                                          truth.returns, truth.classes, o.tau);
  o.ceiling.local_grids.scores += score_grid(maps.binary, occupancy_of(evidence));
  o.global_truth.add(evidence, maps, o.oracle.last_map_from_plane());
}

/// The global map's cells as mapping::Occupancy: occupied where at least `min_revolutions`
/// revolutions put M_BI = 1, free where revolutions saw the cell otherwise, unknown unseen.
cv::Mat global_occupancy(const mapping::GlobalMap& map, int min_revolutions) {
  cv::Mat cells(map.rows(), map.cols(), CV_8U);
  const cv::Mat obstacle_hits = map.obstacle_hits(), seen_cells = map.seen();
  for (int r = 0; r < map.rows(); ++r) {
    const int* hits = obstacle_hits.ptr<int>(r);
    const int* seen = seen_cells.ptr<int>(r);
    auto* out = cells.ptr<std::uint8_t>(r);
    for (int c = 0; c < map.cols(); ++c) {
      out[c] = hits[c] >= min_revolutions ? mapping::kOccupied
               : seen[c] > 0              ? mapping::kFree
                                          : mapping::kUnknown;
    }
  }
  return cells;
}

/// `raster` (world frame) sampled at the centres of `map`'s cells placed by T_world_map.
cv::Mat resample(const mapping::OccupancyRaster& raster, const mapping::GlobalMap& map,
                 const Eigen::Isometry3d& T_world_map) {
  cv::Mat cells(map.rows(), map.cols(), CV_8U, cv::Scalar(mapping::kUnknown));
  const Eigen::Affine2d metres = map.metres_from_cell();
  for (int r = 0; r < map.rows(); ++r) {
    for (int c = 0; c < map.cols(); ++c) {
      const Eigen::Vector2d p = metres * Eigen::Vector2d(c, r);
      int tr = 0, tc = 0;
      if (raster.cell_of((T_world_map * Eigen::Vector3d(p.x(), p.y(), 0.0)).head<2>(), tr, tc))
        cells.at<std::uint8_t>(r, c) = raster.cells.at<std::uint8_t>(tr, tc);
    }
  }
  return cells;
}

/// Green true positive, red false positive, blue false negative, grey true free, white unknown.
cv::Mat overlay(const cv::Mat& estimated, const cv::Mat& truth) {
  cv::Mat picture(estimated.size(), CV_8UC3, cv::Scalar(255, 255, 255));
  for (int r = 0; r < estimated.rows; ++r) {
    for (int c = 0; c < estimated.cols; ++c) {
      const auto t = truth.at<std::uint8_t>(r, c);
      if (t == mapping::kUnknown) continue;
      const bool e = estimated.at<std::uint8_t>(r, c) == mapping::kOccupied;
      const bool o = t == mapping::kOccupied;
      picture.at<cv::Vec3b>(r, c) = e && o ? cv::Vec3b(60, 170, 60)
                                    : e    ? cv::Vec3b(40, 40, 220)
                                    : o    ? cv::Vec3b(220, 90, 30)
                                           : cv::Vec3b(225, 225, 225);
    }
  }
  return picture;
}

/// A global map against the run's truth in its frame, and its coverage of the footprint.
GridEvaluation evaluate_global(const mapping::GlobalMap& map, const GlobalTruth& truth,
                               const mapping::OccupancyRaster& footprint,
                               const Eigen::Isometry3d& T_world_map, int min_revolutions,
                               cv::Mat* picture) {
  GridEvaluation evaluation;
  if (map.empty()) return evaluation;
  const cv::Mat estimated = global_occupancy(map, min_revolutions);
  const cv::Mat true_cells = truth.on(map);
  evaluation.scores = score_grid(estimated, true_cells);
  evaluation.coverage = coverage(estimated, resample(footprint, map, T_world_map));
  if (picture != nullptr) *picture = overlay(estimated, true_cells);
  return evaluation;
}

/// The 3D map (mapper's world frame) against the scene surface, placed by T_world_cloud.
void evaluate_cloud(const mapping::GlobalMap& map, const Eigen::Isometry3d& T_world_cloud,
                    const RunInputs& inputs, const EvaluationConfig& config, Summary& distances_m,
                    std::size_t& measured, std::size_t& beyond_cap) {
  if (!inputs.surface) return;
  // Every stride-th point, read from the map point by point (never a copy of the whole cloud).
  const std::size_t stride =
      std::max<std::size_t>(1, map.point_count() / config.max_surface_points);
  std::vector<Eigen::Vector3d> world;
  std::size_t index = 0;
  map.for_each_point([&](const mapping::MapPoint& point) {
    if (index++ % stride == 0) world.push_back(T_world_cloud * point.p_world.cast<double>());
  });
  const auto distances = inputs.surface->distances_m(world, config.surface_max_distance_m);
  measured = distances.size();
  beyond_cap =
      static_cast<std::size_t>(std::count_if(distances.begin(), distances.end(), [&](double d) {
        return d >= config.surface_max_distance_m;
      }));
  distances_m = summarize(distances);
}

/// summary.json's per-revolution health (the interface of docs/mapping.md).
std::vector<std::string> read_health(const std::filesystem::path& summary_json) {
  nlohmann::json summary;
  try {
    std::ifstream(summary_json) >> summary;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(summary_json.string() + ": not valid JSON (" + e.what() + ")");
  }
  std::vector<std::string> health;
  for (const auto& revolution : summary.at("revolutions"))
    health.push_back(revolution.value("health", std::string("ok")));
  return health;
}

void finish_method(MethodRun& run, const RunInputs& inputs, const EvaluationConfig& config,
                   EvaluationTimes& times) {
  auto& result = run.result;
  const auto& mapper = *run.mapper;
  if (result.revolutions < 2) {
    throw InputError(inputs.pcap.string() + ": " + std::to_string(result.revolutions) +
                     " revolution(s); the evaluation needs at least 2");
  }
  result.plane_angle_deg = summarize(result.plane_angle_error_deg);
  std::vector<double> height_abs;
  for (double e : result.plane_height_error_m) height_abs.push_back(std::abs(e));
  result.plane_height_abs_m = summarize(height_abs);

  // Trajectory: the mapper's world is its first revolution's sensor frame (eq. 5), compared
  // after the first-pose alignment the chaining implies.
  const sensor::Trajectory estimated = mapper.trajectory();
  result.trajectory = trajectory_errors(estimated, inputs.trajectory);
  result.T_world_first_sensor = inputs.trajectory.interpolate(estimated.poses().front().stamp_s) *
                                estimated.poses().front().T_world_sensor.inverse();
  for (const auto& pose : estimated.poses()) {
    result.estimated_in_truth_frame.append(
        {pose.stamp_s, result.T_world_first_sensor * pose.T_world_sensor});
  }

  if (run.T_world_map) result.T_world_map = *run.T_world_map;

  auto start = Clock::now();
  mapping::export_all(mapper, result.map_dir);
  write_truth_frames(result, result.map_dir / "T_world_map.yaml");
  times.outputs_s += seconds_since(start);

  // Failure detection: the health flags as a user of the map folder reads them.
  const auto health = read_health(result.map_dir / "summary.json");
  std::vector<bool> flagged;
  for (const auto& h : health) {
    ++result.health_counts[h];
    flagged.push_back(h != "ok");
  }
  result.step_error_m =
      step_displacement_errors_m(estimated, inputs.trajectory, config.step_error.lever_m);
  result.failure_flags = score_failure_flags(flagged, result.step_error_m, config.step_error);

  const auto& global = mapper.global_map();
  if (run.global_truth && run.T_world_map) {
    result.global_grid =
        evaluate_global(global, *run.global_truth, inputs.footprint, *run.T_world_map,
                        config.global_min_obstacle_revolutions, &result.global_overlay);
    const Eigen::Affine2d metres = global.metres_from_cell();
    const cv::Mat obstacle_hits = global.obstacle_hits();
    for (int r = 0; r < global.rows(); ++r) {
      for (int c = 0; c < global.cols(); ++c) {
        if (obstacle_hits.at<int>(r, c) < config.global_min_obstacle_revolutions) continue;
        const Eigen::Vector2d p = metres * Eigen::Vector2d(c, r);
        result.occupied_world_xy.push_back(
            (*run.T_world_map * Eigen::Vector3d(p.x(), p.y(), 0.0)).head<2>());
      }
    }
  }
  start = Clock::now();
  evaluate_cloud(global, result.T_world_first_sensor, inputs, config, result.map_to_surface_m,
                 result.map_points, result.map_points_beyond_cap);
  times.surface_s += seconds_since(start);
}

}  // namespace

void write_truth_frames(const MethodEvaluation& method, const std::filesystem::path& path) {
  const auto row_major = [](const Eigen::Isometry3d& T) {
    std::ostringstream text;
    text.precision(12);
    text << "[";
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) text << (r + c > 0 ? ", " : "") << T.matrix()(r, c);
    text << "]";
    return text.str();
  };
  const Eigen::Vector3d x_axis = method.T_world_map.linear().col(0);
  std::ostringstream yaml;
  yaml.precision(12);
  yaml << "# The mapper's frames in the truth's world frame (zenea eval, docs/evaluation.md):\n"
       << "# first-pose aligned, T_world_first_sensor = T_true(t0) T_estimated(t0)^-1.\n"
       << "# T_world_map: the 2D maps' frame (map.yaml, map.pgm); 4x4, row-major.\n"
       << "T_world_map: " << row_major(method.T_world_map) << "\n"
       << "# Its planar part, to overlay map.yaml on the run's occupancy.yaml: x, y [m], yaw "
          "[deg].\n"
       << "T_world_map_2d: [" << method.T_world_map.translation().x() << ", "
       << method.T_world_map.translation().y() << ", "
       << std::atan2(x_axis.y(), x_axis.x()) * kRadToDeg << "]\n"
       << "# T_world_first_sensor: the 3D map's and the trajectories' frame (map.ply, map.pcd,\n"
       << "# trajectory_*.txt).\n"
       << "T_world_first_sensor: " << row_major(method.T_world_first_sensor) << "\n";
  sensor::write_file_atomically(path, [&](std::ostream& out) { out << yaml.str(); });
}

RunEvaluation evaluate_run(const std::filesystem::path& run_dir,
                           const std::filesystem::path& out_dir, const EvaluationConfig& config,
                           const EvaluationProgress& progress) {
  const auto begin = Clock::now();
  config.validate();
  const RunInputs inputs = read_run_inputs(run_dir);
  const GroundUnderVehicle ground(inputs, config.ground_search_radius_m);
  TruthStream truth(inputs.ground_truth);
  RunEvaluation run;
  run.run_dir = run_dir;
  run.out_dir = out_dir;
  run.scenario_name = inputs.scenario_name;
  run.packets = truth.header().packet_count;
  run.truth = inputs.trajectory;
  run.times.inputs_s = seconds_since(begin);

  std::vector<MethodRun> methods;
  for (const auto& method : config.methods) {
    MethodRun m;
    m.method = &method;
    m.mapper = std::make_unique<mapping::Mapper>(method.mapper);
    m.result.name = method.name;
    m.result.description = method.description;
    m.result.map_dir = out_dir / ("map-" + method.name);
    methods.push_back(std::move(m));
  }
  // The oracle runs the first method's grid and map settings (they are the defaults for all).
  const auto& grids = config.methods.front().mapper.grids;
  OracleRun oracle{Oracle(config.methods.front().mapper),
                   GlobalTruth(2.0 * grids.half_extent_m / grids.cells_x, grids.half_extent_m),
                   config.occupancy.evidence_for(grids.tau),
                   run.ceiling,
                   {}};

  sensor::CaptureReader capture(inputs.pcap, inputs.calibration);
  const auto file_size = std::filesystem::file_size(inputs.pcap);
  capture.set_progress_callback([&](std::uint64_t done, std::uint64_t) {
    if (progress)
      progress("evaluating", static_cast<double>(done) / static_cast<double>(file_size));
  });

  const auto pass_start = Clock::now();
  sensor::Revolution revolution;
  std::vector<TrueReturn> returns;
  std::vector<ReturnClass> classes;
  std::vector<std::uint8_t> true_ground;
  std::vector<Eigen::Vector3d> ground_hits;
  std::vector<Eigen::Vector3d> true_positions;
  tbb::task_group tasks;
  while (capture.next(revolution)) {
    ++run.revolutions;
    truth.returns_of(revolution, returns);
    true_ground.resize(returns.size());
    ground_hits.clear();
    for (std::size_t i = 0; i < returns.size(); ++i) {
      true_ground[i] = (returns[i].flags & sim::kFlagGround) != 0;
      if (true_ground[i]) ground_hits.push_back(returns[i].hit_world_m.cast<double>());
    }
    // The truth at the revolution's middle, the stamp the mapper gives its pose.
    const double stamp_s = 0.5 * (revolution.start_stamp_s + revolution.end_stamp_s);
    const Eigen::Isometry3d T_world_sensor = run.truth.interpolate(stamp_s);
    true_positions.push_back(T_world_sensor.translation());
    const RevolutionTruth revolution_truth{revolution, returns, true_ground, classes,
                                           ground.at(stamp_s, T_world_sensor, ground_hits)};
    if (revolution_truth.level) {
      const mapping::GroundPlane true_plane =
          in_sensor_frame(*revolution_truth.level, T_world_sensor);
      run.true_height_m.push_back(true_plane.height_m);
      run.true_tilt_deg.push_back(std::acos(std::clamp(true_plane.normal_sensor.z(), -1.0, 1.0)) *
                                  kRadToDeg);
      classes.resize(returns.size());
      for (std::size_t i = 0; i < returns.size(); ++i)
        classes[i] = classify_return(returns[i], *revolution_truth.level, config.occupancy);
    }
    // The methods and the oracle side by side: each has its own state.
    for (auto& m : methods)
      tasks.run([&, method = &m] {
        step_method(*method, revolution_truth, run.truth, config.occupancy);
      });
    if (revolution_truth.level)
      tasks.run([&] { step_oracle(oracle, revolution_truth, T_world_sensor); });
    tasks.wait();
  }
  run.times.pass_s = seconds_since(pass_start);
  if (run.revolutions < 2) {
    throw InputError(inputs.pcap.string() + ": " + std::to_string(run.revolutions) +
                     " revolution(s); the evaluation needs at least 2");
  }
  for (std::size_t i = 1; i < true_positions.size(); ++i)
    run.acquisition_spacing_m.push_back(
        (true_positions[i] - true_positions[i - 1]).head<2>().norm());

  for (auto& m : methods) {
    if (progress) progress("measuring (" + m.result.name + ")", 0.0);
    run.times.mapping_s += m.result.mapping_s;
    finish_method(m, inputs, config, run.times);
    run.methods.push_back(std::move(m.result));
  }
  if (oracle.oracle.started()) {
    if (progress) progress("measuring (oracle)", 0.0);
    auto& ceiling = run.ceiling;
    const Oracle& o = oracle.oracle;
    ceiling.global_grid =
        evaluate_global(o.global_map(), oracle.global_truth, inputs.footprint, o.T_world_map(),
                        config.global_min_obstacle_revolutions, &ceiling.global_overlay);
    const auto start = Clock::now();
    evaluate_cloud(o.global_map(), o.T_world_first_sensor(), inputs, config,
                   ceiling.map_to_surface_m, ceiling.map_points, ceiling.map_points_beyond_cap);
    run.times.surface_s += seconds_since(start);
  }
  run.times.total_s = seconds_since(begin);
  return run;
}

}  // namespace zenea::evaluation
