// zenea sweep SWEEP.yaml -o DIR: expand a sweep to jobs and run them (a local pool, or a Slurm
// job array); zenea sweep-job DIR --index I: one job (what both run); zenea sweep-report DIR:
// the jobs' figures per axis value. docs/sweeps.md.

#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <thread>

#include "sensor_model/atomic_file.hpp"
#include "tools/command.hpp"
#include "tools/sweep/job_runner.hpp"
#include "tools/sweep/local_pool.hpp"
#include "tools/sweep/slurm.hpp"
#include "tools/sweep/sweep.hpp"
#include "tools/sweep/sweep_report.hpp"

namespace zenea::cli {
namespace {

struct SweepOptions {
  std::string sweep_file;
  std::string out_dir;
  std::optional<std::size_t> jobs;  // default: the cores / the sweep's resources.cpus
  bool slurm = false;
  bool dry_run = false;
  bool wait = false;
};

/// The report of the jobs run so far, into DIR/report; throws (exit 1) when some failed.
void report_and_check(const std::filesystem::path& dir) {
  const SweepReport report = build_sweep_report(dir);
  write_sweep_report(report, dir / "report");
  std::printf("%zu of %zu jobs finished, %zu failed, %zu not run; report: %s\n", report.finished,
              report.jobs, report.failed.size(), report.not_run.size(),
              (dir / "report" / "sweep_report.md").string().c_str());
  if (!report.failed.empty() || !report.not_run.empty())
    throw CLI::RuntimeError(
        std::to_string(report.failed.size() + report.not_run.size()) +
            " jobs did not finish (listed in the report); running the sweep again redoes them",
        1);
}

void run_slurm(const Sweep& sweep, const std::filesystem::path& dir, const SweepOptions& options) {
  std::vector<std::size_t> pending;
  for (const auto& job : sweep.jobs)
    if (read_job_state(dir, job).status != JobStatus::kFinished) pending.push_back(job.index);
  if (pending.empty()) {
    std::printf("sweep %s: every one of its %zu jobs is finished\n", sweep.name.c_str(),
                sweep.jobs.size());
    return report_and_check(dir);
  }
  std::filesystem::create_directories(dir / "slurm");
  const auto script = dir / "slurm" / "sweep.sbatch";
  sensor::write_file_atomically(script, [&](std::ostream& out) {
    out << sbatch_script(sweep, dir, pending, this_executable());
  });
  ::chmod(script.c_str(), 0755);
  std::printf("sweep %s: %zu of %zu jobs to run, one array task each: %s\n", sweep.name.c_str(),
              pending.size(), sweep.jobs.size(), script.string().c_str());
  if (options.dry_run) return;
  std::fflush(stdout);
  const std::string job_id = submit_sbatch(script, options.wait);
  std::printf("submitted as Slurm job %s (logs: %s/slurm/%s_<task>.log)\n", job_id.c_str(),
              dir.string().c_str(), job_id.c_str());
  if (options.wait) report_and_check(dir);
}

void run_sweep(const SweepOptions& options) {
  const Sweep sweep = load_sweep(options.sweep_file);  // every job checked before anything runs
  const auto dir = std::filesystem::absolute(options.out_dir).lexically_normal();
  write_sweep_manifest(sweep, dir);
  if (options.slurm) return run_slurm(sweep, dir, options);
  if (options.dry_run || options.wait)
    throw CLI::ValidationError("--dry-run and --wait", "only with --slurm");
  const std::size_t cores = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t jobs = options.jobs.value_or(
      std::max<std::size_t>(1, cores / static_cast<std::size_t>(sweep.resources.cpus)));
  const auto result = run_local_pool(sweep, dir, jobs);
  std::printf("ran %zu jobs: %zu finished, %zu failed\n", result.finished + result.failed,
              result.finished, result.failed);
  report_and_check(dir);
}

const CommandRegistration sweep_registration("sweep", [](CLI::App& app) {
  auto options = std::make_shared<SweepOptions>();
  auto* cmd = app.add_subcommand(
      "sweep",
      "Run a sweep: a base scenario over axes of its fields, each job simulated, mapped and "
      "evaluated (a local pool of processes, or a Slurm job array); resumes where it stopped");
  cmd->add_option("sweep", options->sweep_file, "Sweep YAML file (docs/sweeps.md)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", options->out_dir, "Sweep folder (its manifest, jobs, report)")
      ->required();
  cmd->add_option("-j,--jobs", options->jobs,
                  "Local pool: jobs at a time (default: the cores / resources.cpus)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--slurm", options->slurm,
                "Write an sbatch job-array script (one task per unfinished job) and submit it");
  cmd->add_flag("--dry-run", options->dry_run, "With --slurm: write the script, do not submit");
  cmd->add_flag("--wait", options->wait,
                "With --slurm: wait for the array to end (sbatch --wait), then write the report");
  cmd->callback([options] { run_sweep(*options); });
});

struct SweepJobOptions {
  std::string sweep_dir;
  std::size_t index = 0;
  int threads = 0;
};

const CommandRegistration sweep_job_registration("sweep-job", [](CLI::App& app) {
  auto options = std::make_shared<SweepJobOptions>();
  auto* cmd = app.add_subcommand(
      "sweep-job",
      "Run one job of a sweep folder (what the local pool and each Slurm array task run)");
  cmd->add_option("sweep_dir", options->sweep_dir, "Folder written by `zenea sweep`")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--index", options->index,
                  "The job's index in sweep.json (Slurm: $SLURM_ARRAY_TASK_ID, Kubernetes: "
                  "$JOB_COMPLETION_INDEX)")
      ->required();
  cmd->add_option("--threads", options->threads,
                  "Threads for ray casting and mapping (default: the sweep's resources.cpus)");
  cmd->callback([options] {
    const auto dir = std::filesystem::absolute(options->sweep_dir).lexically_normal();
    const int threads =
        options->threads > 0 ? options->threads : read_sweep_manifest(dir).resources.cpus;
    const JobState state = run_sweep_job(dir, options->index, threads);
    if (state.status != JobStatus::kFinished)
      throw CLI::RuntimeError("job " + std::to_string(options->index) + " failed: " + state.error,
                              1);
    std::printf("job %zu finished\n", options->index);
  });
});

struct SweepReportOptions {
  std::string sweep_dir;
  std::string out_dir;  // default DIR/report
  std::vector<std::string> metrics;
};

const CommandRegistration sweep_report_registration("sweep-report", [](CLI::App& app) {
  auto options = std::make_shared<SweepReportOptions>();
  auto* cmd = app.add_subcommand(
      "sweep-report",
      "Tabulate a sweep's finished jobs: per axis value, each metric's mean, standard deviation "
      "and 95 % interval, plots against each axis, the failed jobs with their errors");
  cmd->add_option("sweep_dir", options->sweep_dir, "Folder written by `zenea sweep`")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("-o,--output", options->out_dir, "Where to write it (default SWEEP_DIR/report)");
  cmd->add_option("--metric", options->metrics,
                  "Only the metrics whose name starts with this (repeatable), e.g. "
                  "trajectory.ate_first_pose_m");
  cmd->callback([options] {
    const std::filesystem::path dir = options->sweep_dir;
    const auto out =
        options->out_dir.empty() ? dir / "report" : std::filesystem::path(options->out_dir);
    const SweepReport report = build_sweep_report(dir, options->metrics);
    write_sweep_report(report, out);
    std::printf("%zu of %zu jobs finished, %zu failed, %zu not run; %zu metrics; report: %s\n",
                report.finished, report.jobs, report.failed.size(), report.not_run.size(),
                report.metrics.size(), (out / "sweep_report.md").string().c_str());
  });
});

}  // namespace
}  // namespace zenea::cli
