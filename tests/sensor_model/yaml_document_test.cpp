// Duplicate keys and empty documents are errors naming the file and the line, in every YAML the
// tools read: calibrations here, scenarios and routes in their own suites.

#include "sensor_model/yaml_document.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "sensor_model/calibration.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::sensor {
namespace {

using ::testing::HasSubstr;

TEST(YamlDocument, NamesADuplicateKeyAndBothLines) {
  EXPECT_EQ(yaml_document_problem(YAML::Load("a: 1\nb:\n  c: 2\n  c: 3\n")),
            "line 4: key 'c' given twice (first on line 3)");
  EXPECT_EQ(yaml_document_problem(YAML::Load("run: {laps: 1}\nseed: 2\nrun: {laps: 3}\n")),
            "line 3: key 'run' given twice (first on line 1)");
  EXPECT_EQ(yaml_document_problem(YAML::Load("- {x: 1, x: 2}\n")),
            "line 1: key 'x' given twice (first on line 1)");
}

TEST(YamlDocument, AnEmptyOrCommentOnlyFileIsNotADocument) {
  EXPECT_EQ(yaml_document_problem(YAML::Load("")), "empty file (no YAML document)");
  EXPECT_EQ(yaml_document_problem(YAML::Load("# nothing but a comment\n")),
            "empty file (no YAML document)");
  EXPECT_EQ(yaml_document_problem(YAML::Load("{}")), "");
  EXPECT_EQ(yaml_document_problem(YAML::Load("a: [1, 1]\nb: {c: 1, d: 1}\n")), "");
}

TEST(YamlDocument, CalibrationWithADuplicateKeyIsRefusedNamingTheFile) {
  const std::string yaml =
      "num_lasers: 1\nnum_lasers: 2\ndistance_resolution: 0.002\nlasers:\n"
      "  - {laser_id: 0, rot_correction: 0.0, vert_correction: 0.0, dist_correction: 0.0,\n"
      "     dist_correction_x: 0.0, dist_correction_y: 0.0, vert_offset_correction: 0.0,\n"
      "     horiz_offset_correction: 0.0, focal_distance: 0.0, focal_slope: 0.0}\n";
  try {
    (void)parse_ros_yaml(yaml, "cal.yaml");
    FAIL() << "a duplicate key was accepted";
  } catch (const InputError& e) {
    // The calibration parser's own check (per field, naming the laser) catches it.
    EXPECT_THAT(e.what(), HasSubstr("cal.yaml"));
    EXPECT_THAT(e.what(), HasSubstr("num_lasers: duplicate field"));
  }
  EXPECT_THROW((void)parse_ros_yaml("", "empty.yaml"), InputError);
}

}  // namespace
}  // namespace zenea::sensor
