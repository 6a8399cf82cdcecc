#include "sensor_model/revolution.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numeric>
#include <random>

#include "sensor_model/errors.hpp"
#include "sensor_model/firing_timing.hpp"
#include "sensor_model/packet_codec.hpp"
#include "sensor_model/status_cycle.hpp"
#include "tests/test_support.hpp"

namespace zenea::sensor {
namespace {

using ::testing::HasSubstr;

using test::kHdl32eCapture;
using test::kVlp16Capture;

// An HDL-64E single-return packet: 6 firings `step` units apart starting at `rotation`, every
// laser at 10 m.
DataPacket hdl64e_packet(int rotation, int step, std::uint32_t stamp_us) {
  DataPacket packet;
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    FiringBlock& block = packet.blocks[b];
    block.block_id = b % 2 == 0 ? kUpperBlockId : kLowerBlockId;
    block.rotation_raw =
        static_cast<std::uint16_t>((rotation + static_cast<int>(b / 2) * step) % 36000);
    for (auto& r : block.returns) r = {5000, 100};
  }
  packet.stamp_us_since_hour = stamp_us;
  return packet;
}

// A stream of HDL-64E packets at 600 RPM: 6 firings of 17.28 units each per 288 us packet.
struct Stream {
  double rotation = 0;
  std::uint32_t stamp_us = 288;
  DataPacket next() {
    const auto packet = hdl64e_packet(static_cast<int>(rotation), 17, stamp_us);
    rotation = std::fmod(rotation + 6 * 17.28, 36000.0);
    stamp_us += 288;
    return packet;
  }
};

RevolutionAssembler assembler(RevolutionConfig config = {}) {
  return RevolutionAssembler(PointConverter(default_hdl64e_calibration()), config);
}

std::vector<Revolution> drain(RevolutionAssembler& a) {
  std::vector<Revolution> out;
  Revolution r;
  while (a.pop(r)) out.push_back(std::move(r));
  return out;
}

TEST(RevolutionAssembler, CutsAtTheWrapAtBlockGranularity) {
  auto a = assembler();
  Stream s;
  s.rotation = 35000;  // starts mid-turn: the first revolution is partial
  for (int i = 0; i < 3 * 348; ++i) a.add(s.next());
  a.finish();
  const auto revolutions = drain(a);
  ASSERT_EQ(revolutions.size(), 2u);
  EXPECT_EQ(a.stats().partial_revolutions, 2u);
  for (const auto& rev : revolutions) {
    EXPECT_NEAR(static_cast<double>(rev.packets), 347.2, 1.0);
    // 64 lasers x 6 firings per packet, all at 10 m; split packets contribute to both sides.
    EXPECT_NEAR(static_cast<double>(rev.points.size()), 347.2 * 384, 2 * 384);
    EXPECT_EQ(rev.dropped_packets, 0u);
    EXPECT_NEAR(rev.end_stamp_s - rev.start_stamp_s, 0.1, 0.001);
  }
  EXPECT_EQ(revolutions[0].index, 0u);
  EXPECT_EQ(revolutions[1].index, 1u);
  EXPECT_NEAR(a.stats().rpm(), 600.0, 0.5);
}

TEST(RevolutionAssembler, KeepsEveryPointOnceWhenKeepingPartials) {
  RevolutionConfig config;
  config.keep_partial_revolutions = true;
  auto a = assembler(config);
  const PointConverter converter(default_hdl64e_calibration());
  Stream s;
  s.rotation = 12345;
  std::vector<Point> all;
  for (int i = 0; i < 1000; ++i) {
    const auto packet = s.next();
    converter.convert_packet(packet, packet.stamp_us_since_hour * 1e-6, all);
    a.add(packet);
  }
  a.finish();
  std::size_t total = 0;
  for (const auto& rev : drain(a)) total += rev.points.size();
  EXPECT_EQ(total, all.size());
  EXPECT_EQ(a.stats().revolutions, 4u);  // partial, 2 complete, partial
}

TEST(RevolutionAssembler, CutAngleStartsEachRevolutionThere) {
  // Without rotation and horizontal offset corrections a point's yaw is -(encoder angle).
  Calibration calibration = default_hdl64e_calibration();
  for (auto& laser : calibration.lasers)
    laser.rot_correction_rad = laser.horiz_offset_correction_m = 0;
  RevolutionConfig config;
  config.cut_azimuth_deg = 90.0;
  RevolutionAssembler a(PointConverter(calibration), config);
  Stream s;
  for (int i = 0; i < 3 * 348; ++i) a.add(s.next());
  a.finish();
  const auto revolutions = drain(a);
  ASSERT_EQ(revolutions.size(), 2u);
  auto past_cut_deg = [](const Point& p) {
    return std::fmod(-std::atan2(p.y_m, p.x_m) * 180.0 / M_PI - 90.0 + 720.0, 360.0);
  };
  auto by_stamp = [](const Point& p, const Point& q) { return p.stamp_s < q.stamp_s; };
  for (const auto& rev : revolutions) {
    const auto [first, last] = std::minmax_element(rev.points.begin(), rev.points.end(), by_stamp);
    EXPECT_LT(past_cut_deg(*first), 0.18) << "one firing (0.17 deg) past the cut at most";
    EXPECT_GT(past_cut_deg(*last), 360.0 - 0.18) << "the last firing before the cut";
    for (const Point& p : rev.points) ASSERT_LT(past_cut_deg(p), 360.0);
  }
  config.cut_azimuth_deg = 360.0;
  EXPECT_THROW(assembler(config), ConfigError);
}

TEST(RevolutionAssembler, ReportsDroppedPacketsAndAzimuthJumps) {
  auto a = assembler();
  Stream s;
  for (int i = 0; i < 500; ++i) {
    const auto packet = s.next();
    if (i >= 200 && i < 205) continue;  // 5 packets lost
    a.add(packet);
  }
  EXPECT_EQ(a.stats().dropped_packets, 5u);
  EXPECT_EQ(a.stats().gaps, 1u);
  EXPECT_EQ(a.stats().azimuth_jumps, 1u);
  EXPECT_EQ(a.stats().packets, 495u);
  a.finish();
  std::size_t dropped_in_revolutions = 0;
  RevolutionConfig keep;
  keep.keep_partial_revolutions = true;
  auto b = assembler(keep);
  Stream t;
  for (int i = 0; i < 500; ++i) {
    const auto packet = t.next();
    if (i != 100) b.add(packet);
  }
  b.finish();
  for (const auto& rev : drain(b)) dropped_in_revolutions += rev.dropped_packets;
  EXPECT_EQ(dropped_in_revolutions, 1u);
}

TEST(RevolutionAssembler, ALongGapEndsTheRevolutionInProgress) {
  // Two stops of a stop-and-go capture, 0.3 s of packets each, 4 s apart: no revolution may
  // join the end of the first stop to the start of the second.
  auto a = assembler();
  Stream s;
  s.rotation = 5000.0;  // each stop starts mid-turn
  for (int i = 0; i < 2 * 1042; ++i) {
    if (i == 1042) {
      s.stamp_us += 4'000'000;
      s.rotation = std::fmod(s.rotation + 12345.0, 36000.0);
    }
    a.add(s.next());
  }
  a.finish();
  const auto revolutions = drain(a);
  ASSERT_EQ(revolutions.size(), 4u);  // 2 whole turns in each stop; the pieces are partial
  for (const auto& revolution : revolutions) {
    EXPECT_LT(revolution.end_stamp_s - revolution.start_stamp_s, 0.101)
        << revolution.index;  // one turn
    EXPECT_GT(revolution.points.size(), 100000u) << revolution.index;
  }
  EXPECT_EQ(a.stats().partial_revolutions, 4u);
  EXPECT_EQ(a.stats().gaps, 1u);
}

TEST(RevolutionAssembler, UnwrapsTheHourlyClock) {
  HourClock clock(7200.0);
  EXPECT_DOUBLE_EQ(clock.unwrap(3'599'999'800), 7200.0 + 3599.9998);
  EXPECT_DOUBLE_EQ(clock.unwrap(88), 10800.0 + 0.000088);
  EXPECT_DOUBLE_EQ(clock.unwrap(376), 10800.0 + 0.000376);

  auto a = assembler();
  Stream s;
  s.stamp_us = 3'600'000'000u - 288 * 500;
  for (int i = 0; i < 1000; ++i) {
    auto packet = s.next();
    packet.stamp_us_since_hour %= 3'600'000'000u;
    a.add(packet);
  }
  EXPECT_EQ(a.stats().stamp_regressions, 0u);
  EXPECT_EQ(a.stats().dropped_packets, 0u);
  EXPECT_NEAR(a.stats().duration_s(), 999 * 288e-6, 1e-9);
}

// ---------------------------------------------------------------------------------------------

// Azimuth wraps counted straight from the payload bytes, independently of the assembler.
std::size_t wraps_in(const std::filesystem::path& path) {
  PcapReader reader(path);
  CapturedPacket packet;
  std::size_t wraps = 0;
  int last = -1;
  while (reader.next(packet)) {
    for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
      const int rotation = packet.payload[100 * b + 2] | (packet.payload[100 * b + 3] << 8);
      if (last >= 0 && rotation < last) ++wraps;
      last = rotation;
    }
  }
  return wraps;
}

struct CaptureFigures {
  const char* file;
  SensorModel model;
  std::uint64_t packets, revolutions, points;
  double rpm;
};

// The stable figures documented in docs/pcap.md ("Real captures").
const CaptureFigures kDocumented[] = {
    {kHdl32eCapture, SensorModel::kHdl32e, 2702, 17, 844738, 706.5},
    {kVlp16Capture, SensorModel::kVlp16, 1902, 50, 694358, 1198.8},
};

TEST(CaptureReader, RealCapturesGiveTheDocumentedFigures) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  for (const CaptureFigures& expected : kDocumented) {
    const auto path = test::shared_data(expected.file);
    CaptureReader reader(path);
    EXPECT_EQ(reader.model(), expected.model);
    EXPECT_EQ(reader.return_mode(), ReturnMode::kStrongest);
    std::uint64_t revolutions = 0, points = 0;
    Revolution rev;
    double last_end_s = 0;
    while (reader.next(rev)) {
      EXPECT_EQ(rev.index, revolutions);
      EXPECT_GT(rev.start_stamp_s, last_end_s);
      last_end_s = rev.end_stamp_s;
      ++revolutions;
      points += rev.points.size();
    }
    const CaptureStats s = reader.stats();
    EXPECT_EQ(s.undecodable_packets, 0u) << "every data packet decodes";
    EXPECT_EQ(s.model_mismatches, 0u);
    EXPECT_EQ(s.assembly.packets, expected.packets);
    EXPECT_EQ(s.assembly.dropped_packets, 0u);
    EXPECT_EQ(s.assembly.azimuth_jumps, 0u);
    EXPECT_EQ(revolutions, expected.revolutions);
    EXPECT_EQ(s.assembly.partial_revolutions, 2u);
    // n complete revolutions lie between n + 1 wraps.
    EXPECT_EQ(wraps_in(path), expected.revolutions + 1) << expected.file;
    EXPECT_EQ(points, expected.points) << expected.file;
    EXPECT_NEAR(s.assembly.rpm(), expected.rpm, 0.05) << expected.file;
  }
}

TEST(CaptureReader, ReportsProgressUpToTheFileSize) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  const auto path = test::shared_data(kVlp16Capture);
  CaptureReader reader(path);
  std::uint64_t last = 0, calls = 0, total = 0;
  reader.set_progress_callback([&](std::uint64_t done, std::uint64_t size) {
    EXPECT_GE(done, last);
    last = done;
    total = size;
    ++calls;
  });
  Revolution rev;
  while (reader.next(rev)) {
  }
  EXPECT_GT(calls, 5u);
  EXPECT_EQ(last, std::filesystem::file_size(path));
  EXPECT_EQ(total, last);
}

