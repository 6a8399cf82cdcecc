#include "sensor_model/point_conversion.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "sensor_model/errors.hpp"
#include "sensor_model/firing_timing.hpp"
#include "sensor_model/packet_codec.hpp"
#include "sensor_model/pcap_io.hpp"
#include "sensor_model/status_cycle.hpp"
#include "tests/test_support.hpp"

namespace zenea::sensor {
namespace {

// rawdata.cc fills its tables at run time with the C library's cosf/sinf; GCC once evaluated
// ours at compile time, correctly rounded, one ulp off glibc's in ~1.3 % of the entries.
TEST(RotationTables, HoldTheCLibrarysCosAndSinOfEveryEncoderAngle) {
  const RotationTables& tables = RotationTables::instance();
  volatile float resolution_deg = 0.01f;  // rawdata.h ROTATION_RESOLUTION; volatile: not folded
  for (std::uint16_t r = 0; r < kRotationUnitsPerTurn; ++r) {
    const float degrees = resolution_deg * static_cast<float>(r);
    const auto rotation =
        static_cast<float>(static_cast<double>(degrees) * std::numbers::pi / 180.0);
    ASSERT_EQ(tables.cos_rot[r], std::cos(rotation)) << "rotation " << r;
    ASSERT_EQ(tables.sin_rot[r], std::sin(rotation)) << "rotation " << r;
  }
}

Calibration uniform_calibration(const LaserCalibration& prototype, std::size_t lasers = 64) {
  Calibration calibration;
  calibration.source = "test";
  for (std::size_t i = 0; i < lasers; ++i) {
    LaserCalibration laser = prototype;
    laser.laser_id = static_cast<int>(i);
    laser.vert_correction_rad = prototype.vert_correction_rad + 0.001 * static_cast<double>(i);
    calibration.lasers.push_back(laser);
  }
  return calibration;
}

TEST(PointConversion, AxesFollowRos) {
  const PointConverter converter(uniform_calibration({}));
  Point p;
  // Encoder 90 deg turns clockwise seen from above: the beam points right, -y in ROS.
  ASSERT_TRUE(converter.convert_return(0, 9000, 5000, 10, p));
  EXPECT_NEAR(p.x_m, 0.0f, 1e-6f);
  EXPECT_NEAR(p.y_m, -10.0f, 1e-5f);
  EXPECT_NEAR(p.z_m, 0.0f, 1e-6f);
  ASSERT_TRUE(converter.convert_return(0, 0, 5000, 10, p));
  EXPECT_NEAR(p.x_m, 10.0f, 1e-5f);
  EXPECT_NEAR(p.y_m, 0.0f, 1e-6f);
}

// Reference values computed by hand (in double, with Python) from the formulas of ROS
// rawdata.cc: d = 21.5, xx = 14.346028, yy = 15.896217, dcx = +0.00944697, dcy = -0.00791327.
TEST(PointConversion, MatchesHandComputedRosFormulaWithTwoPointAndIntensityCorrection) {
  LaserCalibration laser;
  laser.rot_correction_rad = 0.05;
  laser.vert_correction_rad = -0.1;
  laser.dist_correction_m = 1.5;
  laser.dist_correction_x_m = 1.52;
  laser.dist_correction_y_m = 1.48;
  laser.two_pt_correction_available = true;
  laser.vert_offset_correction_m = 0.2;
  laser.horiz_offset_correction_m = 0.026;
  laser.focal_distance_m = 12.0;
  laser.focal_slope = 1.4;
  laser.min_intensity = 30;
  laser.max_intensity = 235;
  Calibration calibration = uniform_calibration(laser);
  calibration.lasers[7].vert_correction_rad = -0.1;
  const PointConverter converter(calibration);
  Point p;
  ASSERT_TRUE(converter.convert_return(7, 4500, 10000, 100, p));
  EXPECT_NEAR(p.x_m, 15.890378, 2e-5);
  EXPECT_NEAR(p.y_m, -14.352334, 2e-5);
  EXPECT_NEAR(p.z_m, -1.946628, 2e-5);
  // 100 + 1.4 * |256 (1 - 12/13100)^2 - 256 (1 - 10000/65535)^2| (ROS's metre/cm quirk);
  // with the manual's cm units it would be 138.378.
  EXPECT_NEAR(p.intensity, 200.37545, 1e-3);
  EXPECT_EQ(p.laser, 7);

  // Without the two-point correction the point moves by dcx/dcy along the beam.
  calibration.lasers[7].two_pt_correction_available = false;
  Point q;
  ASSERT_TRUE(PointConverter(calibration).convert_return(7, 4500, 10000, 100, q));
  EXPECT_GT(std::hypot(p.x_m - q.x_m, p.y_m - q.y_m), 0.005);

  // Clamped to [min_intensity, max_intensity].
  ASSERT_TRUE(converter.convert_return(7, 4500, 10000, 250, p));
  EXPECT_EQ(p.intensity, 235.0f);
  calibration.lasers[7].focal_slope = 0.0;
  ASSERT_TRUE(PointConverter(calibration).convert_return(7, 4500, 10000, 5, p));
  EXPECT_EQ(p.intensity, 30.0f);
}

TEST(PointConversion, RangeFilterActsOnTheDistanceBeforeTwoPointCorrection) {
  LaserCalibration laser;
  laser.dist_correction_m = 0.30;
  laser.dist_correction_x_m = 0.10;  // at short range pulls the corrected x distance below 0.4
  laser.dist_correction_y_m = 0.10;
  laser.two_pt_correction_available = true;
  const PointConverter converter(uniform_calibration(laser));
  Point p;
  EXPECT_FALSE(converter.convert_return(0, 0, 0, 10, p));      // raw 0 = no return
  EXPECT_FALSE(converter.convert_return(0, 0, 49, 10, p));     // 0.398 m < 0.4
  ASSERT_TRUE(converter.convert_return(0, 0, 51, 10, p));      // 0.402 m kept
  EXPECT_LT(std::hypot(p.x_m, p.y_m), 0.4);                    // although it lands closer
  EXPECT_FALSE(converter.convert_return(0, 0, 65000, 10, p));  // 130.3 m > 130
  EXPECT_THROW(PointConverter(uniform_calibration(laser), SensorModel::kHdl64e,
                              ConversionConfig{.min_range_m = 5, .max_range_m = 1}),
               ConfigError);
  EXPECT_THROW(PointConverter(uniform_calibration(laser, 32)), ConfigError);
}

TEST(PointConversion, RingsFollowElevation) {
  LaserCalibration laser;
  Calibration calibration = uniform_calibration(laser);
  std::swap(calibration.lasers[0].vert_correction_rad, calibration.lasers[63].vert_correction_rad);
  const PointConverter converter(calibration);
  Point p;
  ASSERT_TRUE(converter.convert_return(0, 0, 1000, 0, p));
  EXPECT_EQ(p.ring, 63);
  ASSERT_TRUE(converter.convert_return(63, 0, 1000, 0, p));
  EXPECT_EQ(p.ring, 0);
  ASSERT_TRUE(converter.convert_return(5, 0, 1000, 0, p));
  EXPECT_EQ(p.ring, 5);
}

DataPacket full_packet(bool dual) {
  DataPacket packet;
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    packet.blocks[b].block_id = b % 2 == 0 ? kUpperBlockId : kLowerBlockId;
    packet.blocks[b].rotation_raw = static_cast<std::uint16_t>(35990 + 17 * (b / (dual ? 4 : 2)));
    packet.blocks[b].rotation_raw %= 36000;
    for (std::size_t j = 0; j < kLasersPerBlock; ++j) {
      packet.blocks[b].returns[j] = {static_cast<std::uint16_t>(2000 + 10 * j + b), 50};
    }
  }
  return packet;
}

TEST(PointConversion, PacketPointsCarryFiringStampsLasersAndReturns) {
  const PointConverter converter(uniform_calibration({}));
  std::vector<Point> points;
  converter.convert_packet(full_packet(false), 100.0, points);
  ASSERT_EQ(points.size(), 384u);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::size_t b = i / 32, j = i % 32;
    EXPECT_EQ(points[i].laser, j + (b % 2 == 1 ? 32 : 0));
    EXPECT_DOUBLE_EQ(points[i].stamp_s, 100.0 + firing_time_offset_s(SensorModel::kHdl64e,
                                                                     ReturnMode::kStrongest, b, j));
    EXPECT_EQ(points[i].return_index, 0);
  }
  // Dual: second returns equal to the first are dropped (VeloView), the others kept as index 1.
  DataPacket dual = full_packet(true);
  for (std::size_t b = 2; b < kBlocksPerPacket; b += 4) {
    for (std::size_t j = 0; j < 32; ++j) {
      dual.blocks[b].returns[j] = dual.blocks[b - 2].returns[j];
      dual.blocks[b + 1].returns[j] = dual.blocks[b - 1].returns[j];
    }
  }
  dual.blocks[6].returns[3].distance_raw = 9000;
  points.clear();
  converter.convert_packet(dual, 1.0, points);
  ASSERT_EQ(points.size(), 6u * 32 + 1);
  const auto second = std::find_if(points.begin(), points.end(),
                                   [](const Point& p) { return p.return_index == 1; });
  ASSERT_NE(second, points.end());
  EXPECT_EQ(second->laser, 3);
  // Block 6 is firing 1, whose first return (block 4, laser 3) is point 64 + 3.
  EXPECT_EQ(second->stamp_s, points[64 + 3].stamp_s);
  points.clear();
  PointConverter(uniform_calibration({}), SensorModel::kHdl64e,
                 ConversionConfig{.drop_duplicate_second_return = false})
      .convert_packet(dual, 1.0, points);
  EXPECT_EQ(points.size(), 384u);
}

