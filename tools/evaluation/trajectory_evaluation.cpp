#include "tools/evaluation/trajectory_evaluation.hpp"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "mapping/exporters.hpp"
#include "mapping/plot.hpp"
#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"
#include "tools/evaluation/report_format.hpp"

namespace zenea::evaluation {

namespace {

enum class PoseFormat { kKitti, kTum };

/// KITTI lines hold 12 numbers, TUM lines 8: the first pose line decides.
PoseFormat detect_format(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open trajectory file");
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::size_t count = 0;
    for (double value = 0.0; fields >> value;) ++count;
    if (count == 12) return PoseFormat::kKitti;
    if (count == 8) return PoseFormat::kTum;
    throw InputError(path.string() + ": first pose line has " + std::to_string(count) +
                     " numbers; expected 12 (KITTI [R|t]) or 8 (TUM stamp t q)");
  }
  throw InputError(path.string() + ": no poses");
}

std::vector<double> read_stamps(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open timestamp file");
  std::vector<double> stamps;
  std::string line;
  for (std::size_t line_number = 1; std::getline(in, line); ++line_number) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    double stamp = 0.0;
    std::string rest;
    if (!(fields >> stamp) || (fields >> rest)) {
      throw InputError(path.string() + ":" + std::to_string(line_number) +
                       ": expected one timestamp in seconds");
    }
    stamps.push_back(stamp);
  }
  if (stamps.empty()) throw InputError(path.string() + ": no timestamps");
  return stamps;
}

sensor::Trajectory read_poses(const std::filesystem::path& path, PoseFormat format,
                              const std::vector<double>& stamps_s) {
  try {
    return format == PoseFormat::kKitti ? sensor::read_kitti_poses(path, stamps_s)
                                        : sensor::read_tum_poses(path);
  } catch (const ConfigError& error) {  // stamps that do not increase
    throw InputError(path.string() + ": " + error.what());
  }
}

/// T_velo_i = Tr^-1 * P_i * Tr: the camera's motion seen from the velodyne (Tr = T_cam_velo).
sensor::Trajectory camera_to_velodyne(const sensor::Trajectory& camera,
                                      const Eigen::Isometry3d& T_cam_velo) {
  sensor::Trajectory velodyne;
  for (const auto& pose : camera.poses()) {
    velodyne.append({pose.stamp_s, T_cam_velo.inverse() * pose.T_world_sensor * T_cam_velo});
  }
  return velodyne;
}

/// Index matching: the estimate's pose k is the truth's pose offset + k, and takes its stamp.
void match_by_index(TrajectoryEvaluation& evaluation, const sensor::Trajectory& truth) {
  const auto& config = evaluation.config;
  const std::size_t available =
      truth.size() > config.truth_offset ? truth.size() - config.truth_offset : 0;
  if (evaluation.estimate.size() > available) {
    throw InputError(config.estimate.string() + ": " + std::to_string(evaluation.estimate.size()) +
                     " poses, but " + config.truth.string() + " has only " +
                     std::to_string(available) + " from truth pose " +
                     std::to_string(config.truth_offset) + ": the trajectories differ in length");
  }
  sensor::Trajectory estimate;
  sensor::Trajectory matched_truth;
  for (std::size_t k = 0; k < evaluation.estimate.size(); ++k) {
    const auto& truth_pose = truth.poses()[config.truth_offset + k];
    estimate.append({truth_pose.stamp_s, evaluation.estimate.poses()[k].T_world_sensor});
    matched_truth.append(truth_pose);
  }
  evaluation.estimate = std::move(estimate);
  evaluation.truth = std::move(matched_truth);
}

std::string summary_row(const std::string& name, const Summary& s, int decimals) {
  return "| " + name + " | " + fixed(s.rmse, decimals) + " | " + fixed(s.median, decimals) + " | " +
         fixed(s.p95, decimals) + " | " + fixed(s.max, decimals) + " |\n";
}

