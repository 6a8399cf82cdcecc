#include "tools/sweep/local_pool.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "sensor_model/errors.hpp"
#include "tools/sweep/job_runner.hpp"

namespace zenea::cli {
namespace {

struct Running {
  std::size_t index;
  std::chrono::steady_clock::time_point start;
};

/// Starts `zenea sweep-job DIR --index I --threads T`, its output into the job's log.txt: this
/// very program (/proc/self/exe: the same binary even if the file is rebuilt meanwhile). The
/// child asks for SIGTERM when the pool dies, so that no job outlives a killed sweep.
pid_t start_job(const std::filesystem::path& sweep_dir, const SweepJob& job, int threads) {
  const auto dir = job_dir(sweep_dir, job);
  std::filesystem::create_directories(dir);
  const std::string log = (dir / "log.txt").string();
  std::vector<std::string> args = {"zenea",
                                   "sweep-job",
                                   sweep_dir.string(),
                                   "--index",
                                   std::to_string(job.index),
                                   "--threads",
                                   std::to_string(threads)};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) throw InputError("zenea sweep: cannot start a job process (fork failed)");
  if (pid == 0) {  // only async-signal-safe calls until exec
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(1);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, STDOUT_FILENO);
      ::dup2(fd, STDERR_FILENO);
      ::close(fd);
    }
    ::execv("/proc/self/exe", argv.data());
    constexpr char kMessage[] = "zenea sweep: cannot execute /proc/self/exe for the job\n";
    [[maybe_unused]] const auto written = ::write(STDERR_FILENO, kMessage, sizeof kMessage - 1);
    ::_exit(127);
  }
  return pid;
}

}  // namespace

std::filesystem::path this_executable() {
  const std::string path = std::filesystem::read_symlink("/proc/self/exe").string();
  constexpr std::string_view kDeleted = " (deleted)";  // the file was replaced since it started
  if (path.size() > kDeleted.size() && path.ends_with(kDeleted))
    throw InputError(
        path.substr(0, path.size() - kDeleted.size()) +
        ": this program's file was replaced (rebuilt?) since it started; run it again");
  return path;
}

LocalPoolResult run_local_pool(const Sweep& sweep, const std::filesystem::path& sweep_dir,
                               std::size_t processes) {
  if (processes < 1) throw ConfigError("--jobs: must be >= 1");
  LocalPoolResult result;
  std::vector<std::size_t> pending;
  for (const auto& job : sweep.jobs) {
    if (read_job_state(sweep_dir, job).status == JobStatus::kFinished)
      ++result.already_finished;
    else
      pending.push_back(job.index);
  }
  const std::size_t total = pending.size();
  std::printf("sweep %s: %zu jobs, %zu finished before, %zu to run, %zu at a time\n",
              sweep.name.c_str(), sweep.jobs.size(), result.already_finished, total, processes);
  std::fflush(stdout);

  std::map<pid_t, Running> running;
  std::size_t next = 0, done = 0;
  const auto pool_start = std::chrono::steady_clock::now();
  while (next < pending.size() || !running.empty()) {
    while (next < pending.size() && running.size() < processes) {
      const SweepJob& job = sweep.jobs[pending[next++]];
      running[start_job(sweep_dir, job, sweep.resources.cpus)] = {job.index,
                                                                  std::chrono::steady_clock::now()};
    }
    int status = 0;
    struct rusage usage {};
    const pid_t pid = ::wait4(-1, &status, 0, &usage);
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw InputError("zenea sweep: lost track of the job processes (wait4 failed)");
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const SweepJob& job = sweep.jobs[it->second.index];
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - it->second.start).count();
    running.erase(it);
    ++done;
    result.job_wall_s += wall_s;
    result.job_cpu_s += static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
                        1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
    const JobState state = read_job_state(sweep_dir, job);
    if (state.status == JobStatus::kFinished) {
      ++result.finished;
      std::printf("[%zu/%zu] %s %s: finished in %.1f s\n", done, total, job.id.c_str(),
                  job.label().c_str(), wall_s);
    } else {
      ++result.failed;
      std::string why = state.status == JobStatus::kFailed ? state.error : "";
      if (why.empty())
        why = WIFSIGNALED(status) ? "killed by signal " + std::to_string(WTERMSIG(status))
              : WIFEXITED(status) && WEXITSTATUS(status) == 127
                  ? "could not start the job process"
                  : "exit code " + std::to_string(WEXITSTATUS(status));
      std::printf("[%zu/%zu] %s %s: FAILED: %s (log: %s)\n", done, total, job.id.c_str(),
                  job.label().c_str(), why.c_str(),
                  (job_dir(sweep_dir, job) / "log.txt").string().c_str());
    }
    std::fflush(stdout);
  }
  result.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - pool_start).count();
  if (total > 0) {
    const std::size_t cores = std::max(1u, std::thread::hardware_concurrency());
    std::printf(
        "pool: %zu jobs in %.1f s, %zu at a time (each place busy %.0f %% of the time); job CPU "
        "time %.1f s = %.0f %% of the %zu cores (less where other programs share them)\n",
        total, result.wall_s, processes,
        100.0 * result.job_wall_s / (result.wall_s * static_cast<double>(processes)),
        result.job_cpu_s, 100.0 * result.job_cpu_s / (result.wall_s * static_cast<double>(cores)),
        cores);
  }
  return result;
}

}  // namespace zenea::cli