void write_hdl64e_capture(const std::filesystem::path& path, std::size_t packets,
                          const Calibration* status_calibration) {
  PcapWriter writer(path);
  std::optional<StatusCycleWriter> status;
  if (status_calibration != nullptr) status.emplace(*status_calibration);
  Stream s;
  for (std::size_t i = 0; i < packets; ++i) {
    auto packet = s.next();
    if (status) {
      const StatusBytes bytes = status->bytes_for_packet(i, StatusTime{});
      packet.status_type = bytes.type;
      packet.status_value = bytes.value;
    }
    writer.write(encode_packet(packet));
  }
  writer.close();
}

TEST(CaptureReader, Hdl64eWithoutCalibrationUsesTheStatusBytes) {
  const auto dir = test::scratch_dir();
  const Calibration& truth = default_hdl64e_calibration();
  write_hdl64e_capture(dir / "with_status.pcap", kStatusSequencePackets + 100, &truth);
  CaptureReader reader(dir / "with_status.pcap");
  EXPECT_EQ(reader.model(), SensorModel::kHdl64e);
  ASSERT_TRUE(reader.calibration_from_status_bytes());
  ASSERT_EQ(reader.calibration().lasers.size(), 64u);
  for (std::size_t l = 0; l < 64; ++l) {
    // The status cycle carries 0.01 deg and mm.
    EXPECT_NEAR(reader.calibration().lasers[l].vert_correction_rad,
                truth.lasers[l].vert_correction_rad, 0.006 * M_PI / 180.0);
    EXPECT_NEAR(reader.calibration().lasers[l].dist_correction_m, truth.lasers[l].dist_correction_m,
                0.0006);
  }
  Revolution rev;
  std::size_t revolutions = 0;
  while (reader.next(rev)) ++revolutions;
  EXPECT_EQ(revolutions, 12u);  // 4260 packets at 347.2 per turn from 0 deg: 12.3 turns
  EXPECT_TRUE(reader.status().unit_info().has_value());
}

