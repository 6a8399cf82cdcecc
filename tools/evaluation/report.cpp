// report.md, report.json and the plots of `zenea eval` (tools/evaluation/report.hpp).

#include "tools/evaluation/report.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "mapping/exporters.hpp"
#include "mapping/plot.hpp"
#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/run_directory.hpp"
#include "tools/evaluation/report_format.hpp"

namespace zenea::evaluation {

namespace {

// The paper's single-revolution figures (section 1.1) and its acquisition spacing (figure 11a).
constexpr double kPaperHeight_m = 1.745;
constexpr double kPaperTilt_deg = 18.82;
constexpr double kPaperSpacing_m = 2.0;

const std::vector<cv::Scalar> kMethodColours = {{30, 110, 230}, {40, 160, 40}, {180, 60, 160}};
const cv::Scalar kTruthColour{20, 20, 20};

nlohmann::json grid_json(const GridEvaluation& grid, bool with_coverage) {
  const auto& s = grid.scores;
  nlohmann::json json = scores_json(s.exact);
  json["tolerant"] = {{"estimated_occupied", s.estimated_occupied},
                      {"estimated_matched", s.estimated_matched},
                      {"true_occupied", s.true_occupied},
                      {"true_matched", s.true_matched},
                      {"precision", s.tolerant_precision()},
                      {"recall", s.tolerant_recall()},
                      {"f1", s.tolerant_f1()},
                      {"iou", s.tolerant_iou()}};
  if (with_coverage) {
    json["coverage"] = {{"footprint_cells", grid.coverage.footprint_cells},
                        {"covered_cells", grid.coverage.covered_cells},
                        {"fraction", grid.coverage.fraction()}};
  }
  return json;
}

nlohmann::json to_json(const MethodEvaluation& m) {
  nlohmann::json health = nlohmann::json::object();
  for (const auto& [name, count] : m.health_counts) health[name] = count;
  const auto& f = m.failure_flags;
  return {{"name", m.name},
          {"description", m.description},
          {"revolutions", m.revolutions},
          {"plane_failures", m.plane_failures},
          {"registration_failures", m.registration_failures},
          {"plane_normal_angle_error_deg", summary_json(m.plane_angle_deg)},
          {"plane_height_abs_error_m", summary_json(m.plane_height_abs_m)},
          {"segmentation_ground", scores_json(m.segmentation)},
          {"local_grids_occupied", grid_json(m.local_grids, false)},
          {"global_grid_occupied", grid_json(m.global_grid, true)},
          {"trajectory", trajectory_json(m.trajectory)},
          {"failure_detection",
           {{"health", health},
            {"wrong_steps", f.true_positives + f.false_negatives},
            {"flags", scores_json(f)}}},
          {"map_to_surface_m", summary_json(m.map_to_surface_m)},
          {"map_points_measured", m.map_points},
          {"map_points_beyond_cap", m.map_points_beyond_cap},
          {"mapping_s", m.mapping_s},
          {"revolutions_per_s",
           m.mapping_s > 0 ? static_cast<double>(m.revolutions) / m.mapping_s : 0.0},
          {"map_dir", m.map_dir.filename().string()}};
}

nlohmann::json to_json(const CeilingEvaluation& c) {
  return {{"segmentation_ground", scores_json(c.segmentation)},
          {"local_grids_occupied", grid_json(c.local_grids, false)},
          {"global_grid_occupied", grid_json(c.global_grid, true)},
          {"map_to_surface_m", summary_json(c.map_to_surface_m)},
          {"map_points_measured", c.map_points},
          {"map_points_beyond_cap", c.map_points_beyond_cap}};
}

nlohmann::json to_json(const EvaluationTimes& t) {
  return {{"inputs_s", t.inputs_s},   {"pass_s", t.pass_s},       {"mapping_s", t.mapping_s},
          {"surface_s", t.surface_s}, {"outputs_s", t.outputs_s}, {"total_s", t.total_s}};
}

void write_text(const std::filesystem::path& path, const std::string& text) {
  sensor::write_file_atomically(path, [&](std::ostream& out) { out << text; });
}

void write_plots(const RunEvaluation& run, const std::filesystem::path& out) {
  // Estimated and true trajectories over the global 2D map of the method with the smallest ATE
  // (its map is the one least smeared by registration errors).
  std::vector<mapping::PlotSeries> series;
  if (!run.methods.empty()) {
    const auto& best =
        *std::min_element(run.methods.begin(), run.methods.end(), [](const auto& a, const auto& b) {
          return a.trajectory.ate_first_pose_m.rmse < b.trajectory.ate_first_pose_m.rmse;
        });
    mapping::PlotSeries cells{"obstacles (" + best.name + ")", {}, {}, {170, 170, 170}, true, 1};
    for (const auto& p : best.occupied_world_xy) {
      cells.x.push_back(p.x());
      cells.y.push_back(p.y());
    }
    series.push_back(cells);
  }
  mapping::PlotSeries truth{"ground truth", {}, {}, kTruthColour};
  const auto& first = run.methods.front().estimated_in_truth_frame.poses();
  for (const auto& pose : run.truth.poses()) {
    if (pose.stamp_s < first.front().stamp_s || pose.stamp_s > first.back().stamp_s) continue;
    truth.x.push_back(pose.T_world_sensor.translation().x());
    truth.y.push_back(pose.T_world_sensor.translation().y());
  }
  series.push_back(truth);
  for (std::size_t m = 0; m < run.methods.size(); ++m) {
    mapping::PlotSeries estimate{
        run.methods[m].name, {}, {}, kMethodColours[m % kMethodColours.size()]};
    for (const auto& pose : run.methods[m].estimated_in_truth_frame.poses()) {
      estimate.x.push_back(pose.T_world_sensor.translation().x());
      estimate.y.push_back(pose.T_world_sensor.translation().y());
    }
    series.push_back(estimate);
  }
  mapping::write_png(
      mapping::plot_series(series, plot_config("Trajectories over the global map (world frame)",
                                               "x [m]", "y [m]", true)),
      out / "trajectories.png");

  series.clear();
  for (std::size_t m = 0; m < run.methods.size(); ++m) {
    const auto& t = run.methods[m].trajectory;
    series.push_back({run.methods[m].name, t.distance_travelled_m, t.error_first_pose_m,
                      kMethodColours[m % kMethodColours.size()]});
  }
  mapping::write_png(
      mapping::plot_series(series, plot_config("Position error (first-pose aligned)",
                                               "distance travelled [m]", "error [m]")),
      out / "error_vs_distance.png");

  const auto write_overlay = [&](const cv::Mat& picture, const std::string& name) {
    if (picture.empty()) return;
    cv::Mat scaled;
    cv::resize(picture, scaled, {}, 2.0, 2.0, cv::INTER_NEAREST);
    mapping::write_png(scaled, out / ("grid_overlay_" + name + ".png"));
  };
  for (const auto& m : run.methods) {
    mapping::write_png(mapping::plot_histogram(m.plane_angle_error_deg, 30,
                                               plot_config("Plane normal error, " + m.name,
                                                           "angle [deg]", "revolutions")),
                       out / ("plane_error_" + m.name + ".png"));
    write_overlay(m.global_overlay, m.name);
  }
  write_overlay(run.ceiling.global_overlay, "oracle");
  mapping::write_png(
      mapping::plot_histogram(
          run.acquisition_spacing_m, 30,
          plot_config("Distance between consecutive revolutions (truth)", "distance [m]", "pairs")),
      out / "acquisition_spacing.png");
  // Figure 11b, each method's positions over its global map (its map folder's trajectory.png),
  // beside the report so that the report's folder holds every picture it shows.
  for (const auto& m : run.methods) {
    const auto picture = m.map_dir / "trajectory.png";
    std::ifstream in(picture, std::ios::binary);
    if (!in) continue;  // no global map (no revolution was mapped)
    sensor::write_file_atomically(out / ("figure11_" + m.name + ".png"),
                                  [&](std::ostream& copy) { copy << in.rdbuf(); });
  }
}

double median_of(std::vector<double> values) { return summarize(std::move(values)).median; }

/// "achieved (ceiling)".
std::string beside(double achieved, double ceiling, int decimals = 3) {
  return fixed(achieved, decimals) + " (" + fixed(ceiling, decimals) + ")";
}

std::string markdown(const RunEvaluation& run) {
  const auto& ceiling = run.ceiling;
  std::ostringstream md;
  md << "# Evaluation of "
     << (run.scenario_name.empty() ? run.run_dir.filename().string() : run.scenario_name)
     << "\n\nRun directory `" << run.run_dir.string() << "`: " << run.packets << " packets, "
     << run.revolutions << " revolutions. Produced by `zenea eval " << run.run_dir.string()
     << " -o " << run.out_dir.string() << "` in " << fixed(run.times.total_s, 1)
     << " s; definitions in docs/evaluation.md. Figures in parentheses are the ceiling: the "
        "oracle (true poses and true labels through the mapper's own grid and map code) under "
        "the same metric, so a gap between a figure and its ceiling is the mapper's.\n\n";

  md << "## Ground plane (paper section 1.1)\n\n"
     << "| | true (median over revolutions) | paper's figure |\n| --- | --- | --- |\n"
     << "| height h | " << fixed(100 * median_of(run.true_height_m), 1) << " cm | "
     << fixed(100 * kPaperHeight_m, 1) << " cm |\n"
     << "| normal from sensor z | " << fixed(median_of(run.true_tilt_deg), 2) << " deg | "
     << fixed(kPaperTilt_deg, 2) << " deg |\n\n"
     << "| method | failures | normal error median / p95 / max [deg] | abs height error median / "
        "p95 / max [cm] |\n"
     << "| --- | --- | --- | --- |\n";
  for (const auto& m : run.methods) {
    md << "| " << m.name << " | " << m.plane_failures << " / " << m.revolutions << " | "
       << fixed(m.plane_angle_deg.median, 3) << " / " << fixed(m.plane_angle_deg.p95, 3) << " / "
       << fixed(m.plane_angle_deg.max, 3) << " | " << fixed(100 * m.plane_height_abs_m.median, 2)
       << " / " << fixed(100 * m.plane_height_abs_m.p95, 2) << " / "
       << fixed(100 * m.plane_height_abs_m.max, 2) << " |\n";
  }
  md << "\nThe true plane is the ground under the vehicle; the oracle uses it, so its plane "
        "error is 0 by construction.\n\n![plane error](plane_error_"
     << run.methods.front().name << ".png)\n\n";

  md << "## Distance between consecutive revolutions\n\nMedian "
     << fixed(median_of(run.acquisition_spacing_m), 2) << " m (paper: about "
     << fixed(kPaperSpacing_m, 1) << " m between its 133 acquisitions).\n\n"
     << "![spacing](acquisition_spacing.png)\n\n";

  md << "## Ground segmentation\n\nPositive = ground (the scene's ground class); the ceiling is "
        "the mapper's own segmentation with the true plane.\n\n"
     << "| method | precision | recall | F1 | IoU |\n| --- | --- | --- | --- | --- |\n";
  for (const auto& m : run.methods) {
    const auto& s = m.segmentation;
    const auto& c = ceiling.segmentation;
    md << "| " << m.name << " | " << beside(s.precision(), c.precision()) << " | "
       << beside(s.recall(), c.recall()) << " | " << beside(s.f1(), c.f1()) << " | "
       << beside(s.iou(), c.iou()) << " |\n";
  }

  md << "\n## Occupancy grids (M_BI, eq. 2)\n\nOn the cells the observable truth knows; "
        "positive = occupied. Local: each revolution's M_BI against that revolution's truth, "
        "placed with the true pose. Global: the global map against the run's truth, first-pose "
        "aligned. ±1 cell: an occupied cell is right when the other side has one within a cell. "
        "Coverage: the share of the scene's whole obstacle footprint (occupancy.yaml, seen or "
        "not) in the cells the map saw that it marks occupied.\n\n"
     << "| method | local IoU | local ±1 cell IoU | local P / R | global IoU | global ±1 cell IoU "
        "| global P / R | coverage |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& m : run.methods) {
    const auto& l = m.local_grids.scores;
    const auto& g = m.global_grid.scores;
    const auto& cl = ceiling.local_grids.scores;
    const auto& cg = ceiling.global_grid.scores;
    md << "| " << m.name << " | " << beside(l.exact.iou(), cl.exact.iou()) << " | "
       << beside(l.tolerant_iou(), cl.tolerant_iou()) << " | " << fixed(l.exact.precision())
       << " / " << fixed(l.exact.recall()) << " | " << beside(g.exact.iou(), cg.exact.iou())
       << " | " << beside(g.tolerant_iou(), cg.tolerant_iou()) << " | "
       << fixed(g.exact.precision()) << " / " << fixed(g.exact.recall()) << " | "
       << beside(m.global_grid.coverage.fraction(), ceiling.global_grid.coverage.fraction())
       << " |\n";
  }
  md << "\nGlobal M_BI against the truth (green true positive, red false positive, blue false "
        "negative, grey true free), each method and the oracle:\n\n";
  for (const auto& m : run.methods)
    md << "![overlay " << m.name << "](grid_overlay_" << m.name << ".png)\n";
  md << "![overlay oracle](grid_overlay_oracle.png)\n";

