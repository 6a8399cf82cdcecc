// `zenea calib convert|show|compare` end to end, through the built executable.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "sensor_model/calibration.hpp"
#include "tests/test_support.hpp"

namespace zenea {
namespace {

using ::testing::HasSubstr;

std::string shared_calibration(const std::string& name) {
  return "'" + test::shared_data("hdl64e_calibration/" + name).string() + "'";
}

TEST(CalibCommand, HelpListsTheSubcommands) {
  const auto result = test::run_cli("calib --help");
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("convert"));
  EXPECT_THAT(result.output, HasSubstr("compare"));
  EXPECT_EQ(test::run_cli("calib convert --help").exit_code, 0);
}

TEST(CalibCommand, ConvertsXmlToYamlAndBackByExtension) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const auto dir = test::scratch_dir();
  const auto yaml = dir / "unit.yaml";
  const auto xml = dir / "unit.xml";
  auto result =
      test::run_cli("calib convert " + shared_calibration("ros_tests_64e_s2.1-sztaki.xml") + " '" +
                    yaml.string() + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.output, ::testing::Not(HasSubstr("warning")));
  result = test::run_cli("calib convert '" + yaml.string() + "' '" + xml.string() + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const auto original = sensor::load_calibration(
      test::shared_data("hdl64e_calibration/ros_tests_64e_s2.1-sztaki.xml"));
  EXPECT_THAT(sensor::compare_calibrations(original, sensor::load_calibration(yaml)),
              ::testing::IsEmpty());
  EXPECT_THAT(sensor::compare_calibrations(original, sensor::load_calibration(xml)),
              ::testing::IsEmpty());
}

TEST(CalibCommand, ConvertReportsWhatTheOutputFormatCannotHold) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  // db.xml has no two_pt flag (it follows from the corrections): utexas's "true with zero
  // corrections" cannot survive, and the converter says so.
  const auto out = test::scratch_dir() / "utexas.xml";
  const auto result = test::run_cli("calib convert " + shared_calibration("ros_64e_utexas.yaml") +
                                    " '" + out.string() + "'");
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_THAT(result.output,
              HasSubstr("does not preserve laser 0 two_pt_correction_available: true vs false"));
  EXPECT_THAT(result.output, HasSubstr("and 59 more"));
}

TEST(CalibCommand, RejectsBadInputAndUnknownOutputExtension) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const auto dir = test::scratch_dir();
  auto result = test::run_cli("calib convert '" +
                              test::source_dir("tests/data/calibration/nan.yaml").string() + "' '" +
                              (dir / "out.xml").string() + "'");
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_THAT(result.output, HasSubstr("laser 3: rot_correction"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out.xml"));
  result = test::run_cli("calib convert " + shared_calibration("ros_64e_utexas.yaml") + " '" +
                         (dir / "out.txt").string() + "'");
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_THAT(result.output, HasSubstr("unknown extension '.txt'"));
}

TEST(CalibCommand, ShowPrintsTheTableAndTheWarnings) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  auto result = test::run_cli("calib show " + shared_calibration("ros_64e_s2.1-sztaki.yaml"));
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("64 lasers"));
  EXPECT_THAT(result.output, HasSubstr("1 warnings"));
  EXPECT_THAT(result.output, HasSubstr("intensity shift"));
  result = test::run_cli("calib show");
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("built-in"));
  EXPECT_THAT(result.output, HasSubstr("0 warnings"));
}

TEST(CalibCommand, CompareOfTheTwoSztakiFilesReportsTheIntensityMismatch) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  auto result = test::run_cli("calib compare " + shared_calibration("ros_64e_s2.1-sztaki.yaml") +
                              " " + shared_calibration("ros_tests_64e_s2.1-sztaki.xml"));
  EXPECT_EQ(result.exit_code, 3);
  EXPECT_THAT(result.output, HasSubstr("laser 1 min_intensity: 0 vs 30"));
  EXPECT_THAT(result.output, HasSubstr("46 differences"));
  EXPECT_THAT(result.output, ::testing::Not(HasSubstr("vert_correction")));
  result = test::run_cli("calib compare " + shared_calibration("ros_tests_64e_s2.1-sztaki.xml") +
                         " " + shared_calibration("ros_tests_64e_s2.1-sztaki.xml"));
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("0 differences"));
}

}  // namespace
}  // namespace zenea
