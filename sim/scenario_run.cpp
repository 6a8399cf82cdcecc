// run_scenario: a sequence of named stages (scene, drive, acquisitions, lidar, occupancy, top
// view), each writing its files into the staged run directory and returning its part of the
// manifest, which is written last.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <numbers>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/calibration.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/run_directory.hpp"
#include "sim/embree_scene.hpp"
#include "sim/scenario.hpp"
#include "sim/scenario_internals.hpp"
#include "sim/top_view.hpp"

namespace zenea::sim {

using scenario_internals::visit;
using scenario_internals::with_file;

namespace {

constexpr double kPi = std::numbers::pi;

std::string return_mode_name(sensor::ReturnMode mode) {
  switch (mode) {
    case sensor::ReturnMode::kStrongest:
      return "strongest";
    case sensor::ReturnMode::kLast:
      return "last";
    case sensor::ReturnMode::kDual:
      return "dual";
  }
  return "strongest";
}

/// Writes the same fields to JSON (the effective configuration in the manifest).
class JsonWriter {
 public:
  explicit JsonWriter(nlohmann::json& out) : out_(out) {}
  template <typename Body>
  void section(const std::string& key, Body body) {
    JsonWriter child(out_[key] = nlohmann::json::object());
    body(child);
  }
  template <typename T>
  void field(const std::string& key, T& value) {
    out_[key] = to_json(value);
  }
  void waypoints(const std::string& key, RouteSpec& route) {
    auto& list = out_[key] = nlohmann::json::array();
    for (std::size_t i = 0; i < route.waypoints_m.size(); ++i)
      list.push_back({route.waypoints_m[i].x(), route.waypoints_m[i].y(), route.speeds_mps[i]});
  }