  md << "\n## Trajectory\n\nThe oracle's trajectory is the truth (ceiling 0).\n\n"
     << "| method | ATE first pose RMSE / median / max [m] | ATE best fit RMSE [m] | RPE median "
        "[m, deg] | step scale median | drift [%, deg/100 m] | registration failures |\n"
     << "| --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& m : run.methods) {
    const auto& t = m.trajectory;
    md << "| " << m.name << " | " << fixed(t.ate_first_pose_m.rmse) << " / "
       << fixed(t.ate_first_pose_m.median) << " / " << fixed(t.ate_first_pose_m.max) << " | "
       << fixed(t.ate_best_fit_m.rmse) << " | " << fixed(t.rpe_translation_m.median) << ", "
       << fixed(t.rpe_rotation_deg.median) << " | " << fixed(t.step_scale.median) << " | "
       << drift_text(t, false) << ", " << drift_text(t, true) << " | " << m.registration_failures
       << " |\n";
  }
  md << "\nDrift segment lengths [m]:";
  for (double length : run.methods.front().trajectory.segment_lengths_m)
    md << " " << fixed(length, 1);
  md << " (path " << fixed(run.methods.front().trajectory.path_length_m, 1) << " m).\n";
  md << "\n![trajectories](trajectories.png)\n\n![error](error_vs_distance.png)\n\n";