std::string markdown(const TrajectoryEvaluation& evaluation) {
  const auto& c = evaluation.config;
  const auto& t = evaluation.errors;
  std::ostringstream md;
  md << "# Trajectory evaluation\n\n"
     << "- estimate: `" << c.estimate.string() << "` (" << evaluation.estimate.size() << " poses)\n"
     << "- truth: `" << c.truth.string() << "` (" << evaluation.truth_poses_in_file
     << " poses in the file)\n"
     << "- matching: "
     << (evaluation.matching == PoseMatching::kByIndex
             ? "by index, estimate pose k = truth pose " + std::to_string(c.truth_offset) + " + k"
             : std::string("by timestamp, truth interpolated at each estimated stamp"))
     << "\n- frame: "
     << (evaluation.truth_in_velodyne_frame
             ? "truth moved into the velodyne frame with Tr of `" + c.kitti_calib.string() + "`"
             : std::string("truth used as given (no calibration)"))
     << "\n- path length (truth, matched span): " << fixed(t.path_length_m, 1) << " m\n\n"
     << "| error | rmse | median | p95 | max |\n| --- | --- | --- | --- | --- |\n"
     << summary_row("ATE unaligned [m]", t.ate_unaligned_m, 3)
     << summary_row("ATE first-pose aligned [m]", t.ate_first_pose_m, 3)
     << summary_row("ATE best fit (Umeyama, no scale) [m]", t.ate_best_fit_m, 3)
     << summary_row("RPE per step, translation [m]", t.rpe_translation_m, 4)
     << summary_row("RPE per step, rotation [deg]", t.rpe_rotation_deg, 4)
     << summary_row("step scale (estimated / true length, steps > " +
                        fixed(TrajectoryErrors::kScaleMinStep_m, 1) + " m)",
                    t.step_scale, 3)
     << "\n"
     << "KITTI-style drift over segments of";
  for (double length : t.segment_lengths_m) md << ' ' << fixed(length, 0);
  md << " m: translation " << drift_text(t, false) << " %, rotation " << drift_text(t, true)
     << " deg/100 m.\n\n"
     << "![trajectories](trajectories.png)\n\n![error](error_vs_distance.png)\n";
  return md.str();
}

nlohmann::json to_json(const TrajectoryEvaluation& evaluation) {
  return {{"estimate", evaluation.config.estimate.string()},
          {"truth", evaluation.config.truth.string()},
          {"matching", evaluation.matching == PoseMatching::kByIndex ? "by_index" : "by_timestamp"},
          {"truth_offset", evaluation.config.truth_offset},
          {"truth_in_velodyne_frame", evaluation.truth_in_velodyne_frame},
          {"poses", evaluation.estimate.size()},
          {"trajectory", trajectory_json(evaluation.errors)}};
}

void write_plots(const TrajectoryEvaluation& evaluation, const std::filesystem::path& out) {
  // Top view in the truth's frame, the estimate first-pose aligned onto it.
  const auto& truth = evaluation.truth.poses();
  const auto& estimate = evaluation.estimate.poses();
  const Eigen::Isometry3d T_truth_estimate =
      truth.front().T_world_sensor * estimate.front().T_world_sensor.inverse();
  mapping::PlotSeries truth_series{"ground truth", {}, {}, {20, 20, 20}};
  for (const auto& pose : truth) {
    truth_series.x.push_back(pose.T_world_sensor.translation().x());
    truth_series.y.push_back(pose.T_world_sensor.translation().y());
  }
  mapping::PlotSeries estimate_series{"estimate (first-pose aligned)", {}, {}, {30, 110, 230}};
  for (const auto& pose : estimate) {
    const Eigen::Vector3d p = T_truth_estimate * pose.T_world_sensor.translation();
    estimate_series.x.push_back(p.x());
    estimate_series.y.push_back(p.y());
  }
  mapping::write_png(
      mapping::plot_series({truth_series, estimate_series},
                           plot_config("Trajectories (top view)", "x [m]", "y [m]", true)),
      out / "trajectories.png");
  const auto& t = evaluation.errors;
  mapping::write_png(
      mapping::plot_series(
          {{"estimate", t.distance_travelled_m, t.error_first_pose_m, {30, 110, 230}}},
          plot_config("Position error (first-pose aligned)", "distance travelled [m]", "error [m]",
                      false)),
      out / "error_vs_distance.png");
}

}  // namespace

void TrajectoryEvaluationConfig::validate() const {
  if (estimate.empty()) throw ConfigError("eval-trajectory: the estimate file is required");
  if (truth.empty()) throw ConfigError("eval-trajectory: the truth file (--truth) is required");
}

