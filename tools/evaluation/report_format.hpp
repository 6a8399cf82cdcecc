#pragma once
// Formatting shared by the reports of `zenea eval` and `zenea eval-trajectory`.

#include <nlohmann/json.hpp>
#include <string>

#include "mapping/plot.hpp"
#include "tools/evaluation/metrics.hpp"

namespace zenea::evaluation {

/// `value` with a fixed number of decimals.
std::string fixed(double value, int decimals = 3);
nlohmann::json summary_json(const Summary& summary);
nlohmann::json scores_json(const BinaryScores& scores);
/// ATE, RPE, drift and path length, as both reports write them.
nlohmann::json trajectory_json(const TrajectoryErrors& errors);
/// Drift in % (or deg/100 m), "n/a" when the path was too short for any segment.
std::string drift_text(const TrajectoryErrors& errors, bool rotation);
mapping::PlotConfig plot_config(std::string title, std::string x_label, std::string y_label,
                                bool equal_axes = false);

}  // namespace zenea::evaluation
