#include "tools/sweep/sweep_report.hpp"

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "mapping/exporters.hpp"
#include "mapping/plot.hpp"
#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"
#include "tools/evaluation/report_format.hpp"
#include "tools/sweep/job_runner.hpp"

namespace zenea::cli {
namespace {

constexpr const char* kRunFigures = "run";  // the "method" of report.json's run-level figures

/// Wall-clock figures of report.json: they differ from run to run and machine to machine.
bool is_wall_clock(const std::string& key) {
  static const std::set<std::string> kKeys = {"mapping_s", "revolutions_per_s", "wall_s", "timings",
                                              "times"};
  return kKeys.count(key) > 0;
}

using Figures = std::map<std::pair<std::string, std::string>, double>;  // (method, metric)

void flatten(const nlohmann::json& node, const std::string& name, const std::string& method,
             Figures& figures, std::vector<std::string>& order, std::set<std::string>& seen) {
  if (node.is_object()) {
    for (const auto& [key, value] : node.items())
      if (!is_wall_clock(key))
        flatten(value, name.empty() ? key : name + "." + key, method, figures, order, seen);
  } else if (node.is_number()) {
    figures[{method, name}] = node.get<double>();
    if (seen.insert(name).second) order.push_back(name);
  }  // lists (per-revolution series), text, flags and nulls are not metrics
}

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", value);
  return text;
}

std::string optional_number(const std::optional<double>& value) {
  return value ? number(*value) : "n/a";
}

nlohmann::json optional_json(const std::optional<double>& value) {
  return value ? nlohmann::json(*value) : nlohmann::json(nullptr);
}

void write_text(const std::filesystem::path& path, const std::string& text) {
  sensor::write_file_atomically(path, [&](std::ostream& out) { out << text; });
}

/// A file name from a metric or field name: letters, digits, '.', '_' and '-' kept.
std::string file_stem(std::string text) {
  for (char& c : text)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != '-') c = '_';
  return text;
}

std::optional<double> as_number(const std::string& text) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(value)) return std::nullopt;
  return value;
}

const std::vector<cv::Scalar> kColours = {
    {30, 110, 230}, {40, 160, 40}, {180, 60, 160}, {20, 20, 20}, {0, 140, 200}};

/// The metric's mean against the axis' values, one line per method, the 95 % intervals as bars.
cv::Mat metric_plot(const SweepReport& report, const SweepAxis& axis, const std::string& metric) {
  std::vector<double> x(axis.values.size());
  bool numeric = true;
  for (std::size_t i = 0; i < axis.values.size(); ++i) {
    const auto value = as_number(axis.values[i]);
    numeric = numeric && value.has_value();
    x[i] = value.value_or(0.0);
  }
  std::string x_label = axis.path;
  if (!numeric) {
    x_label += " (value number:";
    for (std::size_t i = 0; i < axis.values.size(); ++i) {
      x[i] = static_cast<double>(i);
      x_label += " " + std::to_string(i) + " = " + axis.values[i];
    }
    x_label += ")";
  }
  std::vector<mapping::PlotSeries> series;
  std::vector<std::string> methods = {kRunFigures};
  methods.insert(methods.end(), report.methods.begin(), report.methods.end());
  for (std::size_t m = 0; m < methods.size(); ++m) {
    const cv::Scalar colour = kColours[m % kColours.size()];
    mapping::PlotSeries means{methods[m], {}, {}, colour};
    mapping::PlotSeries points{"", {}, {}, colour, true, 4};
    for (const auto& row : report.rows) {
      if (row.axis != axis.path || row.method != methods[m] || row.metric != metric) continue;
      const auto at = std::find(axis.values.begin(), axis.values.end(), row.value);
      const double xi = x[static_cast<std::size_t>(at - axis.values.begin())];
      means.x.push_back(xi);
      means.y.push_back(row.statistics.mean);
      if (row.statistics.ci95_low)
        series.push_back(
            {"", {xi, xi}, {*row.statistics.ci95_low, *row.statistics.ci95_high}, colour});
    }
    if (means.x.empty()) continue;
    points.x = means.x;
    points.y = means.y;
    series.push_back(std::move(points));
    series.push_back(std::move(means));
  }
  return mapping::plot_series(
      series, evaluation::plot_config(metric + " against " + axis.path + " (mean, 95 % interval)",
                                      x_label, metric));
}

