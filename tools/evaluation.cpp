#include "tools/evaluation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>

#include "mapping/exporters.hpp"
#include "mapping/occupancy_raster.hpp"
#include "sensor_model/calibration.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/revolution.hpp"
#include "sim/ground_truth.hpp"
#include "sim/mount.hpp"
#include "sim/scenario.hpp"
#include "sim/surface_distance.hpp"

namespace zenea::cli {

std::vector<EvaluationMethod> default_evaluation_methods() {
  EvaluationMethod paper{
      "paper", "paper: SVD plane per azimuth, Harris registration (as written)", {}};
  paper.mapper.plane.method = mapping::PlaneMethod::kPaper;
  paper.mapper.refine = mapping::RefineMethod::kNone;

  EvaluationMethod refined{
      "refined", "robust plane, 6-DoF scan-to-map odometry (deskewed, degeneracy flagged)", {}};
  refined.mapper.plane.method = mapping::PlaneMethod::kRobust;
  refined.mapper.method = mapping::RegistrationMethod::kOdometry;
  return {paper, refined};
}

void EvaluationConfig::validate() const {
  if (methods.empty()) throw ConfigError("evaluation.methods: at least one method is needed");
  for (const auto& method : methods) method.mapper.validate();
  if (!(ground_search_radius_m > 0.0))
    throw ConfigError("evaluation.ground_search_radius_m: must be > 0");
  if (!(surface_max_distance_m > 0.0))
    throw ConfigError("evaluation.surface_max_distance_m: must be > 0");
  if (max_surface_points == 0) throw ConfigError("evaluation.max_surface_points: must be >= 1");
  if (!(global_occupied_fraction > 0.0 && global_occupied_fraction <= 1.0)) {
    throw ConfigError("evaluation.global_occupied_fraction: must be in (0, 1]");
  }
}

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

std::filesystem::path require_file(const std::filesystem::path& run_dir, const std::string& name) {
  const auto path = run_dir / name;
  if (!std::filesystem::is_regular_file(path)) {
    throw InputError(path.string() +
                     ": missing (expected the output of `zenea simulate SCENARIO -o " +
                     run_dir.string() + "`)");
  }
  return path;
}

/// The inputs of one run, read once and shared by the methods.
struct RunInputs {
  std::filesystem::path pcap;
  sim::GroundTruthReader truth;
  sensor::Trajectory trajectory;  // T_world_sensor, trajectory clock
  mapping::OccupancyRaster occupancy;
  std::unique_ptr<sim::SurfaceDistance> surface;  // null when the scenario is not at hand
  std::unique_ptr<sim::EmbreeScene> rays;         // likewise
  sensor::Calibration calibration;                // the scenario's, else the built-in one
  std::string scenario_name;
};

RunInputs read_inputs(const std::filesystem::path& run_dir) {
  const auto manifest_path = require_file(run_dir, "manifest.json");
  RunInputs inputs{require_file(run_dir, "capture.pcap"),
                   sim::GroundTruthReader(require_file(run_dir, "ground_truth.bin")),
                   sensor::read_tum_poses(require_file(run_dir, "trajectory_sensor.txt")),
                   mapping::read_map_server(require_file(run_dir, "occupancy.yaml")),
                   nullptr,
                   nullptr,
                   sensor::default_hdl64e_calibration(),
                   ""};
  if (inputs.truth.packet_count() == 0)
    throw InputError(run_dir.string() + "/ground_truth.bin: no packets");

  nlohmann::json manifest;
  try {
    std::ifstream(manifest_path) >> manifest;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(manifest_path.string() + ": not valid JSON (" + e.what() + ")");
  }
  const std::filesystem::path scenario_file = manifest.value("scenario_file", std::string());
  if (!scenario_file.empty() && std::filesystem::is_regular_file(scenario_file)) {
    const auto scenario = sim::load_scenario(scenario_file);
    inputs.scenario_name = scenario.name;
    if (!scenario.calibration.empty())
      inputs.calibration = sensor::load_calibration(scenario.calibration);
    const scenes::Scene scene = sim::build_scene(scenario);
    inputs.surface = std::make_unique<sim::SurfaceDistance>(scene);
    inputs.rays = std::make_unique<sim::EmbreeScene>(scene);
  }
  return inputs;
}

/// The truth of one decoded return: its record in the ground-truth packet.
const sim::ReturnTruth& truth_of(const sim::PacketTruth& packet, const sensor::Point& point,
                                 std::size_t firings_per_packet) {
  const std::size_t blocks_per_firing = sensor::kBlocksPerPacket / firings_per_packet;
  const std::size_t firing = point.block / blocks_per_firing;
  const std::size_t returns_per_firing = packet.returns.size() / firings_per_packet / 64;
  const std::size_t index = (firing * returns_per_firing + point.return_index) * 64 + point.laser;
  if (index >= packet.returns.size() || packet.returns[index].laser != point.laser ||
      packet.returns[index].firing != firing) {
    throw InputError("ground_truth.bin: packet " + std::to_string(packet.header.packet_index) +
                     " does not match the capture (laser " + std::to_string(point.laser) +
                     ", block " + std::to_string(point.block) + ")");
  }
  return packet.returns[index];
}

struct TruePlane {
  Eigen::Vector3d normal_sensor;
  double height_m;
};

/// The true main plane: the surface the car stands on, straight below the sensor (a ray cast
/// into the scene), taken as horizontal; without the scene, the horizontal plane at the median
/// height of the true ground hits within `radius_m`.
std::optional<TruePlane> true_plane(const sim::EmbreeScene* scene,
                                    const std::vector<Eigen::Vector3d>& ground_hits_world,
                                    const Eigen::Isometry3d& T_world_sensor, double radius_m) {
  const Eigen::Vector3d normal_sensor =
      T_world_sensor.rotation().transpose() * Eigen::Vector3d::UnitZ();
  if (scene != nullptr) {
    const auto below = sim::plane_under_sensor(*scene, T_world_sensor);
    if (!below) return std::nullopt;
    return TruePlane{normal_sensor, below->height_m};
  }
  std::vector<double> heights;
  for (const auto& hit : ground_hits_world) {
    if ((hit - T_world_sensor.translation()).head<2>().norm() <= radius_m)
      heights.push_back(hit.z());
  }
  if (heights.size() < 10) return std::nullopt;
  std::nth_element(heights.begin(),
                   heights.begin() + static_cast<std::ptrdiff_t>(heights.size() / 2),
                   heights.end());
  const double ground_z = heights[heights.size() / 2];
  return TruePlane{normal_sensor, T_world_sensor.translation().z() - ground_z};
}

/// Occupied-cell scores of a grid whose cell centres map to world positions by `to_world`.
/// `overlay`, if given (rows x cols, CV_8UC3), gets each scored cell's colour.
template <typename IsOccupied, typename ToWorld>
void score_cells(int rows, int cols, IsOccupied is_occupied, ToWorld to_world,
                 const mapping::OccupancyRaster& truth, mapping::BinaryScores& scores,
                 cv::Mat* overlay = nullptr) {
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const int estimate = is_occupied(r, c);  // -1 unknown, 0 free, 1 occupied
      if (estimate < 0) continue;
      int tr = 0;
      int tc = 0;
      if (!truth.cell_of(to_world(r, c), tr, tc)) continue;
      const auto t = truth.cells.at<std::uint8_t>(tr, tc);
      if (t == mapping::kUnknown) continue;
      const bool e = estimate == 1;
      const bool o = t == mapping::kOccupied;
      scores.true_positives += e && o;
      scores.false_positives += e && !o;
      scores.false_negatives += !e && o;
      scores.true_negatives += !e && !o;
      if (overlay != nullptr) {
        overlay->at<cv::Vec3b>(r, c) = e && o ? cv::Vec3b(60, 170, 60)
                                       : e    ? cv::Vec3b(40, 40, 220)
                                       : o    ? cv::Vec3b(220, 90, 30)
                                              : cv::Vec3b(225, 225, 225);
      }
    }
  }
}

