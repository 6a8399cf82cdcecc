#pragma once
// The report of `zenea eval` (report.md, report.json, the plots), its headline table, and the
// accuracy table of docs/accuracy.md made from report.json files. Every figure of a mapper
// stands beside its ceiling, the oracle's (tools/evaluation/oracle.hpp).

#include <filesystem>
#include <string>
#include <vector>

#include "tools/evaluation/evaluation.hpp"

namespace zenea::evaluation {

/// report.md, report.json and the PNG plots into `out_dir` (atomically, file by file).
void write_report(const RunEvaluation& evaluation, const std::filesystem::path& out_dir);

/// `zenea eval RUN_DIR -o OUT` as one call, for the command line and the Python package: RUN_DIR
/// held against a simulate replacing it meanwhile and checked against its manifest
/// (docs/run-directories.md), evaluated into OUT (evaluate_run), its report written to
/// OUT/report/ (write_report).
RunEvaluation evaluate_and_report(const std::filesystem::path& run_dir,
                                  const std::filesystem::path& out_dir,
                                  const EvaluationConfig& config,
                                  const EvaluationProgress& progress = {});

/// The short table of headline figures printed at the end of `zenea eval`.
std::string headline_table(const RunEvaluation& evaluation);

/// docs/accuracy.md: one table of every figure, for every scenario and method, with the
/// ceilings beside, from the report.json files of `zenea eval` (`command` made them); a second
/// table of the same for the held-out scenarios' reports, when there are any.
std::string accuracy_markdown(const std::vector<std::filesystem::path>& report_jsons,
                              const std::vector<std::filesystem::path>& held_out_report_jsons,
                              const std::string& command);

}  // namespace zenea::evaluation
