#pragma once
// The figures the CI scenario tests hold each shipped scenario to, all in one place, each with
// the value it was set from (measured with the short runs below: `zenea simulate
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
  double min_local_grid_iou;   // on the observable truth's known cells (docs/evaluation.md)
  double min_global_grid_iou;  // likewise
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
// measured: plane failures / angle median / height median / ground F1 / local IoU / global IoU /
// ATE RMSE / 3D map median; every run's ceilings (the oracle's local and global IoU) are held to
// >= 0.9 by the test itself.
inline const std::vector<ScenarioThresholds> kScenarioThresholds = {
    // 4 s: 1.2 s at rest, then accelerating to 3.7 m/s (6 m driven).
    // measured: paper 0 / 0.581 deg / 2.5 cm / F1 0.783 / 0.432 / 0.240 / 0.659 m / 0.056 m
    //           refined 0 / 0.053 deg / 0.33 cm / F1 0.956 / 0.918 / 0.938 / 0.006 m / 0.005 m
    {"plaza_loop", "--duration 4",
     {{"paper", 0, 0.75, 0.03, 0.70, 0.40, 0.22, 0.85, 0.07},
      {"refined", 0, 0.10, 0.01, 0.95, 0.88, 0.90, 0.15, 0.04}}},
    // The paper's tilted stop-and-go, 4 acquisitions 2.7 m apart (6 whole revolutions).
    // measured: paper 0 / 0.479 deg / 2.8 cm / F1 0.805 / 0.723 / 0.584 / 0.174 m / 0.020 m
    //           refined 0 / 0.036 deg / 0.28 cm / F1 0.976 / 0.924 / 0.944 / 0.003 m / 0.003 m
    {"paper_zenea", "--acquisitions 4",
     {{"paper", 0, 1.0, 0.05, 0.75, 0.68, 0.55, 0.45, 0.04},
      {"refined", 0, 0.10, 0.01, 0.95, 0.90, 0.92, 0.08, 0.03}}},
    // 4 s as plaza_loop; at rest ICP creeps ~2 cm per revolution along the street (its walls
    // constrain only across it), most of the refined ATE. In these 4 s the regional model stays
    // on the 15 cm pavement it started on (it comes down to the road later in the drive).
    // measured: paper 0 / 1.129 deg / 6.5 cm / F1 0.844 / 0.782 / 0.504 / 0.721 m / 0.051 m
    //           refined 0 / 0.039 deg / 14.0 cm / F1 0.865 / 0.905 / 0.957 / 0.010 m / 0.005 m
    {"street_canyon", "--duration 4",
     {{"paper", 0, 1.5, 0.08, 0.78, 0.74, 0.47, 0.95, 0.07},
      {"refined", 0, 0.10, 0.20, 0.85, 0.87, 0.92, 0.30, 0.03}}},
};
// clang-format on

}  // namespace zenea
