#pragma once
// A sweep: one base scenario, axes of its fields and the mapper methods to evaluate, expanded to
// independent jobs (a job = one scenario, its simulation, mapping and evaluation). `zenea sweep
// SWEEP.yaml -o DIR` writes the expansion as DIR/sweep.json, the manifest that the local pool,
// the Slurm job array and `zenea sweep-job` all read. Reference: docs/sweeps.md.

#include <cstddef>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace zenea::cli {

/// One scenario field set to one value: the field by its dotted path in the scenario file
/// ("noise.sigma_m", docs/scenarios.md), the value as YAML ("0.02", "[4.5, 1.8, 1.4]").
struct FieldValue {
  std::string path;
  std::string value;
  bool operator==(const FieldValue&) const = default;
};

struct SweepAxis {
  std::string path;
  std::vector<std::string> values;  // as YAML, in the file's order, "A..B" ranges expanded
};

/// Per job, wherever it runs: what Slurm is asked for, and the threads the job uses.
struct SweepResources {
  int cpus = 1;
  std::size_t memory_mb = 4096;
  std::size_t time_limit_min = 60;
  void validate() const;
};

struct SlurmOptions {
  std::size_t max_running = 0;  // the K of `--array=...%K`; 0 = as many as Slurm allows
  std::string partition;        // empty = the cluster's default partition
  std::string account;
  std::vector<std::string> sbatch_options;  // further `#SBATCH` lines, e.g. "--qos=short"
};

struct SweepJob {
  std::size_t index = 0;           // Slurm's array task id, Kubernetes' completion index
  std::string id;                  // stable: a hash of `values` (docs/sweeps.md)
  std::vector<FieldValue> values;  // one per axis, in axis order
  std::string label() const;       // "seed=3 noise.sigma_m=0.02"
  bool operator==(const SweepJob&) const = default;
};

struct Sweep {
  std::string name;
  std::filesystem::path scenario_file;  // where the base scenario was read from
  std::string scenario_text;            // its text, paths made absolute
  std::vector<FieldValue> fixed;        // `set:`, applied to every job
  std::vector<SweepAxis> axes;
  std::vector<std::string> methods;  // the mapping methods every job evaluates (zenea eval's)
  SweepResources resources;
  SlurmOptions slurm;
  bool keep_run_files = false;  // else a finished job deletes its capture, truth and local maps
  std::vector<SweepJob> jobs;   // the grid of the axes, the first axis varying slowest
};

/// Reads SWEEP.yaml, expands the grid and loads every job's scenario as `zenea simulate` would:
/// an unknown field, a bad value, an unknown method or option throws ConfigError naming the sweep
/// file and what is wrong, before anything runs.
Sweep load_sweep(const std::filesystem::path& sweep_file);

/// The job's scenario file: the base scenario with the sweep's `set:` fields and the job's values.
std::string job_scenario_text(const Sweep& sweep, const SweepJob& job);

/// DIR/sweep.json. Writing refuses (ConfigError) a DIR that holds a different sweep: a sweep
/// resumes only into its own folder.
void write_sweep_manifest(const Sweep& sweep, const std::filesystem::path& sweep_dir);
Sweep read_sweep_manifest(const std::filesystem::path& sweep_dir);
nlohmann::json sweep_json(const Sweep& sweep);

/// DIR/jobs/<id>: the job's scenario, its run, its report and its record.
std::filesystem::path job_dir(const std::filesystem::path& sweep_dir, const SweepJob& job);

}  // namespace zenea::cli
