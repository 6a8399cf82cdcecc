// zenea eval RUN_DIR: map a simulated run with every method and measure it against its truth.

#include <iostream>

#include "sensor_model/atomic_file.hpp"
#include "tools/command.hpp"
#include "tools/evaluation.hpp"
#include "tools/progress.hpp"

namespace zenea::cli {
namespace {

struct EvalOptions {
  std::string run_dir;
  std::string out_dir;  // default RUN_DIR/report
};

void run_eval(const EvalOptions& options) {
  EvaluationConfig config;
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
  const auto evaluation = evaluate_run(options.run_dir, config, progress);
  if (bar) bar->finish();
  const std::filesystem::path out = options.out_dir.empty()
                                        ? std::filesystem::path(options.run_dir) / "report"
                                        : std::filesystem::path(options.out_dir);
  write_report(evaluation, out);
  std::cout << headline_table(evaluation) << "report: " << (out / "report.md").string() << "\n";
}

const CommandRegistration eval_registration("eval", [](CLI::App& app) {
  auto options = std::make_shared<EvalOptions>();
  auto* command = app.add_subcommand("eval",
                                     "Map a simulated run (output of `zenea simulate`) with each "
                                     "method and evaluate it against its ground truth");
  command
      ->add_option("run_dir", options->run_dir,
                   "Directory written by `zenea simulate SCENARIO -o DIR`")
      ->required()
      ->check(CLI::ExistingDirectory);
  command->add_option(
      "-o,--output", options->out_dir,
      "Where to write report.md, report.json and the plots (default RUN_DIR/report)");
  command->callback([options] { run_eval(*options); });
});

struct AccuracyOptions {
  std::vector<std::string> reports;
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
  command->add_option("-o,--output", options->output, "Markdown file to write")->required();
  command->add_option("--command", options->command, "The command to name as the table's source");
  command->callback([options] {
    std::vector<std::filesystem::path> reports(options->reports.begin(), options->reports.end());
    const auto markdown = accuracy_markdown(reports, options->command);
    sensor::write_file_atomically(options->output, [&](std::ostream& out) { out << markdown; });
  });
});

}  // namespace
}  // namespace zenea::cli
