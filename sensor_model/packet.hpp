#pragma once
// The 1206-byte Velodyne data packet (HDL-64E S2/S3, HDL-32E, VLP-16), little-endian on the
// wire. Layout: ../shared/reference/hdl64e-format.md section 2.2. Raw wire units only here
// (2 mm distances, 0.01 degree rotations, microseconds since the top of the hour).

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace zenea::sensor {

inline constexpr std::size_t kPacketBytes = 1206;
inline constexpr std::size_t kBlocksPerPacket = 12;
inline constexpr std::size_t kLasersPerBlock = 32;
inline constexpr std::uint16_t kUpperBlockId = 0xEEFF;  // lasers 0-31
inline constexpr std::uint16_t kLowerBlockId = 0xDDFF;  // lasers 32-63
inline constexpr std::uint16_t kRotationUnitsPerTurn = 36000;

using PacketBytes = std::array<std::uint8_t, kPacketBytes>;

struct LaserReturnRaw {
  std::uint16_t distance_raw = 0;  // 0 = no return
  std::uint8_t intensity_raw = 0;
};

struct FiringBlock {
  std::uint16_t block_id = kUpperBlockId;
  std::uint16_t rotation_raw = 0;  // 0..35999, 0.01 degree
  std::array<LaserReturnRaw, kLasersPerBlock> returns{};
};

struct DataPacket {
  std::array<FiringBlock, kBlocksPerPacket> blocks{};
  std::uint32_t stamp_us_since_hour = 0;
  std::uint8_t status_type = 0;   // byte 1204
  std::uint8_t status_value = 0;  // byte 1205
};

enum class SensorModel { kHdl64e, kHdl32e, kVlp16, kUnknown };
enum class ReturnMode { kStrongest, kLast, kDual };

namespace detail {
/// The little-endian 16-bit field at `at` (the codec and the status-byte decoder read these).
inline std::uint16_t get_u16(const std::uint8_t* at) {
  return static_cast<std::uint16_t>(at[0] | (at[1] << 8));
}
}  // namespace detail

}  // namespace zenea::sensor