std::string markdown(const SweepReport& report) {
  std::ostringstream md;
  md << "# Sweep " << report.name << "\n\n"
     << report.finished << " of " << report.jobs << " jobs finished, " << report.failed.size()
     << " failed, " << report.not_run.size()
     << " not run. For every axis value (over all the other axes' values) and method: the "
        "number of jobs, the mean, the sample standard deviation and the 95 % interval of the "
        "mean (Student's t) of each metric of the jobs' report.json (docs/sweeps.md); `all` "
        "is every finished job. Plots of each metric against each axis: `plots/`.\n\n"
     << "| axis | value | method | metric | n | mean | sd | 95 % interval |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& row : report.rows) {
    const auto& s = row.statistics;
    md << "| " << row.axis << " | " << row.value << " | " << row.method << " | " << row.metric
       << " | " << s.count << " | " << number(s.mean) << " | "
       << optional_number(s.standard_deviation) << " | "
       << (s.ci95_low ? number(*s.ci95_low) + " .. " + number(*s.ci95_high) : "n/a") << " |\n";
  }
  auto problems = [&](const char* title, const std::vector<SweepJobProblem>& jobs) {
    if (jobs.empty()) return;
    md << "\n## " << title << "\n\n| job | values | error |\n| --- | --- | --- |\n";
    for (const auto& job : jobs) {
      std::string error = job.error;
      std::replace(error.begin(), error.end(), '\n', ' ');
      std::replace(error.begin(), error.end(), '|', '/');
      md << "| " << job.id << " | " << job.label << " | " << error << " |\n";
    }
  };
  problems("Failed jobs", report.failed);
  problems("Jobs not run (or killed before their end)", report.not_run);
  return md.str();
}

nlohmann::json report_json(const SweepReport& report) {
  nlohmann::json json = {{"name", report.name},
                         {"jobs", report.jobs},
                         {"finished", report.finished},
                         {"methods", report.methods},
                         {"metrics", report.metrics}};
  auto& axes = json["axes"] = nlohmann::json::array();
  for (const auto& axis : report.axes)
    axes.push_back({{"path", axis.path}, {"values", axis.values}});
  auto& rows = json["rows"] = nlohmann::json::array();
  for (const auto& row : report.rows) {
    const auto& s = row.statistics;
    rows.push_back({{"axis", row.axis},
                    {"value", row.value},
                    {"method", row.method},
                    {"metric", row.metric},
                    {"n", s.count},
                    {"mean", s.mean},
                    {"sd", optional_json(s.standard_deviation)},
                    {"ci95", {optional_json(s.ci95_low), optional_json(s.ci95_high)}}});
  }
  auto problems = [](const std::vector<SweepJobProblem>& jobs) {
    auto list = nlohmann::json::array();
    for (const auto& job : jobs)
      list.push_back({{"id", job.id}, {"values", job.label}, {"error", job.error}});
    return list;
  };
  json["failed"] = problems(report.failed);
  json["not_run"] = problems(report.not_run);
  return json;
}

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (const char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

std::string csv(const SweepReport& report) {
  std::ostringstream out;
  out << "axis,value,method,metric,n,mean,sd,ci95_low,ci95_high\n";
  for (const auto& row : report.rows) {
    const auto& s = row.statistics;
    auto optional = [](const std::optional<double>& v) { return v ? number(*v) : std::string(); };
    out << csv_field(row.axis) << ',' << csv_field(row.value) << ',' << csv_field(row.method) << ','
        << csv_field(row.metric) << ',' << s.count << ',' << number(s.mean) << ','
        << optional(s.standard_deviation) << ',' << optional(s.ci95_low) << ','
        << optional(s.ci95_high) << '\n';
  }
  return out.str();
}

}  // namespace

