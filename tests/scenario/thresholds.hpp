#pragma once
// The figures the CI scenario tests hold each shipped scenario to, all in one place, each with
// the value it was set from (measured 2026-12-13 with the short runs below: `zenea simulate
// scenarios/<name>.yaml -o DIR <short_run>` then `zenea eval DIR`; the runs are deterministic).
// Set from what the methods reach, with a margin; tighten them as the methods improve. A
// threshold is never loosened without a note in docs/thresholds.md saying why.

#include <ostream>
#include <string>
#include <vector>

namespace zenea {

struct MethodThresholds {
  std::string method;
  int max_plane_failures;
  double max_plane_angle_median_deg;
  double max_plane_height_median_m;
  double min_ground_f1;
  double min_local_grid_iou;
  double max_ate_rmse_m;
  double max_map_to_surface_median_m;
};

struct ScenarioThresholds {
  std::string scenario;
  std::string short_run;  // zenea simulate options that make it short
  std::vector<MethodThresholds> methods;
};

/// Names the parameter in test listings (gtest would print its bytes otherwise).
inline void PrintTo(const ScenarioThresholds& thresholds, std::ostream* out) {
  *out << thresholds.scenario;
}

// clang-format off
inline const std::vector<ScenarioThresholds> kScenarioThresholds = {
    // 4 s: 1.2 s at rest, then accelerating to 3.7 m/s (6 m driven).
    // measured: paper 0 / 0.581 deg / 2.5 cm / F1 0.783 / IoU 0.085 / ATE 0.659 m / 0.056 m
    //           refined 0 / 0.532 deg / 5.2 cm / F1 0.965 / IoU 0.085 / ATE 0.091 m / 0.025 m
    {"plaza_loop", "--duration 4",
     {{"paper", 0, 0.75, 0.03, 0.70, 0.08, 0.85, 0.07},
      {"refined", 0, 0.70, 0.08, 0.95, 0.08, 0.15, 0.04}}},
    // The paper's tilted stop-and-go, 4 acquisitions 2.7 m apart (6 whole revolutions).
    // measured: paper 0 / 0.479 deg / 2.8 cm / F1 0.805 / IoU 0.067 / ATE 0.302 m / 0.023 m
    //           refined 0 / 0.521 deg / 5.7 cm / F1 0.985 / IoU 0.064 / ATE 0.039 m / 0.011 m
    {"paper_zenea", "--acquisitions 4",
     {{"paper", 0, 1.0, 0.05, 0.75, 0.03, 0.45, 0.04},
      {"refined", 0, 1.0, 0.10, 0.95, 0.03, 0.08, 0.03}}},
    // 4 s as plaza_loop; at rest ICP creeps ~2 cm per revolution along the street (its walls
    // constrain only across it), most of the refined ATE.
    // measured: paper 0 / 1.129 deg / 6.5 cm / F1 0.844 / IoU 0.202 / ATE 0.720 m / 0.050 m
    //           refined 0 / 0.162 deg / 15.4 cm / F1 0.895 / IoU 0.202 / ATE 0.226 m / 0.017 m
    {"street_canyon", "--duration 4",
     {{"paper", 0, 1.5, 0.08, 0.78, 0.18, 0.95, 0.07},
      {"refined", 0, 0.30, 0.20, 0.85, 0.18, 0.30, 0.03}}},
};
// clang-format on

}  // namespace zenea