Eigen::Vector2d xy(const Eigen::Vector3d& p) { return p.head<2>(); }

MethodEvaluation evaluate_method(const EvaluationMethod& method, const RunInputs& inputs,
                                 const EvaluationConfig& config,
                                 const std::filesystem::path& run_dir, RunEvaluation& run,
                                 bool first_method, const EvaluationProgress& progress) {
  MethodEvaluation result;
  result.name = method.name;
  result.description = method.description;
  result.map_dir = run_dir / ("map-" + method.name);

  mapping::Mapper mapper(method.mapper);
  // A real user passes the unit's calibration too (short captures hold no full status cycle).
  sensor::CaptureReader capture(inputs.pcap, inputs.calibration);
  const std::size_t firings = inputs.truth.header().firings_per_packet;
  const auto file_size = std::filesystem::file_size(inputs.pcap);
  capture.set_progress_callback([&](std::uint64_t done, std::uint64_t) {
    if (progress)
      progress("mapping (" + method.name + ")",
               static_cast<double>(done) / static_cast<double>(file_size));
  });

  std::optional<Eigen::Isometry3d> T_plane_sensor_first;
  sensor::Revolution revolution;
  double mapping_s = 0.0;
  while (capture.next(revolution)) {
    const auto start = std::chrono::steady_clock::now();
    const auto& mapped = mapper.add(revolution);
    mapping_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ++result.revolutions;
    if (!mapped.plane.valid) ++result.plane_failures;
    if (!mapped.first && !mapped.registered) ++result.registration_failures;

    // Per-return truth of this revolution, and the segmentation the mapper's plane gives.
    const auto labels =
        mapping::segment_ground(revolution, mapped.plane, method.mapper.segmentation);
    std::vector<std::uint8_t> estimated_ground;
    std::vector<std::uint8_t> true_ground;
    std::vector<Eigen::Vector3d> ground_hits_world;
    // The truth of the packet of the last point, by its record number in the file: records
    // match the capture's packets by position (their packet_index restarts at every stop of an
    // acquisitions capture).
    std::optional<sim::PacketTruth> packet;
    std::uint64_t packet_record = 0;
    for (std::size_t i = 0; i < revolution.points.size(); ++i) {
      const auto& point = revolution.points[i];
      if (point.packet >= inputs.truth.packet_count()) {
        throw InputError("ground_truth.bin: " + std::to_string(inputs.truth.packet_count()) +
                         " packets, but capture.pcap has more: they are not from the same run");
      }
      if (!packet || packet_record != point.packet) {
        packet = inputs.truth.packet(point.packet);
        packet_record = point.packet;
      }
      const auto& truth = truth_of(*packet, point, firings);
      const bool ground = (truth.flags & sim::kFlagGround) != 0;
      estimated_ground.push_back(labels[i] == mapping::kGroundLabel);
      true_ground.push_back(ground);
      if (ground)
        ground_hits_world.emplace_back(truth.hit_world_m[0], truth.hit_world_m[1],
                                       truth.hit_world_m[2]);
    }
    result.segmentation += mapping::compare_labels(estimated_ground, true_ground);
    // The capture and the truth's trajectory are on one clock (docs/evaluation.md).
    const Eigen::Isometry3d T_world_sensor = inputs.trajectory.interpolate(mapped.stamp_s);

    const auto plane_truth = true_plane(inputs.rays.get(), ground_hits_world, T_world_sensor,
                                        config.ground_search_radius_m);
    if (plane_truth && first_method) {
      run.true_height_m.push_back(plane_truth->height_m);
      run.true_tilt_deg.push_back(std::acos(std::clamp(plane_truth->normal_sensor.z(), -1.0, 1.0)) *
                                  kRadToDeg);
    }
    if (plane_truth && mapped.plane.valid) {
      const auto error = mapping::plane_error(mapped.plane.normal_sensor, mapped.plane.height_m,
                                              plane_truth->normal_sensor, plane_truth->height_m);
      result.plane_angle_error_deg.push_back(error.normal_angle_deg);
      result.plane_height_error_m.push_back(error.height_error_m);
    }

    // Local M_BI against the truth raster, placed with the TRUE pose: this scores the grid
    // itself, not the registration.
    const auto& local = mapper.last_local_maps();
    if (local.valid && mapped.plane.valid) {
      if (!T_plane_sensor_first) T_plane_sensor_first = local.T_plane_sensor;
      const Eigen::Isometry3d T_world_plane = T_world_sensor * local.T_plane_sensor.inverse();
      score_cells(
          local.rows(), local.cols(),
          [&](int r, int c) { return int{local.binary.at<std::uint8_t>(r, c) != 0}; },
          [&](int r, int c) {
            const Eigen::Vector2d p = local.cell_center_m(r, c);
            return xy(T_world_plane * Eigen::Vector3d(p.x(), p.y(), 0.0));
          },
          inputs.occupancy, result.local_grids);
    }
  }
  result.mapping_s = mapping_s;
  if (result.revolutions < 2) {
    throw InputError(inputs.pcap.string() + ": " + std::to_string(result.revolutions) +
                     " revolution(s); the evaluation needs at least 2");
  }
  if (first_method) run.revolutions = result.revolutions;
  result.plane_angle_deg = mapping::summarize(result.plane_angle_error_deg);
  std::vector<double> height_abs;
  for (double e : result.plane_height_error_m) height_abs.push_back(std::abs(e));
  result.plane_height_abs_m = mapping::summarize(height_abs);

  // Trajectory: the mapper's world is its first revolution's sensor frame (eq. 5).
  const sensor::Trajectory estimated = mapper.trajectory();
  result.trajectory = mapping::trajectory_errors(estimated, inputs.trajectory);
  const Eigen::Isometry3d T_truth_world =
      inputs.trajectory.interpolate(estimated.poses().front().stamp_s) *
      estimated.poses().front().T_world_sensor.inverse();
  for (const auto& pose : estimated.poses()) {
    result.estimated_in_truth_frame.append({pose.stamp_s, T_truth_world * pose.T_world_sensor});
  }
  if (first_method) {
    for (std::size_t i = 1; i < estimated.size(); ++i) {
      const Eigen::Vector3d a =
          inputs.trajectory.interpolate(estimated.poses()[i - 1].stamp_s).translation();
      const Eigen::Vector3d b =
          inputs.trajectory.interpolate(estimated.poses()[i].stamp_s).translation();
      run.acquisition_spacing_m.push_back((b - a).head<2>().norm());
    }
  }

  // Global M_BI, first-pose aligned: map frame -> mapper world -> true world.
  const auto& global = mapper.global_map();
  if (!global.empty() && T_plane_sensor_first) {
    const Eigen::Isometry3d T_truth_map = T_truth_world * T_plane_sensor_first->inverse();
    const cv::Mat occupancy = global.occupancy();
    const Eigen::Affine2d metres = global.metres_from_cell();
    result.global_overlay = cv::Mat(occupancy.size(), CV_8UC3, cv::Scalar(255, 255, 255));
    score_cells(
        occupancy.rows, occupancy.cols,
        [&](int r, int c) {
          const float f = occupancy.at<float>(r, c);
          return f < 0.0f ? -1 : int{f >= config.global_occupied_fraction};
        },
        [&](int r, int c) {
          const Eigen::Vector2d p = metres * Eigen::Vector2d(c, r);
          return xy(T_truth_map * Eigen::Vector3d(p.x(), p.y(), 0.0));
        },
        inputs.occupancy, result.global_grid, &result.global_overlay);
    for (int r = 0; r < occupancy.rows; ++r) {
      for (int c = 0; c < occupancy.cols; ++c) {
        if (occupancy.at<float>(r, c) < config.global_occupied_fraction) continue;
        const Eigen::Vector2d p = metres * Eigen::Vector2d(c, r);
        result.occupied_world_xy.push_back(xy(T_truth_map * Eigen::Vector3d(p.x(), p.y(), 0.0)));
      }
    }
  }

  // 3D map against the true surface.
  if (inputs.surface) {
    const auto points = global.points();
    const std::size_t stride = std::max<std::size_t>(1, points.size() / config.max_surface_points);
    std::vector<Eigen::Vector3d> world;
    for (std::size_t i = 0; i < points.size(); i += stride) {
      world.push_back(T_truth_world * points[i].p_world.cast<double>());
    }
    if (progress) progress("3D map distances (" + method.name + ")", 0.0);
    const auto distances = inputs.surface->distances_m(world, config.surface_max_distance_m);
    result.map_points = distances.size();
    result.map_points_beyond_cap =
        static_cast<std::size_t>(std::count_if(distances.begin(), distances.end(), [&](double d) {
          return d >= config.surface_max_distance_m;
        }));
    result.map_to_surface_m = mapping::summarize(distances);
  }

  mapping::export_all(mapper, result.map_dir);
  return result;
}

}  // namespace

RunEvaluation evaluate_run(const std::filesystem::path& run_dir, const EvaluationConfig& config,
                           const EvaluationProgress& progress) {
  config.validate();
  if (!std::filesystem::is_directory(run_dir))
    throw InputError(run_dir.string() + ": not a directory");
  const RunInputs inputs = read_inputs(run_dir);
  RunEvaluation run;
  run.run_dir = run_dir;
  run.scenario_name = inputs.scenario_name;
  run.packets = inputs.truth.packet_count();
  run.truth = inputs.trajectory;
  for (std::size_t m = 0; m < config.methods.size(); ++m) {
    run.methods.push_back(
        evaluate_method(config.methods[m], inputs, config, run_dir, run, m == 0, progress));
  }
  return run;
}

}  // namespace zenea::cli
