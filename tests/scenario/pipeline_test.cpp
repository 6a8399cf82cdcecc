// End to end, as a user runs it: `zenea simulate` a short version of every shipped scenario,
// `zenea eval` it (which maps it with every method and the oracle), and hold the figures of
// report.json to the thresholds in thresholds.hpp and the ceilings to the truth.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tests/scenario/thresholds.hpp"
#include "tests/test_support.hpp"

namespace zenea {
namespace {

class PipelineScenario : public ::testing::TestWithParam<ScenarioThresholds> {};

TEST_P(PipelineScenario, SimulateMapEvaluateMeetsItsThresholds) {
  const auto& expected = GetParam();
  const auto run_dir = test::scratch_dir() / "run";
  const auto scenario = test::source_dir("scenarios/" + expected.scenario + ".yaml");
  const auto simulate = test::run_cli("simulate '" + scenario.string() + "' -o '" +
                                      run_dir.string() + "' " + expected.short_run);
  ASSERT_EQ(simulate.exit_code, 0) << simulate.output;
  const auto eval = test::run_cli("eval '" + run_dir.string() + "'");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;

  const auto report = nlohmann::json::parse(test::read_text(run_dir / "report/report.json"));
  for (const char* picture :
       {"trajectories.png", "error_vs_distance.png", "acquisition_spacing.png"}) {
    EXPECT_TRUE(std::filesystem::exists(run_dir / "report" / picture)) << picture;
  }
  // The metric measures the mapper, not itself: a mapper given the true poses and labels (the
  // oracle) reaches the truth on the grids (docs/evaluation.md, "Ceilings").
  const auto& ceiling = report.at("ceiling");
  EXPECT_GE(ceiling.at("local_grids_occupied").at("iou").get<double>(), 0.9);
  EXPECT_GE(ceiling.at("global_grid_occupied").at("iou").get<double>(), 0.9);
  ASSERT_EQ(report.at("methods").size(), expected.methods.size());
  for (std::size_t m = 0; m < expected.methods.size(); ++m) {
    const auto& method = report.at("methods")[m];
    const auto& limit = expected.methods[m];
    SCOPED_TRACE(expected.scenario + " / " + method.at("name").get<std::string>());
    EXPECT_EQ(method.at("name").get<std::string>(), limit.method);
    EXPECT_LE(method.at("plane_failures").get<int>(), limit.max_plane_failures);
    EXPECT_LE(method.at("plane_normal_angle_error_deg").at("median").get<double>(),
              limit.max_plane_angle_median_deg);
    EXPECT_LE(method.at("plane_height_abs_error_m").at("median").get<double>(),
              limit.max_plane_height_median_m);
    EXPECT_GE(method.at("segmentation_ground").at("f1").get<double>(), limit.min_ground_f1);
    EXPECT_GE(method.at("local_grids_occupied").at("iou").get<double>(), limit.min_local_grid_iou);
    EXPECT_GE(method.at("global_grid_occupied").at("iou").get<double>(), limit.min_global_grid_iou);
    EXPECT_LE(method.at("trajectory").at("ate_first_pose_m").at("rmse").get<double>(),
              limit.max_ate_rmse_m);
    EXPECT_LE(method.at("map_to_surface_m").at("median").get<double>(),
              limit.max_map_to_surface_median_m);
  }
}

// One clock (docs/evaluation.md): the mapped trajectory and the simulator's truth files of the
// same run are stamped alike, so `zenea eval-trajectory` takes the run's own pair as it is and
// measures what `zenea eval` measured.
TEST(PipelineClock, EvalTrajectoryTakesTheRunsOwnMappedAndTrueTrajectories) {
  const auto run_dir = test::scratch_dir() / "run";
  const auto scenario = test::source_dir("scenarios/plaza_loop.yaml");
  ASSERT_EQ(test::run_cli("simulate '" + scenario.string() + "' -o '" + run_dir.string() +
                          "' --duration 2")
                .exit_code,
            0);
  const auto eval = test::run_cli("eval '" + run_dir.string() + "'");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  const auto report = nlohmann::json::parse(test::read_text(run_dir / "report/report.json"));
  for (const char* truth : {"poses_tum.txt", "trajectory_sensor.txt"}) {
    const auto out = run_dir / (std::string("trajectory_report_") + truth);
    const auto result =
        test::run_cli("eval-trajectory '" + (run_dir / "map-refined/trajectory_tum.txt").string() +
                      "' --truth '" + (run_dir / truth).string() + "' -o '" + out.string() + "'");
    ASSERT_EQ(result.exit_code, 0) << truth << ": " << result.output;
    const auto measured = nlohmann::json::parse(test::read_text(out / "trajectory_report.json"));
    EXPECT_EQ(measured.at("matching"), "by_timestamp");
    // The same ATE as the run's report (the truth sampled per packet or at the physics rate).
    EXPECT_NEAR(
        measured.at("trajectory").at("ate_first_pose_m").at("rmse").get<double>(),
        report.at("methods")[1].at("trajectory").at("ate_first_pose_m").at("rmse").get<double>(),
        1e-3)
        << truth;
  }
}

// The paper's field test turns 15-26 deg between two stops in each corner of the plaza; its
// unrotated correlation does not match corners turned that much, the paper-rotation variant
// does, and paper-rotation-window, which fits each pose to its matches with the last 8 mapped
// revolutions, averages the chain's errors (docs/mapping.md, "Named variants of the paper's
// method"). The first 25 acquisitions of paper_zenea drive through the first corner
// (acquisitions 18-23).
TEST(PaperVariants, RegisterEveryAcquisitionThroughTheFirstCornerWhereThePaperFails) {
  const auto run_dir = test::scratch_dir() / "run";
  const auto scenario = test::source_dir("scenarios/paper_zenea.yaml");
  const auto simulate = test::run_cli("simulate '" + scenario.string() + "' -o '" +
                                      run_dir.string() + "' --acquisitions 25");
  ASSERT_EQ(simulate.exit_code, 0) << simulate.output;
  const auto eval = test::run_cli("eval '" + run_dir.string() +
                                  "' --method paper --method paper-rotation "
                                  "--method paper-rotation-window");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  const auto report = nlohmann::json::parse(test::read_text(run_dir / "report/report.json"));
  const auto& paper = report.at("methods")[0];
  const auto& rotation = report.at("methods")[1];
  const auto& window = report.at("methods")[2];
  ASSERT_EQ(rotation.at("name"), "paper-rotation");
  ASSERT_EQ(window.at("name"), "paper-rotation-window");
  const auto ate_m = [](const nlohmann::json& method) {
    return method.at("trajectory").at("ate_first_pose_m").at("rmse").get<double>();
  };
  // measured: paper 4 failures, ATE 3.98 m; paper-rotation 0 failures, ATE 0.355 m;
  // paper-rotation-window 0 failures, ATE 0.262 m.
  EXPECT_GE(paper.at("registration_failures").get<int>(), 1);
  for (const auto* variant : {&rotation, &window}) {
    EXPECT_EQ(variant->at("registration_failures").get<int>(), 0) << variant->at("name");
    EXPECT_NEAR(variant->at("trajectory").at("step_scale").at("median").get<double>(), 1.0, 0.02)
        << variant->at("name");
  }
  EXPECT_LT(ate_m(rotation), 0.5);
  EXPECT_LT(ate_m(window), 0.9 * ate_m(rotation));
  // Figure 11 in the report: the positions over the global map.
  for (const std::string name : {"paper-rotation", "paper-rotation-window"}) {
    EXPECT_TRUE(std::filesystem::exists(run_dir / ("report/figure11_" + name + ".png"))) << name;
    EXPECT_NE(test::read_text(run_dir / "report/report.md").find("(figure11_" + name + ".png)"),
              std::string::npos)
        << name;
  }
}

// `zenea simulate SCENARIO -o RUN SIMULATE_OPTIONS`, then `zenea eval RUN --method refined`:
// the refined method's figures of report.json into `refined` (scenario relative to the source
// tree).
void simulate_and_evaluate_refined(const std::string& scenario, const std::string& simulate_options,
                                   nlohmann::json& refined) {
  const auto run_dir = test::scratch_dir() / "run";
  const auto simulate = test::run_cli("simulate '" + test::source_dir(scenario).string() +
                                      "' -o '" + run_dir.string() + "' " + simulate_options);
  ASSERT_EQ(simulate.exit_code, 0) << simulate.output;
  const auto eval = test::run_cli("eval '" + run_dir.string() + "' --method refined");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  const auto report = nlohmann::json::parse(test::read_text(run_dir / "report/report.json"));
  refined = report.at("methods")[0];
  ASSERT_EQ(refined.at("name"), "refined");
}

// Across the gaps of a stop-and-go capture in a street canyon the facades hold everything but
// the translation along the street; with stops 4 m apart (the coarse map's search reaches 2 m)
// the refined odometry searches that translation and places every stop (docs/mapping.md,
// "6-DoF odometry"). scenarios/tuning/canyon_wide_stops.yaml is a tuning case of its own
// (canyon_stops, held out, is only reported on). Measured on its first 10 acquisitions: ATE
// 0.005 m, step scale 1.001; without the search 23.0 m and 0.009 (the pose stays at the first
// stop).
TEST(OdometryStopAndGo, PlacesEveryStopAlongAStreetCanyon) {
  nlohmann::json refined;
  ASSERT_NO_FATAL_FAILURE(simulate_and_evaluate_refined("scenarios/tuning/canyon_wide_stops.yaml",
                                                        "--acquisitions 10", refined));
  EXPECT_EQ(refined.at("registration_failures").get<int>(), 0);
  EXPECT_NEAR(refined.at("trajectory").at("step_scale").at("median").get<double>(), 1.0, 0.01);
  EXPECT_LT(refined.at("trajectory").at("ate_first_pose_m").at("rmse").get<double>(), 0.05);
}

// Inside the shipped tunnel nothing faces the car along the axis for 50 s: the pose keeps the
// velocity held at the portal, where the car is still speeding up (docs/mapping.md, "The motion
// prior and degeneracy"). Measured on its first 35 s (162 m, 30 s inside): drift 0.11 %; with the
// median velocity of the last 10 held steps, 1.16 %.
TEST(OdometryTunnel, TheAxisHeldFromThePortalDriftsUnderHalfAPercent) {
  nlohmann::json refined;
  ASSERT_NO_FATAL_FAILURE(
      simulate_and_evaluate_refined("scenarios/tunnel.yaml", "--duration 35", refined));
  EXPECT_EQ(refined.at("registration_failures").get<int>(), 0);
  EXPECT_LT(refined.at("trajectory").at("drift_translation_percent").get<double>(), 0.5);
}

// The car stands for its first second on an open field whose few features hold neither
// horizontal translation. Its second revolution, the first registered (no velocity known yet,
// so on the coarse map), keeps the first one's position along what that fit leaves free.
// Measured on its first 3 s: ATE 0.026 m; with the coarse fit's move along the free directions
// kept, 14.3 m (the pose jumped 1.6 m and drove on at that velocity).
TEST(OdometryOpenField, ACarStandingAtTheStartStaysWhereItStands) {
  nlohmann::json refined;
  ASSERT_NO_FATAL_FAILURE(simulate_and_evaluate_refined("scenarios/tuning/open_field_seed108.yaml",
                                                        "--duration 3", refined));
  EXPECT_EQ(refined.at("registration_failures").get<int>(), 0);
  EXPECT_LT(refined.at("trajectory").at("ate_first_pose_m").at("rmse").get<double>(), 0.1);
}

INSTANTIATE_TEST_SUITE_P(ShippedScenarios, PipelineScenario,
                         ::testing::ValuesIn(kScenarioThresholds),
                         [](const auto& test_info) { return test_info.param.scenario; });

}  // namespace
}  // namespace zenea
