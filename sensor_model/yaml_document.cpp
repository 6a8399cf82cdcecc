#include "sensor_model/yaml_document.hpp"

#include <yaml-cpp/yaml.h>

#include <map>

namespace zenea::sensor {
namespace {

std::string key_line(const YAML::Node& node) { return std::to_string(node.Mark().line + 1); }

// Depth-first over maps and sequences; the first duplicate key found.
std::string duplicate_key(const YAML::Node& node) {
  if (node.IsSequence()) {
    for (const auto& element : node)
      if (auto problem = duplicate_key(element); !problem.empty()) return problem;
  } else if (node.IsMap()) {
    std::map<std::string, YAML::Node> seen;
    for (const auto& entry : node) {
      const YAML::Node& key = entry.first;
      if (key.IsScalar()) {
        const auto [first, inserted] = seen.emplace(key.Scalar(), key);
        if (!inserted)
          return "line " + key_line(key) + ": key '" + key.Scalar() +
                 "' given twice (first on line " + key_line(first->second) + ")";
      }
      if (auto problem = duplicate_key(entry.second); !problem.empty()) return problem;
    }
  }
  return "";
}

}  // namespace

std::string yaml_document_problem(const YAML::Node& root) {
  if (!root.IsDefined() || root.IsNull()) return "empty file (no YAML document)";
  return duplicate_key(root);
}

}  // namespace zenea::sensor
