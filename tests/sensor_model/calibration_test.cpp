#include "sensor_model/calibration.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::sensor {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

Calibration shared(const std::string& name) {
  return load_calibration(test::shared_data("hdl64e_calibration/" + name));
}

bool has_warning(const Calibration& calibration, const std::string& text) {
  for (const std::string& warning : calibration.warnings)
    if (warning.find(text) != std::string::npos) return true;
  return false;
}

// Relative agreement at the level of the cm/degree conversion's double rounding.
void expect_close(double a, double b, const std::string& what) {
  EXPECT_LE(std::abs(a - b), 1e-12 * std::max(std::abs(a), std::abs(b)) + 1e-15) << what;
}

TEST(Calibration, LoadsEveryRealFileWith64LasersInIdOrder) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  for (const char* name :
       {"ros_64e_s2.1-sztaki.yaml", "ros_64e_s3-xiesc.yaml", "ros_64e_utexas.yaml",
        "ros_tests_64e_s2.1-sztaki.xml", "veloview_HDL-64.xml"}) {
    const Calibration calibration = shared(name);
    ASSERT_EQ(calibration.lasers.size(), 64u) << name;
    for (int i = 0; i < 64; ++i) EXPECT_EQ(calibration.lasers[i].laser_id, i) << name;
    EXPECT_DOUBLE_EQ(calibration.distance_resolution_m, 0.002) << name;
    EXPECT_THAT(calibration.source, HasSubstr(name));
  }
}

TEST(Calibration, DbXmlCentimetresAndDegreesAreConvertedToSi) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  // ros_tests_64e_s2.1-sztaki.xml, laser 0: rotCorrection_ -7.1559157 deg, vertCorrection_
  // -8.7686234 deg, distCorrection_ 151.95264 cm, focalDistance_ 1200 cm, focalSlope_ 1.4.
  const LaserCalibration l = shared("ros_tests_64e_s2.1-sztaki.xml").lasers[0];
  constexpr double kDeg = std::numbers::pi / 180.0;
  EXPECT_NEAR(l.rot_correction_rad, -7.1559157 * kDeg, 1e-15);
  EXPECT_NEAR(l.vert_correction_rad, -8.7686234 * kDeg, 1e-15);
  EXPECT_NEAR(l.dist_correction_m, 1.5195264, 1e-15);
  EXPECT_NEAR(l.dist_correction_x_m, 1.5500304, 1e-15);
  EXPECT_NEAR(l.dist_correction_y_m, 1.5231381, 1e-15);
  EXPECT_NEAR(l.vert_offset_correction_m, 0.19548199, 1e-15);
  EXPECT_NEAR(l.horiz_offset_correction_m, 0.025999999, 1e-15);
  EXPECT_NEAR(l.focal_distance_m, 12.0, 1e-13);
  EXPECT_DOUBLE_EQ(l.focal_slope, 1.4);
  EXPECT_TRUE(l.two_pt_correction_available);
  EXPECT_EQ(l.min_intensity, 0);
  EXPECT_EQ(l.max_intensity, 235);
  // VeloView's file: distLSB_ 0.2 cm, focalDistance_ 1700 cm, ids written as "0.0".
  const Calibration veloview = shared("veloview_HDL-64.xml");
  EXPECT_NEAR(veloview.lasers[0].focal_distance_m, 17.0, 1e-12);
  EXPECT_NEAR(veloview.lasers[0].dist_correction_m, 1.238, 1e-15);
}

