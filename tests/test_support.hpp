#pragma once
// Paths and helpers shared by the test suites.

#include <filesystem>
#include <string>

namespace zenea::test {

/// Real captures in shared_data(): VeloView's HDL-32E and VLP-16 samples.
inline constexpr const char* kHdl32eCapture =
    "pcap_hdl32e_vlp16/veloview_monterey-first-100-packets_HDL-32E.pcap";
inline constexpr const char* kVlp16Capture =
    "pcap_hdl32e_vlp16/veloview_vlp-16-test-90deg-1-50-frames_VLP-16.pcap";

/// ../shared/data beside the checkout: real calibrations, captures and scans that are not ours,
/// so not in the repository (README, "Data and licences"). A bare checkout has none.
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

}  // namespace zenea::test

/// Skips the running test (GTEST_SKIP naming the missing folder) when it needs
/// shared_data(relative) and the checkout has no such data beside it.
#define ZENEA_SKIP_WITHOUT_SHARED_DATA(relative)                                  \
  do {                                                                            \
    if (const std::string missing = ::zenea::test::missing_shared_data(relative); \
        !missing.empty())                                                         \
      GTEST_SKIP() << missing;                                                    \
  } while (false)
