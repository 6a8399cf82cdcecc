#include "sensor_model/status_cycle.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::sensor {
namespace {

constexpr double kPi = 3.14159265358979323846;

Calibration sztaki() {
  return load_calibration(test::shared_data("hdl64e_calibration/ros_64e_s2.1-sztaki.yaml"));
}

StatusConfig unit_config() {
  StatusConfig config;
  config.motor_rpm = 900;
  config.return_mode = ReturnMode::kDual;
  config.upper_threshold = 0x12;
  config.lower_threshold = 0x34;
  config.power_level = 0x58;
  config.humidity = 33;
  config.calibration_time = {2011, 6, 15, 10, 20, 30};
  return config;
}

void feed_packets(StatusCycleReader& reader, const StatusCycleWriter& writer, std::uint64_t first,
                  std::uint64_t count, const StatusTime& utc, std::uint64_t skip = ~0ull) {
  for (std::uint64_t n = first; n < first + count; ++n) {
    if (n == skip) continue;
    const StatusBytes bytes = writer.bytes_for_packet(n, utc);
    reader.feed(bytes.type, bytes.value);
  }
}

void expect_calibration_within_wire_resolution(const Calibration& written,
                                               const Calibration& read) {
  ASSERT_EQ(read.lasers.size(), 64u);
  constexpr double kHalfCentiDegree = 0.005 * kPi / 180.0 + 1e-12;
  constexpr double kHalfMillimetre = 0.0005 + 1e-12;
  for (std::size_t i = 0; i < 64; ++i) {
    const LaserCalibration& a = written.lasers[i];
    const LaserCalibration& b = read.lasers[i];
    SCOPED_TRACE("laser " + std::to_string(i));
    EXPECT_EQ(b.laser_id, a.laser_id);
    EXPECT_NEAR(b.vert_correction_rad, a.vert_correction_rad, kHalfCentiDegree);
    EXPECT_NEAR(b.rot_correction_rad, a.rot_correction_rad, kHalfCentiDegree);
    EXPECT_NEAR(b.dist_correction_m, a.dist_correction_m, kHalfMillimetre);
    EXPECT_NEAR(b.dist_correction_x_m, a.dist_correction_x_m, kHalfMillimetre);
    EXPECT_NEAR(b.dist_correction_y_m, a.dist_correction_y_m, kHalfMillimetre);
    EXPECT_NEAR(b.vert_offset_correction_m, a.vert_offset_correction_m, kHalfMillimetre);
    EXPECT_NEAR(b.horiz_offset_correction_m, a.horiz_offset_correction_m, kHalfMillimetre);
    EXPECT_NEAR(b.focal_distance_m, a.focal_distance_m, kHalfMillimetre);
    EXPECT_NEAR(b.focal_slope, a.focal_slope, 0.0005 + 1e-12);
    EXPECT_EQ(b.min_intensity, a.min_intensity);
    EXPECT_EQ(b.max_intensity, a.max_intensity);
    // The wire has no flag: the reader applies gen_calibration.py's rule (X and Y given).
    EXPECT_EQ(b.two_pt_correction_available, std::round(a.dist_correction_x_m * 1000) != 0 &&
                                                 std::round(a.dist_correction_y_m * 1000) != 0);
  }
}

TEST(StatusCycle, FixedEntriesAndUnitMarkerSitWhereTheManualPutsThem) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const StatusCycleWriter writer(sztaki(), unit_config());
  const StatusTime utc{2026, 12, 13, 4, 5, 6};
  const std::string fixed_types = "HMSDNYGTV";
  const int fixed_values[] = {4, 5, 6, 13, 12, 26, 'A', 40, 0x47};
  for (std::size_t n = 0; n < 9; ++n) {
    EXPECT_EQ(writer.bytes_for_packet(16 * 7 + n, utc).type, fixed_types[n]);
    EXPECT_EQ(writer.bytes_for_packet(16 * 7 + n, utc).value, fixed_values[n]);
  }
  const std::uint8_t unit_types[] = {'1', '2', '3', '4', '5', 0xF7, 0xF6};
  const std::uint8_t unit_values[] = {'U', 'N', 'I', 'T', '#', 0x12, 0x34};
  for (std::size_t k = 0; k < 7; ++k) {
    const StatusBytes bytes = writer.bytes_for_packet(4160 * 3 + 9 + k, utc);
    EXPECT_EQ(bytes.type, unit_types[k]);
    EXPECT_EQ(bytes.value, unit_values[k]);
  }
  // Cycle 1 starts laser 0's record: channel number, then vert correction in 0.01 deg.
  EXPECT_EQ(writer.bytes_for_packet(16 + 9, utc).value, 0);
  EXPECT_EQ(writer.bytes_for_packet(16 * 5 + 9, utc).value, 1);
  EXPECT_EQ(writer.rolling_sequence().size(), 260u * 7);
}

