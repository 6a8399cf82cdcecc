#pragma once
// Paths and helpers shared by the test suites.

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace zenea::test {

/// Real captures in shared_data(): VeloView's HDL-32E and VLP-16 samples.
inline constexpr const char* kHdl32eCapture =
    "pcap_hdl32e_vlp16/veloview_monterey-first-100-packets_HDL-32E.pcap";
inline constexpr const char* kVlp16Capture =
    "pcap_hdl32e_vlp16/veloview_vlp-16-test-90deg-1-50-frames_VLP-16.pcap";

/// ../shared/data beside the checkout: real calibrations, captures and scans that are not ours,
/// so not in the repository (docs/test-data.md). A bare checkout has none.
std::filesystem::path shared_data(const std::string& relative = "");
/// Empty when shared_data(relative) exists; else says which folder (or file) is missing.
std::string missing_shared_data(const std::string& relative);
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

/// The built `zenea` executable as a child process, for tests that signal it at a chosen point
/// or limit what it may write. Its stdout and stderr go to a file (output()).
class CliProcess {
 public:
  struct Limits {
    /// RLIMIT_FSIZE with SIGXFSZ ignored: writes past this size fail with EFBIG, as on a full
    /// disk.
    std::optional<std::uint64_t> file_size_bytes;
  };
  explicit CliProcess(const std::vector<std::string>& arguments, Limits limits = {});
  ~CliProcess();  // a child still running is killed
  CliProcess(const CliProcess&) = delete;
  CliProcess& operator=(const CliProcess&) = delete;

  pid_t pid() const { return pid_; }
  void send(int signal) const;
  /// Waits for the end: its exit code, or 128 + the signal that ended it (as shells say).
  int wait();
  std::string output() const;

 private:
  pid_t pid_ = -1;
  std::optional<int> status_;
  std::filesystem::path log_;
};

/// Polls `condition` every 10 ms for up to `timeout_s`; true once it holds.
bool eventually(const std::function<bool()>& condition, double timeout_s = 300);

}  // namespace zenea::test

/// Skips the running test (GTEST_SKIP naming the missing folder) when it needs
/// shared_data(relative) and the checkout has no such data beside it.
#define ZENEA_SKIP_WITHOUT_SHARED_DATA(relative)                                  \
  do {                                                                            \
    if (const std::string missing = ::zenea::test::missing_shared_data(relative); \
        !missing.empty())                                                         \
      GTEST_SKIP() << missing;                                                    \
  } while (false)
