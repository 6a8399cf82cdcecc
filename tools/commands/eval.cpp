// zenea eval RUN_DIR: map a simulated run with every method and measure it against its truth.

#include <algorithm>
#include <iostream>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"
#include "tools/command.hpp"
#include "tools/evaluation/evaluation.hpp"
#include "tools/evaluation/report.hpp"
#include "tools/progress.hpp"

namespace zenea::cli {
namespace {

struct EvalOptions {
  std::string run_dir;
  std::string out_dir;               // default RUN_DIR
  std::vector<std::string> methods;  // empty: the default ones
  evaluation::EvaluationConfig config;
};

std::vector<evaluation::EvaluationMethod> chosen_methods(const std::vector<std::string>& names) {
  if (names.empty()) return evaluation::default_evaluation_methods();
  const auto available = evaluation::available_evaluation_methods();
  std::vector<evaluation::EvaluationMethod> chosen;
  for (const auto& name : names) {
    const auto found = std::find_if(available.begin(), available.end(),
                                    [&](const auto& method) { return method.name == name; });
    if (found == available.end()) {
      std::string known;
      for (const auto& method : available) known += (known.empty() ? "" : ", ") + method.name;
      throw ConfigError("eval --method: unknown method '" + name + "' (known: " + known + ")");
    }
    if (std::none_of(chosen.begin(), chosen.end(),
                     [&](const auto& method) { return method.name == name; }))
      chosen.push_back(*found);
  }
  return chosen;
}

void run_eval(const EvalOptions& options) {
  evaluation::EvaluationConfig config = options.config;
  config.methods = chosen_methods(options.methods);
  std::unique_ptr<ProgressBar> bar;
  std::string stage;
  const auto progress = [&](const std::string& name, double fraction) {
    if (name != stage) {
      if (bar) bar->finish();
      stage = name;
      bar = std::make_unique<ProgressBar>(name, "");
    }
    bar->update_fraction(fraction);
  };
  const std::filesystem::path out = options.out_dir.empty() ? options.run_dir : options.out_dir;
  const auto result = evaluation::evaluate_and_report(options.run_dir, out, config, progress);
  if (bar) bar->finish();
  std::cout << evaluation::headline_table(result)
            << "report: " << (out / "report" / "report.md").string() << "\n";
}

const CommandRegistration eval_registration("eval", [](CLI::App& app) {
  auto options = std::make_shared<EvalOptions>();
  auto* command = app.add_subcommand("eval",
                                     "Map a simulated run (output of `zenea simulate`) with each "
                                     "method and evaluate it against its ground truth");
  command
      ->add_option("run_dir", options->run_dir,
                   "Directory written by `zenea simulate SCENARIO -o DIR` (only read)")
      ->required()
      ->check(CLI::ExistingDirectory);
  command->add_option("-o,--output", options->out_dir,
                      "Where to write: OUT/map-<method>/ (each method's maps) and OUT/report/ "
                      "(report.md, report.json, the plots); default RUN_DIR");
  command->add_option("--method", options->methods,
                      "A method to evaluate (repeat for several): paper, refined, robust, "
                      "paper-rotation, paper-rotation-window (default: paper and refined)");
  command
      ->add_option("--truth-min-returns", options->config.occupancy.min_obstacle_returns,
                   "Obstacle returns a cell needs in one revolution to be occupied in the "
                   "occupancy truth (0 = eq. 2's tau, the default; docs/evaluation.md)")
      ->check(CLI::NonNegativeNumber);
  command->callback([options] { run_eval(*options); });
});

struct AccuracyOptions {
  std::vector<std::string> reports, held_out;
  std::string output;
  std::string command = "tools/accuracy.sh";
};

const CommandRegistration accuracy_registration("accuracy", [](CLI::App& app) {
  auto options = std::make_shared<AccuracyOptions>();
  auto* command = app.add_subcommand(
      "accuracy", "Tabulate report.json files of `zenea eval` as docs/accuracy.md");
  command->add_option("reports", options->reports, "report.json files")
      ->required()
      ->check(CLI::ExistingFile);
  command
      ->add_option("--held-out", options->held_out,
                   "report.json files of held-out scenarios: a table of their own")
      ->check(CLI::ExistingFile);
  command->add_option("-o,--output", options->output, "Markdown file to write")->required();
  command->add_option("--command", options->command, "The command to name as the table's source");
  command->callback([options] {
    const std::vector<std::filesystem::path> reports(options->reports.begin(),
                                                     options->reports.end());
    const std::vector<std::filesystem::path> held_out(options->held_out.begin(),
                                                      options->held_out.end());
    const auto markdown = evaluation::accuracy_markdown(reports, held_out, options->command);
    sensor::write_file_atomically(options->output, [&](std::ostream& out) { out << markdown; });
  });
});

}  // namespace
}  // namespace zenea::cli
