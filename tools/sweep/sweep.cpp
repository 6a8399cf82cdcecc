#include "tools/sweep/sweep.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/yaml_document.hpp"
#include "sim/scenario.hpp"
#include "tools/evaluation/evaluation.hpp"

namespace zenea::cli {

void SweepResources::validate() const {
  require_config(cpus >= 1 && cpus <= 1024, "resources.cpus", "in [1, 1024]");
  require_config(memory_mb >= 64, "resources.memory_mb", ">= 64");
  require_config(time_limit_min >= 1, "resources.time_limit_min", ">= 1");
}

std::string SweepJob::label() const {
  std::string text;
  for (const auto& v : values) text += (text.empty() ? "" : " ") + v.path + "=" + v.value;
  return text.empty() ? "(the base scenario)" : text;
}

namespace {

constexpr const char* kManifestFormat = "zenea-sweep 1";

std::string read_text(const std::filesystem::path& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open the " + what);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string yaml_text(const YAML::Node& node) {
  YAML::Emitter out;
  out << YAML::Flow << node;
  return out.c_str();
}

/// The sweep file's own fields: every key must be known, as in scenario files.
class SweepReader {
 public:
  SweepReader(const std::filesystem::path& file, const YAML::Node& root) : file_(file) {
    if (!root.IsMap()) fail("(top level)", "expected a map of fields (docs/sweeps.md)");
    static const std::set<std::string> kKnown = {"name",    "scenario",  "set",   "axes",
                                                 "methods", "resources", "slurm", "keep_run_files"};
    for (const auto& item : root)
      if (const auto key = item.first.Scalar(); !kKnown.count(key)) fail(key, "unknown field");
  }

  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw ConfigError(file_.string() + ": " + field + ": " + what);
  }

  template <typename T>
  void read(const YAML::Node& node, const std::string& field, T& value) const {
    if (!node) return;
    if (!node.IsScalar()) fail(field, "expected a single value");
    try {
      value = node.as<T>();
    } catch (const YAML::Exception&) {
      fail(field, "not a valid value: '" + node.Scalar() + "'");
    }
  }

  /// Fields of a nested map, each read by `read_field(key, node)`; unknown keys fail.
  template <typename F>
  void section(const YAML::Node& node, const std::string& name, const std::set<std::string>& keys,
               F read_field) const {
    if (!node) return;
    if (!node.IsMap()) fail(name, "expected a map of fields");
    for (const auto& item : node) {
      const auto key = item.first.Scalar();  // a word: yaml_document_problem refused other keys
      if (!keys.count(key)) fail(name + "." + key, "unknown field");
      read_field(key, item.second);
    }
  }

  /// A map of dotted scenario paths to values (`set:`), in the file's order.
  std::vector<FieldValue> field_values(const YAML::Node& node, const std::string& name) const {
    std::vector<FieldValue> values;
    if (!node) return values;
    if (!node.IsMap()) fail(name, "expected a map of scenario fields to values");
    for (const auto& item : node) values.push_back({item.first.Scalar(), yaml_text(item.second)});
    return values;
  }

  /// An axis: a list of values, where a plain scalar "A..B" stands for the integers A to B.
  SweepAxis axis(const std::string& path, const YAML::Node& node) const {
    const std::string field = "axes." + path;
    if (!node.IsSequence() || node.size() == 0)
      fail(field, "expected a non-empty list of values, e.g. [1..20] or [0.01, 0.02]");
    static const std::regex kRange(R"((-?\d+)\.\.(-?\d+))");
    SweepAxis axis{path, {}};
    std::set<std::string> seen;
    for (const auto& item : node) {
      std::smatch range;
      std::vector<std::string> values;
      if (item.IsScalar() && item.Tag() == "?" && std::regex_match(item.Scalar(), range, kRange)) {
        const long long first = std::stoll(range[1]), last = std::stoll(range[2]);
        if (last < first) fail(field, "empty range " + item.Scalar());
        if (last - first >= 100000) fail(field, "range " + item.Scalar() + " too long");
        for (long long v = first; v <= last; ++v) values.push_back(std::to_string(v));
      } else {
        values.push_back(yaml_text(item));
      }
      for (auto& v : values) {
        if (!seen.insert(v).second) fail(field, "value " + v + " given twice");
        axis.values.push_back(std::move(v));
      }
    }
    return axis;
  }