TEST(CaptureReader, Hdl64eWithoutAnyCalibrationSaysToPassCalib) {
  const auto dir = test::scratch_dir();
  write_hdl64e_capture(dir / "bare.pcap", 500, nullptr);
  try {
    CaptureReader reader(dir / "bare.pcap");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("bare.pcap: HDL-64E capture without a calibration"));
    EXPECT_THAT(e.what(), HasSubstr("pass --calib FILE"));
  }
  CaptureReader with(dir / "bare.pcap", default_hdl64e_calibration());
  EXPECT_FALSE(with.calibration_from_status_bytes());
  Revolution rev;
  EXPECT_TRUE(with.next(rev));  // 500 packets from 0 deg: one full turn
  EXPECT_FALSE(with.next(rev));
}

TEST(CaptureReader, AbsoluteTimeFollowsThePcapRecordHour) {
  const auto dir = test::scratch_dir();
  write_hdl64e_capture(dir / "t.pcap", 400, nullptr);
  CaptureConfig relative;
  relative.absolute_time = false;
  CaptureReader a(dir / "t.pcap", default_hdl64e_calibration());
  CaptureReader b(dir / "t.pcap", default_hdl64e_calibration(), relative);
  Revolution ra, rb;
  ASSERT_TRUE(a.next(ra));
  ASSERT_TRUE(b.next(rb));
  EXPECT_DOUBLE_EQ(ra.start_stamp_s - rb.start_stamp_s,
                   static_cast<double>(PcapWriterConfig{}.hour_start_unix_s));
}

