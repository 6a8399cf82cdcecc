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
    // measured: paper 0 / 0.559 deg / 2.1 cm / F1 0.740 / IoU 0.084 / ATE 0.050 m / 0.015 m
    //           refined 0 / 0.532 deg / 5.4 cm / F1 0.989 / IoU 0.096 / ATE 0.021 m / 0.010 m
    {"plaza_loop", "--revolutions 10",
     {{"paper", 0, 0.75, 0.03, 0.70, 0.08, 0.10, 0.04},
      {"refined", 0, 0.70, 0.08, 0.95, 0.08, 0.05, 0.04}}},
    // The paper's tilted stop-and-go; registration over its 2.7 m steps fails (ATE tens of m).
    // measured: paper 0 / 0.472 deg / 2.7 cm / F1 0.813 / IoU 0.064 / ATE 33.4 m / 0.029 m
    //           refined 0 / 0.516 deg / 5.7 cm / F1 0.984 / IoU 0.060 / ATE 42.2 m / 0.022 m
    {"paper_zenea", "--acquisitions 4",
     {{"paper", 0, 1.0, 0.05, 0.75, 0.03, 60.0, 0.40},
      {"refined", 0, 1.0, 0.10, 0.95, 0.03, 55.0, 0.65}}},
    // measured: paper 0 / 1.160 deg / 6.1 cm / F1 0.829 / IoU 0.201 / ATE 0.038 m / 0.012 m
    //           refined 0 / 0.202 deg / 15.4 cm / F1 0.872 / IoU 0.202 / ATE 0.033 m / 0.008 m
    {"street_canyon", "--revolutions 10",
     {{"paper", 0, 1.5, 0.08, 0.78, 0.18, 0.35, 0.03},
      {"refined", 0, 0.30, 0.20, 0.85, 0.18, 0.06, 0.03}}},
};
// clang-format on

}  // namespace zenea
