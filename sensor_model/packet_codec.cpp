#include "sensor_model/packet_codec.hpp"

#include <algorithm>
#include <cstdio>
#include <string>

#include "sensor_model/errors.hpp"

namespace zenea::sensor {
namespace {

constexpr std::size_t kBlockBytes = 100;
constexpr std::size_t kStampOffset = 1200;
constexpr std::size_t kStatusTypeOffset = 1204;
constexpr std::size_t kStatusValueOffset = 1205;

// HDL-32E / VLP-16 factory bytes (HDL-32E manual; VLP-16 manual section 9.3).
constexpr std::uint8_t kFactoryStrongest = 0x37;
constexpr std::uint8_t kFactoryLast = 0x38;
constexpr std::uint8_t kFactoryDual = 0x39;
constexpr std::uint8_t kFactoryVlp16 = 0x22;

void put_u16(std::uint8_t* at, std::uint16_t value) {
  at[0] = static_cast<std::uint8_t>(value & 0xFF);
  at[1] = static_cast<std::uint8_t>(value >> 8);
}

using detail::get_u16;

std::string hex16(unsigned value) {
  char text[8];
  std::snprintf(text, sizeof text, "0x%04X", value & 0xFFFFu);
  return text;
}

int rotation_step(std::uint16_t from, std::uint16_t to) {
  return (static_cast<int>(to) - static_cast<int>(from) + kRotationUnitsPerTurn) %
         kRotationUnitsPerTurn;
}

struct Agreement {
  int compared = 0, close = 0;
  void add(int a, int b) {
    if (a == 0 || b == 0) return;
    ++compared;
    if (std::abs(a - b) * 20 <= std::max(a, b)) ++close;  // within 5 %
  }
  double fraction() const { return compared > 0 ? static_cast<double>(close) / compared : 0.0; }
};

// VLP-16: channels k and k+16 of a block are the same laser fired 55.296 us apart, so their
// distances agree about as often as one channel's in consecutive blocks; on the HDL-32E they
// are lasers ~10 deg apart in elevation. On both real captures the ratio of the two agreement
// fractions is <= 0.82 for every HDL-32E packet and >= 0.91 for every VLP-16 packet.
bool looks_like_repeated_sequences(const DataPacket& packet) {
  Agreement halves, blocks;
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    const auto& r = packet.blocks[b].returns;
    for (std::size_t k = 0; k < 16; ++k) halves.add(r[k].distance_raw, r[k + 16].distance_raw);
    if (b == 0) continue;
    const auto& previous = packet.blocks[b - 1].returns;
    for (std::size_t k = 0; k < kLasersPerBlock; ++k) {
      blocks.add(previous[k].distance_raw, r[k].distance_raw);
    }
  }
  return halves.compared >= 48 && halves.fraction() >= 0.9 * blocks.fraction();
}

}  // namespace

void encode_packet(const DataPacket& packet, PacketBytes& out) {
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    const FiringBlock& block = packet.blocks[b];
    std::uint8_t* at = out.data() + b * kBlockBytes;
    put_u16(at, block.block_id);
    put_u16(at + 2, block.rotation_raw);
    for (std::size_t j = 0; j < kLasersPerBlock; ++j) {
      put_u16(at + 4 + 3 * j, block.returns[j].distance_raw);
      at[6 + 3 * j] = block.returns[j].intensity_raw;
    }
  }
  const std::uint32_t stamp = packet.stamp_us_since_hour;
  for (std::size_t i = 0; i < 4; ++i) {
    out[kStampOffset + i] = static_cast<std::uint8_t>(stamp >> (8 * i));
  }
  out[kStatusTypeOffset] = packet.status_type;
  out[kStatusValueOffset] = packet.status_value;
}

PacketBytes encode_packet(const DataPacket& packet) {
  PacketBytes out{};
  encode_packet(packet, out);
  return out;
}

