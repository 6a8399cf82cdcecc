// zenea simulate scenario.yaml -o DIR: drives the car through the scene, ray-casts the HDL-64E
// and writes the capture, the ground truth, the occupancy raster, the top view and a manifest.

#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>

#include "sim/scenario.hpp"
#include "tools/command.hpp"
#include "tools/progress.hpp"

namespace zenea::cli {
namespace {

struct SimulateOptions {
  std::string scenario;
  std::string out_dir;
  std::optional<double> duration_s;
  std::optional<std::size_t> revolutions, acquisitions, laps;
  std::optional<std::uint64_t> seed;
  std::optional<int> threads;
  bool force = false;
};

void run(const SimulateOptions& options) {
  sim::Scenario scenario = sim::load_scenario(options.scenario);
  if (options.duration_s) {
    scenario.run.duration_s = *options.duration_s;
    scenario.run.revolutions = 0;
  }
  if (options.revolutions) {
    scenario.run.revolutions = *options.revolutions;
    scenario.run.duration_s = 0;
  }
  if (options.acquisitions) scenario.run.acquisitions = *options.acquisitions;
  if (options.laps) scenario.run.laps = *options.laps;
  if (options.seed) {
    scenario.seed = *options.seed;
    scenario.sensor.seed = *options.seed;
  }
  if (options.threads) scenario.sensor.threads = *options.threads;
  scenario.validate();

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
      options.force);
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
  cmd->add_option("--duration", options->duration_s, "Override run.duration_s (seconds)");
  cmd->add_option("--revolutions", options->revolutions, "Override run.revolutions");
  cmd->add_option("--acquisitions", options->acquisitions, "Override run.acquisitions");
  cmd->add_option("--laps", options->laps, "Override run.laps");
  cmd->add_option("--seed", options->seed, "Override the scenario's seed");
  cmd->add_option("--threads", options->threads, "Ray-casting threads (0 = all)");
  cmd->callback([options] { run(*options); });
});

}  // namespace
}  // namespace zenea::cli
