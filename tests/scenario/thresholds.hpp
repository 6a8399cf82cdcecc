#pragma once
// The figures the CI scenario tests hold each shipped scenario to, all in one place, each with
// the value it was set from (measured 2026-12-13 with the short runs below: `zenea simulate
// scenarios/<name>.yaml -o DIR <short_run>` then `zenea eval DIR`; the runs are deterministic).
// Set from what the methods reach, with a margin; tighten them as the methods improve. A
// threshold is never loosened without a note in docs/accuracy.md saying why.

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
    // measured: paper 0 / 0.045 deg / 1.2 cm / F1 0.963 / IoU 0.096 / ATE 0.052 m / 0.019 m
    //           refined 0 / 0.280 deg / 11.0 cm / F1 0.975 / IoU 0.096 / ATE 0.021 m / 0.017 m
    //   after the plane changes of 2026-12-13 (not yet meeting the old paper figures: the
    //   paper's angle, F1 and the refined angle now FAIL, see docs/mapping-plane-and-grids.md):
    //           paper 0 / 0.559 deg / 2.1 cm / F1 0.740; refined 0 / 0.532 deg / 5.4 cm / F1 0.989
    {"plaza_loop", "--revolutions 10",
     {{"paper", 0, 0.10, 0.03, 0.95, 0.08, 0.10, 0.04},
      {"refined", 0, 0.45, 0.08, 0.95, 0.08, 0.05, 0.04}}},
    // The paper's tilted stop-and-go. Plane figures after the profile fit and the lowest-large-
    // plane rule (docs/mapping-plane-and-grids.md); registration over 2.7 m steps still fails.
    // measured: paper 0 / 0.472 deg / 2.7 cm / F1 0.813 / IoU 0.064 / ATE 33.4 m / 0.520 m
    //           refined 0 / 0.516 deg / 5.7 cm / F1 0.984 / IoU 0.060 / ATE 42.2 m / 0.336 m
    //   (before: paper 8.23 deg / 18.2 cm / F1 0.197; refined 2.75 deg / 18.9 cm / F1 0.630,
    //   ATE 8.10 m; the ATE and map figures were not loosened: the refined ATE now fails)
    {"paper_zenea", "--acquisitions 4",
     {{"paper", 0, 1.0, 0.05, 0.75, 0.03, 60.0, 0.40},
      {"refined", 0, 1.0, 0.10, 0.95, 0.03, 10.0, 0.65}}},
    // measured: paper 0 / 0.044 deg / 0.6 cm / F1 0.933 / IoU 0.201 / ATE 0.244 m / 0.012 m
    //           refined 0 / 0.236 deg / 15.4 cm / F1 0.873 / IoU 0.201 / ATE 0.032 m / 0.009 m
    //   after the plane changes of 2026-12-13 (the paper's angle, height and F1 now FAIL):
    //           paper 0 / 1.160 deg / 6.1 cm / F1 0.829; refined 0 / 0.202 deg / 15.4 cm / F1 0.872
    {"street_canyon", "--revolutions 10",
     {{"paper", 0, 0.10, 0.02, 0.90, 0.18, 0.35, 0.03},
      {"refined", 0, 0.30, 0.20, 0.85, 0.18, 0.06, 0.03}}},
};
// clang-format on

}  // namespace zenea
