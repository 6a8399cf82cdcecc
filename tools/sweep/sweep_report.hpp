#pragma once
// `zenea sweep-report DIR`: the finished jobs' report.json files as one table - for every axis
// value (over all the other axes' values) and every mapping method, each metric's count, mean,
// standard deviation and 95 % interval of the mean - and a plot of each metric against each
// axis; the jobs that failed are listed with their error. Metrics are read generically: every
// number in report.json (docs/evaluation.md), by its dotted name, except the wall-clock timings,
// which differ from machine to machine and would make the report irreproducible.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "tools/sweep/sweep.hpp"

namespace zenea::cli {

struct MetricStatistics {
  std::size_t count = 0;
  double mean = 0.0;
  std::optional<double> standard_deviation;   // sample (n - 1); none below 2 values
  std::optional<double> ci95_low, ci95_high;  // mean -+ t(0.975, n - 1) sd / sqrt(n)
};

/// Statistics of `values` (in the order given: the sums are deterministic).
MetricStatistics metric_statistics(const std::vector<double>& values);

struct SweepReportRow {
  std::string axis;    // the scenario field
  std::string value;   // as in the sweep file
  std::string method;  // a mapping method, or "run" for the run's own figures
  std::string metric;  // dotted name in report.json ("trajectory.ate_first_pose_m.rmse")
  MetricStatistics statistics;
};

struct SweepJobProblem {
  std::string id;
  std::string label;
  std::string error;  // the job's, or why it has no record
};

struct SweepReport {
  std::string name;
  std::size_t jobs = 0;
  std::size_t finished = 0;
  std::vector<SweepAxis> axes;
  std::vector<std::string> methods;
  std::vector<std::string> metrics;  // in the order first met
  std::vector<SweepReportRow> rows;  // by axis, value, method, metric
  std::vector<SweepJobProblem> failed, not_run;
};

/// Reads DIR/sweep.json, every job's record and the finished jobs' report.json. `metric_prefixes`
/// keeps only the metrics that start with one of them (all when empty).
SweepReport build_sweep_report(const std::filesystem::path& sweep_dir,
                               const std::vector<std::string>& metric_prefixes = {});

/// sweep_report.md, sweep_report.json, sweep_report.csv and plots/<metric>_vs_<axis>.png into
/// `out_dir`, each file atomically. The same jobs give the same bytes, wherever they ran.
void write_sweep_report(const SweepReport& report, const std::filesystem::path& out_dir);

}  // namespace zenea::cli