MetricStatistics metric_statistics(const std::vector<double>& values) {
  MetricStatistics s;
  s.count = values.size();
  if (values.empty()) return s;
  double sum = 0.0;
  for (const double v : values) sum += v;
  s.mean = sum / static_cast<double>(values.size());
  if (values.size() < 2) return s;
  double squares = 0.0;
  for (const double v : values) squares += (v - s.mean) * (v - s.mean);
  const double n = static_cast<double>(values.size());
  s.standard_deviation = std::sqrt(squares / (n - 1.0));
  const boost::math::students_t_distribution<double> t(n - 1.0);
  const double half_width = boost::math::quantile(boost::math::complement(t, 0.025)) *
                            *s.standard_deviation / std::sqrt(n);
  s.ci95_low = s.mean - half_width;
  s.ci95_high = s.mean + half_width;
  return s;
}

SweepReport build_sweep_report(const std::filesystem::path& sweep_dir,
                               const std::vector<std::string>& metric_prefixes) {
  const Sweep sweep = read_sweep_manifest(sweep_dir);
  SweepReport report;
  report.name = sweep.name;
  report.jobs = sweep.jobs.size();
  report.axes = sweep.axes;
  report.methods = sweep.methods;

  std::vector<std::optional<Figures>> figures(sweep.jobs.size());
  std::set<std::string> seen;
  for (const auto& job : sweep.jobs) {
    const JobState state = read_job_state(sweep_dir, job);
    if (state.status == JobStatus::kFailed) {
      report.failed.push_back({job.id, job.label(), state.error});
      continue;
    }
    if (state.status == JobStatus::kNotRun) {
      report.not_run.push_back(
          {job.id, job.label(),
           "no complete record (jobs/" + job.id + "/job.json): not run, or stopped"});
      continue;
    }
    const auto path = job_dir(sweep_dir, job) / "report" / "report.json";
    nlohmann::json json;
    try {
      std::ifstream in(path);
      json = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
      throw InputError(path.string() + ": not valid JSON (" + e.what() + ")");
    }
    Figures f;
    for (const auto& [key, value] : json.items())
      if (key != "methods" && !is_wall_clock(key))
        flatten(value, key, kRunFigures, f, report.metrics, seen);
    if (json.contains("methods") && json["methods"].is_array())
      for (const auto& method : json["methods"])
        flatten(method, "", method.value("name", std::string("?")), f, report.metrics, seen);
    figures[job.index] = std::move(f);
    ++report.finished;
  }
  if (!metric_prefixes.empty())
    std::erase_if(report.metrics, [&](const std::string& metric) {
      return std::none_of(metric_prefixes.begin(), metric_prefixes.end(),
                          [&](const std::string& p) { return metric.rfind(p, 0) == 0; });
    });

  std::vector<std::string> methods = {kRunFigures};
  methods.insert(methods.end(), sweep.methods.begin(), sweep.methods.end());
  // The rows of one value of one axis: the jobs `in(job)` selects.
  auto add_rows = [&](const std::string& axis, const std::string& value, auto in) {
    for (const auto& method : methods)
      for (const auto& metric : report.metrics) {
        std::vector<double> values;
        for (const auto& job : sweep.jobs) {
          if (!figures[job.index] || !in(job)) continue;
          const auto it = figures[job.index]->find({method, metric});
          if (it != figures[job.index]->end()) values.push_back(it->second);
        }
        if (!values.empty())
          report.rows.push_back({axis, value, method, metric, metric_statistics(values)});
      }
  };
  add_rows("all", "", [](const SweepJob&) { return true; });
  for (std::size_t a = 0; a < sweep.axes.size(); ++a)
    for (const auto& value : sweep.axes[a].values)
      add_rows(sweep.axes[a].path, value,
               [&](const SweepJob& job) { return job.values[a].value == value; });
  return report;
}

void write_sweep_report(const SweepReport& report, const std::filesystem::path& out_dir) {
  std::filesystem::create_directories(out_dir / "plots");
  for (const auto& axis : report.axes)
    for (const auto& metric : report.metrics)
      mapping::write_png(
          metric_plot(report, axis, metric),
          out_dir / "plots" / (file_stem(metric) + "_vs_" + file_stem(axis.path) + ".png"));
  write_text(out_dir / "sweep_report.json", report_json(report).dump(2) + "\n");
  write_text(out_dir / "sweep_report.csv", csv(report));
  write_text(out_dir / "sweep_report.md", markdown(report));
}

}  // namespace zenea::cli
