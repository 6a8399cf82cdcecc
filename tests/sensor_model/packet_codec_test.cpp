#include "sensor_model/packet_codec.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "sensor_model/errors.hpp"
#include "sensor_model/pcap_io.hpp"
#include "tests/test_support.hpp"

namespace zenea::sensor {
namespace {

using ::testing::HasSubstr;

DataPacket random_hdl64e_packet(std::uint32_t seed) {
  std::mt19937 rng(seed);
  DataPacket packet;
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    packet.blocks[b].block_id = b % 2 == 0 ? kUpperBlockId : kLowerBlockId;
    packet.blocks[b].rotation_raw = static_cast<std::uint16_t>((1000 + 17 * (b / 2)) % 36000);
    for (auto& r : packet.blocks[b].returns) {
      r.distance_raw = static_cast<std::uint16_t>(rng());
      r.intensity_raw = static_cast<std::uint8_t>(rng());
    }
  }
  packet.stamp_us_since_hour = 3599999999u;
  packet.status_type = 'H';
  packet.status_value = 13;
  return packet;
}

bool same(const DataPacket& a, const DataPacket& b) {
  if (a.stamp_us_since_hour != b.stamp_us_since_hour || a.status_type != b.status_type ||
      a.status_value != b.status_value) {
    return false;
  }
  for (std::size_t i = 0; i < kBlocksPerPacket; ++i) {
    const FiringBlock &x = a.blocks[i], &y = b.blocks[i];
    if (x.block_id != y.block_id || x.rotation_raw != y.rotation_raw) return false;
    for (std::size_t j = 0; j < kLasersPerBlock; ++j) {
      if (x.returns[j].distance_raw != y.returns[j].distance_raw ||
          x.returns[j].intensity_raw != y.returns[j].intensity_raw) {
        return false;
      }
    }
  }
  return true;
}

TEST(PacketCodec, WritesTheWireLayoutLittleEndian) {
  DataPacket packet = random_hdl64e_packet(1);
  packet.blocks[1].rotation_raw = 0x1234;
  packet.blocks[1].returns[2] = {0xABCD, 0x7F};
  packet.stamp_us_since_hour = 0x01020304;
  const PacketBytes bytes = encode_packet(packet);
  EXPECT_EQ(bytes[0], 0xFF);  // "FF EE" = upper block
  EXPECT_EQ(bytes[1], 0xEE);
  EXPECT_EQ(bytes[100], 0xFF);  // "FF DD" = lower block
  EXPECT_EQ(bytes[101], 0xDD);
  EXPECT_EQ(bytes[102], 0x34);
  EXPECT_EQ(bytes[103], 0x12);
  EXPECT_EQ(bytes[100 + 4 + 3 * 2], 0xCD);
  EXPECT_EQ(bytes[100 + 5 + 3 * 2], 0xAB);
  EXPECT_EQ(bytes[100 + 6 + 3 * 2], 0x7F);
  EXPECT_EQ(bytes[1200], 0x04);
  EXPECT_EQ(bytes[1203], 0x01);
  EXPECT_EQ(bytes[1204], 'H');
  EXPECT_EQ(bytes[1205], 13);
}

TEST(PacketCodec, DecodeInvertsEncode) {
  for (std::uint32_t seed = 0; seed < 20; ++seed) {
    const DataPacket packet = random_hdl64e_packet(seed);
    const PacketBytes bytes = encode_packet(packet);
    EXPECT_TRUE(same(decode_packet(bytes), packet)) << "seed " << seed;
    EXPECT_EQ(encode_packet(decode_packet(bytes)), bytes);
  }
}

TEST(PacketCodec, RejectsWrongSizeAndBadBlockIdWithOffset) {
  const PacketBytes bytes = encode_packet(random_hdl64e_packet(2));
  try {
    decode_packet(std::span<const std::uint8_t>(bytes.data(), 1205));
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("1205 bytes, expected 1206"));
  }
  PacketBytes bad = bytes;
  bad[300] = 0x34;
  bad[301] = 0x12;
  try {
    decode_packet(bad);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("block 3 at byte offset 300 has id 0x1234"));
  }
}

TEST(PacketCodec, DetectsHdl64eAndItsDualReturnMode) {
  DataPacket packet = random_hdl64e_packet(3);
  EXPECT_EQ(detect_model(packet), SensorModel::kHdl64e);
  EXPECT_EQ(detect_return_mode(packet, SensorModel::kHdl64e), ReturnMode::kStrongest);
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    packet.blocks[b].rotation_raw = static_cast<std::uint16_t>(500 + 20 * (b / 4));
  }
  EXPECT_EQ(detect_return_mode(packet, SensorModel::kHdl64e), ReturnMode::kDual);
  packet.blocks[1].block_id = kUpperBlockId;
  packet.blocks[5].block_id = kLowerBlockId;
  EXPECT_EQ(detect_model(packet), SensorModel::kUnknown);
}

TEST(PacketCodec, FactoryBytesGiveModelAndReturnModeOfSmallSensors) {
  DataPacket packet = random_hdl64e_packet(4);
  for (auto& block : packet.blocks) block.block_id = kUpperBlockId;
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    packet.blocks[b].rotation_raw = static_cast<std::uint16_t>(100 + 20 * b);
  }
  packet.status_type = 0x39;
  packet.status_value = 0x22;
  EXPECT_EQ(detect_model(packet), SensorModel::kVlp16);
  EXPECT_EQ(detect_return_mode(packet, SensorModel::kVlp16), ReturnMode::kDual);
  packet.status_type = 0x38;
  EXPECT_EQ(detect_return_mode(packet, SensorModel::kHdl32e), ReturnMode::kLast);
}

struct Capture {
  std::string file;
  SensorModel model;
  std::size_t data_packets;
};

// Every data packet of the real captures decodes, re-encodes to the same 1206 bytes, and is
// recognised as its model although both carry factory byte 0x21.
TEST(PacketCodec, RealCapturesDecodeReencodeAndAreRecognised) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  const std::vector<Capture> captures{
      {"veloview_monterey-first-100-packets_HDL-32E.pcap", SensorModel::kHdl32e, 2702},
      {"veloview_vlp-16-test-90deg-1-50-frames_VLP-16.pcap", SensorModel::kVlp16, 1902}};
  for (const Capture& capture : captures) {
    PcapReader reader(test::shared_data("pcap_hdl32e_vlp16/" + capture.file));
    CapturedPacket captured;
    std::size_t count = 0, factory_0x21 = 0;
    while (reader.next(captured)) {
      const DataPacket packet = decode_packet(captured.payload);
      ASSERT_EQ(encode_packet(packet), captured.payload) << capture.file << " #" << count;
      EXPECT_EQ(detect_model(packet), capture.model) << capture.file << " #" << count;
      EXPECT_EQ(detect_return_mode(packet, capture.model), ReturnMode::kStrongest);
      if (packet.status_value == 0x21) ++factory_0x21;
      ++count;
    }
    EXPECT_EQ(count, capture.data_packets) << capture.file;
    EXPECT_EQ(factory_0x21, count) << capture.file;
  }
}

}  // namespace
}  // namespace zenea::sensor