// The real captures decode to plausible clouds: every point inside the range window, beams at
// the manuals' elevations, per-point stamps inside the packet's firing window.
TEST(PointConversion, RealHdl32eAndVlp16CapturesGivePlausibleClouds) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  struct Case {
    std::string file;
    SensorModel model;
    Calibration calibration;
  };
  const std::vector<Case> cases{{"veloview_monterey-first-100-packets_HDL-32E.pcap",
                                 SensorModel::kHdl32e, hdl32e_calibration()},
                                {"veloview_vlp-16-test-90deg-1-50-frames_VLP-16.pcap",
                                 SensorModel::kVlp16, vlp16_calibration()}};
  for (const Case& c : cases) {
    const PointConverter converter(c.calibration, c.model);
    PcapReader reader(test::shared_data("pcap_hdl32e_vlp16/" + c.file));
    CapturedPacket captured;
    std::vector<Point> points;
    std::size_t packets = 0, implausible = 0;
    while (reader.next(captured)) {
      const DataPacket packet = decode_packet(captured.payload);
      const std::size_t before = points.size();
      converter.convert_packet(packet, 10.0, points);
      for (std::size_t i = before; i < points.size(); ++i) {
        const Point& p = points[i];
        const double range = std::sqrt(p.x_m * p.x_m + p.y_m * p.y_m + p.z_m * p.z_m);
        const double elevation = std::asin(p.z_m / range);
        const double expected = c.calibration.lasers[p.laser].vert_correction_rad;
        const bool plausible = range >= 0.39 && range <= 130.1 &&
                               std::abs(elevation - expected) <= 0.002 + 0.015 / range &&
                               p.stamp_s >= 10.0 &&
                               p.stamp_s < 10.0 + packet_period_s(c.model, ReturnMode::kStrongest);
        if (!plausible) ++implausible;
      }
      ++packets;
    }
    EXPECT_EQ(implausible, 0u) << c.file;
    EXPECT_GT(points.size(), packets * 100) << c.file;
  }
}

