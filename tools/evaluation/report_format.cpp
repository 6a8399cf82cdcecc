#include "tools/evaluation/report_format.hpp"

#include <cstdio>

namespace zenea::evaluation {

std::string fixed(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

nlohmann::json summary_json(const Summary& s) {
  return {{"count", s.count},   {"mean", s.mean}, {"rmse", s.rmse},
          {"median", s.median}, {"p95", s.p95},   {"max", s.max}};
}

nlohmann::json scores_json(const BinaryScores& s) {
  return {{"true_positives", s.true_positives},
          {"false_positives", s.false_positives},
          {"false_negatives", s.false_negatives},
          {"true_negatives", s.true_negatives},
          {"precision", s.precision()},
          {"recall", s.recall()},
          {"f1", s.f1()},
          {"iou", s.iou()}};
}

nlohmann::json trajectory_json(const TrajectoryErrors& t) {
  return {{"ate_unaligned_m", summary_json(t.ate_unaligned_m)},
          {"ate_first_pose_m", summary_json(t.ate_first_pose_m)},
          {"ate_best_fit_m", summary_json(t.ate_best_fit_m)},
          {"rpe_translation_m", summary_json(t.rpe_translation_m)},
          {"rpe_rotation_deg", summary_json(t.rpe_rotation_deg)},
          {"step_scale", summary_json(t.step_scale)},
          {"drift_translation_percent", t.drift_translation_percent},
          {"drift_rotation_deg_per_100m", t.drift_rotation_deg_per_100m},
          {"segment_lengths_m", t.segment_lengths_m},
          {"path_length_m", t.path_length_m}};
}

/// Drift needs a path long enough for its segments (trajectory_errors).
std::string drift_text(const TrajectoryErrors& t, bool rotation) {
  if (t.segment_lengths_m.empty()) return "n/a";
  return fixed(rotation ? t.drift_rotation_deg_per_100m : t.drift_translation_percent, 2);
}

mapping::PlotConfig plot_config(std::string title, std::string x_label, std::string y_label,
                                bool equal_axes) {
  mapping::PlotConfig config;
  config.title = std::move(title);
  config.x_label = std::move(x_label);
  config.y_label = std::move(y_label);
  config.equal_axes = equal_axes;
  return config;
}

}  // namespace zenea::evaluation
