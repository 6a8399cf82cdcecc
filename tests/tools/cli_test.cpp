// The `zenea` executable itself: its version, and what it says to a command it does not know.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/test_support.hpp"

namespace zenea {
namespace {

using ::testing::HasSubstr;

TEST(Cli, VersionPrintsTheProjectsVersion) {
  const auto result = test::run_cli("--version");
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_EQ(result.output, "zenea " ZENEA_VERSION "\n");
}

TEST(Cli, AnUnknownCommandIsNamedWithTheCommandsThereAre) {
  const auto result = test::run_cli("bogus");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("unknown command 'bogus'"));
  EXPECT_THAT(result.output, HasSubstr("map, scene, simulate"));
}

TEST(Cli, NoCommandAsksForOne) {
  const auto result = test::run_cli("");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("A subcommand is required"));
}

}  // namespace
}  // namespace zenea