  md << "## Failure detection\n\nThe per-revolution health of each map folder's summary.json "
        "against the truth: a step is wrong when its error moves a point 20 m away by more than "
        "one cell (0.2 m). Positive = flagged / wrong.\n\n"
     << "| method | health ok / degenerate / failed | wrong steps | precision | recall |\n"
     << "| --- | --- | --- | --- | --- |\n";
  for (const auto& m : run.methods) {
    const auto count = [&](const char* name) {
      const auto it = m.health_counts.find(name);
      return it == m.health_counts.end() ? std::size_t{0} : it->second;
    };
    const auto& f = m.failure_flags;
    const auto flagged = f.true_positives + f.false_positives;
    const auto wrong = f.true_positives + f.false_negatives;
    md << "| " << m.name << " | " << count("ok") << " / " << count("degenerate") << " / "
       << count("failed") << " | " << wrong << " | "
       << (flagged == 0 ? std::string("n/a (none flagged)") : fixed(f.precision())) << " | "
       << (wrong == 0 ? std::string("n/a (none wrong)") : fixed(f.recall())) << " |\n";
  }

  md << "\n## 3D map against the scene surface\n\nThe global cloud with the estimated poses, and "
        "in parentheses the oracle's with the true poses.\n\n"
     << "| method | points measured | mean / p95 distance [m] | beyond the cap |\n"
     << "| --- | --- | --- | --- |\n";
  for (const auto& m : run.methods) {
    md << "| " << m.name << " | " << m.map_points << " | " << fixed(m.map_to_surface_m.mean)
       << " / " << fixed(m.map_to_surface_m.p95) << " (" << fixed(ceiling.map_to_surface_m.mean)
       << " / " << fixed(ceiling.map_to_surface_m.p95) << ") | " << m.map_points_beyond_cap
       << " |\n";
  }
  const auto& t = run.times;
  md << "\n## Time\n\nThe evaluation's own timing: reading the run " << fixed(t.inputs_s, 1)
     << " s, the pass over the capture " << fixed(t.pass_s, 1) << " s (of which the mappers "
     << fixed(t.mapping_s, 1) << " s), 3D map distances " << fixed(t.surface_s, 1)
     << " s, maps written " << fixed(t.outputs_s, 1) << " s; total " << fixed(t.total_s, 1)
     << " s.\n";
  md << "\n## The paper's figures\n\nEach method's maps are in `map-<method>/` beside this "
        "report's folder: figure 8's local M_INT is `local/<index>_int.png` (with `zenea map "
        "--local-maps`), figure 10's global map `global_occupancy.png` and "
        "`global_intensity.png`, figure 11's positions over the map `trajectory.png`; figure 6's "
        "segmented plane is the ground segmentation scored above.\n\n"
        "Figure 11: the spacing of the acquisitions is the histogram above; the positions "
        "(white circles, joined in red) over each method's global intensity map, obstacles "
        "blue (`map-<method>/trajectory.png`, copied here):\n\n";
  for (const auto& m : run.methods)
    md << "![figure 11, " << m.name << "](figure11_" << m.name << ".png)\n";
  return md.str();
}

}  // namespace