TEST(Calibration, SztakiYamlAndXmlHaveIdenticalGeometry) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const Calibration yaml = shared("ros_64e_s2.1-sztaki.yaml");
  const Calibration xml = shared("ros_tests_64e_s2.1-sztaki.xml");
  ASSERT_EQ(yaml.lasers.size(), xml.lasers.size());
  for (std::size_t i = 0; i < yaml.lasers.size(); ++i) {
    const LaserCalibration& a = yaml.lasers[i];
    const LaserCalibration& b = xml.lasers[i];
    const std::string laser = "laser " + std::to_string(i) + " ";
    expect_close(a.rot_correction_rad, b.rot_correction_rad, laser + "rot_correction");
    expect_close(a.vert_correction_rad, b.vert_correction_rad, laser + "vert_correction");
    expect_close(a.dist_correction_m, b.dist_correction_m, laser + "dist_correction");
    expect_close(a.dist_correction_x_m, b.dist_correction_x_m, laser + "dist_correction_x");
    expect_close(a.dist_correction_y_m, b.dist_correction_y_m, laser + "dist_correction_y");
    expect_close(a.vert_offset_correction_m, b.vert_offset_correction_m, laser + "vert_offset");
    expect_close(a.horiz_offset_correction_m, b.horiz_offset_correction_m, laser + "horiz_offset");
    expect_close(a.focal_distance_m, b.focal_distance_m, laser + "focal_distance");
    expect_close(a.focal_slope, b.focal_slope, laser + "focal_slope");
    EXPECT_EQ(a.two_pt_correction_available, b.two_pt_correction_available) << laser;
  }
  EXPECT_EQ(yaml.ring_of_laser(), xml.ring_of_laser());
}

TEST(Calibration, SztakiYamlIntensityShiftIsDetectedFromTheYamlAlone) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const Calibration yaml = shared("ros_64e_s2.1-sztaki.yaml");
  ASSERT_EQ(yaml.warnings.size(), 1u);
  EXPECT_THAT(yaml.warnings[0], AllOf(HasSubstr("ros_64e_s2.1-sztaki.yaml"),
                                      HasSubstr("lasers 0..43"), HasSubstr("intensity shift")));
  // The shifted values are not used: limits fall back to ROS's defaults.
  for (const LaserCalibration& l : yaml.lasers) {
    EXPECT_EQ(l.min_intensity, 0) << l.laser_id;
    EXPECT_EQ(l.max_intensity, 255) << l.laser_id;
  }
  // The S3 xiesc YAML carries the same signature (min_intensity on lasers 0..11 only).
  EXPECT_TRUE(has_warning(shared("ros_64e_s3-xiesc.yaml"), "lasers 0..11"));
  // The xml of the same unit is the truth and needs no warning.
  const Calibration xml = shared("ros_tests_64e_s2.1-sztaki.xml");
  EXPECT_TRUE(xml.warnings.empty());
  EXPECT_EQ(xml.lasers[1].min_intensity, 30);
  EXPECT_EQ(xml.lasers[56].max_intensity, 220);
}

TEST(Calibration, ComparingTheTwoSztakiFilesReportsOnlyTheIntensityMismatch) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const Calibration xml = shared("ros_tests_64e_s2.1-sztaki.xml");
  std::size_t expected = 0;
  for (const LaserCalibration& l : xml.lasers)
    expected += (l.min_intensity != 0 ? 1 : 0) + (l.max_intensity != 255 ? 1 : 0);
  const auto differences = compare_calibrations(shared("ros_64e_s2.1-sztaki.yaml"), xml);
  EXPECT_EQ(differences.size(), expected);
  for (const std::string& line : differences) EXPECT_THAT(line, HasSubstr("_intensity"));
  EXPECT_THAT(differences, ::testing::Contains("laser 1 min_intensity: 0 vs 30"));
}

TEST(Calibration, RawYamlIntensitiesDifferFromTheXmlByTheDocumentedShift) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  // Without the reset, the YAML's min_intensity of laser k is the xml's k-th non-zero value:
  // proven here on the raw text so that the detection rule is grounded in the real defect.
  const Calibration xml = shared("ros_tests_64e_s2.1-sztaki.xml");
  std::vector<int> nonzero;
  for (const LaserCalibration& l : xml.lasers)
    if (l.min_intensity != 0) nonzero.push_back(l.min_intensity);
  ASSERT_EQ(nonzero.size(), 44u);
  const std::string text =
      test::read_text(test::shared_data("hdl64e_calibration/ros_64e_s2.1-sztaki.yaml"));
  std::size_t position = 0;
  for (const int value : nonzero) {
    position = text.find("min_intensity: ", position);
    ASSERT_NE(position, std::string::npos);
    position += 15;
    EXPECT_EQ(std::stoi(text.substr(position)), value);
  }
  EXPECT_EQ(text.find("min_intensity: ", position), std::string::npos);
}