TEST(CaptureReader, NoDataPacketsIsAnInputError) {
  const auto dir = test::scratch_dir();
  PcapWriterConfig elsewhere;
  elsewhere.port = 9999;
  PcapWriter writer(dir / "elsewhere.pcap", elsewhere);
  writer.write(encode_packet(hdl64e_packet(0, 17, 288)));
  writer.close();
  try {
    CaptureReader reader(dir / "elsewhere.pcap", default_hdl64e_calibration());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("elsewhere.pcap: no Velodyne data packet on UDP port 2368 (1 "
                                    "records: 0 position, 1 foreign"));
  }
  try {
    CaptureReader reader(test::source_dir("tests/data/pcap/truncated_record.pcap"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("truncated_record.pcap: no Velodyne data packet"));
    EXPECT_THAT(e.what(), HasSubstr("the file is cut inside the record at byte offset 24"));
  }
}

// Captures as a switch, a recorder or a GPS-synchronised sensor deliver them: the same packets
// duplicated, reordered, or with the sensor clock stepping while the recorder's does not.
struct WrittenCapture {
  std::filesystem::path path;
  std::size_t packets = 0;
};

// 3.5 revolutions of the synthetic HDL-64E stream in the order `order` gives (indices into the
// stream, repeats allowed), record times following the packet clock as PcapWriter writes them.
WrittenCapture write_stream(const std::filesystem::path& path, const std::vector<int>& order) {
  Stream s;
  std::vector<PacketBytes> packets;
  for (int i = 0; i < 3 * 348 + 174; ++i) packets.push_back(encode_packet(s.next()));
  PcapWriter writer(path);
  for (const int i : order) writer.write(packets[static_cast<std::size_t>(i)]);
  writer.close();
  return {path, order.size()};
}

