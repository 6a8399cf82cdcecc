// report.md, report.json and the plots of `zenea eval` (tools/evaluation.hpp).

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
#include "tools/evaluation.hpp"
#include "tools/report_format.hpp"

namespace zenea::cli {

namespace {

// The paper's single-revolution figures (section 1.1) and its acquisition spacing (figure 11a).
constexpr double kPaperHeight_m = 1.745;
constexpr double kPaperTilt_deg = 18.82;
constexpr double kPaperSpacing_m = 2.0;

const std::vector<cv::Scalar> kMethodColours = {{30, 110, 230}, {40, 160, 40}, {180, 60, 160}};
const cv::Scalar kTruthColour{20, 20, 20};

nlohmann::json to_json(const mapping::BinaryScores& s) {
  return {{"true_positives", s.true_positives},
          {"false_positives", s.false_positives},
          {"false_negatives", s.false_negatives},
          {"true_negatives", s.true_negatives},
          {"precision", s.precision()},
          {"recall", s.recall()},
          {"f1", s.f1()},
          {"iou", s.iou()}};
}

nlohmann::json to_json(const MethodEvaluation& m) {
  const auto& t = m.trajectory;
  return {{"name", m.name},
          {"description", m.description},
          {"revolutions", m.revolutions},
          {"plane_failures", m.plane_failures},
          {"registration_failures", m.registration_failures},
          {"plane_normal_angle_error_deg", summary_json(m.plane_angle_deg)},
          {"plane_height_abs_error_m", summary_json(m.plane_height_abs_m)},
          {"segmentation_ground", to_json(m.segmentation)},
          {"local_grids_occupied", to_json(m.local_grids)},
          {"global_grid_occupied", to_json(m.global_grid)},
          {"trajectory", trajectory_json(t)},
          {"map_to_surface_m", summary_json(m.map_to_surface_m)},
          {"map_points_measured", m.map_points},
          {"map_points_beyond_cap", m.map_points_beyond_cap},
          {"mapping_s", m.mapping_s},
          {"revolutions_per_s",
           m.mapping_s > 0 ? static_cast<double>(m.revolutions) / m.mapping_s : 0.0},
          {"map_dir", m.map_dir.filename().string()}};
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
  const double begin_s = run.methods.empty()
                             ? 0.0
                             : run.methods.front().estimated_in_truth_frame.poses().front().stamp_s;
  const double end_s = run.methods.empty()
                           ? 0.0
                           : run.methods.front().estimated_in_truth_frame.poses().back().stamp_s;
  for (const auto& pose : run.truth.poses()) {
    if (pose.stamp_s < begin_s || pose.stamp_s > end_s) continue;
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

  // Error against distance travelled.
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

  for (const auto& m : run.methods) {
    mapping::write_png(mapping::plot_histogram(m.plane_angle_error_deg, 30,
                                               plot_config("Plane normal error, " + m.name,
                                                           "angle [deg]", "revolutions")),
                       out / ("plane_error_" + m.name + ".png"));
    if (!m.global_overlay.empty()) {
      cv::Mat scaled;
      cv::resize(m.global_overlay, scaled, {}, 2.0, 2.0, cv::INTER_NEAREST);
      mapping::write_png(scaled, out / ("grid_overlay_" + m.name + ".png"));
    }
  }
  mapping::write_png(
      mapping::plot_histogram(
          run.acquisition_spacing_m, 30,
          plot_config("Distance between consecutive revolutions (truth)", "distance [m]", "pairs")),
      out / "acquisition_spacing.png");
}

double median_of(std::vector<double> values) {
  return mapping::summarize(std::move(values)).median;
}

std::string markdown(const RunEvaluation& run) {
  std::ostringstream md;
  md << "# Evaluation of "
     << (run.scenario_name.empty() ? run.run_dir.filename().string() : run.scenario_name)
     << "\n\nRun directory `" << run.run_dir.string() << "`: " << run.packets << " packets, "
     << run.revolutions << " revolutions. Produced by `zenea eval " << run.run_dir.string()
     << "`; protocols in docs/evaluation.md.\n\n";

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
  md << "\n![plane error](plane_error_" << (run.methods.empty() ? "" : run.methods.front().name)
     << ".png)\n\n";

  md << "## Distance between consecutive revolutions\n\nMedian "
     << fixed(median_of(run.acquisition_spacing_m), 2) << " m (paper: about "
     << fixed(kPaperSpacing_m, 1) << " m between its 133 acquisitions).\n\n"
     << "![spacing](acquisition_spacing.png)\n\n";

  md << "## Ground segmentation and grids\n\n| method | ground P / R / F1 / IoU | local M_BI P / R "
        "/ IoU | global M_BI P / R / IoU |\n"
     << "| --- | --- | --- | --- |\n";
  for (const auto& m : run.methods) {
    md << "| " << m.name << " | " << fixed(m.segmentation.precision()) << " / "
       << fixed(m.segmentation.recall()) << " / " << fixed(m.segmentation.f1()) << " / "
       << fixed(m.segmentation.iou()) << " | " << fixed(m.local_grids.precision()) << " / "
       << fixed(m.local_grids.recall()) << " / " << fixed(m.local_grids.iou()) << " | "
       << fixed(m.global_grid.precision()) << " / " << fixed(m.global_grid.recall()) << " / "
       << fixed(m.global_grid.iou()) << " |\n";
  }
  md << "\nGlobal M_BI against the true occupancy (green true positive, red false positive, blue "
        "false negative):\n\n";
  for (const auto& m : run.methods)
    md << "![overlay " << m.name << "](grid_overlay_" << m.name << ".png)\n";

  md << "\n## Trajectory\n\n| method | ATE first pose RMSE / median / max [m] | ATE best fit RMSE "
        "[m] | RPE median [m, deg] | step scale median | drift [%, deg/100 m] | registration "
        "failures |\n"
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
  if (!run.methods.empty()) {
    md << "\nDrift segment lengths [m]:";
    for (double length : run.methods.front().trajectory.segment_lengths_m)
      md << " " << fixed(length, 1);
    md << " (path " << fixed(run.methods.front().trajectory.path_length_m, 1) << " m).\n";
  }
  md << "\n![trajectories](trajectories.png)\n\n![error](error_vs_distance.png)\n\n";

  md << "## 3D map against the scene surface\n\n| method | points measured | mean / p95 distance "
        "[m] | beyond the cap |\n| --- | --- | --- | --- |\n";
  for (const auto& m : run.methods) {
    md << "| " << m.name << " | " << m.map_points << " | " << fixed(m.map_to_surface_m.mean)
       << " / " << fixed(m.map_to_surface_m.p95) << " | " << m.map_points_beyond_cap << " |\n";
  }
  md << "\n## The paper's figures\n\nEach method's maps are in `map-<method>/`: figure 8's local "
        "M_INT is "
        "`local/<index>_int.png`, figure 10's global map `global_occupancy.png` and "
        "`global_intensity.png`, "
        "figure 11's positions over the map `trajectory.png`; figure 6's segmented plane is the "
        "ground "
        "segmentation scored above.\n";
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
      {"true_height_m", summary_json(mapping::summarize(run.true_height_m))},
      {"true_tilt_deg", summary_json(mapping::summarize(run.true_tilt_deg))},
      {"acquisition_spacing_m", summary_json(mapping::summarize(run.acquisition_spacing_m))},
      {"paper",
       {{"height_m", kPaperHeight_m},
        {"tilt_deg", kPaperTilt_deg},
        {"spacing_m", kPaperSpacing_m}}},
      {"methods", nlohmann::json::array()}};
  for (const auto& m : run.methods) json["methods"].push_back(to_json(m));
  write_text(out_dir / "report.json", json.dump(2) + "\n");
  write_text(out_dir / "report.md", markdown(run));
}

std::string headline_table(const RunEvaluation& run) {
  std::ostringstream table;
  table << "method    plane angle err  height err  ground F1  global M_BI IoU  ATE RMSE  drift     "
           "3D map p95\n"
        << "          median [deg]     median [cm]                             [m]       [%]       "
           "[m]\n";
  for (const auto& m : run.methods) {
    char line[256];
    std::snprintf(line, sizeof line, "%-9s %-16s %-11s %-10s %-16s %-9s %-9s %s\n", m.name.c_str(),
                  fixed(m.plane_angle_deg.median, 3).c_str(),
                  fixed(100 * m.plane_height_abs_m.median, 2).c_str(),
                  fixed(m.segmentation.f1()).c_str(), fixed(m.global_grid.iou()).c_str(),
                  fixed(m.trajectory.ate_first_pose_m.rmse).c_str(),
                  drift_text(m.trajectory, false).c_str(), fixed(m.map_to_surface_m.p95).c_str());
    table << line;
  }
  return table.str();
}

std::string accuracy_markdown(const std::vector<std::filesystem::path>& report_jsons,
                              const std::string& command) {
  std::ostringstream md;
  md << "# Accuracy of the mapper on the shipped scenarios\n\nMade by `" << command
     << "` (simulate each scenario, `zenea eval` it, tabulate the report.json files; `--short` "
        "runs the CI scenario tests' short versions). "
        "Protocols: docs/evaluation.md. Plane errors are medians over revolutions; ATE after the "
        "first-pose alignment the paper's chaining implies.\n\n"
     << "| scenario | method | revolutions | plane angle err [deg] | height err [cm] | ground F1 | "
        "local M_BI IoU | global M_BI IoU | ATE RMSE [m] | RPE [m] | drift [%] | drift [deg/100 m] "
        "| "
        "3D map mean / p95 [m] | rev/s |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& path : report_jsons) {
    nlohmann::json report;
    try {
      std::ifstream(path) >> report;
    } catch (const nlohmann::json::exception& e) {
      throw InputError(path.string() + ": not valid JSON (" + e.what() + ")");
    }
    for (const auto& m : report.at("methods")) {
      const auto& t = m.at("trajectory");
      const bool drift = !t.at("segment_lengths_m").empty();  // too short a path has none
      md << "| " << report.value("scenario", std::string("?")) << " | "
         << m.at("name").get<std::string>() << " | " << m.at("revolutions").get<std::size_t>()
         << " | " << fixed(m.at("plane_normal_angle_error_deg").at("median").get<double>()) << " | "
         << fixed(100 * m.at("plane_height_abs_error_m").at("median").get<double>(), 2) << " | "
         << fixed(m.at("segmentation_ground").at("f1").get<double>()) << " | "
         << fixed(m.at("local_grids_occupied").at("iou").get<double>()) << " | "
         << fixed(m.at("global_grid_occupied").at("iou").get<double>()) << " | "
         << fixed(t.at("ate_first_pose_m").at("rmse").get<double>()) << " | "
         << fixed(t.at("rpe_translation_m").at("median").get<double>()) << " | "
         << (drift ? fixed(t.at("drift_translation_percent").get<double>(), 2) : "n/a") << " | "
         << (drift ? fixed(t.at("drift_rotation_deg_per_100m").get<double>(), 2) : "n/a") << " | "
         << fixed(m.at("map_to_surface_m").at("mean").get<double>()) << " / "
         << fixed(m.at("map_to_surface_m").at("p95").get<double>()) << " | "
         << fixed(m.at("revolutions_per_s").get<double>(), 1) << " |\n";
    }
  }
  return md.str();
}

}  // namespace zenea::cli
