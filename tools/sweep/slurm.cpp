#include "tools/sweep/slurm.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <sstream>

#include "sensor_model/errors.hpp"

namespace zenea::cli {
namespace {

/// A word for bash: in single quotes, each ' as '\''.
std::string shell_quoted(const std::string& text) {
  std::string quoted = "'";
  for (const char c : text) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

}  // namespace

std::string slurm_array_spec(const std::vector<std::size_t>& indices, std::size_t max_running) {
  std::string spec;
  for (std::size_t i = 0; i < indices.size();) {
    std::size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    spec += (spec.empty() ? "" : ",") + std::to_string(indices[i]);
    if (j > i) spec += "-" + std::to_string(indices[j]);
    i = j + 1;
  }
  if (max_running > 0) spec += "%" + std::to_string(max_running);
  return spec;
}

std::string sbatch_script(const Sweep& sweep, const std::filesystem::path& sweep_dir,
                          const std::vector<std::size_t>& indices,
                          const std::filesystem::path& zenea) {
  const auto& r = sweep.resources;
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# zenea sweep " << sweep.name << ": one array task per job of " << sweep_dir.string()
    << "/sweep.json\n# (task id = job index; docs/sweeps.md). Written by `zenea sweep --slurm`.\n"
    << "#SBATCH --job-name=zenea-" << sweep.name << "\n"
    << "#SBATCH --array=" << slurm_array_spec(indices, sweep.slurm.max_running) << "\n"
    << "#SBATCH --ntasks=1\n"
    << "#SBATCH --cpus-per-task=" << r.cpus << "\n"
    << "#SBATCH --mem=" << r.memory_mb << "M\n"
    << "#SBATCH --time=" << r.time_limit_min << "\n"
    << "#SBATCH --output=" << (sweep_dir / "slurm" / "%A_%a.log").string() << "\n";
  if (!sweep.slurm.partition.empty()) s << "#SBATCH --partition=" << sweep.slurm.partition << "\n";
  if (!sweep.slurm.account.empty()) s << "#SBATCH --account=" << sweep.slurm.account << "\n";
  for (const auto& option : sweep.slurm.sbatch_options) s << "#SBATCH " << option << "\n";
  s << "exec " << shell_quoted(zenea.string()) << " sweep-job " << shell_quoted(sweep_dir.string())
    << " --index \"$SLURM_ARRAY_TASK_ID\" --threads \"${SLURM_CPUS_PER_TASK:-" << r.cpus << "}\"\n";
  return s.str();
}

std::string submit_sbatch(const std::filesystem::path& script, bool wait) {
  std::vector<std::string> args = {"sbatch", "--parsable"};
  if (wait) args.push_back("--wait");
  args.push_back(script.string());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  int pipe_fds[2];
  if (::pipe(pipe_fds) != 0) throw InputError("sbatch: cannot create a pipe");
  const pid_t pid = ::fork();
  if (pid < 0) throw InputError("sbatch: cannot start it (fork failed)");
  if (pid == 0) {
    ::dup2(pipe_fds[1], STDOUT_FILENO);
    ::close(pipe_fds[0]);
    ::close(pipe_fds[1]);
    ::execvp(argv[0], argv.data());
    ::_exit(127);
  }
  ::close(pipe_fds[1]);
  std::string output;
  char buffer[4096];
  for (ssize_t n; (n = ::read(pipe_fds[0], buffer, sizeof buffer)) != 0;) {
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    output.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(pipe_fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  const std::string job_id = output.substr(0, output.find_first_of(";\n"));
  if (WIFEXITED(status) && WEXITSTATUS(status) == 127)
    throw InputError("sbatch: not found (is Slurm installed here? `--dry-run` only writes " +
                     script.string() + ")");
  // With --wait, sbatch's exit code is the array's worst task's: the jobs' records say which.
  if (job_id.empty() || (!wait && !(WIFEXITED(status) && WEXITSTATUS(status) == 0)))
    throw InputError("sbatch " + script.string() + ": submission failed (its message above)");
  return job_id;
}

}  // namespace zenea::cli
