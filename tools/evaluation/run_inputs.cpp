#include "tools/evaluation/run_inputs.hpp"

#include <fstream>
#include <nlohmann/json.hpp>

#include "sensor_model/errors.hpp"
#include "sim/scenario.hpp"

namespace zenea::evaluation {

std::filesystem::path require_run_file(const std::filesystem::path& run_dir,
                                       const std::string& name) {
  const auto path = run_dir / name;
  if (!std::filesystem::is_regular_file(path)) {
    throw InputError(path.string() +
                     ": missing (expected the output of `zenea simulate SCENARIO -o " +
                     run_dir.string() + "`)");
  }
  return path;
}

RunInputs read_run_inputs(const std::filesystem::path& run_dir) {
  if (!std::filesystem::is_directory(run_dir))
    throw InputError(run_dir.string() + ": not a directory");
  const auto manifest_path = require_run_file(run_dir, "manifest.json");
  RunInputs inputs;
  inputs.run_dir = run_dir;
  inputs.pcap = require_run_file(run_dir, "capture.pcap");
  inputs.ground_truth = require_run_file(run_dir, "ground_truth.bin");
  inputs.trajectory = sensor::read_tum_poses(require_run_file(run_dir, "trajectory_sensor.txt"));
  inputs.footprint = mapping::read_map_server(require_run_file(run_dir, "occupancy.yaml"));
  if (std::filesystem::is_regular_file(run_dir / "ground_under_vehicle.txt"))
    inputs.ground_under_vehicle = run_dir / "ground_under_vehicle.txt";
  // A real user passes the unit's calibration too (short captures hold no full status cycle).
  inputs.calibration = std::filesystem::is_regular_file(run_dir / "calibration.yaml")
                           ? sensor::load_calibration(run_dir / "calibration.yaml")
                           : sensor::default_hdl64e_calibration();

  nlohmann::json manifest;
  try {
    std::ifstream(manifest_path) >> manifest;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(manifest_path.string() + ": not valid JSON (" + e.what() + ")");
  }
  const std::filesystem::path scenario_file = manifest.value("scenario_file", std::string());
  if (!scenario_file.empty() && std::filesystem::is_regular_file(scenario_file)) {
    sim::Scenario scenario = sim::load_scenario(scenario_file);
    inputs.scenario_name = scenario.name;
    // The scene as the run built it: `zenea simulate --seed` and `--scene` change it, and the
    // manifest records the seed and scene file the run used, the scenario file does not.
    sim::ScenarioOverrides as_run;
    if (manifest.contains("seed")) as_run.seed = manifest.at("seed").get<std::uint64_t>();
    const std::string scene_file =
        manifest.value(nlohmann::json::json_pointer("/config/scene/file"), std::string());
    if (!scene_file.empty()) as_run.scene_file = scene_file;
    as_run.apply(scenario);
    const scenes::Scene scene = sim::build_scene(scenario);
    inputs.surface = std::make_unique<sim::SurfaceDistance>(scene);
    inputs.rays = std::make_unique<sim::EmbreeScene>(scene);
  }
  return inputs;
}

}  // namespace zenea::evaluation
