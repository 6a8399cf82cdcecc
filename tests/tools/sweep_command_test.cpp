// `zenea sweep`, `sweep-job` and `sweep-report` end to end on tiny drives: the local pool, the
// report, failed jobs, resuming after SIGKILL without redoing finished jobs, the Slurm script,
// the compact truth's figures against the full one's.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>
#include <chrono>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "sensor_model/run_directory.hpp"
#include "tests/test_support.hpp"

namespace zenea {
namespace {

namespace fs = std::filesystem;

/// Half a second of driving in a small plaza, the paper's method only: ~2 s a job.
fs::path write_tiny_sweep(const fs::path& dir, const std::string& axes) {
  const auto path = dir / "tiny.yaml";
  std::ofstream(path) << "scenario: " << test::source_dir("scenarios/plaza_loop.yaml").string()
                      << "\nset:\n  run.duration_s: 0.5\n  scene.plaza.length_m: 40\n"
                         "  scene.plaza.width_m: 30\nmethods: [paper]\naxes:\n"
                      << axes;
  return path;
}

std::string quoted(const fs::path& path) { return "'" + path.string() + "'"; }

nlohmann::json read_json(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

std::vector<fs::path> job_records(const fs::path& sweep_dir) {
  std::vector<fs::path> records;
  for (const auto& entry : fs::directory_iterator(sweep_dir / "jobs"))
    if (fs::exists(entry.path() / "job.json")) records.push_back(entry.path() / "job.json");
  return records;
}

TEST(SweepCommand, RunsEveryJobAndReportsPerAxisValue) {
  const auto dir = test::scratch_dir();
  const auto sweep = write_tiny_sweep(dir, "  seed: [1..2]\n  mount.height_m: [1.6, 1.9]\n");
  const auto result =
      test::run_cli("sweep " + quoted(sweep) + " -o " + quoted(dir / "out") + " --jobs 2");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find("4 of 4 jobs finished"), std::string::npos) << result.output;

  const auto report = read_json(dir / "out/report/sweep_report.json");
  EXPECT_EQ(report.at("finished"), 4);
  EXPECT_TRUE(report.at("failed").empty());
  // The true sensor height per mount.height_m value: each over its 2 seeds.
  std::map<std::string, double> true_height;
  for (const auto& row : report.at("rows")) {
    if (row.at("metric") != "true_height_m.median") continue;
    EXPECT_EQ(row.at("method"), "run");
    EXPECT_EQ(row.at("n"), row.at("axis") == "all" ? 4 : 2);
    if (row.at("axis") == "mount.height_m") true_height[row.at("value")] = row.at("mean");
  }
  ASSERT_EQ(true_height.size(), 2u);
  EXPECT_NEAR(true_height["1.9"] - true_height["1.6"], 0.3, 0.02);
  // A metric of the method, its plot against each axis; no wall-clock timing among the metrics.
  const auto metrics = report.at("metrics").get<std::vector<std::string>>();
  EXPECT_NE(std::find(metrics.begin(), metrics.end(), "trajectory.ate_first_pose_m.rmse"),
            metrics.end());
  EXPECT_EQ(std::find(metrics.begin(), metrics.end(), "mapping_s"), metrics.end());
  EXPECT_TRUE(fs::exists(dir / "out/report/plots/trajectory.ate_first_pose_m.rmse_vs_seed.png"));
  EXPECT_TRUE(fs::exists(dir / "out/report/sweep_report.md"));
  // Each job dropped its run's capture and truth: the run's manifest lists what is left (every
  // file there, as listed) and names what was removed.
  for (const auto& record : job_records(dir / "out")) {
    const auto run = record.parent_path() / "run";
    EXPECT_FALSE(fs::exists(run / "capture.pcap"));
    const auto manifest = sensor::verify_manifest(run);
    std::vector<std::string> removed;
    for (const auto& file : manifest.at("removed")) removed.push_back(file.at("name"));
    EXPECT_EQ(removed, (std::vector<std::string>{"capture.pcap", "ground_truth.bin"})) << run;
  }

  // Run again: every job is finished, nothing is redone, the report is the same bytes.
  const auto before = test::read_text(dir / "out/report/sweep_report.md");
  const auto record = test::read_text(job_records(dir / "out").front());
  const auto again = test::run_cli("sweep " + quoted(sweep) + " -o " + quoted(dir / "out"));
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_NE(again.output.find("4 finished before, 0 to run"), std::string::npos) << again.output;
  EXPECT_EQ(test::read_text(job_records(dir / "out").front()), record);
  EXPECT_EQ(test::read_text(dir / "out/report/sweep_report.md"), before);
}

TEST(SweepCommand, CompactTruthLeavesEveryMetricUnchanged) {
  const auto dir = test::scratch_dir();
  const auto sweep = write_tiny_sweep(
      dir, "  outputs.ground_truth_format: [full, compact]\nkeep_run_files: true\n");
  const auto result = test::run_cli("sweep " + quoted(sweep) + " -o " + quoted(dir / "out"));
  ASSERT_EQ(result.exit_code, 0) << result.output;

  // The compact job's truth is the small one (the format reached the simulator).
  std::map<std::string, std::uintmax_t> truth_bytes;
  for (const auto& record : job_records(dir / "out")) {
    const std::string label = read_json(record).at("label");
    const auto format = label.find("compact") != std::string::npos ? "compact" : "full";
    truth_bytes[format] = fs::file_size(record.parent_path() / "run/ground_truth.bin");
  }
  ASSERT_EQ(truth_bytes.size(), 2u);
  EXPECT_LT(truth_bytes["compact"] * 8, truth_bytes["full"]);

  // Every metric of the methods and the run, per format: the same figures from either truth.
  // The oracle's ceilings are left out: they place the true hit points, which the compact
  // record recomputes to 13 um, and the plaza's grass lies on the grids' height window edge
  // (+0.20 m), so a few of its cells flip (docs/ground-truth-format.md).
  std::map<std::string, std::map<std::string, double>> mean_by_format;
  const auto report = read_json(dir / "out/report/sweep_report.json");
  for (const auto& row : report.at("rows"))
    if (row.at("axis") == "outputs.ground_truth_format" &&
        row.at("metric").get<std::string>().rfind("ceiling.", 0) != 0)
      mean_by_format[row.at("value")][row.at("method").get<std::string>() + " " +
                                      row.at("metric").get<std::string>()] = row.at("mean");
  ASSERT_EQ(mean_by_format.size(), 2u);
  ASSERT_GT(mean_by_format["full"].size(), 20u);
  EXPECT_EQ(mean_by_format["compact"].size(), mean_by_format["full"].size());
  for (const auto& [metric, full] : mean_by_format["full"])
    EXPECT_NEAR(mean_by_format["compact"][metric], full, 1e-9 * std::max(1.0, std::abs(full)))
        << metric;
}

TEST(SweepCommand, FailedJobsAreListedWithTheirErrorAndExitNonZero) {
  const auto dir = test::scratch_dir();
  // Without a capture the evaluation cannot run: that job fails, the other finishes.
  const auto sweep = write_tiny_sweep(dir, "  outputs.pcap: [true, false]\n");
  const auto result = test::run_cli("sweep " + quoted(sweep) + " -o " + quoted(dir / "out"));
  EXPECT_NE(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find("FAILED"), std::string::npos) << result.output;
  const auto report = read_json(dir / "out/report/sweep_report.json");
  EXPECT_EQ(report.at("finished"), 1);
  ASSERT_EQ(report.at("failed").size(), 1u);
  EXPECT_EQ(report.at("failed")[0].at("values"), "outputs.pcap=false");
  const std::string error = report.at("failed")[0].at("error");
  EXPECT_NE(error.find("capture.pcap: missing"), std::string::npos) << error;
  EXPECT_EQ(error.find(dir.string()), std::string::npos)
      << "paths relative to the sweep: " << error;
  EXPECT_NE(test::read_text(dir / "out/report/sweep_report.md").find("## Failed jobs"),
            std::string::npos);
}

TEST(SweepCommand, BadSweepFailsBeforeAnythingRuns) {
  const auto dir = test::scratch_dir();
  const auto sweep = write_tiny_sweep(dir, "  seed: [1..2]\n  noise.sigma: [0.01]\n");
  const auto result = test::run_cli("sweep " + quoted(sweep) + " -o " + quoted(dir / "out"));
  EXPECT_EQ(result.exit_code, 2) << result.output;
  EXPECT_NE(result.output.find("axes.noise.sigma"), std::string::npos) << result.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

/// True when no process holds the job folder's lock (its job process has ended).
bool unlocked(const fs::path& job_dir) {
  const int fd = ::open((job_dir / ".lock").c_str(), O_RDWR);
  if (fd < 0) return true;
  const bool free = ::flock(fd, LOCK_EX | LOCK_NB) == 0;
  ::close(fd);
  return free;
}

TEST(SweepCommand, ResumesAfterSigkillWithoutRedoingFinishedJobs) {
  const auto dir = test::scratch_dir();
  const auto sweep = write_tiny_sweep(dir, "  seed: [1..5]\n");
  const auto out = dir / "out";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, STDOUT_FILENO);
    ::dup2(null, STDERR_FILENO);
    ::execl(ZENEA_CLI, ZENEA_CLI, "sweep", sweep.c_str(), "-o", out.c_str(), "--jobs", "1",
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Kill the pool (SIGKILL: no chance to clean up) once the first jobs are finished.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (!fs::exists(out / "jobs") || job_records(out).size() < 2) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "no job finished";
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  // Its job process dies with it.
  for (const auto& entry : fs::directory_iterator(out / "jobs"))
    while (!unlocked(entry.path())) {
      ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "a job outlived the pool";
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  std::map<fs::path, std::string> finished;
  for (const auto& record : job_records(out))
    if (read_json(record).at("status") == "finished") finished[record] = test::read_text(record);
  ASSERT_GE(finished.size(), 2u);
  ASSERT_LT(finished.size(), 5u) << "the sweep ended before it was killed";

  const auto result = test::run_cli("sweep " + quoted(sweep) + " -o " + quoted(out));
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find(std::to_string(finished.size()) + " finished before, " +
                               std::to_string(5 - finished.size()) + " to run"),
            std::string::npos)
      << result.output;
  for (const auto& [record, text] : finished) EXPECT_EQ(test::read_text(record), text);
  EXPECT_EQ(read_json(out / "report/sweep_report.json").at("finished"), 5);
}

TEST(SweepCommand, SlurmDryRunWritesAnArrayOfTheUnfinishedJobs) {
  const auto dir = test::scratch_dir();
  const auto sweep = write_tiny_sweep(dir, "  seed: [1..3]\n");
  const auto out = dir / "out";
  ASSERT_EQ(test::run_cli("sweep-job --help").exit_code, 0);
  auto result =
      test::run_cli("sweep " + quoted(sweep) + " -o " + quoted(out) + " --slurm --dry-run");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(test::read_text(out / "slurm/sweep.sbatch").find("#SBATCH --array=0-2\n"),
            std::string::npos);
  // Task 1 run by hand (as its array task would): the next script leaves it out.
  result = test::run_cli("sweep-job " + quoted(out) + " --index 1");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  result = test::run_cli("sweep " + quoted(sweep) + " -o " + quoted(out) + " --slurm --dry-run");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(test::read_text(out / "slurm/sweep.sbatch").find("#SBATCH --array=0,2\n"),
            std::string::npos);
  EXPECT_NE(test::run_cli("sweep-job " + quoted(out) + " --index 3").output.find("out of range"),
            std::string::npos);
}

}  // namespace
}  // namespace zenea
