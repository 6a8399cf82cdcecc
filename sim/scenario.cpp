// Scenario files: read (every field, strictly), and their relative paths resolved.
#include "sim/scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "sensor_model/errors.hpp"
#include "sensor_model/yaml_document.hpp"
#include "sim/scenario_internals.hpp"

namespace zenea::sim {
namespace {

using scenario_internals::visit;

static_assert(std::is_same_v<std::uint64_t, std::size_t>, "the seed is read as a size_t");

/// Reads a YAML map section by section; every key must be consumed, else "unknown field".
class YamlReader {
 public:
  YamlReader(const YAML::Node& node, std::string prefix, const std::filesystem::path& file)
      : node_(node), prefix_(std::move(prefix)), file_(file) {
    if (node_ && !node_.IsNull() && !node_.IsMap())
      fail(prefix_.empty() ? "(top level)" : prefix_, "expected a map of fields");
  }

  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw ConfigError(file_.string() + ": " + field + ": " + what);
  }
  std::string name(const std::string& key) const {
    return prefix_.empty() ? key : prefix_ + "." + key;
  }

  template <typename Body>
  void section(const std::string& key, Body body) {
    const YAML::Node child = take(key);
    YamlReader reader(child, name(key), file_);
    body(reader);
    reader.finish();
  }

  template <typename T>
  void field(const std::string& key, T& value) {
    const YAML::Node child = take(key);
    if (!child) return;
    convert(child, name(key), value);
  }