 private:
  std::filesystem::path file_;
};

/// Sets `path` (dotted) in a scenario's YAML to `value`, creating the sections on the way.
void set_field(YAML::Node& root, const FieldValue& field) {
  if (field.path.empty() || field.path.front() == '.' || field.path.back() == '.' ||
      field.path.find("..") != std::string::npos)
    throw ConfigError(field.path + ": not a field path (sections joined by dots: noise.sigma_m)");
  YAML::Node node = root;
  std::size_t start = 0;
  for (std::size_t dot; (dot = field.path.find('.', start)) != std::string::npos; start = dot + 1) {
    const std::string key = field.path.substr(start, dot - start);
    const std::string prefix = field.path.substr(0, dot);
    const YAML::Node& view = node;  // const access: never inserts the key
    if (!view[key] || view[key].IsNull())
      node[key] = YAML::Node(YAML::NodeType::Map);
    else if (!view[key].IsMap())
      throw ConfigError(field.path + ": " + prefix + " is a value, not a section");
    node.reset(node[key]);  // rebinds (operator= would assign the child's content to the parent)
  }
  YAML::Node value;
  try {
    value = YAML::Load(field.value);
  } catch (const YAML::Exception&) {
    throw ConfigError(field.path + ": not valid YAML: " + field.value);
  }
  node[field.path.substr(start)] = value;
}

std::string scenario_with(const Sweep& sweep, const std::vector<FieldValue>& values) {
  YAML::Node root = YAML::Load(sweep.scenario_text);
  if (!root || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) throw ConfigError(sweep.scenario_file.string() + ": expected a map of fields");
  for (const auto& field : sweep.fixed) set_field(root, field);
  for (const auto& field : values) set_field(root, field);
  // Saved in the job's folder, the scenario would take that file's name: keep the base's.
  if (const YAML::Node& view = root; !view["name"])
    root["name"] = sweep.scenario_file.stem().string();
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

/// The job's id: a hash of its field values ("path=value" lines, in axis order), so that it
/// stays the job's whatever the other jobs are. FNV-1a (64 bits), then splitmix64's finaliser to
/// spread the bits (ids of jobs that differ in one digit differ in every digit).
std::string job_id(const std::vector<FieldValue>& values) {
  std::uint64_t hash = 14695981039346656037ULL;
  for (const auto& v : values)
    for (const char c : v.path + "=" + v.value + "\n") {
      hash ^= static_cast<unsigned char>(c);
      hash *= 1099511628211ULL;
    }
  hash = (hash ^ (hash >> 30)) * 0xbf58476d1ce4e5b9ULL;
  hash = (hash ^ (hash >> 27)) * 0x94d049bb133111ebULL;
  hash ^= hash >> 31;
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(hash));
  return text;
}

std::vector<SweepJob> expand(const std::vector<SweepAxis>& axes) {
  std::vector<SweepJob> jobs(1);
  for (const auto& axis : axes) {
    std::vector<SweepJob> next;
    for (const auto& job : jobs)
      for (const auto& value : axis.values) {
        SweepJob j = job;
        j.values.push_back({axis.path, value});
        next.push_back(std::move(j));
      }
    jobs = std::move(next);
  }
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    jobs[i].index = i;
    jobs[i].id = job_id(jobs[i].values);
  }
  return jobs;
}

/// The scenario with these values, loaded as `zenea simulate` loads a file.
void check_scenario(const Sweep& sweep, const std::vector<FieldValue>& values) {
  sim::parse_scenario(scenario_with(sweep, values), sweep.scenario_file);
}

nlohmann::json field_values_json(const std::vector<FieldValue>& values) {
  auto list = nlohmann::json::array();
  for (const auto& v : values) list.push_back({v.path, v.value});
  return list;
}

std::vector<FieldValue> field_values_from(const nlohmann::json& list) {
  std::vector<FieldValue> values;
  for (const auto& v : list)
    values.push_back({v.at(0).get<std::string>(), v.at(1).get<std::string>()});
  return values;
}

/// What makes the jobs' results: a folder resumes only the sweep with the same definition (the
/// resources and Slurm options may change between submissions).
nlohmann::json definition(const nlohmann::json& manifest) {
  nlohmann::json d = manifest;
  d.erase("resources");
  d.erase("slurm");
  return d;
}

}  // namespace

