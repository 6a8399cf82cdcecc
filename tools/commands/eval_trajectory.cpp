// zenea eval-trajectory ESTIMATE --truth POSES: a mapped trajectory against a ground-truth pose
// file (KITTI odometry poses with the sequence's calib.txt, or any KITTI/TUM pair).

#include <iostream>

#include "tools/command.hpp"
#include "tools/evaluation/trajectory_evaluation.hpp"

namespace zenea::cli {
namespace {

struct EvalTrajectoryOptions {
  evaluation::TrajectoryEvaluationConfig config;
  std::string out_dir = "trajectory_report";
};

const CommandRegistration eval_trajectory_registration("eval-trajectory", [](CLI::App& app) {
  auto options = std::make_shared<EvalTrajectoryOptions>();
  auto* command = app.add_subcommand(
      "eval-trajectory",
      "Evaluate an estimated trajectory (e.g. `zenea map`'s trajectory_kitti.txt) against a "
      "ground-truth pose file: ATE, RPE and KITTI-style drift, report and plots");
  command
      ->add_option("estimate", options->config.estimate,
                   "Estimated poses, KITTI (12 numbers a line: matched by index) or TUM (8: "
                   "matched by timestamp)")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--truth", options->config.truth, "Ground-truth poses, KITTI or TUM")
      ->required()
      ->check(CLI::ExistingFile);
  command
      ->add_option("--truth-times", options->config.truth_times,
                   "KITTI times.txt of the truth (needed to match a TUM estimate by stamp)")
      ->check(CLI::ExistingFile);
  command
      ->add_option("--calib", options->config.kitti_calib,
                   "KITTI calib.txt: its Tr moves the camera truth into the velodyne frame")
      ->check(CLI::ExistingFile);
  command->add_option("--truth-offset", options->config.truth_offset,
                      "Index of the truth pose that matches the estimate's first (default 0)");
  command->add_option("-o,--output", options->out_dir,
                      "Where to write trajectory_report.md/.json and the plots");
  command->callback([options] {
    const auto result = evaluation::evaluate_trajectory(options->config);
    evaluation::write_trajectory_report(result, options->out_dir);
    std::cout << evaluation::trajectory_headline(result) << "report: "
              << (std::filesystem::path(options->out_dir) / "trajectory_report.md").string()
              << "\n";
  });
});

}  // namespace
}  // namespace zenea::cli