Eigen::Isometry3d read_kitti_velo_to_cam(const std::filesystem::path& calib_txt) {
  std::ifstream in(calib_txt);
  if (!in) throw InputError(calib_txt.string() + ": cannot open KITTI calibration");
  std::string line;
  for (std::size_t line_number = 1; std::getline(in, line); ++line_number) {
    if (line.rfind("Tr:", 0) != 0) continue;
    std::istringstream fields(line.substr(3));
    std::vector<double> values;
    for (double value = 0.0; fields >> value;) values.push_back(value);
    if (values.size() != 12 || !fields.eof()) {
      throw InputError(calib_txt.string() + ":" + std::to_string(line_number) +
                       ": Tr needs 12 numbers (3x4 row-major velodyne-to-camera)");
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) T.matrix()(r, c) = values[static_cast<std::size_t>(r * 4 + c)];
    const Eigen::Matrix3d R = T.linear();
    if (!((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-4 && R.determinant() > 0)) {
      throw InputError(calib_txt.string() + ":" + std::to_string(line_number) +
                       ": Tr's rotation is not orthonormal");
    }
    return T;
  }
  throw InputError(calib_txt.string() + ": no \"Tr:\" line (velodyne-to-camera calibration)");
}

TrajectoryEvaluation evaluate_trajectory(const TrajectoryEvaluationConfig& config) {
  config.validate();
  TrajectoryEvaluation evaluation;
  evaluation.config = config;
  const auto truth_format = detect_format(config.truth);
  const auto estimate_format = detect_format(config.estimate);
  std::vector<double> truth_stamps;
  if (!config.truth_times.empty()) truth_stamps = read_stamps(config.truth_times);
  if (truth_format == PoseFormat::kTum && !truth_stamps.empty()) {
    throw InputError(config.truth_times.string() + ": " + config.truth.string() +
                     " is a TUM file and carries its own stamps");
  }
  auto truth = read_poses(config.truth, truth_format, truth_stamps);
  evaluation.truth_poses_in_file = truth.size();
  if (!config.kitti_calib.empty()) {
    truth = camera_to_velodyne(truth, read_kitti_velo_to_cam(config.kitti_calib));
    evaluation.truth_in_velodyne_frame = true;
  }
  evaluation.estimate = read_poses(config.estimate, estimate_format, {});

  if (estimate_format == PoseFormat::kKitti) {
    evaluation.matching = PoseMatching::kByIndex;
    match_by_index(evaluation, truth);
  } else {
    if (truth_format == PoseFormat::kKitti && truth_stamps.empty()) {
      throw InputError(config.estimate.string() + " has timestamps (TUM) but " +
                       config.truth.string() +
                       " has none: give the sequence's times.txt with --truth-times");
    }
    if (config.truth_offset != 0) {
      throw InputError("--truth-offset applies to index matching (a KITTI estimate); " +
                       config.estimate.string() + " is matched by its timestamps");
    }
    evaluation.matching = PoseMatching::kByStamp;
    evaluation.truth = truth;
  }
  try {
    evaluation.errors = trajectory_errors(evaluation.estimate, evaluation.truth);
  } catch (const InputError& error) {
    throw InputError(config.estimate.string() + " against " + config.truth.string() + ": " +
                     error.what());
  }
  return evaluation;
}

void write_trajectory_report(const TrajectoryEvaluation& evaluation,
                             const std::filesystem::path& out_dir) {
  std::filesystem::create_directories(out_dir);
  sensor::write_file_atomically(out_dir / "trajectory_report.md",
                                [&](std::ostream& out) { out << markdown(evaluation); });
  sensor::write_file_atomically(out_dir / "trajectory_report.json", [&](std::ostream& out) {
    out << to_json(evaluation).dump(2) << '\n';
  });
  write_plots(evaluation, out_dir);
}

std::string trajectory_headline(const TrajectoryEvaluation& evaluation) {
  const auto& t = evaluation.errors;
  std::ostringstream out;
  out << "poses " << evaluation.estimate.size() << ", path " << fixed(t.path_length_m, 1) << " m\n"
      << "ATE first-pose aligned: rmse " << fixed(t.ate_first_pose_m.rmse) << " m, max "
      << fixed(t.ate_first_pose_m.max) << " m\n"
      << "ATE best fit:           rmse " << fixed(t.ate_best_fit_m.rmse) << " m\n"
      << "drift: " << drift_text(t, false) << " %, " << drift_text(t, true) << " deg/100 m\n";
  return out.str();
}

}  // namespace zenea::evaluation