Sweep load_sweep(const std::filesystem::path& sweep_file) {
  const auto file = std::filesystem::absolute(sweep_file).lexically_normal();
  const YAML::Node root = [&] {  // const: reading a key never inserts it
    try {
      return YAML::Load(read_text(file, "sweep file"));
    } catch (const YAML::Exception& e) {
      throw ConfigError(file.string() + ": not valid YAML: " + e.what());
    }
  }();
  if (const auto problem = sensor::yaml_document_problem(root); !problem.empty())
    throw ConfigError(file.string() + ": " + problem);
  const SweepReader reader(file, root);
  Sweep sweep;
  sweep.name = file.stem().string();
  reader.read(root["name"], "name", sweep.name);
  std::string scenario;
  reader.read(root["scenario"], "scenario", scenario);
  if (scenario.empty()) reader.fail("scenario", "required: the base scenario file");
  sweep.scenario_file = (file.parent_path() / scenario).lexically_normal();
  if (!std::filesystem::is_regular_file(sweep.scenario_file))
    reader.fail("scenario", "no such file: " + sweep.scenario_file.string());
  sweep.scenario_text = sim::scenario_text_with_absolute_paths(
      read_text(sweep.scenario_file, "scenario file"), sweep.scenario_file);
  sweep.fixed = reader.field_values(root["set"], "set");
  if (const auto axes = root["axes"]) {
    if (!axes.IsMap()) reader.fail("axes", "expected a map of scenario fields to lists of values");
    for (const auto& item : axes)
      sweep.axes.push_back(reader.axis(item.first.Scalar(), item.second));
  }

  const auto available = evaluation::default_evaluation_methods();
  auto known = [&](const std::string& name) {
    return std::any_of(available.begin(), available.end(),
                       [&](const auto& m) { return m.name == name; });
  };
  if (const auto methods = root["methods"]) {
    if (!methods.IsSequence() || methods.size() == 0)
      reader.fail("methods", "expected a non-empty list of mapping methods");
    for (const auto& m : methods) {
      std::string name;
      reader.read(m, "methods", name);
      if (!known(name)) {
        std::string names;
        for (const auto& a : available) names += (names.empty() ? "" : ", ") + a.name;
        reader.fail("methods", "unknown method '" + name + "' (known: " + names + ")");
      }
      sweep.methods.push_back(name);
    }
  } else {
    for (const auto& m : available) sweep.methods.push_back(m.name);
  }

  reader.section(root["resources"], "resources", {"cpus", "memory_mb", "time_limit_min"},
                 [&](const std::string& key, const YAML::Node& node) {
                   const std::string field = "resources." + key;
                   if (key == "cpus") reader.read(node, field, sweep.resources.cpus);
                   if (key == "memory_mb") reader.read(node, field, sweep.resources.memory_mb);
                   if (key == "time_limit_min")
                     reader.read(node, field, sweep.resources.time_limit_min);
                 });
  try {
    sweep.resources.validate();
  } catch (const ConfigError& e) {
    throw ConfigError(file.string() + ": " + e.what());
  }
  reader.section(root["slurm"], "slurm", {"max_running", "partition", "account", "sbatch_options"},
                 [&](const std::string& key, const YAML::Node& node) {
                   const std::string field = "slurm." + key;
                   if (key == "max_running") reader.read(node, field, sweep.slurm.max_running);
                   if (key == "partition") reader.read(node, field, sweep.slurm.partition);
                   if (key == "account") reader.read(node, field, sweep.slurm.account);
                   if (key == "sbatch_options") {
                     if (!node.IsSequence()) reader.fail(field, "expected a list of options");
                     for (const auto& option : node) {
                       std::string text;
                       reader.read(option, field, text);
                       if (text.rfind("--", 0) != 0 || text.find('\n') != std::string::npos)
                         reader.fail(field, "expected sbatch options like --qos=short");
                       sweep.slurm.sbatch_options.push_back(text);
                     }
                   }
                 });
  reader.read(root["keep_run_files"], "keep_run_files", sweep.keep_run_files);

  sweep.jobs = expand(sweep.axes);
  // Every path and value, first one at a time (the clearest message), then every job (the
  // rules between fields).
  auto checked = [&](const std::string& where, const std::vector<FieldValue>& values) {
    try {
      check_scenario(sweep, values);
    } catch (const ConfigError& e) {
      reader.fail(where, e.what());
    }
  };
  for (std::size_t i = 0; i < sweep.fixed.size(); ++i) checked("set." + sweep.fixed[i].path, {});
  for (const auto& axis : sweep.axes)
    for (const auto& value : axis.values)
      checked("axes." + axis.path + " = " + value, {{axis.path, value}});
  for (const auto& job : sweep.jobs) checked("job " + job.label(), job.values);
  return sweep;
}