  YAML::Node take(const std::string& key) {
    consumed_.insert(key);
    if (!node_ || !node_.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node& map = node_;  // const access: never inserts the key
    return map[key];
  }

  void finish() const {
    if (!node_ || !node_.IsMap()) return;
    for (const auto& item : node_) {
      // A key that is a map or a list (`{a: 1}: 2`) is no field name either.
      const std::string key = item.first.IsScalar() ? item.first.Scalar() : YAML::Dump(item.first);
      if (!item.first.IsScalar() || !consumed_.count(key)) fail(name(key), "unknown field");
    }
  }

  void convert(const YAML::Node& n, const std::string& field_name, double& v) const {
    if (!n.IsScalar()) fail(field_name, "expected a number");
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(field_name, "expected a number, got '" + n.Scalar() + "'");
    }
    if (!std::isfinite(v)) fail(field_name, "expected a finite number");
  }
  void convert(const YAML::Node& n, const std::string& field_name, bool& v) const {
    try {
      v = n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(field_name, "expected true or false");
    }
  }
  void convert(const YAML::Node& n, const std::string& field_name, long long& v) const {
    if (!n.IsScalar()) fail(field_name, "expected an integer");
    try {
      v = n.as<long long>();
    } catch (const YAML::Exception&) {
      fail(field_name, "expected an integer, got '" + n.Scalar() + "'");
    }
  }
  void convert(const YAML::Node& n, const std::string& field_name, int& v) const {
    long long x = 0;
    convert(n, field_name, x);
    if (x < -1000000000LL || x > 1000000000LL) fail(field_name, "integer out of range");
    v = static_cast<int>(x);
  }
  void convert(const YAML::Node& n, const std::string& field_name, std::size_t& v) const {
    long long x = 0;
    convert(n, field_name, x);
    if (x < 0) fail(field_name, "must be >= 0, got " + std::to_string(x));
    v = static_cast<std::size_t>(x);
  }
  void convert(const YAML::Node& n, const std::string& field_name, std::string& v) const {
    if (!n.IsScalar()) fail(field_name, "expected a string");
    v = n.Scalar();
  }
  void convert(const YAML::Node& n, const std::string& field_name, std::filesystem::path& v) const {
    std::string s;
    convert(n, field_name, s);
    v = s;
    if (v.is_relative()) v = file_.parent_path() / v;  // relative to the scenario file
    v = v.lexically_normal();
  }
  void convert(const YAML::Node& n, const std::string& field_name, Eigen::Vector3d& v) const {
    if (!n.IsSequence() || n.size() != 3) fail(field_name, "expected a list of 3 numbers");
    for (std::size_t i = 0; i < 3; ++i)
      convert(n[i], field_name + "[" + std::to_string(i) + "]", v[static_cast<Eigen::Index>(i)]);
  }
  void convert(const YAML::Node& n, const std::string& field_name, std::vector<double>& v) const {
    if (!n.IsSequence()) fail(field_name, "expected a list of numbers");
    v.assign(n.size(), 0.0);
    for (std::size_t i = 0; i < n.size(); ++i)
      convert(n[i], field_name + "[" + std::to_string(i) + "]", v[i]);
  }
  /// A list of strings, or one string.
  void convert(const YAML::Node& n, const std::string& field_name,
               std::vector<std::string>& v) const {
    v.clear();
    if (n.IsScalar()) {
      v.push_back(n.Scalar());
      return;
    }
    if (!n.IsSequence()) fail(field_name, "expected a list of names or glob patterns");
    for (std::size_t i = 0; i < n.size(); ++i) {
      std::string item;
      convert(n[i], field_name + "[" + std::to_string(i) + "]", item);
      v.push_back(item);
    }
  }
  /// A map of glob patterns to semantic classes, in the file's order.
  void convert(const YAML::Node& n, const std::string& field_name,
               std::vector<scenes::ClassRule>& v) const {
    if (!n.IsMap()) fail(field_name, "expected a map of name patterns to classes");
    v.clear();
    for (const auto& item : n) {
      if (!item.first.IsScalar()) fail(field_name, "expected name patterns as keys");
      const std::string pattern = item.first.Scalar();
      std::string name;
      convert(item.second, field_name + "." + pattern, name);
      try {
        v.push_back({pattern, scenes::semantic_class_from_string(name)});
      } catch (const ConfigError& e) {
        fail(field_name + "." + pattern, e.what());
      }
    }
  }
  /// A map of glob patterns to table materials or reflectivities, in the file's order.
  void convert(const YAML::Node& n, const std::string& field_name,
               std::vector<scenes::MaterialRule>& v) const {
    if (!n.IsMap()) fail(field_name, "expected a map of name patterns to materials");
    v.clear();
    for (const auto& item : n) {
      if (!item.first.IsScalar()) fail(field_name, "expected name patterns as keys");
      const std::string pattern = item.first.Scalar();
      std::string value;
      convert(item.second, field_name + "." + pattern, value);
      v.push_back({pattern, value});
    }
  }
  void convert(const YAML::Node& n, const std::string& field_name, sensor::ReturnMode& v) const {
    std::string s;
    convert(n, field_name, s);
    if (s == "strongest")
      v = sensor::ReturnMode::kStrongest;
    else if (s == "last")
      v = sensor::ReturnMode::kLast;
    else if (s == "dual")
      v = sensor::ReturnMode::kDual;
    else
      fail(field_name, "expected strongest, last or dual, got '" + s + "'");
  }
  void convert(const YAML::Node& n, const std::string& field_name, CaptureMode& v) const {
    std::string s;
    convert(n, field_name, s);
    if (s == "continuous")
      v = CaptureMode::kContinuous;
    else if (s == "acquisitions")
      v = CaptureMode::kAcquisitions;
    else
      fail(field_name, "expected continuous or acquisitions, got '" + s + "'");
  }
  void convert(const YAML::Node& n, const std::string& field_name, DriveFailurePolicy& v) const {
    std::string s;
    convert(n, field_name, s);
    if (s == "error")
      v = DriveFailurePolicy::kError;
    else if (s == "warning")
      v = DriveFailurePolicy::kWarning;
    else
      fail(field_name, "expected error or warning, got '" + s + "'");
  }
  void convert(const YAML::Node& n, const std::string& field_name, GroundTruthFormat& v) const {
    std::string s;
    convert(n, field_name, s);
    if (s == "full")
      v = GroundTruthFormat::kFull;
    else if (s == "compact")
      v = GroundTruthFormat::kCompact;
    else
      fail(field_name, "expected full or compact, got '" + s + "'");
  }
  void convert(const YAML::Node& n, const std::string& field_name, scenes::UpAxis& v) const {
    std::string s;
    convert(n, field_name, s);
    try {
      v = scenes::up_axis_from_string(s);
    } catch (const ConfigError& e) {
      fail(field_name, e.what());
    }
  }
  /// Waypoints: [x, y] or [x, y, speed_mps] each.
  void waypoints(const std::string& key, RouteSpec& route) {
    const YAML::Node n = take(key);
    if (!n) return;
    const std::string field_name = name(key);
    if (!n.IsSequence()) fail(field_name, "expected a list of [x, y] or [x, y, speed_mps]");
    route.waypoints_m.clear();
    route.speeds_mps.clear();
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string item = field_name + "[" + std::to_string(i) + "]";
      if (!n[i].IsSequence() || n[i].size() < 2 || n[i].size() > 3)
        fail(item, "expected [x, y] or [x, y, speed_mps]");
      Eigen::Vector2d p;
      convert(n[i][0], item + "[0]", p.x());
      convert(n[i][1], item + "[1]", p.y());
      double speed = -1.0;  // marks "route.speed_mps"
      if (n[i].size() == 3) {
        convert(n[i][2], item + "[2]", speed);
        if (speed <= 0) fail(item + "[2]", "speed must be > 0 m/s, got " + std::to_string(speed));
      }
      route.waypoints_m.push_back(p);
      route.speeds_mps.push_back(speed);
    }
  }

 private:
  YAML::Node node_;
  std::string prefix_;
  std::filesystem::path file_;
  std::set<std::string> consumed_;
};

