#include "tests/test_support.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

namespace zenea::test {

std::filesystem::path shared_data(const std::string& relative) {
  return std::filesystem::path(ZENEA_SHARED_DATA_DIR) / relative;
}

std::string missing_shared_data(const std::string& relative) {
  // The folder the test needs, and the outermost one missing: a bare checkout lacks ../shared.
  std::filesystem::path path(ZENEA_SHARED_DATA_DIR);
  if (!std::filesystem::exists(path))
    return "no " + (path / relative).lexically_normal().string() + ": the test data folder " +
           path.lexically_normal().string() + " is absent (docs/test-data.md)";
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

CliProcess::CliProcess(const std::vector<std::string>& arguments, Limits limits) {
  std::string name = (std::filesystem::temp_directory_path() / "zenea-cli-XXXXXX").string();
  const int log = mkstemp(name.data());
  if (log < 0) throw std::runtime_error("mkstemp failed");
  log_ = name;
  std::vector<std::string> words{ZENEA_CLI};
  words.insert(words.end(), arguments.begin(), arguments.end());
  std::vector<char*> argv;
  for (auto& word : words) argv.push_back(word.data());
  argv.push_back(nullptr);
  pid_ = fork();
  if (pid_ < 0) throw std::runtime_error("fork failed");
  if (pid_ == 0) {
    dup2(log, STDOUT_FILENO);
    dup2(log, STDERR_FILENO);
    if (limits.file_size_bytes) {
      std::signal(SIGXFSZ, SIG_IGN);  // ignored dispositions survive exec
      const rlimit limit{*limits.file_size_bytes, *limits.file_size_bytes};
      setrlimit(RLIMIT_FSIZE, &limit);
    }
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(log);
}

CliProcess::~CliProcess() {
  if (!status_) {
    kill(pid_, SIGKILL);
    wait();
  }
  std::error_code ignored;
  std::filesystem::remove(log_, ignored);
}

void CliProcess::send(int signal) const { kill(pid_, signal); }

int CliProcess::wait() {
  if (!status_) {
    int status = 0;
    while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    status_ = status;
  }
  return WIFEXITED(*status_) ? WEXITSTATUS(*status_) : 128 + WTERMSIG(*status_);
}

std::string CliProcess::output() const { return read_text(log_); }

bool eventually(const std::function<bool()>& condition, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!condition()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

}  // namespace zenea::test