TEST(Calibration, UtexasTwoPointFlagWithoutCorrectionsIsReported) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const Calibration utexas = shared("ros_64e_utexas.yaml");
  EXPECT_TRUE(has_warning(utexas, "dist_correction_y are both 0 for lasers 0..63;"));
  EXPECT_FALSE(has_warning(utexas, "intensity shift"));
  EXPECT_TRUE(utexas.lasers[0].two_pt_correction_available);  // kept as ROS reads it
}

TEST(Calibration, DbXmlTwoPointCorrectionNeedsBothCorrections) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  std::string text =
      test::read_text(test::shared_data("hdl64e_calibration/ros_tests_64e_s2.1-sztaki.xml"));
  const std::string x_of_laser0 = "<distCorrectionX_>155.00304</distCorrectionX_>";
  text.replace(text.find(x_of_laser0), x_of_laser0.size(),
               "<distCorrectionX_>0</distCorrectionX_>");
  const Calibration calibration = parse_db_xml(text, "edited.xml");
  EXPECT_FALSE(calibration.lasers[0].two_pt_correction_available);
  EXPECT_TRUE(calibration.lasers[1].two_pt_correction_available);
}

TEST(Calibration, RingsSortLasersByElevationLowestFirst) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const Calibration calibration = shared("ros_tests_64e_s2.1-sztaki.xml");
  const std::vector<int> ring = calibration.ring_of_laser();
  ASSERT_EQ(ring.size(), 64u);
  std::vector<bool> used(64, false);
  for (int a = 0; a < 64; ++a) {
    ASSERT_GE(ring[a], 0);
    ASSERT_LT(ring[a], 64);
    EXPECT_FALSE(used[ring[a]]) << "ring " << ring[a] << " twice";
    used[ring[a]] = true;
    for (int b = 0; b < 64; ++b) {
      if (calibration.lasers[a].vert_correction_rad < calibration.lasers[b].vert_correction_rad) {
        EXPECT_LT(ring[a], ring[b]) << a << " " << b;
      }
    }
  }
  Calibration tied;
  tied.lasers.resize(3);
  tied.lasers[0].vert_correction_rad = 0.1;
  tied.lasers[1].vert_correction_rad = -0.1;
  tied.lasers[2].vert_correction_rad = 0.1;
  EXPECT_EQ(tied.ring_of_laser(), (std::vector<int>{1, 0, 2}));
}

TEST(Calibration, XmlToYamlToXmlRoundTripKeepsEveryField) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const Calibration original = shared("ros_tests_64e_s2.1-sztaki.xml");
  const auto dir = test::scratch_dir();
  write_ros_yaml(original, dir / "unit.yaml");
  const Calibration yaml = load_calibration(dir / "unit.yaml");
  EXPECT_TRUE(yaml.warnings.empty());
  EXPECT_THAT(compare_calibrations(original, yaml), ::testing::IsEmpty());
  write_db_xml(yaml, dir / "unit.xml");
  const Calibration xml = load_calibration(dir / "unit.xml");
  EXPECT_TRUE(xml.warnings.empty());
  EXPECT_THAT(compare_calibrations(original, xml), ::testing::IsEmpty());
  // YAML numbers are written as the shortest exact text: YAML -> YAML is bit-exact.
  write_ros_yaml(yaml, dir / "again.yaml");
  const Calibration again = load_calibration(dir / "again.yaml");
  for (int i = 0; i < 64; ++i)
    EXPECT_EQ(again.lasers[i].rot_correction_rad, yaml.lasers[i].rot_correction_rad);
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    EXPECT_THAT(entry.path().filename().string(), ::testing::Not(HasSubstr(".tmp-")));
}