void write_report(const RunEvaluation& run, const std::filesystem::path& out_dir) {
  std::filesystem::create_directories(out_dir);
  write_plots(run, out_dir);
  nlohmann::json json = {
      {"run_dir", run.run_dir.string()},
      {"scenario", run.scenario_name},
      {"packets", run.packets},
      {"revolutions", run.revolutions},
      {"true_height_m", summary_json(summarize(run.true_height_m))},
      {"true_tilt_deg", summary_json(summarize(run.true_tilt_deg))},
      {"acquisition_spacing_m", summary_json(summarize(run.acquisition_spacing_m))},
      {"paper",
       {{"height_m", kPaperHeight_m},
        {"tilt_deg", kPaperTilt_deg},
        {"spacing_m", kPaperSpacing_m}}},
      {"methods", nlohmann::json::array()},
      {"ceiling", to_json(run.ceiling)},
      {"times", to_json(run.times)}};
  for (const auto& m : run.methods) json["methods"].push_back(to_json(m));
  write_text(out_dir / "report.json", json.dump(2) + "\n");
  write_text(out_dir / "report.md", markdown(run));
}

std::string headline_table(const RunEvaluation& run) {
  std::ostringstream table;
  table << "method         plane angle err  height err  ground F1  global M_BI IoU  ATE RMSE  "
           "drift   3D map p95\n"
        << "               median [deg]     median [cm]  (ceiling)  (ceiling)        [m]       "
           "[%]     [m] (true poses)\n";
  for (const auto& m : run.methods) {
    char line[320];
    std::snprintf(
        line, sizeof line, "%-14s %-16s %-12s %-10s %-16s %-9s %-7s %s\n", m.name.c_str(),
        fixed(m.plane_angle_deg.median, 3).c_str(),
        fixed(100 * m.plane_height_abs_m.median, 2).c_str(),
        beside(m.segmentation.f1(), run.ceiling.segmentation.f1(), 2).c_str(),
        beside(m.global_grid.scores.exact.iou(), run.ceiling.global_grid.scores.exact.iou(), 2)
            .c_str(),
        fixed(m.trajectory.ate_first_pose_m.rmse).c_str(), drift_text(m.trajectory, false).c_str(),
        beside(m.map_to_surface_m.p95, run.ceiling.map_to_surface_m.p95, 2).c_str());
    table << line;
  }
  table << "evaluated in " << fixed(run.times.total_s, 1) << " s\n";
  return table.str();
}