std::vector<int> in_order() {
  std::vector<int> order(3 * 348 + 174);
  std::iota(order.begin(), order.end(), 0);
  return order;
}

struct ReadBack {
  std::vector<Revolution> revolutions;
  CaptureStats stats;
  std::vector<std::string> warnings;
};

ReadBack read_back(const std::filesystem::path& path) {
  CaptureReader reader(path, default_hdl64e_calibration());
  ReadBack out;
  Revolution revolution;
  while (reader.next(revolution)) out.revolutions.push_back(std::move(revolution));
  out.stats = reader.stats();
  out.warnings = reader.warnings();
  return out;
}

void expect_same_revolutions(const ReadBack& a, const ReadBack& b) {
  ASSERT_EQ(a.revolutions.size(), b.revolutions.size());
  for (std::size_t r = 0; r < a.revolutions.size(); ++r) {
    ASSERT_EQ(a.revolutions[r].points.size(), b.revolutions[r].points.size()) << r;
    EXPECT_DOUBLE_EQ(a.revolutions[r].start_stamp_s, b.revolutions[r].start_stamp_s) << r;
    EXPECT_DOUBLE_EQ(a.revolutions[r].end_stamp_s, b.revolutions[r].end_stamp_s) << r;
  }
}

TEST(CaptureReader, DuplicatePacketsAreDroppedAndCounted) {
  const auto dir = test::scratch_dir();
  const auto clean = read_back(write_stream(dir / "clean.pcap", in_order()).path);
  std::vector<int> doubled;
  for (const int i : in_order()) {
    doubled.push_back(i);
    if (i % 10 == 3) doubled.push_back(i);                               // right after it
    if (i % 50 == 7 && i + 5 < 3 * 348 + 174) doubled.push_back(i - 5);  // a few packets late
  }
  const auto read = read_back(write_stream(dir / "doubled.pcap", doubled).path);
  expect_same_revolutions(clean, read);
  EXPECT_EQ(read.stats.duplicate_packets, doubled.size() - in_order().size());
  EXPECT_EQ(read.stats.assembly.dropped_packets, 0u);
  ASSERT_FALSE(read.warnings.empty());
  EXPECT_THAT(read.warnings.front(),
              HasSubstr("doubled.pcap: " + std::to_string(read.stats.duplicate_packets) +
                        " duplicate packets dropped"));
}

TEST(CaptureReader, PacketsReorderedWithinTheWindowArePutBackInOrder) {
  const auto dir = test::scratch_dir();
  const auto clean = read_back(write_stream(dir / "clean.pcap", in_order()).path);
  std::vector<int> order = in_order();
  for (std::size_t first = 0; first + 8 <= order.size(); first += 8)
    std::reverse(order.begin() + static_cast<std::ptrdiff_t>(first),
                 order.begin() + static_cast<std::ptrdiff_t>(first + 8));
  const auto read = read_back(write_stream(dir / "reordered.pcap", order).path);
  expect_same_revolutions(clean, read);
  EXPECT_EQ(read.stats.assembly.dropped_packets, 0u);
  EXPECT_EQ(read.stats.assembly.stamp_regressions, 0u);
  EXPECT_EQ(read.stats.late_packets, 0u);
  EXPECT_GT(read.stats.reordered_packets, order.size() / 2);
}

TEST(CaptureReader, AShuffledCaptureHasNoNegativeDurationAndSaysWhatItDropped) {
  const auto dir = test::scratch_dir();
  std::vector<int> order = in_order();
  std::mt19937 random(3);
  std::shuffle(order.begin(), order.end(), random);
  const auto read = read_back(write_stream(dir / "shuffled.pcap", order).path);
  EXPECT_GE(read.stats.assembly.duration_s(), 0.0);
  EXPECT_GT(read.stats.late_packets, 0u);
  EXPECT_EQ(read.stats.late_packets + read.stats.assembly.packets, order.size());
  EXPECT_THAT(read.warnings.back(), HasSubstr("further out of order than the reorder window"));
}