DataPacket decode_packet(std::span<const std::uint8_t> bytes) {
  if (bytes.size() != kPacketBytes) {
    throw InputError("data packet: " + std::to_string(bytes.size()) + " bytes, expected " +
                     std::to_string(kPacketBytes));
  }
  DataPacket packet;
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    const std::uint8_t* at = bytes.data() + b * kBlockBytes;
    FiringBlock& block = packet.blocks[b];
    block.block_id = get_u16(at);
    if (block.block_id != kUpperBlockId && block.block_id != kLowerBlockId) {
      throw InputError("data packet: block " + std::to_string(b) + " at byte offset " +
                       std::to_string(b * kBlockBytes) + " has id " + hex16(block.block_id) +
                       ", expected 0xEEFF or 0xDDFF");
    }
    block.rotation_raw = get_u16(at + 2);
    for (std::size_t j = 0; j < kLasersPerBlock; ++j) {
      block.returns[j].distance_raw = get_u16(at + 4 + 3 * j);
      block.returns[j].intensity_raw = at[6 + 3 * j];
    }
  }
  const std::uint8_t* stamp = bytes.data() + kStampOffset;
  packet.stamp_us_since_hour =
      static_cast<std::uint32_t>(stamp[0]) | static_cast<std::uint32_t>(stamp[1]) << 8 |
      static_cast<std::uint32_t>(stamp[2]) << 16 | static_cast<std::uint32_t>(stamp[3]) << 24;
  packet.status_type = bytes[kStatusTypeOffset];
  packet.status_value = bytes[kStatusValueOffset];
  return packet;
}

SensorModel detect_model(const DataPacket& packet) {
  const auto& blocks = packet.blocks;
  if (blocks[1].block_id == kLowerBlockId && blocks[2].block_id == kUpperBlockId) {
    return SensorModel::kHdl64e;
  }
  const bool all_upper = std::all_of(blocks.begin(), blocks.end(), [](const FiringBlock& block) {
    return block.block_id == kUpperBlockId;
  });
  if (!all_upper) return SensorModel::kUnknown;
  if (packet.status_value == kFactoryVlp16) return SensorModel::kVlp16;
  // Largest azimuth advance between consecutive blocks (dual return repeats a rotation).
  // HDL-32E: 46.08 us per block, at most 1200 RPM -> <= 33.2 units; VLP-16: 110.592 us per
  // block, at least 300 RPM -> >= 19.9 units. Above 34 units it cannot be a 32E.
  int step = 0;
  for (std::size_t b = 1; b < kBlocksPerPacket; ++b) {
    step = std::max(step, rotation_step(blocks[b - 1].rotation_raw, blocks[b].rotation_raw));
  }
  if (step > 34 && step < 100) return SensorModel::kVlp16;
  return looks_like_repeated_sequences(packet) ? SensorModel::kVlp16 : SensorModel::kHdl32e;
}

ReturnMode detect_return_mode(const DataPacket& packet, SensorModel model) {
  if (model == SensorModel::kHdl64e) {
    return packet.blocks[2].rotation_raw == packet.blocks[0].rotation_raw ? ReturnMode::kDual
                                                                          : ReturnMode::kStrongest;
  }
  switch (packet.status_type) {
    case kFactoryLast:
      return ReturnMode::kLast;
    case kFactoryDual:
      return ReturnMode::kDual;
    case kFactoryStrongest:
    default:
      return ReturnMode::kStrongest;
  }
}

std::string_view to_string(SensorModel model) {
  switch (model) {
    case SensorModel::kHdl64e:
      return "HDL-64E";
    case SensorModel::kHdl32e:
      return "HDL-32E";
    case SensorModel::kVlp16:
      return "VLP-16";
    case SensorModel::kUnknown:
      break;
  }
  return "unknown";
}

std::string_view to_string(ReturnMode mode) {
  switch (mode) {
    case ReturnMode::kStrongest:
      return "strongest";
    case ReturnMode::kLast:
      return "last";
    case ReturnMode::kDual:
      return "dual";
  }
  return "unknown";
}

}  // namespace zenea::sensor