namespace {

// The table of every figure, a row per method of each report.json.
void write_accuracy_table(const std::vector<std::filesystem::path>& report_jsons,
                          std::ostream& md) {
  md << "| scenario | method | revolutions | plane angle err [deg] | height err [cm] | ground F1 "
        "| local M_BI IoU | local ±1 cell | global M_BI IoU | global ±1 cell | coverage | ATE "
        "RMSE [m] | RPE [m] | drift [%] | drift [deg/100 m] | flags P / R | 3D map mean / p95 "
        "[m] | rev/s |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | "
        "--- | --- | --- | --- |\n";
  for (const auto& path : report_jsons) {
    nlohmann::json report;
    try {
      std::ifstream(path) >> report;
    } catch (const nlohmann::json::exception& e) {
      throw InputError(path.string() + ": not valid JSON (" + e.what() + ")");
    }
    try {
      const auto& c = report.at("ceiling");
      const auto score = [](const nlohmann::json& j, const char* key) {
        return j.at(key).get<double>();
      };
      for (const auto& m : report.at("methods")) {
        const auto& t = m.at("trajectory");
        const bool drift = !t.at("segment_lengths_m").empty();  // too short a path has none
        const auto& local = m.at("local_grids_occupied");
        const auto& global = m.at("global_grid_occupied");
        const auto& flags = m.at("failure_detection").at("flags");
        const auto flagged =
            flags.at("true_positives").get<double>() + flags.at("false_positives").get<double>();
        const auto wrong =
            flags.at("true_positives").get<double>() + flags.at("false_negatives").get<double>();
        md << "| " << report.value("scenario", std::string("?")) << " | "
           << m.at("name").get<std::string>() << " | " << m.at("revolutions").get<std::size_t>()
           << " | " << fixed(m.at("plane_normal_angle_error_deg").at("median").get<double>())
           << " | " << fixed(100 * m.at("plane_height_abs_error_m").at("median").get<double>(), 2)
           << " | "
           << beside(score(m.at("segmentation_ground"), "f1"),
                     score(c.at("segmentation_ground"), "f1"))
           << " | " << beside(score(local, "iou"), score(c.at("local_grids_occupied"), "iou"))
           << " | "
           << beside(score(local.at("tolerant"), "iou"),
                     score(c.at("local_grids_occupied").at("tolerant"), "iou"))
           << " | " << beside(score(global, "iou"), score(c.at("global_grid_occupied"), "iou"))
           << " | "
           << beside(score(global.at("tolerant"), "iou"),
                     score(c.at("global_grid_occupied").at("tolerant"), "iou"))
           << " | "
           << beside(score(global.at("coverage"), "fraction"),
                     score(c.at("global_grid_occupied").at("coverage"), "fraction"))
           << " | " << fixed(t.at("ate_first_pose_m").at("rmse").get<double>()) << " | "
           << fixed(t.at("rpe_translation_m").at("median").get<double>()) << " | "
           << (drift ? fixed(t.at("drift_translation_percent").get<double>(), 2) : "n/a") << " | "
           << (drift ? fixed(t.at("drift_rotation_deg_per_100m").get<double>(), 2) : "n/a") << " | "
           << (flagged == 0 ? std::string("-") : fixed(score(flags, "precision"), 2)) << " / "
           << (wrong == 0 ? std::string("-") : fixed(score(flags, "recall"), 2)) << " | "
           << fixed(m.at("map_to_surface_m").at("mean").get<double>()) << " / "
           << fixed(m.at("map_to_surface_m").at("p95").get<double>()) << " ("
           << fixed(c.at("map_to_surface_m").at("mean").get<double>()) << " / "
           << fixed(c.at("map_to_surface_m").at("p95").get<double>()) << ") | "
           << fixed(m.at("revolutions_per_s").get<double>(), 1) << " |\n";
      }
    } catch (const nlohmann::json::exception& e) {
      throw InputError(path.string() + ": not a report.json of this zenea eval (" + e.what() + ")");
    }
  }
}

}  // namespace

