#include "tools/sweep/job_runner.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <oneapi/tbb/global_control.h>
#include <algorithm>
#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/run_directory.hpp"
#include "sim/scenario.hpp"
#include "tools/evaluation/evaluation.hpp"
#include "tools/evaluation/report.hpp"

namespace zenea::cli {
namespace {

constexpr const char* kRecordFormat = "zenea-sweep-job 1";

/// Holds an exclusive lock on a file while alive: one process per job folder at a time.
class FolderLock {
 public:
  explicit FolderLock(const std::filesystem::path& path)
      : fd_(::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644)) {
    if (fd_ < 0) throw InputError(path.string() + ": cannot create the job's lock file");
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw InputError(path.parent_path().string() +
                       ": the job is being run by another process (its lock is held)");
    }
  }
  ~FolderLock() { ::close(fd_); }
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_;
};

/// The job's files (scenario, run, report) as the record lists them, relative to its folder.
std::vector<std::filesystem::path> job_files(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  for (const auto& name : {"scenario.yaml", "run", "report"}) {
    const auto path = dir / name;
    if (std::filesystem::is_regular_file(path)) files.push_back(name);
    if (std::filesystem::is_directory(path))
      for (const auto& entry : std::filesystem::recursive_directory_iterator(path))
        if (entry.is_regular_file()) files.push_back(entry.path().lexically_relative(dir));
  }
  std::sort(files.begin(), files.end());
  return files;
}

/// The bulk of a run, gone once it is evaluated unless the sweep keeps run files: the capture,
/// the per-return truth, each method's 3D map and per-revolution maps (the report keeps the
/// figures, the map folders their trajectories, 2D maps and summaries). The run's manifest then
/// lists what is left and names what was removed.
void delete_run_bulk(const std::filesystem::path& run_dir) {
  sensor::remove_listed_files(run_dir, [](const std::string& name) {
    return name == "capture.pcap" || name == "ground_truth.bin" || name == "ground_truth.csv";
  });
  for (const auto& entry : std::filesystem::directory_iterator(run_dir))
    if (entry.is_directory() && entry.path().filename().string().rfind("map-", 0) == 0) {
      std::filesystem::remove_all(entry.path() / "local");
      for (const auto& name : {"map.ply", "map.pcd"}) std::filesystem::remove(entry.path() / name);
    }
}

/// Messages name files by their place in the sweep folder, so that the same failure reads the
/// same wherever the sweep ran.
std::string relative_to(std::string text, const std::filesystem::path& sweep_dir) {
  const std::string prefix = sweep_dir.string() + "/";
  for (std::size_t at; (at = text.find(prefix)) != std::string::npos;)
    text.erase(at, prefix.size());
  return text;
}

void write_record(const std::filesystem::path& dir, const SweepJob& job, const JobState& state,
                  double wall_s) {
  nlohmann::json record = {{"format", kRecordFormat},
                           {"index", job.index},
                           {"id", job.id},
                           {"label", job.label()},
                           {"status", state.status == JobStatus::kFinished ? "finished" : "failed"},
                           {"error", state.error},
                           {"wall_s", wall_s}};
  auto& files = record["files"] = nlohmann::json::array();
  for (const auto& file : job_files(dir))
    files.push_back({{"name", file.string()}, {"bytes", std::filesystem::file_size(dir / file)}});
  sensor::write_file_atomically(dir / "job.json",
                                [&](std::ostream& out) { out << record.dump(2) << '\n'; });
}

}  // namespace

JobState read_job_state(const std::filesystem::path& sweep_dir, const SweepJob& job) {
  const auto dir = job_dir(sweep_dir, job);
  std::ifstream in(dir / "job.json");
  if (!in) return {};
  try {
    const auto record = nlohmann::json::parse(in);
    if (record.at("format") != kRecordFormat || record.at("id") != job.id) return {};
    if (record.at("status") == "failed")
      return {JobStatus::kFailed, record.at("error").get<std::string>()};
    if (record.at("status") != "finished") return {};
    for (const auto& file : record.at("files")) {
      const auto path = dir / file.at("name").get<std::string>();
      std::error_code error;
      if (std::filesystem::file_size(path, error) != file.at("bytes").get<std::uintmax_t>() ||
          error)
        return {};
    }
    return {JobStatus::kFinished, ""};
  } catch (const nlohmann::json::exception&) {
    return {};
  }
}

JobState run_sweep_job(const std::filesystem::path& sweep_dir, std::size_t index, int threads) {
  const Sweep sweep = read_sweep_manifest(sweep_dir);
  if (index >= sweep.jobs.size())
    throw ConfigError(sweep_dir.string() + ": job index " + std::to_string(index) +
                      " out of range (the sweep has " + std::to_string(sweep.jobs.size()) +
                      " jobs, 0 to " + std::to_string(sweep.jobs.size() - 1) + ")");
  if (threads < 1) throw ConfigError("--threads: must be >= 1");
  const SweepJob& job = sweep.jobs[index];
  const auto dir = job_dir(sweep_dir, job);
  std::filesystem::create_directories(dir);
  const FolderLock lock(dir / ".lock");
  if (const auto state = read_job_state(sweep_dir, job); state.status == JobStatus::kFinished)
    return state;

  for (const auto& name : {"job.json", "scenario.yaml"}) std::filesystem::remove(dir / name);
  for (const auto& name : {"run", "report"}) std::filesystem::remove_all(dir / name);
  const auto start = std::chrono::steady_clock::now();
  JobState state{JobStatus::kFinished, ""};
  try {
    // Ray casting and mapping both draw on this many threads (the bytes do not depend on it).
    const tbb::global_control parallelism(tbb::global_control::max_allowed_parallelism,
                                          static_cast<std::size_t>(threads));
    sensor::write_file_atomically(dir / "scenario.yaml",
                                  [&](std::ostream& out) { out << job_scenario_text(sweep, job); });
    sim::Scenario scenario = sim::load_scenario(dir / "scenario.yaml");
    scenario.sensor.threads = threads;
    sim::run_scenario(scenario, dir / "run");

    evaluation::EvaluationConfig config;
    std::erase_if(config.methods, [&](const evaluation::EvaluationMethod& m) {
      return std::find(sweep.methods.begin(), sweep.methods.end(), m.name) == sweep.methods.end();
    });
    // The map folders beside the run's files (docs/sweeps.md), the report beside the run.
    const auto result = evaluation::evaluate_run(dir / "run", dir / "run", config);
    evaluation::write_report(result, dir / "report");
    if (!sweep.keep_run_files) delete_run_bulk(dir / "run");
  } catch (const std::exception& e) {
    state = {JobStatus::kFailed, relative_to(e.what(), sweep_dir)};
  }
  write_record(dir, job, state,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return state;
}

}  // namespace zenea::cli
