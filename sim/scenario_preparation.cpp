// What a run needs, checked before the drive and before anything is written: the scenario's
// fields, the calibration, the scene, the route and the drivable ground under it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "scenes/surface_index.hpp"
#include "sensor_model/calibration.hpp"
#include "sensor_model/errors.hpp"
#include "sim/printf_string.hpp"
#include "sim/scenario.hpp"
#include "sim/scenario_internals.hpp"
#include "sim/top_view.hpp"
#include "sim/vehicle_controller.hpp"

namespace zenea::sim {

using scenario_internals::is_file;
using scenario_internals::with_file;

namespace {

double polyline_length(const std::vector<Eigen::Vector2d>& p, bool closed) {
  double length = 0;
  for (std::size_t i = 1; i < p.size(); ++i) length += (p[i] - p[i - 1]).norm();
  if (closed && p.size() > 1) length += (p.front() - p.back()).norm();
  return length;
}

}  // namespace

void Scenario::validate() const {
  with_file(file, [&] {
    const auto& names = scene_generators();
    if (scene.file.empty() && std::find(names.begin(), names.end(), scene.generator) == names.end())
      throw ConfigError(
          "scene.generator: expected plaza, street_canyon, hills, tunnel, "
          "open_field or interchange (or give scene.file), got '" +
          scene.generator + "'");
    if (!scene.file.empty() && !is_file(scene.file))
      throw ConfigError("scene.file: no such file: " + scene.file.string());
    scene.load.validate();
    scene.plaza.validate();
    scene.street_canyon.validate();
    scene.hills.validate();
    scene.tunnel.validate();
    scene.open_field.validate();
    scene.interchange.validate();
    if (route.source != "default" && route.source != "inline" && route.source != "file")
      throw ConfigError("route.source: expected default, inline or file, got '" + route.source +
                        "'");
    if (route.source == "inline" && route.waypoints_m.size() < 2)
      throw ConfigError("route.waypoints: a route needs at least 2 points, got " +
                        std::to_string(route.waypoints_m.size()));
    if (route.source == "file" && !is_file(route.file))
      throw ConfigError("route.file: no such file: " + route.file.string());
    if (route.source == "default" && !scene.file.empty())
      throw ConfigError(
          "route.source: a scene file has no default route; give route.waypoints or route.file");
    if (!(route.max_speed_mps >= 0 && route.max_speed_mps <= 40))
      throw ConfigError("route.max_speed_mps: must be in [0, 40] m/s (0 = no cap)");
    if (!(route.speed_mps > 0 && route.speed_mps <= 40))
      throw ConfigError("route.speed_mps: must be in (0, 40] m/s, got " +
                        std::to_string(route.speed_mps));
    const auto& g = route.stop_and_go;
    if (!(g.spacing_m >= 0 && g.spacing_m <= 1000))
      throw ConfigError("route.stop_and_go.spacing_m: must be in [0, 1000] m");
    if (g.spacing_m > 0 && g.count > 0)
      throw ConfigError("route.stop_and_go: give spacing_m or count, not both");
    if (!(g.first_at_m >= 0)) throw ConfigError("route.stop_and_go.first_at_m: must be >= 0 m");
    if (!(g.dwell_s >= 0 && g.dwell_s < 600))
      throw ConfigError("route.stop_and_go.dwell_s: must be in [0, 600) s");
    if (!(run.duration_s >= 0 && run.duration_s <= 36000))
      throw ConfigError("run.duration_s: must be in [0, 36000] s");
    if (run.duration_s > 0 && run.revolutions > 0)
      throw ConfigError("run: give duration_s or revolutions, not both");
    if (route.closed && run.laps == 0 && run.duration_s == 0 && run.revolutions == 0 &&
        run.acquisitions == 0)
      throw ConfigError(
          "run.laps: 0 drives a closed route until run.duration_s, run.revolutions or "
          "run.acquisitions ends the run, and none is given (the drive would never end)");
    if (run.capture == CaptureMode::kAcquisitions && g.spacing_m == 0 && g.count == 0 &&
        !route.file_stop_and_go)
      throw ConfigError("run.capture: 'acquisitions' needs route.stop_and_go.spacing_m or count");
    vehicle.validate();
    controller.validate();
    mount.validate();
    sensor.validate();
    outputs.occupancy_config.validate();
    if (!(outputs.top_view_resolution_m >= 0.02 && outputs.top_view_resolution_m <= 5))
      throw ConfigError("outputs.top_view_resolution_m: must be in [0.02, 5] m");
    if (!calibration.empty() && !is_file(calibration))
      throw ConfigError("sensor.calibration: no such file: " + calibration.string());
  });
}

const std::vector<std::string>& scene_generators() {
  static const std::vector<std::string> names = {"plaza",  "street_canyon", "hills",
                                                 "tunnel", "open_field",    "interchange"};
  return names;
}

GeneratedScene generated_scene(const SceneSpec& spec, std::uint64_t seed, bool with_scene) {
  GeneratedScene out;
  const auto make = [&](auto config, auto generate, auto route) {
    config.seed = seed;
    if (with_scene) out.scene = generate(config);
    out.route = route(config);
  };
  const std::string& name = spec.generator;
  if (name == "street_canyon")
    make(spec.street_canyon, scenes::generate_street_canyon, scenes::default_street_canyon_route);
  else if (name == "hills")
    make(spec.hills, scenes::generate_hills, scenes::default_hills_route);
  else if (name == "tunnel")
    make(spec.tunnel, scenes::generate_tunnel, scenes::default_tunnel_route);
  else if (name == "open_field")
    make(spec.open_field, scenes::generate_open_field, scenes::default_open_field_route);
  else if (name == "interchange")
    make(spec.interchange, scenes::generate_interchange, scenes::default_interchange_route);
  else
    make(spec.plaza, scenes::generate_plaza, scenes::default_plaza_route);
  return out;
}

scenes::Scene build_scene(const Scenario& scenario) {
  scenes::Scene scene;
  if (!scenario.scene.file.empty()) {
    scene = scenes::load_scene(scenario.scene.file, scenario.scene.load);
  } else {
    scene = generated_scene(scenario.scene, scenario.seed).scene;
  }
  if (scenario.scene.file.empty())
    scenes::apply_material_rules(scene, scenario.scene.load.materials);
  scenes::apply_class_rules(scene, scenario.scene.classes);
  return scene;
}

DrivePath build_drive_path(const Scenario& scenario) {
  DrivePath path;
  const auto& route = scenario.route;
  std::optional<scenes::StopAndGo> route_stops = route.file_stop_and_go;
  if (route.source == "default") {
    const scenes::Route generated =
        generated_scene(scenario.scene, scenario.seed, /*with_scene=*/false).route;
    for (const auto& w : generated.waypoints) {
      path.points_m.emplace_back(w.x_m, w.y_m);
      path.speeds_mps.push_back(w.speed_mps);
    }
    path.closed = generated.closed;
    route_stops = generated.stop_and_go;
  } else {
    path.points_m = route.waypoints_m;
    path.speeds_mps = route.speeds_mps;
    path.closed = route.closed;
  }
  if (route.max_speed_mps > 0)
    for (auto& v : path.speeds_mps) v = std::min(v, route.max_speed_mps);
  const double length = polyline_length(path.points_m, path.closed);
  const auto& g = route.stop_and_go;
  double spacing = g.count > 0 ? length / static_cast<double>(g.count) : g.spacing_m;
  path.dwell_s = g.dwell_s;
  if (spacing == 0 && route_stops) {
    spacing = route_stops->interval_m;
    path.dwell_s = route_stops->dwell_s;
  }
  if (spacing > 0) {
    const double end = path.closed ? length - spacing / 2 : length;
    for (double s = g.first_at_m; s <= end + 1e-9; s += spacing) path.stops_at_m.push_back(s);
  }
  with_file(scenario.file, [&] { path.validate(); });
  return path;
}

namespace {

/// Runs `f`; a ConfigError or InputError it throws comes out as a ConfigError
/// "<file>: <field>: <what>": whatever is wrong in what a scenario names makes it unrunnable.
template <typename F>
auto with_field(const std::filesystem::path& file, const std::string& field, F&& f) {
  try {
    return f();
  } catch (const ConfigError& e) {
    throw ConfigError(file.string() + ": " + field + ": " + e.what());
  } catch (const InputError& e) {
    throw ConfigError(file.string() + ": " + field + ": " + e.what());
  }
}

/// The route's field that holds segment `segment` (from waypoint `segment` to the next).
std::string route_field(const Scenario& scenario, std::size_t segment, std::size_t waypoints) {
  const std::size_t to = (segment + 1) % waypoints;
  const std::string span = "[" + std::to_string(segment) + "]..[" + std::to_string(to) + "]";
  if (scenario.route.source == "inline") return "route.waypoints" + span;
  if (scenario.route.source == "file")
    return "route.file (" + scenario.route.file.string() + ") waypoints" + span;
  return "route (the generator's default route, waypoints" + span + ")";
}

/// The segment of `path` at arc length `s_m` of its first lap.
std::size_t segment_at(const DrivePath& path, double s_m) {
  double arc = 0;
  const std::size_t n = path.points_m.size();
  for (std::size_t i = 0; i + 1 < n + (path.closed ? 1 : 0); ++i) {
    arc += (path.points_m[(i + 1) % n] - path.points_m[i]).norm();
    if (s_m <= arc) return i;
  }
  return n - 2;
}

/// The route on the drivable ground, everywhere the rear wheels go, and no steeper than the
/// car climbs or descends (over a wheelbase), with no step it cannot mount.
void check_route(const Scenario& scenario, const DrivePath& path,
                 const scenes::DrivableGround& ground) {
  constexpr double kSampleM = 0.25;
  const scenes::SurfaceIndex index(ground.triangles);
  const PathGeometry geometry(path, scenario.controller);
  const ClimbLimits climb = climbable_grades(scenario.vehicle, scenario.controller);
  const double half_track = scenario.vehicle.track_m / 2;
  const double wheelbase = scenario.vehicle.wheelbase_m;
  const double max_step = scenario.scene.drivable.max_step_m;
  const auto fail = [&](double s_m, const std::string& what) {
    throw ConfigError(scenario.file.string() + ": " +
                      route_field(scenario, segment_at(path, s_m), path.points_m.size()) + ": " +
                      what);
  };
  const auto where = [&](const Eigen::Vector2d& p, double s_m) {
    return printf_string("(%.2f, %.2f), %.1f m along the route", p.x(), p.y(), s_m);
  };
  std::vector<double> z_at;  // the ground under the route, every kSampleM
  const auto samples = static_cast<std::size_t>(std::ceil(geometry.length_m() / kSampleM));
  for (std::size_t k = 0; k <= samples; ++k) {
    const double s = std::min(geometry.length_m(), static_cast<double>(k) * kSampleM);
    const Eigen::Vector2d p = geometry.point_at(s);
    const double heading = geometry.heading_at(s);
    const Eigen::Vector2d left(-std::sin(heading), std::cos(heading));
    for (const double side : {0.0, -half_track, half_track}) {
      if (!index.at(p + side * left).empty()) continue;
      fail(s, (side == 0 ? "the route leaves the drivable ground at "
                         : "the car's wheels (the track is vehicle.track_m) leave the drivable "
                           "ground at ") +
                  where(p + side * left, s) + " (" + scenes::to_string(ground.rule) + " found " +
                  printf_string("%.0f m^2", ground.area_m2) +
                  " of it): move the route onto it, or name the ground with scene.drivable");
    }
    const auto levels = index.at(p);
    // The level the car is on: the highest at the start (where it is placed), then the one
    // nearest the last.
    double z = levels.front().z_m;
    if (!z_at.empty()) {
      const double last = z_at.back();
      z = std::min_element(levels.begin(), levels.end(), [&](const auto& a, const auto& b) {
            return std::abs(a.z_m - last) < std::abs(b.z_m - last);
          })->z_m;
      const double step = std::abs(z - last) - climb.uphill_grade * kSampleM;
      if (step > max_step)
        fail(s, printf_string("the ground steps by %.2f m at %s, more than the car mounts "
                              "(scene.drivable_max_step_m = %.2f m)",
                              std::abs(z - last), where(p, s).c_str(), max_step));
    }
    z_at.push_back(z);
    const auto back = static_cast<std::size_t>(std::lround(wheelbase / kSampleM));
    if (z_at.size() <= back) continue;
    const double grade =
        (z - z_at[z_at.size() - 1 - back]) / (static_cast<double>(back) * kSampleM);
    if (grade > climb.uphill_grade) {
      const auto& v = scenario.vehicle;
      const double needed_n = engine_force_for_grade_n(v, scenario.controller, grade);
      fail(s, printf_string(
                  "the ground rises at %.1f %% over the wheelbase at %s; the car climbs at "
                  "most %.1f %% (%s): %s",
                  100 * grade, where(p, s).c_str(), 100 * climb.uphill_grade,
                  climb.uphill_engine_bound ? "its engine" : "its rear tyres' grip",
                  climb.uphill_engine_bound
                      ? printf_string("raise vehicle.max_engine_force_n (now %.0f N) to at least "
                                      "%.0f N",
                                      v.max_engine_force_n, needed_n)
                            .c_str()
                      : printf_string("raise vehicle.tyre_friction (now %.2f)", v.tyre_friction)
                            .c_str()));
    }
    if (-grade > climb.downhill_grade)
      fail(s,
           printf_string("the ground falls at %.1f %% over the wheelbase at %s; the car brakes on "
                         "at most %.1f %%: raise vehicle.max_brake_force_n (now %.0f N) or "
                         "vehicle.tyre_friction (now %.2f)",
                         -100 * grade, where(p, s).c_str(), 100 * climb.downhill_grade,
                         scenario.vehicle.max_brake_force_n, scenario.vehicle.tyre_friction));
  }
}

/// The drivable ground the car starts on; an error saying what to do when there is none.
scenes::DrivableGround drivable_ground_of(const Scenario& scenario, const scenes::Scene& scene,
                                          const DrivePath& path) {
  const Eigen::Vector2d start = path.points_m.front();
  auto ground = with_field(scenario.file, "scene.drivable", [&] {
    return scenes::find_drivable_ground(scene, scenario.scene.drivable, start);
  });
  if (!ground.triangles.empty()) return ground;
  const std::string what =
      printf_string("no drivable ground under the route's start (%.2f, %.2f): ", start.x(),
                    start.y()) +
      scenes::nothing_drivable_hint(ground, scenario.scene.drivable);
  throw ConfigError(scenario.file.string() + ": " +
                    (scenario.scene.file.empty()
                         ? std::string("scene.generator")
                         : "scene.file (" + scenario.scene.file.string() + ")") +
                    ": " + what);
}

/// The outputs' sizes for this scene, before anything is drawn or allocated.
void check_output_sizes(const Scenario& scenario, const scenes::Scene& scene,
                        const DrivePath& path) {
  const auto& outputs = scenario.outputs;
  if (outputs.top_view) {
    TopViewConfig view;
    view.resolution_m = outputs.top_view_resolution_m;
    const TopViewFrame frame = top_view_frame(scene, path, view);
    if (frame.megapixels() > kTopViewMaxMegapixels)
      throw ConfigError(scenario.file.string() + ": outputs.top_view_resolution_m: " +
                        top_view_size_problem(frame, view) + " (or outputs.top_view: false)");
  }
  if (outputs.occupancy) {
    constexpr double kMaxCells = 100e6;
    const Eigen::AlignedBox3d box = scenes::world_bounds(scene);
    const double res = outputs.occupancy_config.resolution_m;
    const double cells =
        std::ceil(box.sizes().x() / res + 1) * std::ceil(box.sizes().y() / res + 1);
    if (cells > kMaxCells)
      throw ConfigError(
          scenario.file.string() +
          printf_string(": outputs.occupancy_resolution_m: the occupancy raster of "
                        "%.0f m x %.0f m at %g m per cell would have %.0f M cells, more "
                        "than %.0f M: make it at least %.2f m (or outputs.occupancy: "
                        "false)",
                        box.sizes().x(), box.sizes().y(), res, cells / 1e6, kMaxCells / 1e6,
                        std::ceil(res * std::sqrt(cells / kMaxCells) * 100) / 100));
  }
}

sensor::Calibration calibration_of(const Scenario& scenario) {
  if (scenario.calibration.empty()) return sensor::default_hdl64e_calibration();
  auto calibration = with_field(scenario.file, "sensor.calibration",
                                [&] { return sensor::load_calibration(scenario.calibration); });
  with_field(scenario.file, "sensor.calibration", [&] {
    if (calibration.lasers.size() != 64)
      throw ConfigError(scenario.calibration.string() + " has " +
                        std::to_string(calibration.lasers.size()) +
                        " lasers; the simulated HDL-64E has 64");
    for (const auto& laser : calibration.lasers)
      if (laser.laser_id < 0 || laser.laser_id >= 64)
        throw ConfigError(scenario.calibration.string() + " has laser id " +
                          std::to_string(laser.laser_id) + ", outside 0..63");
  });
  return calibration;
}

}  // namespace

PreparedScenario prepare_scenario(const Scenario& scenario) {
  scenario.validate();
  PreparedScenario prepared;
  prepared.calibration = calibration_of(scenario);
  prepared.scene =
      with_field(scenario.file, scenario.scene.file.empty() ? "scene.generator" : "scene.file",
                 [&] { return build_scene(scenario); });
  prepared.path = build_drive_path(scenario);
  prepared.ground = drivable_ground_of(scenario, prepared.scene, prepared.path);
  check_route(scenario, prepared.path, prepared.ground);
  check_output_sizes(scenario, prepared.scene, prepared.path);
  return prepared;
}

}  // namespace zenea::sim