TEST(StatusCycle, CalibrationWrittenThroughTheCycleIsReadBackWithinWireResolution) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const Calibration calibration = sztaki();
  const StatusConfig config = unit_config();
  const StatusCycleWriter writer(calibration, config);
  StatusCycleReader reader;
  const StatusTime utc{2026, 12, 13, 4, 5, 6};
  // Start mid-sequence, as a capture does: the first full sequence is decoded.
  feed_packets(reader, writer, 1234, 4160, utc);
  EXPECT_FALSE(reader.unit_info());
  feed_packets(reader, writer, 1234 + 4160, 4160, utc);
  ASSERT_TRUE(reader.unit_info());
  EXPECT_EQ(reader.sequences_decoded(), 1u);
  EXPECT_EQ(reader.sync_losses(), 0u);
  const StatusUnitInfo& info = *reader.unit_info();
  expect_calibration_within_wire_resolution(calibration, info.calibration);
  EXPECT_EQ(info.motor_rpm, 900);
  EXPECT_EQ(info.return_mode, ReturnMode::kDual);
  EXPECT_EQ(info.upper_threshold, 0x12);
  EXPECT_EQ(info.lower_threshold, 0x34);
  EXPECT_EQ(info.power_level, 0x58);
  EXPECT_EQ(info.humidity, 33);
  EXPECT_EQ(info.calibration_time.year, 2011);
  EXPECT_EQ(info.calibration_time.second, 30);
  EXPECT_EQ(info.source_ip, config.source_ip);
  EXPECT_EQ(info.destination_ip, config.destination_ip);
  EXPECT_EQ(info.fov_end_raw, 35999);
  ASSERT_TRUE(reader.time());
  EXPECT_EQ(reader.time()->year, 2026);
  EXPECT_EQ(reader.time()->hour, 4);
  EXPECT_EQ(reader.time()->second, 6);
  EXPECT_EQ(reader.gps_status(), 'A');
  EXPECT_EQ(reader.firmware_version(), 0x47);
}

TEST(StatusCycle, EveryShippedCalibrationRoundTrips) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  for (const std::string file : {"ros_64e_s3-xiesc.yaml", "ros_64e_utexas.yaml",
                                 "ros_tests_64e_s2.1-sztaki.xml", "veloview_HDL-64.xml"}) {
    SCOPED_TRACE(file);
    const Calibration calibration =
        load_calibration(test::shared_data("hdl64e_calibration/" + file));
    const StatusCycleWriter writer(calibration);
    StatusCycleReader reader;
    feed_packets(reader, writer, 0, 4160, {});
    ASSERT_TRUE(reader.unit_info());
    expect_calibration_within_wire_resolution(calibration, reader.unit_info()->calibration);
  }
}

TEST(StatusCycle, DroppedPacketLosesSyncAndTheNextSequenceStillDecodes) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const StatusCycleWriter writer(sztaki(), unit_config());
  StatusCycleReader reader;
  feed_packets(reader, writer, 0, 2 * 4160, {}, 3004);  // a rolling packet lost
  EXPECT_EQ(reader.sync_losses(), 1u);
  ASSERT_TRUE(reader.unit_info());
  EXPECT_EQ(reader.sequences_decoded(), 1u);
  StatusCycleReader reader2;
  feed_packets(reader2, writer, 0, 4160, {}, 16 * 20 + 2);  // a fixed ('S') packet lost
  EXPECT_EQ(reader2.sync_losses(), 1u);
  EXPECT_FALSE(reader2.unit_info());
}

TEST(StatusCycle, RejectsWhatTheWireCannotCarry) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  Calibration calibration = sztaki();
  calibration.lasers[5].focal_distance_m = 40.0;  // 40000 mm > int16
  EXPECT_THROW(StatusCycleWriter{calibration}, ConfigError);
  calibration.lasers.pop_back();
  EXPECT_THROW(StatusCycleWriter{calibration}, ConfigError);
  StatusConfig config;
  config.motor_rpm = 2000;
  EXPECT_THROW(config.validate(), ConfigError);
}

TEST(StatusCycle, UtcCalendarFromUnixTime) {
  const StatusTime t = status_time_from_unix(1700000000.7);  // 2023-11-14 22:13:20 UTC
  EXPECT_EQ(t.year, 2023);
  EXPECT_EQ(t.month, 11);
  EXPECT_EQ(t.day, 14);
  EXPECT_EQ(t.hour, 22);
  EXPECT_EQ(t.minute, 13);
  EXPECT_EQ(t.second, 20);
  const StatusTime leap = status_time_from_unix(951782400.0);  // 2000-02-29 00:00:00
  EXPECT_EQ(leap.month, 2);
  EXPECT_EQ(leap.day, 29);
}

}  // namespace
}  // namespace zenea::sensor
