#include "sensor_model/yaml_document.hpp"

#include <yaml-cpp/yaml.h>

#include <map>

namespace zenea::sensor {
namespace {

std::string key_line(const YAML::Node& node) { return std::to_string(node.Mark().line + 1); }

// Depth-first over maps and sequences; the first key that is not a word or is given twice.
std::string key_problem(const YAML::Node& node) {
  if (node.IsSequence()) {
    for (const auto& element : node)
      if (auto problem = key_problem(element); !problem.empty()) return problem;
  } else if (node.IsMap()) {
    std::map<std::string, YAML::Node> seen;
    for (const auto& entry : node) {
      const YAML::Node& key = entry.first;
      if (!key.IsScalar())  // a '?' complex key: no field of a configuration is named so
        return "line " + key_line(key) + ": a field named by a list or a map ('?' key), not a word";
      const auto [first, inserted] = seen.emplace(key.Scalar(), key);
      if (!inserted)
        return "line " + key_line(key) + ": key '" + key.Scalar() +
               "' given twice (first on line " + key_line(first->second) + ")";
      if (auto problem = key_problem(entry.second); !problem.empty()) return problem;
    }
  }
  return "";
}

}  // namespace

std::string yaml_document_problem(const YAML::Node& root) {
  if (!root.IsDefined() || root.IsNull()) return "empty file (no YAML document)";
  return key_problem(root);
}

}  // namespace zenea::sensor