 private:
  template <typename T>
  static nlohmann::json to_json(const T& v) {
    if constexpr (std::is_same_v<T, std::filesystem::path>)
      return v.string();
    else if constexpr (std::is_same_v<T, Eigen::Vector3d>)
      return {v.x(), v.y(), v.z()};
    else if constexpr (std::is_same_v<T, sensor::ReturnMode>)
      return return_mode_name(v);
    else if constexpr (std::is_same_v<T, CaptureMode>)
      return v == CaptureMode::kContinuous ? "continuous" : "acquisitions";
    else if constexpr (std::is_same_v<T, std::vector<scenes::ClassRule>>) {
      auto rules = nlohmann::json::array();
      for (const auto& rule : v)
        rules.push_back({{rule.pattern, scenes::to_string(rule.semantic)}});
      return rules;
    } else if constexpr (std::is_same_v<T, std::vector<scenes::MaterialRule>>) {
      auto rules = nlohmann::json::array();
      for (const auto& rule : v) rules.push_back({{rule.pattern, rule.value}});
      return rules;
    } else if constexpr (std::is_same_v<T, GroundTruthFormat>)
      return v == GroundTruthFormat::kFull ? "full" : "compact";
    else if constexpr (std::is_same_v<T, DriveFailurePolicy>)
      return v == DriveFailurePolicy::kError ? "error" : "warning";
    else if constexpr (std::is_same_v<T, scenes::UpAxis>)
      return v == scenes::UpAxis::kY ? "y" : v == scenes::UpAxis::kZ ? "z" : "auto";
    else
      return v;
  }
  nlohmann::json& out_;
};

/// ground_under_vehicle.txt (docs/ground-truth-format.md): per trajectory sample the plane
/// n . p = d the car stands on, stamped as trajectory_sensor.txt (the capture's clock, %.9f).
void write_ground_under_vehicle(const DriveResult& drive, double capture_clock_offset_s,
                                const std::filesystem::path& path) {
  sensor::write_file_atomically(path, [&](std::ostream& out) {
    out << "# stamp_s nx ny nz d (world frame: the plane n.p = d under the vehicle, n up)\n";
    char line[160];
    for (std::size_t i = 0; i < drive.vehicle.size(); ++i) {
      const auto& plane = drive.ground[i];
      std::snprintf(line, sizeof line, "%.9f %.15g %.15g %.15g %.15g\n",
                    drive.vehicle.poses()[i].stamp_s + capture_clock_offset_s, plane.normal.x(),
                    plane.normal.y(), plane.normal.z(), plane.offset_m);
      out << line;
    }
  });
}

/// A stage's progress: `done` of `total` `unit`s (total 0: not counted).
using Report = std::function<void(const char* stage, double done, double total, const char* unit)>;

/// Writes a stage's wall time into the manifest's timings ("top view" -> "top_view_s").
class StageTimer {
 public:
  StageTimer(nlohmann::json& timings, std::string name)
      : timings_(timings), key_(std::move(name) + "_s") {
    std::replace(key_.begin(), key_.end(), ' ', '_');
  }
  StageTimer(const StageTimer&) = delete;
  StageTimer& operator=(const StageTimer&) = delete;
  ~StageTimer() {
    timings_[key_] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  nlohmann::json& timings_;
  std::string key_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

/// The drive: the car's and the sensor's trajectories and its stops.
struct DriveStage {
  DriveResult result;
  Eigen::Isometry3d T_vehicle_sensor = Eigen::Isometry3d::Identity();
  sensor::Trajectory sensor_trajectory;
  std::string warning;  // run.on_drive_failure: warning, the drive ended early: why
  nlohmann::json manifest;
};

// A stamp on the capture's clock, as every text file of a run writes it (docs/evaluation.md,
// "One clock").
std::string capture_stamp(double simulation_s, double capture_clock_s) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6f", simulation_s + capture_clock_s);
  return text;
}

DriveStage drive_stage(const Scenario& scenario, const PreparedScenario& prepared,
                       const std::filesystem::path& dir, const Report& report) {
  DriveLimits limits;
  limits.duration_s = scenario.run.duration_s;
  if (scenario.run.revolutions > 0)
    limits.duration_s = static_cast<double>(scenario.run.revolutions) * 60.0 / scenario.sensor.rpm;
  limits.acquisitions = scenario.run.acquisitions;
  limits.laps = scenario.run.laps;
  limits.on_failure = scenario.run.on_drive_failure;
  const double expected_s = limits.duration_s > 0 ? limits.duration_s : 0.0;
  DriveStage stage;
  with_file(scenario.file, [&] {
    stage.result =
        drive(prepared.ground.triangles, prepared.path, scenario.vehicle, scenario.controller,
              limits, [&](double stamp_s) { report("drive", stamp_s, expected_s, "s"); });
  });
  const DriveResult& drive_result = stage.result;
  if (drive_result.failure)
    stage.warning = scenario.file.string() + ": " + drive_result.failure->message;
  stage.T_vehicle_sensor = mount_transform(scenario.mount);
  stage.sensor_trajectory = drive_result.vehicle.sensor_trajectory(stage.T_vehicle_sensor);

  const double capture_clock_s = scenario.sensor.capture_clock_offset_s();
  sensor::write_tum_poses(sensor::shift_stamps(drive_result.vehicle, capture_clock_s),
                          dir / "trajectory_vehicle.txt");
  sensor::write_tum_poses(sensor::shift_stamps(stage.sensor_trajectory, capture_clock_s),
                          dir / "trajectory_sensor.txt");
  write_ground_under_vehicle(drive_result, capture_clock_s, dir / "ground_under_vehicle.txt");
  sensor::write_file_atomically(dir / "vehicle_state.csv", [&](std::ostream& out) {
    out << "stamp_s,speed_mps,pitch_deg,cross_track_m\n" << std::setprecision(9);
    for (std::size_t i = 0; i < drive_result.vehicle.size(); ++i)
      out << capture_stamp(drive_result.vehicle.poses()[i].stamp_s, capture_clock_s) << ','
          << drive_result.speed_mps[i] << ',' << drive_result.pitch_deg[i] << ','
          << drive_result.cross_track_m[i] << '\n';
  });
  const auto& d = drive_result.statistics;
  stage.manifest = {{"simulated_s", drive_result.vehicle.poses().back().stamp_s},
                    {"distance_m", d.distance_m},
                    {"acquisitions", drive_result.stops.size()},
                    {"cross_track_rms_m", d.cross_track_rms_m},
                    {"cross_track_max_m", d.cross_track_max_m},
                    {"max_abs_pitch_deg", d.max_abs_pitch_deg},
                    {"max_abs_roll_deg", d.max_abs_roll_deg},
                    {"max_speed_mps", d.max_speed_mps},
                    {"physics_steps", d.steps},
                    {"steps_off_surface", d.steps_off_surface},
                    {"max_abs_grade", d.max_abs_grade},
                    {"rest_height_m", drive_result.rest_height_m}};
  if (drive_result.failure) {
    const auto& f = *drive_result.failure;
    stage.manifest["failure"] = {
        {"kind", f.kind == DriveFailure::Kind::kStalled ? "stalled" : "left_route"},
        {"stamp_s", f.stamp_s},
        {"position_m", {f.position_m.x(), f.position_m.y(), f.position_m.z()}},
        {"progress_m", f.progress_m},
        {"grade", f.grade},
        {"cross_track_m", f.cross_track_m},
        {"message", f.message}};
  }
  return stage;
}

/// acquisitions.csv: every stop and the ground plane under the sensor there, measured in the
/// scene geometry. Its part of the manifest: the planes' means.
nlohmann::json acquisitions_stage(const Scenario& scenario, const PreparedScenario& prepared,
                                  const DriveStage& driven, const std::filesystem::path& dir) {
  const double capture_clock_s = scenario.sensor.capture_clock_offset_s();
  const EmbreeScene embree(prepared.scene);
  nlohmann::json plane_summary;
  sensor::write_file_atomically(dir / "acquisitions.csv", [&](std::ostream& out) {
    out << "index,start_s,end_s,x_m,y_m,yaw_deg,plane_height_m,plane_normal_angle_deg,"
           "plane_normal_azimuth_deg\n"
        << std::setprecision(9);
    double sum_h = 0, sum_phi = 0;
    std::size_t n = 0;
    for (const auto& stop : driven.result.stops) {
      const double mid_s = (stop.start_s + stop.end_s) / 2;
      const Eigen::Isometry3d T_ws = driven.sensor_trajectory.interpolate(mid_s);
      const auto plane = plane_under_sensor(embree, T_ws);
      const Eigen::Vector3d x_axis = stop.T_world_vehicle.linear().col(0);
      out << stop.index << ',' << capture_stamp(stop.start_s, capture_clock_s) << ','
          << capture_stamp(stop.end_s, capture_clock_s) << ','
          << stop.T_world_vehicle.translation().x() << ',' << stop.T_world_vehicle.translation().y()
          << ',' << std::atan2(x_axis.y(), x_axis.x()) * 180 / kPi << ',';
      if (plane) {
        out << plane->height_m << ',' << plane->normal_angle_deg << ','
            << plane->normal_azimuth_deg;
        sum_h += plane->height_m;
        sum_phi += plane->normal_angle_deg;
        ++n;
      } else {
        out << ",,";
      }
      out << '\n';
    }
    if (n > 0) {
      plane_summary["mean_height_m"] = sum_h / static_cast<double>(n);
      plane_summary["mean_normal_angle_deg"] = sum_phi / static_cast<double>(n);
    }
  });
  return plane_summary;
}

/// The ray caster over the drive (continuous) or over its stops (acquisitions): the unit's
/// calibration.yaml, capture.pcap, the ground truth and the sensor poses.
SimulationReport lidar_stage(const Scenario& scenario, const PreparedScenario& prepared,
                             const DriveStage& driven, const std::filesystem::path& dir,
                             const Report& report) {
  const sensor::Calibration& calibration = prepared.calibration;
  // The unit's calibration file, as a real unit ships with one: a capture of stops holds no
  // complete status-byte cycle, so `zenea map` needs it (--calib).
  sensor::write_ros_yaml(calibration, dir / "calibration.yaml");
  VehicleBody body{vehicle_body_scene(scenario.vehicle), driven.T_vehicle_sensor};
  const LidarSimulator simulator(prepared.scene, calibration, scenario.sensor,
                                 scenario.vehicle_body ? &body : nullptr);
  std::vector<TimeWindow> windows;
  if (scenario.run.capture == CaptureMode::kContinuous)
    windows.push_back({0.0, driven.result.vehicle.poses().back().stamp_s});
  else
    for (const auto& stop : driven.result.stops) windows.push_back({stop.start_s, stop.end_s});
  OutputOptions options;
  options.ground_truth = scenario.outputs.ground_truth;
  options.ground_truth_csv = scenario.outputs.ground_truth_csv;
  options.ground_truth_format = scenario.outputs.ground_truth_format;
  return simulate_to_directory(
      simulator, driven.sensor_trajectory, windows, dir, options, [&](const SimulationProgress& p) {
        report("lidar", double(p.packets_done), double(p.packets_total), "packets");
      });
}

void occupancy_stage(const Scenario& scenario, const PreparedScenario& prepared,
                     const std::filesystem::path& dir) {
  const OccupancyGrid grid = compute_occupancy(prepared.scene, scenario.outputs.occupancy_config);
  write_occupancy(grid, dir / "occupancy.yaml");  // and occupancy.pgm
}

void top_view_stage(const Scenario& scenario, const PreparedScenario& prepared,
                    const DriveStage& driven, const std::filesystem::path& dir) {
  TopViewConfig view;
  view.resolution_m = scenario.outputs.top_view_resolution_m;
  write_top_view(prepared.scene, prepared.path, driven.result, view, dir / "top_view.png");
}

}  // namespace

ScenarioResult run_scenario(const Scenario& scenario, const std::filesystem::path& out_dir,
                            const std::function<void(const ScenarioProgress&)>& progress,
                            bool replace_existing, const std::vector<ExtraOutput>& extra_outputs) {
  const auto wall_start = std::chrono::steady_clock::now();
  const Report report = [&](const char* stage, double done, double total, const char* unit) {
    if (progress)
      progress({stage, total > 0 ? std::min(1.0, done / total) : 0.0, done, total, unit});
  };
  nlohmann::json manifest;
  manifest["scenario_file"] = scenario.file.string();
  manifest["seed"] = scenario.seed;
  // capture clock - simulation clock
  manifest["capture_clock_offset_s"] = scenario.sensor.capture_clock_offset_s();
  Scenario effective = scenario;
  JsonWriter writer(manifest["config"] = nlohmann::json::object());
  visit(writer, effective);
  nlohmann::json& timings = manifest["timings"];
  // Runs one named stage: its progress starts at 0, its wall time goes into the timings.
  const auto stage = [&](const char* name, const auto& run) {
    report(name, 0.0, 0.0, "");
    const StageTimer timer(timings, name);
    return run();
  };

  // Everything is checked before the drive and before anything is written.
  const PreparedScenario prepared = stage("scene", [&] { return prepare_scenario(scenario); });
  sensor::OutputDirectory out(out_dir, replace_existing);
  const std::filesystem::path& dir = out.staging();
  ScenarioResult result;
  result.notices = out.notices();
  const DriveStage driven =
      stage("drive", [&] { return drive_stage(scenario, prepared, dir, report); });
  manifest["drive"] = driven.manifest;
  manifest["ground_plane_at_acquisitions"] =
      stage("acquisitions", [&] { return acquisitions_stage(scenario, prepared, driven, dir); });
  if (scenario.outputs.pcap)
    result.lidar =
        stage("lidar", [&] { return lidar_stage(scenario, prepared, driven, dir, report); });
  manifest["lidar"] = {{"packets", result.lidar.packets},
                       {"pulses", result.lidar.pulses},
                       {"rays", result.lidar.rays},
                       {"real_time_factor", result.lidar.real_time_factor()},
                       {"rays_per_s", result.lidar.rays_per_s()}};
  if (scenario.outputs.occupancy)
    stage("occupancy", [&] { occupancy_stage(scenario, prepared, dir); });
  if (scenario.outputs.top_view)
    stage("top view", [&] { top_view_stage(scenario, prepared, driven, dir); });
  for (const ExtraOutput& extra : extra_outputs) {
    stage(extra.name.c_str(), [&] {
      extra.write(dir, [&](double fraction, double done, double total) {
        if (progress) progress({extra.name, fraction, done, total, extra.unit});
      });
    });
  }

  report("manifest", 0.0, 0.0, "");  // the last point at which the run can stop without a trace
  result.drive = driven.result.statistics;
  result.drive_warning = driven.warning;
  result.acquisitions = driven.result.stops.size();
  result.simulated_s = driven.result.vehicle.poses().back().stamp_s;
  result.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  timings["total_s"] = result.wall_s;
  for (const auto& file : out.commit(manifest)) result.written.push_back(out.path() / file.name);
  result.written.push_back(out.path() / sensor::kManifestName);
  return result;
}

}  // namespace zenea::sim
