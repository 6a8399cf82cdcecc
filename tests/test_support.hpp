#pragma once
// Paths and helpers shared by the test suites.

#include <filesystem>
#include <string>

namespace zenea::test {

/// ../shared/data beside the checkout (real calibrations, captures and scans).
std::filesystem::path shared_data(const std::string& relative = "");
/// The project's source tree (for tests/data, shipped scenes and calibrations).
std::filesystem::path source_dir(const std::string& relative = "");
/// A fresh, empty directory for this test, removed at the next run of the same test.
std::filesystem::path scratch_dir();

struct CommandResult {
  int exit_code = 0;
  std::string output;  // stdout and stderr together
};
/// Runs the built `zenea` executable with `arguments` (a shell-quoted string).
CommandResult run_cli(const std::string& arguments);

std::string read_text(const std::filesystem::path& path);

}  // namespace zenea::test
