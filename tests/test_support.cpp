#include "tests/test_support.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace zenea::test {

std::filesystem::path shared_data(const std::string& relative) {
  return std::filesystem::path(ZENEA_SHARED_DATA_DIR) / relative;
}

std::string missing_shared_data(const std::string& relative) {
  // The outermost missing folder: a bare checkout lacks ../shared itself.
  std::filesystem::path path(ZENEA_SHARED_DATA_DIR);
  if (!std::filesystem::exists(path))
    return "no test data folder " + path.lexically_normal().string() +
           " (README, \"Data and licences\")";
  for (const auto& part : std::filesystem::path(relative)) {
    path /= part;
    if (!std::filesystem::exists(path))
      return "no " + path.lexically_normal().string() + " in the test data folder";
  }
  return "";
}

std::filesystem::path source_dir(const std::string& relative) {
  return std::filesystem::path(ZENEA_SOURCE_DIR) / relative;
}

std::filesystem::path scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const auto dir = std::filesystem::path(ZENEA_BINARY_DIR) / "test_scratch" /
                   (std::string(info->test_suite_name()) + "." + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

CommandResult run_cli(const std::string& arguments) {
  const std::string command = std::string("'") + ZENEA_CLI + "' " + arguments + " 2>&1";
  CommandResult result;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return {127, "popen failed"};
  std::array<char, 4096> buffer{};
  std::size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    result.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
  return result;
}

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace zenea::test
