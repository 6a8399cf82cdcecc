// `zenea eval` on inputs that do not fit: clear errors naming the file, non-zero exit.

#include <gtest/gtest.h>

#include <fstream>

#include "tests/test_support.hpp"

namespace zenea {
namespace {

TEST(EvalCommand, MissingGroundTruthFileIsNamed) {
  const auto dir = test::scratch_dir();
  std::ofstream(dir / "manifest.json") << "{}";
  std::ofstream(dir / "capture.pcap") << "";
  const auto result = test::run_cli("eval '" + dir.string() + "'");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.output.find("ground_truth.bin: missing"), std::string::npos) << result.output;
}

TEST(EvalCommand, NotADirectoryIsRejected) {
  const auto result = test::run_cli("eval '" + (test::scratch_dir() / "nothing").string() + "'");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.output.find("nothing"), std::string::npos) << result.output;
}

TEST(EvalCommand, TruthFromAShorterRunDoesNotMatchTheCapture) {
  const auto dir = test::scratch_dir();
  const auto scenario = test::source_dir("scenarios/plaza_loop.yaml").string();
  ASSERT_EQ(test::run_cli("simulate '" + scenario + "' -o '" + (dir / "long").string() +
                          "' --revolutions 4")
                .exit_code,
            0);
  ASSERT_EQ(test::run_cli("simulate '" + scenario + "' -o '" + (dir / "short").string() +
                          "' --revolutions 2")
                .exit_code,
            0);
  std::filesystem::copy_file(dir / "short/ground_truth.bin", dir / "long/ground_truth.bin",
                             std::filesystem::copy_options::overwrite_existing);
  const auto result = test::run_cli("eval '" + (dir / "long").string() + "'");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.output.find("not from the same run"), std::string::npos) << result.output;
}

}  // namespace
}  // namespace zenea
