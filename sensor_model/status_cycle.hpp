#pragma once
// The HDL-64E S2/S3 status bytes (packet bytes 1204 type, 1205 value): a 16-packet cycle of 9
// fixed entries (UTC time and date, GPS status, temperature, firmware version) and 7 rolling
// bytes; 260 cycles = 4160 packets carry the unit's calibration and parameters.
// Layout: S3 manual 63-HDL64ES3 REV G appendix E (pp. 31-42) as VeloView implements it
// (HDLLaserCorrectionByte / last4cyclesByte: per laser 4 cycles = warning/UNIT#, channel +
// vert + rot + far distance, distX + distY + vertOffset + horizOffset low byte, horizOffset
// high byte + focal distance + focal slope + min/max intensity), and
// ../shared/reference/hdl64e-format.md section 2.3. Wire units: 0.01 deg, mm, focal slope
// 0.001; converted to SI here. See docs/packet-format.md.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "sensor_model/calibration.hpp"
#include "sensor_model/packet.hpp"

namespace zenea::sensor {

inline constexpr std::size_t kStatusCycleLength = 16;  // packets per status cycle
inline constexpr std::size_t kStatusFixedEntries = 9;  // H M S D N Y G T V
inline constexpr std::size_t kStatusRollingBytes = 7;  // per cycle
inline constexpr std::size_t kStatusCyclesPerSequence = 260;
inline constexpr std::size_t kStatusSequencePackets = 4160;  // 260 x 16 (VeloView expectedLength)
inline constexpr std::size_t kStatusCalibratedLasers = 64;

struct StatusBytes {
  std::uint8_t type = 0;
  std::uint8_t value = 0;
};

/// UTC calendar time as the status cycle carries it.
struct StatusTime {
  int year = 2000;  // on the wire: year - 2000
  int month = 1, day = 1, hour = 0, minute = 0, second = 0;
};
/// UTC calendar time of `unix_stamp_s` (seconds since 1970-01-01, truncated to the second).
StatusTime status_time_from_unix(double unix_stamp_s);

/// The unit parameters the cycle reports besides the calibration.
struct StatusConfig {
  std::uint8_t gps_status = 'A';  // 'A' PPS+NMEA, 'V' NMEA only, 'P' PPS only, 0 none
  std::uint8_t temperature_c = 40;
  std::uint8_t firmware_version = 0x47;  // 4.07
  int motor_rpm = 600;                   // 300..1200
  ReturnMode return_mode = ReturnMode::kStrongest;
  std::uint8_t upper_threshold = 0;
  std::uint8_t lower_threshold = 0;
  std::uint8_t power_level = 0xA8;    // auto
  std::uint16_t fov_start_raw = 0;    // 0.01 deg
  std::uint16_t fov_end_raw = 35999;  // 0.01 deg
  std::uint8_t humidity = 0;
  StatusTime calibration_time{};
  std::array<std::uint8_t, 4> source_ip{192, 168, 3, 43};
  std::array<std::uint8_t, 4> destination_ip{192, 168, 3, 255};

  void validate() const;  // ConfigError naming the field
};

/// Produces the (type, value) pair of every packet.
class StatusCycleWriter {
 public:
  /// The calibration must have 64 lasers; its values are rounded to the wire's resolution
  /// (ConfigError if a value does not fit the wire field).
  StatusCycleWriter(const Calibration& calibration, StatusConfig config = {});

  /// Bytes 1204/1205 of packet number `packet_index` (0 = first packet of the stream, which
  /// starts a rolling sequence); the time entries come from `utc`.
  StatusBytes bytes_for_packet(std::uint64_t packet_index, const StatusTime& utc) const;

  /// The 1820 rolling bytes (260 cycles x 7) with their types, for tests and tools.
  const std::vector<StatusBytes>& rolling_sequence() const { return rolling_; }

 private:
  StatusConfig config_;
  std::vector<StatusBytes> rolling_;
};

/// What a complete rolling sequence told us.
struct StatusUnitInfo {
  Calibration calibration;  // 64 lasers at the wire resolution, SI units
  std::uint8_t upper_threshold = 0, lower_threshold = 0;
  int motor_rpm = 0;
  std::uint16_t fov_start_raw = 0, fov_end_raw = 0;
  ReturnMode return_mode = ReturnMode::kStrongest;
  std::uint8_t power_level = 0;
  std::uint8_t humidity = 0;
  StatusTime calibration_time{};
  std::array<std::uint8_t, 4> source_ip{}, destination_ip{};
  std::uint16_t calibration_crc = 0;
};

/// Consumes the (type, value) pair of consecutive packets. Finds the position in the 16-packet
/// cycle from the fixed types, re-synchronises after a dropped packet (the partial sequence is
/// discarded and counted), and decodes the calibration after a full 4160-packet sequence
/// starting at the UNIT# marker.
class StatusCycleReader {
 public:
  void feed(std::uint8_t type, std::uint8_t value);
  void feed(const DataPacket& packet) { feed(packet.status_type, packet.status_value); }

  bool in_sync() const { return position_ >= 0; }
  /// Latest fixed entries (nullopt until a full time has been seen).
  std::optional<StatusTime> time() const;
  std::optional<std::uint8_t> gps_status() const { return gps_status_; }
  std::optional<std::uint8_t> temperature_c() const { return temperature_c_; }
  std::optional<std::uint8_t> firmware_version() const { return firmware_version_; }

  /// From the last complete rolling sequence, if any.
  const std::optional<StatusUnitInfo>& unit_info() const { return unit_info_; }
  std::size_t sync_losses() const { return sync_losses_; }
  std::size_t sequences_decoded() const { return sequences_decoded_; }

 private:
  void end_of_cycle();
  void lose_sync();

  int position_ = -1;  // position in the 16-packet cycle of the NEXT packet, -1 = no sync
  std::array<int, 6> time_fields_{-1, -1, -1, -1, -1, -1};
  std::optional<std::uint8_t> gps_status_, temperature_c_, firmware_version_;
  std::array<std::uint8_t, kStatusRollingBytes> cycle_bytes_{};
  // Rolling bytes of the sequence being collected since its UNIT# cycle; not collecting
  // (waiting for the marker) while `collecting_` is false.
  std::vector<std::uint8_t> rolling_;
  bool collecting_ = false;
  std::optional<StatusUnitInfo> unit_info_;
  std::size_t sync_losses_ = 0;
  std::size_t sequences_decoded_ = 0;
};

}  // namespace zenea::sensor
