#pragma once
// What yaml-cpp lets through and a configuration file must not: a map with the same key twice
// (yaml-cpp keeps the first and drops the rest without a word) and an empty document (which
// would silently mean "all defaults"). Scenarios, routes and calibrations check their parsed
// document with this and throw their own error type, naming the file.

#include <string>

namespace YAML {
class Node;
}

namespace zenea::sensor {

/// "" if `root` is a non-empty document without duplicate keys; else what is wrong, with the
/// line: "empty file (no YAML document)", "line 7: key 'run' given twice (first on line 2)",
/// "line 3: a field named by a list or a map ('?' key), not a word".
std::string yaml_document_problem(const YAML::Node& root);

}  // namespace zenea::sensor
