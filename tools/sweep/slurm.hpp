#pragma once
// `zenea sweep --slurm`: an sbatch job-array script, one array task per unfinished job (the task
// id is the job's index in DIR/sweep.json), each task `zenea sweep-job DIR --index
// $SLURM_ARRAY_TASK_ID` with the sweep's per-job CPUs, memory and time; and its submission.

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "tools/sweep/sweep.hpp"

namespace zenea::cli {

/// Slurm's --array value for these task ids: runs of consecutive ids as ranges, "%K" when at
/// most K may run at once (0 = no limit): {0,1,2,5,7,8} with K = 4 -> "0-2,5,7-8%4".
std::string slurm_array_spec(const std::vector<std::size_t>& indices, std::size_t max_running);

/// The script's text; `zenea` and `sweep_dir` absolute (the cluster's nodes must see both at
/// the same paths: a shared file system).
std::string sbatch_script(const Sweep& sweep, const std::filesystem::path& sweep_dir,
                          const std::vector<std::size_t>& indices,
                          const std::filesystem::path& zenea);

/// `sbatch --parsable [--wait] SCRIPT`: returns the array's job id. With `wait`, returns once
/// every task has ended (whatever their exit codes: the jobs' records tell). Throws InputError
/// with sbatch's message when it cannot submit.
std::string submit_sbatch(const std::filesystem::path& script, bool wait);

}  // namespace zenea::cli
