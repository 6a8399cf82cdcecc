#include "tools/report_format.hpp"

#include <cstdio>

namespace zenea::cli {

std::string fixed(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

nlohmann::json summary_json(const mapping::Summary& s) {
  return {{"count", s.count},   {"mean", s.mean}, {"rmse", s.rmse},
          {"median", s.median}, {"p95", s.p95},   {"max", s.max}};
}

/// Drift needs a path long enough for its segments (mapping::trajectory_errors).
std::string drift_text(const mapping::TrajectoryErrors& t, bool rotation) {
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

}  // namespace zenea::cli