// Acceptance (issue 2): an HDL-64E stream written by the encoder, with the status cycle, decodes
// to the same points, and its status cycle gives back the calibration it was written with.
TEST(PointConversion, EncodedHdl64eStreamDecodesToTheSamePointsAndCalibration) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const Calibration calibration =
      load_calibration(test::shared_data("hdl64e_calibration/ros_64e_s2.1-sztaki.yaml"));
  const StatusCycleWriter status(calibration);
  const PointConverter converter(calibration);
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> distance(0, 50000);
  StatusCycleReader reader;
  std::vector<Point> expected, decoded;
  std::vector<DataPacket> packets;
  const std::size_t count = kStatusSequencePackets + 16;
  for (std::size_t n = 0; n < count; ++n) {
    DataPacket packet;
    for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
      packet.blocks[b].block_id = b % 2 == 0 ? kUpperBlockId : kLowerBlockId;
      packet.blocks[b].rotation_raw = static_cast<std::uint16_t>((17 * (6 * n + b / 2)) % 36000);
      for (auto& r : packet.blocks[b].returns) {
        r = {static_cast<std::uint16_t>(distance(rng)), static_cast<std::uint8_t>(rng())};
      }
    }
    packet.stamp_us_since_hour = static_cast<std::uint32_t>(288 * n);
    const StatusBytes bytes = status.bytes_for_packet(n, status_time_from_unix(1.7e9));
    packet.status_type = bytes.type;
    packet.status_value = bytes.value;
    converter.convert_packet(packet, 1e-6 * packet.stamp_us_since_hour, expected);

    const DataPacket again = decode_packet(encode_packet(packet));
    reader.feed(again);
    converter.convert_packet(again, 1e-6 * again.stamp_us_since_hour, decoded);
    if (n % 97 == 0) packets.push_back(again);
  }
  ASSERT_EQ(decoded.size(), expected.size());
  EXPECT_GT(decoded.size(), count * 300);
  std::size_t differing = 0;
  for (std::size_t i = 0; i < decoded.size(); ++i) {
    const Point &a = decoded[i], &b = expected[i];
    if (a.x_m != b.x_m || a.y_m != b.y_m || a.z_m != b.z_m || a.intensity != b.intensity ||
        a.stamp_s != b.stamp_s || a.laser != b.laser || a.ring != b.ring) {
      ++differing;
    }
  }
  EXPECT_EQ(differing, 0u);
  // The calibration recovered from the status bytes decodes the stream to within the wire's
  // resolution: 0.005 deg per angle (1.1 cm at 130 m), 0.5 mm per offset, and the two-point
  // slopes (dc - dcX)/22.64 m known to 1 mm, i.e. 0.044 mm per metre of |xx| and of |yy|.
  ASSERT_TRUE(reader.unit_info());
  const PointConverter recovered(reader.unit_info()->calibration);
  for (const DataPacket& packet : packets) {
    std::vector<Point> a, b;
    converter.convert_packet(packet, 0.0, a);
    recovered.convert_packet(packet, 0.0, b);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      const double range = std::hypot(a[i].x_m, a[i].y_m, a[i].z_m);
      EXPECT_LT(std::hypot(a[i].x_m - b[i].x_m, a[i].y_m - b[i].y_m, a[i].z_m - b[i].z_m),
                2 * 0.005 * 3.14159265 / 180 * range + 0.003 + 1e-4 * range);
    }
  }
}

}  // namespace
}  // namespace zenea::sensor