// Adds `delta_us` to the sensor stamp of every packet from record `first` on, leaving the pcap
// record times alone: the sensor clock jumps, the recorder's does not.
void shift_sensor_clock(const std::filesystem::path& path, std::size_t first,
                        std::int64_t delta_us) {
  std::fstream file(path, std::ios::binary | std::ios::in | std::ios::out);
  constexpr std::size_t kGlobalHeader = 24, kRecordHeader = 16;
  constexpr std::size_t kStampInFrame =
      kFrameBytes - 6;  // the payload's last 6 bytes: stamp, factory
  for (std::size_t record = first;; ++record) {
    const auto at = static_cast<std::streamoff>(
        kGlobalHeader + record * (kRecordHeader + kFrameBytes) + kRecordHeader + kStampInFrame);
    file.seekg(at);
    std::uint8_t bytes[4];
    if (!file.read(reinterpret_cast<char*>(bytes), 4)) break;
    std::uint32_t stamp = static_cast<std::uint32_t>(bytes[0] | bytes[1] << 8 | bytes[2] << 16 |
                                                     static_cast<std::uint32_t>(bytes[3]) << 24);
    constexpr std::int64_t kHourUs = 3'600'000'000LL;
    stamp = static_cast<std::uint32_t>(((stamp + delta_us) % kHourUs + kHourUs) % kHourUs);
    for (int b = 0; b < 4; ++b) bytes[b] = static_cast<std::uint8_t>(stamp >> (8 * b));
    file.seekp(at);
    file.write(reinterpret_cast<const char*>(bytes), 4);
  }
}

TEST(CaptureReader, ASensorClockJumpStartsANewSegment) {
  const auto dir = test::scratch_dir();
  const auto clean = read_back(write_stream(dir / "clean.pcap", in_order()).path);
  for (const std::int64_t jump_us : {600'000'000LL, -200'000'000LL}) {
    const auto path = dir / "jump.pcap";
    write_stream(path, in_order());
    shift_sensor_clock(path, 2 * 348 + 100, jump_us);  // in the third revolution
    const auto read = read_back(path);
    EXPECT_EQ(read.stats.assembly.clock_jumps, 1u) << jump_us;
    EXPECT_EQ(read.stats.assembly.dropped_packets, 0u) << jump_us;
    // The revolution the jump cut is partial: two complete ones before it, the next after.
    ASSERT_EQ(read.revolutions.size(), 2u) << jump_us;
    EXPECT_FALSE(read.revolutions[0].segment_start);
    EXPECT_FALSE(read.revolutions[1].segment_start);
    EXPECT_NEAR(read.stats.assembly.duration_s(), clean.stats.assembly.duration_s(), 0.001)
        << "a jump is not time";
    EXPECT_THAT(read.warnings.back(), HasSubstr("1 sensor-clock jumps or resets"));
  }
  // One more revolution after the jump: it is the new segment's first.
  const auto path = dir / "jump_early.pcap";
  write_stream(path, in_order());
  shift_sensor_clock(path, 348 + 100, 600'000'000LL);
  const auto read = read_back(path);
  ASSERT_EQ(read.revolutions.size(), 2u);
  EXPECT_FALSE(read.revolutions[0].segment_start);
  EXPECT_TRUE(read.revolutions[1].segment_start);
  EXPECT_NEAR(read.revolutions[1].start_stamp_s - read.revolutions[0].end_stamp_s, 600.1, 0.01);
}

TEST(CaptureReader, ACutCaptureIsReadUpToItsLastCompleteRecord) {
  const auto dir = test::scratch_dir();
  const auto path = write_stream(dir / "whole.pcap", in_order()).path;
  const auto whole = read_back(path);
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size - 500);  // the recorder killed inside the last record
  const auto cut = read_back(path);
  EXPECT_EQ(cut.stats.pcap.data_packets, whole.stats.pcap.data_packets - 1);
  ASSERT_TRUE(cut.stats.pcap.cut_at_offset.has_value());
  const auto last_record = size - (16 + kFrameBytes);
  EXPECT_EQ(*cut.stats.pcap.cut_at_offset, last_record);
  EXPECT_THAT(cut.warnings.front(), HasSubstr("whole.pcap: cut inside the record at byte offset " +
                                              std::to_string(last_record)));
  CaptureConfig strict;
  strict.pcap.strict = true;
  try {
    CaptureReader reader(path, default_hdl64e_calibration(), strict);
    Revolution revolution;
    while (reader.next(revolution)) {
    }
    FAIL() << "--strict read a cut capture";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("at byte offset " + std::to_string(last_record)));
  }
}

}  // namespace
}  // namespace zenea::sensor
