// Sweep files: the grid, the jobs' scenarios and ids, the errors before anything runs, the
// manifest, the Slurm script and the statistics of the sweep report.

#include "tools/sweep/sweep.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "sensor_model/errors.hpp"
#include "sim/scenario.hpp"
#include "tests/test_support.hpp"
#include "tools/sweep/slurm.hpp"
#include "tools/sweep/sweep_report.hpp"

namespace zenea::cli {
namespace {

/// A sweep file in a fresh folder, over the shipped plaza scenario.
std::filesystem::path write_sweep(const std::string& body) {
  const auto dir = test::scratch_dir();
  const auto path = dir / "sweep.yaml";
  std::ofstream(path) << "scenario: " << test::source_dir("scenarios/plaza_loop.yaml").string()
                      << "\n"
                      << body;
  return path;
}

std::string load_error(const std::string& body) {
  try {
    load_sweep(write_sweep(body));
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Sweep, ExpandsTheGridWithTheFirstAxisSlowest) {
  const Sweep sweep = load_sweep(
      write_sweep("axes:\n  noise.sigma_m: [0.01, 0.03]\n  seed: [1..3]\nmethods: [refined]\n"));
  ASSERT_EQ(sweep.jobs.size(), 6u);
  EXPECT_EQ(sweep.axes[1].values, (std::vector<std::string>{"1", "2", "3"}));
  EXPECT_EQ(sweep.jobs[0].label(), "noise.sigma_m=0.01 seed=1");
  EXPECT_EQ(sweep.jobs[2].label(), "noise.sigma_m=0.01 seed=3");
  EXPECT_EQ(sweep.jobs[3].label(), "noise.sigma_m=0.03 seed=1");
  EXPECT_EQ(sweep.methods, std::vector<std::string>{"refined"});
  std::set<std::string> ids;
  for (std::size_t i = 0; i < sweep.jobs.size(); ++i) {
    EXPECT_EQ(sweep.jobs[i].index, i);
    EXPECT_EQ(sweep.jobs[i].id.size(), 16u);
    ids.insert(sweep.jobs[i].id);
  }
  EXPECT_EQ(ids.size(), 6u);
}

TEST(Sweep, JobIdsDependOnlyOnTheJobsValues) {
  const Sweep small = load_sweep(write_sweep("axes:\n  noise.sigma_m: [0.01]\n  seed: [1..2]\n"));
  const Sweep large =
      load_sweep(write_sweep("axes:\n  noise.sigma_m: [0.03, 0.01]\n  seed: [1..4]\n"));
  // noise.sigma_m=0.01 seed=2: job 1 of the small grid, job 5 of the large one
  EXPECT_EQ(small.jobs[1].label(), large.jobs[5].label());
  EXPECT_EQ(small.jobs[1].id, large.jobs[5].id);
  EXPECT_NE(small.jobs[0].id, small.jobs[1].id);
}

TEST(Sweep, JobScenarioHasTheSetFieldsAndTheJobsValues) {
  const Sweep sweep = load_sweep(write_sweep(
      "set:\n  run.duration_s: 2\n  mount.height_m: 1.9\naxes:\n  noise.sigma_m: [0.02]\n  "
      "route.max_speed_mps: [3, 4]\n"));
  const auto scenario =
      sim::parse_scenario(job_scenario_text(sweep, sweep.jobs[1]), sweep.scenario_file);
  EXPECT_EQ(scenario.name, "plaza_loop");
  EXPECT_EQ(scenario.run.duration_s, 2.0);
  EXPECT_EQ(scenario.mount.height_m, 1.9);
  EXPECT_EQ(scenario.sensor.noise.sigma_m, 0.02);
  EXPECT_EQ(scenario.route.max_speed_mps, 4.0);
  EXPECT_EQ(scenario.seed, 7u);  // the base scenario's, untouched
}

TEST(Sweep, JobScenarioKeepsRelativePathsWorkingFromAnotherFolder) {
  const auto dir = test::scratch_dir();
  std::ofstream(dir / "unit.yaml") << "# a unit's calibration (only its presence is checked)\n";
  std::ofstream(dir / "base.yaml") << "sensor:\n  calibration: unit.yaml\n";
  std::ofstream(dir / "sweep.yaml") << "scenario: base.yaml\naxes:\n  seed: [1, 2]\n";
  const Sweep sweep = load_sweep(dir / "sweep.yaml");
  std::filesystem::create_directories(dir / "elsewhere");
  std::ofstream(dir / "elsewhere" / "job.yaml") << job_scenario_text(sweep, sweep.jobs[0]);
  const auto scenario = sim::load_scenario(dir / "elsewhere" / "job.yaml");
  EXPECT_EQ(scenario.calibration, (dir / "unit.yaml").lexically_normal());
  EXPECT_EQ(scenario.name, "base");
}

TEST(Sweep, ShippedSweepLoads) {
  const Sweep sweep = load_sweep(test::source_dir("scenarios/sweeps/plaza_noise_seeds.yaml"));
  EXPECT_EQ(sweep.jobs.size(), 100u);
  EXPECT_EQ(sweep.jobs.back().label(), "noise.sigma_m=0.03 seed=25");
}

TEST(Sweep, AnEmptyFileIsAnErrorNamingIt) {
  const auto path = test::scratch_dir() / "empty.yaml";
  std::ofstream(path) << "# no fields\n";
  try {
    load_sweep(path);
    FAIL() << "an empty sweep file was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string() + ": empty file"), std::string::npos)
        << e.what();
  }
}

TEST(Sweep, UnknownPathsAndBadValuesAreErrorsNamingTheAxis) {
  EXPECT_NE(load_error("axes:\n  noise.sigmaa_m: [0.01]\n").find("axes.noise.sigmaa_m"),
            std::string::npos);
  EXPECT_NE(load_error("axes:\n  noise.sigmaa_m: [0.01]\n").find("unknown field"),
            std::string::npos);
  EXPECT_NE(load_error("axes:\n  mount.height_m: [1.7, fast]\n").find("expected a number"),
            std::string::npos);
  EXPECT_NE(load_error("axes:\n  route.max_speed_mps: [5, 99]\n").find("route.max_speed_mps"),
            std::string::npos);
  EXPECT_NE(load_error("axes:\n  seed.value: [1]\n").find("seed is a value, not a section"),
            std::string::npos);
  EXPECT_NE(load_error("set:\n  run.duration_z: 3\n").find("unknown field"), std::string::npos);
  EXPECT_NE(load_error("axes:\n  seed: []\n").find("non-empty list"), std::string::npos);
  EXPECT_NE(load_error("axes:\n  seed: [1..3, 2]\n").find("given twice"), std::string::npos);
  EXPECT_NE(load_error("methods: [paper, magic]\n").find("unknown method 'magic'"),
            std::string::npos);
  EXPECT_NE(load_error("axis:\n  seed: [1]\n").find("axis: unknown field"), std::string::npos);
  EXPECT_NE(load_error("resources:\n  cpus: 0\n").find("resources.cpus"), std::string::npos);
  EXPECT_NE(load_error("slurm:\n  sbatch_options: [qos=short]\n").find("slurm.sbatch_options"),
            std::string::npos);
  // A field given twice, at the top or inside a section; the sweep's scenario line is first.
  EXPECT_NE(load_error("axes:\n  seed: [1]\naxes:\n  seed: [2]\n").find("key 'axes' given twice"),
            std::string::npos);
  EXPECT_NE(load_error("axes:\n  seed: [1]\n  seed: [2]\n")
                .find("line 4: key 'seed' given twice (first on line 3)"),
            std::string::npos);
  // Fields named by a list or a map ('?' complex keys) at every level.
  for (const char* body : {"? [1]\n: 2\n", "axes:\n  ? [seed]\n  : [1]\n",
                           "set:\n  ? {a: 1}\n  : 3\n", "resources:\n  ? [cpus]\n  : 1\n"}) {
    EXPECT_NE(load_error(body).find("a field named by a list or a map"), std::string::npos) << body;
  }
}

TEST(Sweep, RulesBetweenFieldsAreCheckedForEveryJob) {
  // Each value is fine alone; a duration and a number of revolutions together are not.
  const auto error = load_error("axes:\n  run.duration_s: [0, 2]\n  run.revolutions: [0, 5]\n");
  EXPECT_NE(error.find("job run.duration_s=2 run.revolutions=5"), std::string::npos) << error;
  EXPECT_NE(error.find("not both"), std::string::npos) << error;
}

TEST(Sweep, MissingScenarioIsNamed) {
  const auto dir = test::scratch_dir();
  std::ofstream(dir / "sweep.yaml") << "scenario: nowhere.yaml\n";
  try {
    load_sweep(dir / "sweep.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("nowhere.yaml"), std::string::npos) << e.what();
  }
}

TEST(SweepManifest, RoundTripsAndRefusesAnotherSweepInTheSameFolder) {
  const auto file = write_sweep("axes:\n  seed: [1..3]\nslurm:\n  max_running: 2\n");
  const auto dir = file.parent_path() / "out";
  const Sweep sweep = load_sweep(file);
  write_sweep_manifest(sweep, dir);
  const Sweep read = read_sweep_manifest(dir);
  EXPECT_EQ(sweep_json(read), sweep_json(sweep));

  Sweep more_time = sweep;  // resources may change between submissions
  more_time.resources.time_limit_min = 240;
  EXPECT_NO_THROW(write_sweep_manifest(more_time, dir));
  Sweep other = sweep;
  other.axes[0].values.pop_back();
  other.jobs.pop_back();
  EXPECT_THROW(write_sweep_manifest(other, dir), ConfigError);
}

TEST(SweepManifest, EditedJobsAreRejected) {
  const auto file = write_sweep("axes:\n  seed: [1..2]\n");
  const auto dir = file.parent_path() / "out";
  write_sweep_manifest(load_sweep(file), dir);
  auto text = test::read_text(dir / "sweep.json");
  const auto at = text.rfind("\"2\"");  // the last job's value
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 3, "\"9\"");
  std::ofstream(dir / "sweep.json") << text;
  EXPECT_THROW(read_sweep_manifest(dir), InputError);
}

TEST(Slurm, ArraySpecJoinsConsecutiveTasksAndLimitsThoseRunning) {
  EXPECT_EQ(slurm_array_spec({0, 1, 2, 3, 4, 5}, 0), "0-5");
  EXPECT_EQ(slurm_array_spec({0, 1, 2, 5, 7, 8}, 4), "0-2,5,7-8%4");
  EXPECT_EQ(slurm_array_spec({3}, 2), "3%2");
}

TEST(Slurm, ScriptAsksForTheSweepsResourcesAndRunsTheJobRunner) {
  Sweep sweep = load_sweep(write_sweep(
      "name: noise\naxes:\n  seed: [1..4]\nresources:\n  cpus: 2\n  memory_mb: 3000\n  "
      "time_limit_min: 25\nslurm:\n  max_running: 3\n  partition: batch\n  sbatch_options: "
      "[--qos=short]\n"));
  const auto script = sbatch_script(sweep, "/data/sweeps/it's", {0, 1, 3}, "/opt/zenea/bin/zenea");
  for (const std::string line :
       {"#SBATCH --array=0-1,3%3\n", "#SBATCH --cpus-per-task=2\n", "#SBATCH --mem=3000M\n",
        "#SBATCH --time=25\n", "#SBATCH --partition=batch\n", "#SBATCH --qos=short\n",
        "#SBATCH --job-name=zenea-noise\n",
        "exec '/opt/zenea/bin/zenea' sweep-job '/data/sweeps/it'\\''s' --index "
        "\"$SLURM_ARRAY_TASK_ID\""})
    EXPECT_NE(script.find(line), std::string::npos) << line << "\n" << script;
  EXPECT_EQ(script.find("--account"), std::string::npos);
}

TEST(SweepReport, StatisticsOfTheMean) {
  const auto s = metric_statistics({1.0, 2.0, 3.0, 4.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_NEAR(*s.standard_deviation, 1.2909944, 1e-7);
  // t(0.975, 3) = 3.182446 (any Student's t table): half width 3.182446 * 1.290994 / 2
  EXPECT_NEAR(*s.ci95_high - s.mean, 2.0542603, 1e-6);
  EXPECT_NEAR(s.mean - *s.ci95_low, 2.0542603, 1e-6);
  const auto one = metric_statistics({0.5});
  EXPECT_EQ(one.count, 1u);
  EXPECT_EQ(one.mean, 0.5);
  EXPECT_FALSE(one.standard_deviation.has_value());
  EXPECT_FALSE(one.ci95_low.has_value());
}

}  // namespace
}  // namespace zenea::cli