TEST(Calibration, YamlToXmlToYamlRoundTripKeepsEveryField) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  for (const char* name : {"ros_64e_s3-xiesc.yaml", "ros_64e_s2.1-sztaki.yaml"}) {
    const Calibration original = shared(name);
    const auto dir = test::scratch_dir();
    write_db_xml(original, dir / "unit.xml");
    write_ros_yaml(load_calibration(dir / "unit.xml"), dir / "unit.yaml");
    EXPECT_THAT(compare_calibrations(original, load_calibration(dir / "unit.yaml")),
                ::testing::IsEmpty())
        << name;
  }
}

TEST(Calibration, WritersRejectUnwritablePathsAndUnknownExtensions) {
  const auto dir = test::scratch_dir();
  { std::ofstream(dir / "file") << "x"; }
  // The parent is a regular file: nothing can be written there, and nothing is left behind.
  EXPECT_THROW(write_ros_yaml(default_hdl64e_calibration(), dir / "file" / "out.yaml"),
               std::exception);
  EXPECT_THROW(write_db_xml(default_hdl64e_calibration(), dir / "file" / "out.xml"),
               std::exception);
  EXPECT_THAT([&] { write_calibration(default_hdl64e_calibration(), dir / "out.txt"); },
              ::testing::ThrowsMessage<ConfigError>(HasSubstr("unknown extension '.txt'")));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir),
                          std::filesystem::directory_iterator()),
            1);
}

TEST(Calibration, ShippedDefaultIsTheSztakiXmlEmbeddedInTheLibrary) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const Calibration& calibration = default_hdl64e_calibration();
  ASSERT_EQ(calibration.lasers.size(), 64u);
  EXPECT_TRUE(calibration.warnings.empty());
  EXPECT_THAT(calibration.source, HasSubstr("built-in"));
  EXPECT_THAT(compare_calibrations(calibration, shared("ros_tests_64e_s2.1-sztaki.xml")),
              ::testing::IsEmpty());
  EXPECT_NO_THROW(require_laser_count(calibration, 64, "HDL-64E"));
  EXPECT_THROW(require_laser_count(calibration, 32, "HDL-32E"), InputError);
}

// The bad-file corpus: every error path, with the message it must give.
struct BadFile {
  const char* file;
  const char* message;
};

class BadCalibrationFile : public ::testing::TestWithParam<BadFile> {};

TEST_P(BadCalibrationFile, IsRejectedWithAMessageNamingFileLaserAndField) {
  const auto path = test::source_dir("tests/data/calibration") / GetParam().file;
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  try {
    load_calibration(path);
    FAIL() << "accepted " << path;
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr(GetParam().file), HasSubstr(GetParam().message)));
  }
}

