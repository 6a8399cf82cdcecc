#pragma once
// The local pool of `zenea sweep --jobs N`: every job that is not finished, N processes at a
// time, each `zenea sweep-job DIR --index I` (the same job runner as a Slurm array task). Jobs run
// as processes of their own rather than threads: one job's crash, memory or stuck thread cannot
// take the others down, the memory of a finished job goes back to the system, and the pool and
// the cluster run exactly the same code. Each child dies with the pool (a killed sweep leaves no
// job running behind it); a rerun skips the finished jobs and redoes the rest.

#include <cstddef>
#include <filesystem>

#include "tools/sweep/sweep.hpp"

namespace zenea::cli {

struct LocalPoolResult {
  std::size_t already_finished = 0;
  std::size_t finished = 0;
  std::size_t failed = 0;
  double wall_s = 0.0;      // from the first job's start to the last one's end
  double job_wall_s = 0.0;  // the job processes' wall times, summed
  double job_cpu_s = 0.0;   // their user + system CPU time, summed (wait4's rusage)
};

/// Runs the sweep's unfinished jobs with `processes` at a time, each a process of this program;
/// each job's output goes to DIR/jobs/<id>/log.txt. Prints a line per job and the pool's figures.
LocalPoolResult run_local_pool(const Sweep& sweep, const std::filesystem::path& sweep_dir,
                               std::size_t processes);

/// This program's own executable, by path (/proc/self/exe's target): what a Slurm task starts.
std::filesystem::path this_executable();

}  // namespace zenea::cli
