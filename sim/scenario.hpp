#pragma once
// A scenario file (YAML) describes one simulated run: the scene, the route and its speeds, the
// car, the sensor mount, the sensor and its physics, the limits of the run, the seed and the
// outputs. Every field has a default: the default member initialisers of the component Config
// structs (VehicleConfig, ControllerConfig, MountConfig, SimulatorConfig, ...), never repeated
// here. Unknown fields, wrong types and out-of-range values throw ConfigError naming the file and
// the field. Relative paths resolve against the scenario file. Reference: docs/scenarios.md.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "scenes/drivable_ground.hpp"
#include "scenes/plaza_generator.hpp"
#include "scenes/route.hpp"
#include "scenes/scene_loader.hpp"
#include "scenes/scene_rules.hpp"
#include "scenes/terrain_generators.hpp"
#include "sensor_model/calibration.hpp"
#include "sim/lidar_simulator.hpp"
#include "sim/mount.hpp"
#include "sim/occupancy.hpp"
#include "sim/vehicle_dynamics.hpp"

namespace zenea::sim {

struct SceneSpec {
  // plaza, street_canyon, hills, tunnel, open_field or interchange; ignored when `file` is set
  std::string generator = "plaza";
  std::filesystem::path file;  // any assimp format (absolute after loading)
  scenes::PlazaConfig plaza;
  scenes::StreetCanyonConfig street_canyon;
  scenes::HillsConfig hills;
  scenes::TunnelConfig tunnel;
  scenes::OpenFieldConfig open_field;
  scenes::InterchangeConfig interchange;
  scenes::SceneLoadConfig load;
  std::vector<scenes::ClassRule> classes;  // scene.classes: name patterns -> semantic classes
  scenes::DrivableGroundConfig drivable;   // scene.drivable and the geometric rule's limits
};

struct StopAndGoSpec {
  double spacing_m = 0.0;  // a stop every spacing_m along the route (0 = none) ...
  std::size_t count = 0;   // ... or this many stops spread evenly over one lap
  double first_at_m = 0.0;
  double dwell_s = 0.2;  // held still for the acquisition (after the settle time)
};

struct RouteSpec {
  std::string source = "default";  // "default" (the scene generator's), "inline", "file"
  std::filesystem::path file;      // a route file (scenes/route.hpp format), read at load
  std::vector<Eigen::Vector2d> waypoints_m;
  std::vector<double> speeds_mps;  // one per waypoint
  bool closed = true;
  double speed_mps = 3.0;      // for inline waypoints without their own speed
  double max_speed_mps = 0.0;  // caps every waypoint's speed (0 = no cap)
  StopAndGoSpec stop_and_go;   // overrides a route file's / default route's stop-and-go
  std::optional<scenes::StopAndGo> file_stop_and_go;  // from route.file (scenes/route.hpp)
};

enum class CaptureMode { kContinuous, kAcquisitions };

struct RunSpec {
  double duration_s = 0.0;      // 0 = until the route, laps or acquisitions end
  std::size_t revolutions = 0;  // > 0: duration of that many sensor revolutions
  std::size_t acquisitions = 0;
  std::size_t laps = 1;  // closed routes
  CaptureMode capture = CaptureMode::kContinuous;
  // A stall or a departure from the route ends the run with an error, or (kWarning) ends the
  // drive there, records the failure in the manifest and warns.
  DriveFailurePolicy on_drive_failure = DriveFailurePolicy::kError;
};

struct OutputSpec {
  bool pcap = true;  // capture.pcap (+ ground truth) from the ray caster
  bool ground_truth = true;
  bool ground_truth_csv = false;
  GroundTruthFormat ground_truth_format = GroundTruthFormat::kFull;
  bool occupancy = true;
  OccupancyConfig occupancy_config;
  bool top_view = true;
  double top_view_resolution_m = 0.1;
};

struct Scenario {
  std::filesystem::path file;  // where it was read from ("" when built in code)
  std::string name;
  std::uint64_t seed = 1;
  SceneSpec scene;
  RouteSpec route;
  RunSpec run;
  VehicleConfig vehicle;
  ControllerConfig controller;
  MountConfig mount;
  std::filesystem::path calibration;  // empty = the built-in HDL-64E calibration
  SimulatorConfig sensor;             // rpm, return mode, ranges, noise, intensity, threads
  bool vehicle_body = true;           // cast the car's own body (it shadows beams)
  OutputSpec outputs;
  void validate() const;  // the component validate()s, plus the cross-field rules
};

/// What `zenea simulate`'s options (and the Python package's simulate()) change in a loaded
/// scenario: a duration or a revolution count replaces the other as the end of the run; a seed is
/// the scenario's and its sensor's; a scene file replaces the scene (the generator and its
/// settings stay, unused), a route file the route (read as the scenario reads one).
struct ScenarioOverrides {
  std::optional<double> duration_s;
  std::optional<std::size_t> revolutions, acquisitions, laps;
  std::optional<std::uint64_t> seed;
  std::optional<int> threads;
  std::optional<std::filesystem::path> scene_file, route_file;
  void apply(Scenario& scenario) const;  // then scenario.validate() again
};

/// Reads and validates a scenario; throws ConfigError "<file>: <field>: <problem>" or InputError
/// for unreadable files.
Scenario load_scenario(const std::filesystem::path& path);
Scenario parse_scenario(const std::string& yaml_text, const std::filesystem::path& file);

/// The scenario file's text with every relative path (scene.file, route.file,
/// sensor.calibration) made absolute as load_scenario resolves it against `file`, so that the
/// text can be saved in another folder and still load to the same scenario (sweeps save each
/// job's scenario in its own folder). Comments are not kept. Throws ConfigError on invalid YAML.
std::string scenario_text_with_absolute_paths(const std::string& yaml_text,
                                              const std::filesystem::path& file);

/// The route the car follows (the default route of a generated scene, or the waypoints), with
/// its stop stations.
DrivePath build_drive_path(const Scenario& scenario);
scenes::Scene build_scene(const Scenario& scenario);

/// The names scene.generator accepts.
const std::vector<std::string>& scene_generators();
/// A generated scene and its default route, from `spec`'s generator and its config with `seed`
/// (the route alone when `with_scene` is false).
struct GeneratedScene {
  scenes::Scene scene;
  scenes::Route route;
};
GeneratedScene generated_scene(const SceneSpec& spec, std::uint64_t seed, bool with_scene = true);

/// What a run needs, built and checked before the drive and before anything is written: the
/// calibration (64 lasers), the scene (with scene.classes applied), the route, the drivable
/// ground the car starts on, the route on it (everywhere the rear wheels go, no grade steeper
/// than the car climbs, no step higher than it mounts) and the outputs' sizes. Every error is a
/// ConfigError "<scenario file>: <field>: <what> (and what to do)".
struct PreparedScenario {
  sensor::Calibration calibration;
  scenes::Scene scene;
  DrivePath path;
  scenes::DrivableGround ground;
};
PreparedScenario prepare_scenario(const Scenario& scenario);

struct ScenarioProgress {
  std::string stage;  // run_scenario's stages
  double fraction = 0.0;
  /// What the stage has worked through, of `total` (0 = not counted): the drive in simulated
  /// seconds, the lidar in packets.
  double done = 0.0, total = 0.0;
  std::string unit;  // "s", "packets"; empty when not counted
};

struct ScenarioResult {
  std::vector<std::filesystem::path> written;  // every file of the run directory
  std::vector<std::string> notices;            // what interrupted runs left, removed
  DriveStatistics drive;
  std::string drive_warning;  // run.on_drive_failure: warning, the drive ended early: why
  std::size_t acquisitions = 0;
  double simulated_s = 0.0;
  SimulationReport lidar;
  double wall_s = 0.0;
};

/// A file a caller adds to the run directory before its manifest (`zenea simulate --bag`): the
/// stage `name` runs `write` on the staging directory, where the run's other files are complete,
/// and `write` reports how far it is, as ScenarioProgress counts (the fraction done; done of
/// total in `unit`, total 0 = not counted).
struct ExtraOutput {
  using Progress = std::function<void(double fraction, double done, double total)>;
  std::string name, unit;
  std::function<void(const std::filesystem::path& dir, const Progress& progress)> write;
};

/// prepare_scenario() (nothing is written before it passes), then drives the car, runs the ray
/// caster and writes the run directory `out_dir` as one transaction
/// (sensor_model/run_directory.hpp): every stage writes into a staging directory, and
/// manifest.json (each file with its size and checksum, the effective scenario, the seed, each
/// stage's figures and timings) is written last, before the staging directory replaces
/// `out_dir`. An existing non-empty `out_dir` is refused unless `replace_existing`. The stages,
/// each reported to `progress` as it starts (a callback that throws stops the run and leaves
/// `out_dir` as it was): "scene", "drive", "acquisitions", "lidar", "occupancy", "top view",
/// each of `extra_outputs`, "manifest".
ScenarioResult run_scenario(const Scenario& scenario, const std::filesystem::path& out_dir,
                            const std::function<void(const ScenarioProgress&)>& progress = {},
                            bool replace_existing = false,
                            const std::vector<ExtraOutput>& extra_outputs = {});

}  // namespace zenea::sim