INSTANTIATE_TEST_SUITE_P(
    Corpus, BadCalibrationFile,
    ::testing::Values(
        BadFile{"empty.yaml", "empty calibration file"},
        BadFile{"empty.xml", "empty calibration file"}, BadFile{"not_yaml.yaml", "not valid YAML"},
        BadFile{"binary_garbage.yaml", "not valid YAML"},
        BadFile{"scalar.yaml", "expected a YAML map"},
        BadFile{"wrong_laser_count.yaml", "15 laser entries; expected 64 (HDL-64E)"},
        BadFile{"num_lasers_mismatch.yaml", "lasers: 16 entries but num_lasers is 64"},
        BadFile{"missing_num_lasers.yaml", "num_lasers: required field missing"},
        BadFile{"missing_field.yaml", "line 9: laser 5: vert_correction: required field missing"},
        BadFile{"nan.yaml", "laser 3: rot_correction: expected a finite number, got '.nan'"},
        BadFile{"non_numeric.yaml",
                "laser 7: dist_correction: expected a finite number, got 'abc'"},
        BadFile{"duplicate_id.yaml", "laser 4: laser_id: duplicate id 4 (first at line 8)"},
        BadFile{"id_out_of_range.yaml", "laser 16: laser_id: 16 is outside 0..15"},
        BadFile{"fractional_id.yaml", "laser_id: expected an integer"},
        BadFile{"duplicate_field.yaml", "laser 6: focal_slope: duplicate field"},
        BadFile{"bad_intensity.yaml", "laser 11: max_intensity: expected 0..255, got '300'"},
        BadFile{"bad_bool.yaml", "laser 12: two_pt_correction_available: expected true or false"},
        BadFile{"degrees_as_radians.yaml", "laser 1: vert_correction: -8.3563347 is outside"},
        BadFile{"centimetres_as_metres.yaml", "laser 0: dist_correction: 151.95264 is outside"},
        BadFile{"bad_resolution.yaml", "distance_resolution"},
        BadFile{"lasers_not_list.yaml", "lasers: expected a list of laser entries"},
        BadFile{"laser_not_map.yaml", "lasers[8]: expected a map of fields"},
        BadFile{"not_xml.xml", "not valid XML"}, BadFile{"xml_truncated.xml", "not valid XML"},
        BadFile{"not_db.xml", "no <boost_serialization><DB> element"},
        BadFile{"xml_wrong_laser_count.xml", "15 laser entries; expected 64"},
        BadFile{"xml_missing_field.xml", "laser 5: vertCorrection_: required field missing"},
        BadFile{"xml_nan.xml", "laser 3: rotCorrection_: expected a finite number, got 'nan'"},
        BadFile{"xml_non_numeric.xml", "laser 7: distCorrection_: expected a finite number"},
        BadFile{"xml_duplicate_id.xml", "laser 4: laser_id: duplicate id 4"},
        BadFile{"xml_id_out_of_range.xml", "laser 64: laser_id: 64 is outside 0..15"},
        BadFile{"xml_degrees_out_of_range.xml", "laser 2: vert_correction"},
        BadFile{"xml_count_mismatch.xml", "points_: <count> says 17 but there are 16"},
        BadFile{"xml_min_intensity_length.xml", "minIntensity_: 10 items for 16 lasers"},
        BadFile{"xml_bad_max_intensity.xml",
                "laser 6: maxIntensity_: expected an integer in 0..255"},
        BadFile{"xml_missing_points.xml", "DB/points_: required element missing"},
        BadFile{"xml_item_without_px.xml", "points_/item[4]: no <px> element"},
        BadFile{"xml_duplicate_field.xml", "laser 6: focalSlope_: duplicate field"}),
    [](const ::testing::TestParamInfo<BadFile>& param_info) {
      std::string name = param_info.param.file;
      for (char& c : name)
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
      return name;
    });

TEST(Calibration, MissingFileIsAnInputErrorNamingIt) {
  EXPECT_THAT([] { load_calibration("/nonexistent/calib.yaml"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("/nonexistent/calib.yaml")));
}

TEST(Calibration, DefaultedYamlFieldsTakeRosDefaults) {
  // calibration.cc defaults: two_pt_correction_available false, horiz_offset_correction 0,
  // min_intensity 0, max_intensity 255.
  std::string text = "num_lasers: 16\ndistance_resolution: 0.002\nlasers:\n";
  for (int i = 0; i < 16; ++i)
    text += "- {laser_id: " + std::to_string(i) +
            ", rot_correction: 0, vert_correction: 0.01, dist_correction: 1, dist_correction_x: "
            "1, dist_correction_y: 1, vert_offset_correction: 0.2, focal_distance: 0, "
            "focal_slope: 0}\n";
  const Calibration calibration = parse_ros_yaml(text, "defaults.yaml");
  for (const LaserCalibration& l : calibration.lasers) {
    EXPECT_FALSE(l.two_pt_correction_available);
    EXPECT_EQ(l.horiz_offset_correction_m, 0.0);
    EXPECT_EQ(l.min_intensity, 0);
    EXPECT_EQ(l.max_intensity, 255);
  }
  EXPECT_TRUE(calibration.warnings.empty());
  EXPECT_THROW(require_laser_count(calibration, 64, "HDL-64E"), InputError);
}

}  // namespace
}  // namespace zenea::sensor