std::string job_scenario_text(const Sweep& sweep, const SweepJob& job) {
  return scenario_with(sweep, job.values);
}

std::filesystem::path job_dir(const std::filesystem::path& sweep_dir, const SweepJob& job) {
  return sweep_dir / "jobs" / job.id;
}

nlohmann::json sweep_json(const Sweep& sweep) {
  nlohmann::json json = {{"format", kManifestFormat},
                         {"name", sweep.name},
                         {"scenario_file", sweep.scenario_file.string()},
                         {"scenario_text", sweep.scenario_text},
                         {"set", field_values_json(sweep.fixed)},
                         {"methods", sweep.methods},
                         {"keep_run_files", sweep.keep_run_files},
                         {"resources",
                          {{"cpus", sweep.resources.cpus},
                           {"memory_mb", sweep.resources.memory_mb},
                           {"time_limit_min", sweep.resources.time_limit_min}}},
                         {"slurm",
                          {{"max_running", sweep.slurm.max_running},
                           {"partition", sweep.slurm.partition},
                           {"account", sweep.slurm.account},
                           {"sbatch_options", sweep.slurm.sbatch_options}}}};
  auto& axes = json["axes"] = nlohmann::json::array();
  for (const auto& axis : sweep.axes)
    axes.push_back({{"path", axis.path}, {"values", axis.values}});
  auto& jobs = json["jobs"] = nlohmann::json::array();
  for (const auto& job : sweep.jobs)
    jobs.push_back(
        {{"index", job.index}, {"id", job.id}, {"values", field_values_json(job.values)}});
  return json;
}

void write_sweep_manifest(const Sweep& sweep, const std::filesystem::path& sweep_dir) {
  const auto path = sweep_dir / "sweep.json";
  const nlohmann::json json = sweep_json(sweep);
  if (std::filesystem::exists(path)) {
    nlohmann::json existing;
    try {
      existing = nlohmann::json::parse(read_text(path, "sweep manifest"));
    } catch (const nlohmann::json::exception& e) {
      throw InputError(path.string() + ": not valid JSON (" + e.what() + ")");
    }
    if (definition(existing) != definition(json))
      throw ConfigError(path.string() +
                        ": this folder holds a different sweep (another base scenario, set, axes "
                        "or methods); give another -o, or delete the folder to start over");
  }
  std::filesystem::create_directories(sweep_dir);
  sensor::write_file_atomically(path, [&](std::ostream& out) { out << json.dump(2) << '\n'; });
}

Sweep read_sweep_manifest(const std::filesystem::path& sweep_dir) {
  const auto path = sweep_dir / "sweep.json";
  try {
    const auto json = nlohmann::json::parse(read_text(path, "sweep manifest"));
    if (json.at("format") != kManifestFormat)
      throw InputError(path.string() + ": not a zenea sweep manifest (format " +
                       json.at("format").dump() + ", expected \"" + kManifestFormat + "\")");
    Sweep sweep;
    sweep.name = json.at("name").get<std::string>();
    sweep.scenario_file = json.at("scenario_file").get<std::string>();
    sweep.scenario_text = json.at("scenario_text").get<std::string>();
    sweep.fixed = field_values_from(json.at("set"));
    for (const auto& axis : json.at("axes"))
      sweep.axes.push_back(
          {axis.at("path").get<std::string>(), axis.at("values").get<std::vector<std::string>>()});
    sweep.methods = json.at("methods").get<std::vector<std::string>>();
    sweep.keep_run_files = json.at("keep_run_files").get<bool>();
    const auto& r = json.at("resources");
    sweep.resources = {r.at("cpus").get<int>(), r.at("memory_mb").get<std::size_t>(),
                       r.at("time_limit_min").get<std::size_t>()};
    const auto& s = json.at("slurm");
    sweep.slurm = {s.at("max_running").get<std::size_t>(), s.at("partition").get<std::string>(),
                   s.at("account").get<std::string>(),
                   s.at("sbatch_options").get<std::vector<std::string>>()};
    for (const auto& job : json.at("jobs"))
      sweep.jobs.push_back({job.at("index").get<std::size_t>(), job.at("id").get<std::string>(),
                            field_values_from(job.at("values"))});
    if (sweep.jobs != expand(sweep.axes))
      throw InputError(path.string() +
                       ": the jobs do not match the grid of the axes (edited by hand?)");
    return sweep;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path.string() + ": not a valid sweep manifest (" + e.what() + ")");
  }
}

}  // namespace zenea::cli