/// Makes the relative paths of a scenario's YAML absolute, resolved as YamlReader does, field by
/// field as visit() names them; "built-in" and empty values stay as they are.
class PathResolver {
 public:
  PathResolver(const YAML::Node& node, const std::filesystem::path& file)
      : node_(node), file_(file) {}
  template <typename Body>
  void section(const std::string& key, Body body) {
    if (const YAML::Node child = lookup(key); child && child.IsMap()) {
      PathResolver resolver(child, file_);
      body(resolver);
    }
  }
  template <typename T>
  void field(const std::string& key, T&) {
    if constexpr (std::is_same_v<T, std::filesystem::path>) {
      const YAML::Node child = lookup(key);
      if (!child || !child.IsScalar() || child.Scalar().empty() || child.Scalar() == "built-in")
        return;
      const std::filesystem::path path = child.Scalar();
      if (path.is_relative()) node_[key] = (file_.parent_path() / path).lexically_normal().string();
    }
  }
  void waypoints(const std::string&, RouteSpec&) {}

 private:
  YAML::Node lookup(const std::string& key) const {
    const YAML::Node& map = node_;  // const access: never inserts the key
    return map.IsMap() ? map[key] : YAML::Node(YAML::NodeType::Undefined);
  }
  YAML::Node node_;
  std::filesystem::path file_;
};

// The waypoints, speeds and stops of route.file into `route`; errors name that file.
void read_route_file(RouteSpec& route) {
  const scenes::Route file_route = scenes::load_route(route.file);
  route.waypoints_m.clear();
  route.speeds_mps.clear();
  for (const auto& w : file_route.waypoints) {
    route.waypoints_m.emplace_back(w.x_m, w.y_m);
    route.speeds_mps.push_back(w.speed_mps);
  }
  route.closed = file_route.closed;
  route.file_stop_and_go = file_route.stop_and_go;
}

}  // namespace

Scenario parse_scenario(const std::string& yaml_text, const std::filesystem::path& file) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(file.string() + ": not valid YAML: " + e.what());
  }
  if (const auto problem = sensor::yaml_document_problem(root); !problem.empty())
    throw ConfigError(file.string() + ": " + problem);
  Scenario s;
  s.file = file;
  s.name = file.stem().string();
  YamlReader reader(root, "", file);
  visit(reader, s);
  reader.finish();
  // Choices made by presence: a scene file replaces the generator, waypoints or a route file
  // replace the default route, "built-in" names the shipped calibration.
  const YAML::Node& r = root;
  if (r && r.IsMap() && r["scene"] && r["scene"]["file"] && !r["scene"]["generator"])
    s.scene.generator.clear();
  if (r && r.IsMap() && r["route"] && r["route"].IsMap() && !r["route"]["source"]) {
    if (r["route"]["waypoints"])
      s.route.source = "inline";
    else if (r["route"]["file"])
      s.route.source = "file";
  }
  if (r && r.IsMap() && r["sensor"] && r["sensor"].IsMap() && r["sensor"]["calibration"] &&
      r["sensor"]["calibration"].Scalar() == "built-in")
    s.calibration.clear();
  for (auto& speed : s.route.speeds_mps)
    if (speed < 0) speed = s.route.speed_mps;
  s.sensor.seed = s.seed;
  if (s.route.source == "file" && scenario_internals::is_file(s.route.file))
    read_route_file(s.route);
  s.validate();
  return s;
}

std::string scenario_text_with_absolute_paths(const std::string& yaml_text,
                                              const std::filesystem::path& file) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(file.string() + ": not valid YAML: " + e.what());
  }
  Scenario unused;
  PathResolver resolver(root, std::filesystem::absolute(file));
  visit(resolver, unused);
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

void ScenarioOverrides::apply(Scenario& scenario) const {
  if (duration_s) {
    scenario.run.duration_s = *duration_s;
    scenario.run.revolutions = 0;
  }
  if (revolutions) {
    scenario.run.revolutions = *revolutions;
    scenario.run.duration_s = 0;
  }
  if (acquisitions) scenario.run.acquisitions = *acquisitions;
  if (laps) scenario.run.laps = *laps;
  if (seed) {
    scenario.seed = *seed;
    scenario.sensor.seed = *seed;
  }
  if (threads) scenario.sensor.threads = *threads;
  if (scene_file) scenario.scene.file = std::filesystem::absolute(*scene_file).lexically_normal();
  if (route_file) {
    scenario.route.source = "file";
    scenario.route.file = std::filesystem::absolute(*route_file).lexically_normal();
    if (!scenario_internals::is_file(scenario.route.file))
      throw ConfigError("--route: no such file: " + route_file->string());
    read_route_file(scenario.route);
  }
}

Scenario load_scenario(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open the scenario file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_scenario(text.str(), std::filesystem::absolute(path).lexically_normal());
}

}  // namespace zenea::sim
