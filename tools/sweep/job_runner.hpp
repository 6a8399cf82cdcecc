#pragma once
// One job of a sweep, run in this process: its scenario, `zenea simulate`'s run, `zenea eval`'s
// mapping and evaluation, and last its record DIR/jobs/<id>/job.json. The local pool and every
// Slurm array task run jobs through `zenea sweep-job DIR --index I`, which calls run_sweep_job.

#include <cstddef>
#include <filesystem>
#include <string>

#include "tools/sweep/sweep.hpp"

namespace zenea::cli {

enum class JobStatus { kNotRun, kFailed, kFinished };

struct JobState {
  JobStatus status = JobStatus::kNotRun;
  std::string error;  // kFailed: what went wrong, paths relative to the sweep folder
};

/// A job is finished when its record says so and every file the record lists is there, of the
/// size it lists; a record that does not parse counts as not run.
JobState read_job_state(const std::filesystem::path& sweep_dir, const SweepJob& job);

/// Runs job `index` of the sweep in `sweep_dir` unless it is finished, with `threads` threads
/// (ray casting and mapping). Starts from a clean job folder (a killed attempt leaves no half
/// result behind that counts), holds a lock on it while it runs, and writes job.json last, also
/// when the job fails (with the error). Returns the job's state afterwards; throws only when the
/// sweep folder itself is unusable (no manifest, an index out of range, the job locked by
/// another process).
JobState run_sweep_job(const std::filesystem::path& sweep_dir, std::size_t index, int threads);

}  // namespace zenea::cli