std::string accuracy_markdown(const std::vector<std::filesystem::path>& report_jsons,
                              const std::vector<std::filesystem::path>& held_out_report_jsons,
                              const std::string& command) {
  std::ostringstream md;
  md << "# Accuracy of the mapper on the shipped scenarios\n\nMade by `" << command
     << "` (simulate each scenario, `zenea eval` it, tabulate the report.json files; `--short` "
        "runs the CI scenario tests' short versions). Definitions: docs/evaluation.md. Figures "
        "in parentheses are the ceiling, the oracle's (true poses and true labels through the "
        "mapper's own grid and map code) under the same metric. Plane errors are medians over "
        "revolutions; grids are scored on the cells the observable truth knows; ATE after the "
        "first-pose alignment the paper's chaining implies; the 3D map's ceiling is the cloud at "
        "the true poses.\n\n";
  write_accuracy_table(report_jsons, md);
  if (!held_out_report_jsons.empty()) {
    md << "\n## Held out\n\nScenarios no method was tuned on (scenarios/held_out/: other "
          "terrain, layouts, mounts and stops), most of them simulated from their scene written "
          "as OBJ, glTF or COLLADA and read back through the scene loader as a foreign mesh "
          "(the format is in the scenario's comment), the same figures:\n\n";
    write_accuracy_table(held_out_report_jsons, md);
  }
  md << "\nflags P / R: precision and recall of the per-revolution health flags against the "
        "steps the truth finds wrong (\"-\": none flagged, or none wrong). rev/s: `zenea "
        "eval`'s wall-clock mapping speed, on the machine and under the load the table was made "
        "with; the speed targets are the benchmarks' (docs/performance.md).\n";
  return md.str();
}

RunEvaluation evaluate_and_report(const std::filesystem::path& run_dir,
                                  const std::filesystem::path& out_dir,
                                  const EvaluationConfig& config,
                                  const EvaluationProgress& progress) {
  const sensor::DirectoryReadLock lock(run_dir);
  sensor::verify_manifest(run_dir);
  RunEvaluation evaluation = evaluate_run(run_dir, out_dir, config, progress);
  write_report(evaluation, out_dir / "report");
  return evaluation;
}

}  // namespace zenea::evaluation
