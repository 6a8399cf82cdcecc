// zenea simulate scenario.yaml -o DIR: drives the car through the scene, ray-casts the HDL-64E
// and writes the capture, the ground truth, the occupancy raster, the top view and a manifest;
// with --bag also capture.bag (docs/rosbag.md).

#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>

#include "sensor_model/calibration.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/revolution.hpp"
#include "sim/scenario.hpp"
#include "tools/command.hpp"
#include "tools/progress.hpp"
#include "tools/rosbag/run_bag.hpp"

namespace zenea::cli {
namespace {

struct SimulateOptions {
  std::string scenario;
  std::string out_dir;
  sim::ScenarioOverrides overrides;
  bool force = false;
  bool bag = false;
};

/// capture.bag beside the run's other files, before its manifest: the capture read back as
/// `zenea map` reads it (with the calibration it was simulated with), and the ground truth.
sim::ExtraOutput capture_bag_output() {
  return {"bag", "revolutions",
          [](const std::filesystem::path& dir, const sim::ExtraOutput::Progress& progress) {
            sensor::CaptureReader reader(dir / "capture.pcap",
                                         sensor::load_calibration(dir / "calibration.yaml"));
            rosbag::write_capture_bag(reader, dir, dir / "capture.bag",
                                      [&](double fraction, std::uint64_t revolutions) {
                                        progress(fraction, double(revolutions), 0.0);
                                      });
          }};
}

void run(const SimulateOptions& options) {
  sim::Scenario scenario = sim::load_scenario(options.scenario);
  options.overrides.apply(scenario);
  scenario.validate();
  if (options.bag && !scenario.outputs.pcap)
    throw ConfigError(options.scenario + ": --bag needs the capture (outputs.pcap is false)");
  std::vector<sim::ExtraOutput> extra_outputs;
  if (options.bag) extra_outputs.push_back(capture_bag_output());

  std::unique_ptr<ProgressBar> bar;
  std::string stage;
  const auto result = sim::run_scenario(
      scenario, options.out_dir,
      [&](const sim::ScenarioProgress& p) {
        if (p.stage != stage) {
          if (bar) bar->finish();
          stage = p.stage;
          bar = std::make_unique<ProgressBar>(stage, p.unit, p.unit == "s" ? 1 : 0);
        }
        if (p.total > 0) {
          bar->update(p.done, p.total);
        } else {
          bar->update_fraction(p.fraction, p.done);
        }
      },
      options.force, extra_outputs);
  if (bar) bar->finish();
  for (const auto& notice : result.notices) std::fprintf(stderr, "zenea: %s\n", notice.c_str());

  const auto& d = result.drive;
  std::printf(
      "drive: %.1f s simulated, %.1f m, %zu acquisitions, cross-track rms %.3f m max %.3f m, "
      "max pitch %.2f deg, max roll %.2f deg, max grade %.1f %%, %zu steps off the drivable "
      "surface\n",
      result.simulated_s, d.distance_m, result.acquisitions, d.cross_track_rms_m,
      d.cross_track_max_m, d.max_abs_pitch_deg, d.max_abs_roll_deg, 100 * d.max_abs_grade,
      d.steps_off_surface);
  const auto& l = result.lidar;
  if (l.packets > 0)
    std::printf(
        "lidar: %llu packets, %.2f s of sensor time in %.2f s: real-time factor %.3f, "
        "%.3g rays/s (per-pulse path: %s, %s)\n",
        static_cast<unsigned long long>(l.packets), l.simulated_s, l.wall_s, l.real_time_factor(),
        l.rays_per_s(), sim::to_string(l.pulse_isa), l.lane_path ? "lanes" : "general");
  if (!result.drive_warning.empty())
    std::fprintf(stderr, "warning: the drive ended early: %s\n", result.drive_warning.c_str());
  std::printf("wrote %zu files to %s in %.1f s\n", result.written.size(), options.out_dir.c_str(),
              result.wall_s);
}

const CommandRegistration simulate_registration("simulate", [](CLI::App& app) {
  auto options = std::make_shared<SimulateOptions>();
  auto* cmd = app.add_subcommand(
      "simulate", "Run a scenario file: drive, ray-cast, write capture and ground truth");
  cmd->add_option("scenario", options->scenario, "Scenario YAML file (docs/scenarios.md)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", options->out_dir,
                  "Output directory (written as a whole at the end; docs/run-directories.md)")
      ->required();
  cmd->add_flag("--force", options->force,
                "Replace an existing run directory as a whole (refused otherwise)");
  cmd->add_option("--duration", options->overrides.duration_s, "Override run.duration_s (seconds)");
  cmd->add_option("--revolutions", options->overrides.revolutions, "Override run.revolutions");
  cmd->add_option("--acquisitions", options->overrides.acquisitions, "Override run.acquisitions");
  cmd->add_option("--laps", options->overrides.laps, "Override run.laps");
  cmd->add_option("--seed", options->overrides.seed, "Override the scenario's seed");
  cmd->add_option("--threads", options->overrides.threads, "Ray-casting threads (0 = all)");
  cmd->add_option("--scene", options->overrides.scene_file,
                  "Override scene.file: ray-cast this mesh (any assimp format) instead")
      ->check(CLI::ExistingFile);
  cmd->add_option("--route", options->overrides.route_file,
                  "Override the route with a route file (docs/scenes.md)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--bag", options->bag,
                "Also write capture.bag: a sensor_msgs/PointCloud2 per revolution, the ground "
                "truth as nav_msgs/Odometry and /tf (docs/rosbag.md)");
  cmd->callback([options] { run(*options); });
});

}  // namespace
}  // namespace zenea::cli
