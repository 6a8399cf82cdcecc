#include "sensor_model/status_cycle.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "sensor_model/errors.hpp"

namespace zenea::sensor {
namespace {

constexpr std::array<std::uint8_t, kStatusFixedEntries> kFixedTypes{'H', 'M', 'S', 'D', 'N',
                                                                    'Y', 'G', 'T', 'V'};
constexpr std::array<std::uint8_t, kStatusRollingBytes> kDigitTypes{'1', '2', '3', '4',
                                                                    '5', '6', '7'};
constexpr std::array<std::uint8_t, kStatusRollingBytes> kUnitTypes{'1', '2',  '3', '4',
                                                                   '5', 0xF7, 0xF6};
constexpr std::array<std::uint8_t, kStatusRollingBytes> kWarningTypes{'W', '2', '3', '4',
                                                                      '5', '6', '7'};
constexpr std::array<std::uint8_t, kStatusRollingBytes> kMotorTypes{0xFE, 0xFF, 0xFC, 0xFD,
                                                                    0xFA, 0xFB, '7'};
constexpr std::array<std::uint8_t, kStatusRollingBytes> kReturnTypes{'1',  '2', 0xF9, '4',
                                                                     0xF8, '6', '7'};
constexpr std::array<std::uint8_t, 5> kUnitMarker{'U', 'N', 'I', 'T', '#'};
constexpr std::size_t kLaserCycles = 4;  // per laser: warning/UNIT#, (a), (b), (c)
constexpr std::size_t kTailCycle = kStatusCalibratedLasers * kLaserCycles;  // 256

bool is_fixed_type(std::uint8_t type) {
  for (std::uint8_t t : kFixedTypes) {
    if (t == type) return true;
  }
  return false;
}

// Wire value = round(value * scale); ConfigError if it does not fit the field.
template <typename Int>
Int to_wire(double value, double scale, const std::string& field, int laser) {
  const double wire = std::round(value * scale);
  if (!std::isfinite(wire) || wire < std::numeric_limits<Int>::min() ||
      wire > std::numeric_limits<Int>::max()) {
    throw ConfigError("status cycle: laser " + std::to_string(laser) + " " + field + " = " +
                      std::to_string(value) + " does not fit the wire field");
  }
  return static_cast<Int>(wire);
}

class RollingBuilder {
 public:
  void cycle(const std::array<std::uint8_t, kStatusRollingBytes>& types) {
    types_ = types;
    used_ = 0;
  }
  void u8(std::uint8_t value) { out.push_back({types_[used_++], value}); }
  void u16(std::uint16_t value) {
    u8(static_cast<std::uint8_t>(value & 0xFF));
    u8(static_cast<std::uint8_t>(value >> 8));
  }
  void i16(std::int16_t value) { u16(static_cast<std::uint16_t>(value)); }
  std::vector<StatusBytes> out;

 private:
  std::array<std::uint8_t, kStatusRollingBytes> types_{};
  std::size_t used_ = 0;
};

std::uint8_t return_status(ReturnMode mode) {
  switch (mode) {
    case ReturnMode::kLast:
      return 1;
    case ReturnMode::kDual:
      return 2;
    case ReturnMode::kStrongest:
      break;
  }
  return 0;
}

// CRC-16/CCITT-FALSE over the 64 per-laser records; the unit's own algorithm is not
// documented in the sources we have (docs/packet-format.md), readers do not check it.
std::uint16_t crc16(const std::vector<std::uint8_t>& bytes) {
  std::uint16_t crc = 0xFFFF;
  for (std::uint8_t byte : bytes) {
    crc = static_cast<std::uint16_t>(crc ^ (byte << 8));
    for (int bit = 0; bit < 8; ++bit) {
      crc = static_cast<std::uint16_t>((crc & 0x8000) ? (crc << 1) ^ 0x1021 : crc << 1);
    }
  }
  return crc;
}

using detail::get_u16;
std::int16_t get_i16(const std::uint8_t* at) { return static_cast<std::int16_t>(get_u16(at)); }

void check_time(const StatusTime& t, const std::string& field) {
  if (t.year < 2000 || t.year > 2255 || t.month < 1 || t.month > 12 || t.day < 1 || t.day > 31 ||
      t.hour < 0 || t.hour > 23 || t.minute < 0 || t.minute > 59 || t.second < 0 || t.second > 60) {
    throw ConfigError("status." + field + ": not a calendar time in 2000..2255");
  }
}

}  // namespace

StatusTime status_time_from_unix(double unix_stamp_s) {
  // Days to civil date: H. Hinnant's public-domain "civil_from_days" algorithm.
  const auto seconds = static_cast<long long>(std::floor(unix_stamp_s));
  long long days = seconds / 86400;
  long long rest = seconds % 86400;
  if (rest < 0) {
    rest += 86400;
    --days;
  }
  days += 719468;
  const long long era = (days >= 0 ? days : days - 146096) / 146097;
  const long long doe = days - era * 146097;
  const long long yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const long long doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const long long mp = (5 * doy + 2) / 153;
  StatusTime t;
  t.day = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  t.month = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  t.year = static_cast<int>(yoe + era * 400 + (t.month <= 2 ? 1 : 0));
  t.hour = static_cast<int>(rest / 3600);
  t.minute = static_cast<int>(rest / 60 % 60);
  t.second = static_cast<int>(rest % 60);
  return t;
}

void StatusConfig::validate() const {
  if (motor_rpm < 300 || motor_rpm > 1200) {
    throw ConfigError("status.motor_rpm = " + std::to_string(motor_rpm) + ": allowed 300..1200");
  }
  if (fov_start_raw >= kRotationUnitsPerTurn || fov_end_raw >= kRotationUnitsPerTurn) {
    throw ConfigError("status.fov_start_raw / fov_end_raw: allowed 0..35999");
  }
  check_time(calibration_time, "calibration_time");
}

StatusCycleWriter::StatusCycleWriter(const Calibration& calibration, StatusConfig config)
    : config_(config) {
  config_.validate();
  if (calibration.lasers.size() != kStatusCalibratedLasers) {
    throw ConfigError("status cycle: calibration '" + calibration.source + "' has " +
                      std::to_string(calibration.lasers.size()) + " lasers, expected 64");
  }
  std::array<const LaserCalibration*, kStatusCalibratedLasers> by_id{};
  for (const LaserCalibration& laser : calibration.lasers) {
    if (laser.laser_id < 0 || laser.laser_id >= 64 || by_id[laser.laser_id] != nullptr) {
      throw ConfigError("status cycle: calibration '" + calibration.source +
                        "' has a bad or duplicate laser id " + std::to_string(laser.laser_id));
    }
    by_id[laser.laser_id] = &laser;
  }
  constexpr double kCentiDeg = 100.0 * 180.0 / std::numbers::pi;  // rad -> 0.01 deg
  RollingBuilder b;
  for (std::size_t id = 0; id < kStatusCalibratedLasers; ++id) {
    const LaserCalibration& l = *by_id[id];
    const int laser = static_cast<int>(id);
    if (l.min_intensity < 0 || l.min_intensity > 255 || l.max_intensity < 0 ||
        l.max_intensity > 255) {
      throw ConfigError("status cycle: laser " + std::to_string(laser) +
                        " min/max_intensity outside 0..255");
    }
    if (id == 0) {  // UNIT# marker and the block thresholds (VeloView: laser 0's cycle n+0)
      b.cycle(kUnitTypes);
      for (std::uint8_t c : kUnitMarker) b.u8(c);
      b.u8(config_.upper_threshold);
      b.u8(config_.lower_threshold);
    } else {  // warning bits (none set) and reserved bytes
      b.cycle(kWarningTypes);
      for (std::size_t i = 0; i < kStatusRollingBytes; ++i) b.u8(0);
    }
    b.cycle(kDigitTypes);  // (a)
    b.u8(static_cast<std::uint8_t>(id));
    b.i16(to_wire<std::int16_t>(l.vert_correction_rad, kCentiDeg, "vert_correction", laser));
    b.i16(to_wire<std::int16_t>(l.rot_correction_rad, kCentiDeg, "rot_correction", laser));
    b.i16(to_wire<std::int16_t>(l.dist_correction_m, 1000, "dist_correction", laser));
    b.cycle(kDigitTypes);  // (b)
    b.i16(to_wire<std::int16_t>(l.dist_correction_x_m, 1000, "dist_correction_x", laser));
    b.i16(to_wire<std::int16_t>(l.dist_correction_y_m, 1000, "dist_correction_y", laser));
    b.i16(to_wire<std::int16_t>(l.vert_offset_correction_m, 1000, "vert_offset", laser));
    const auto horiz = static_cast<std::uint16_t>(
        to_wire<std::int16_t>(l.horiz_offset_correction_m, 1000, "horiz_offset", laser));
    b.u8(static_cast<std::uint8_t>(horiz & 0xFF));
    b.cycle(kDigitTypes);  // (c)
    b.u8(static_cast<std::uint8_t>(horiz >> 8));
    b.i16(to_wire<std::int16_t>(l.focal_distance_m, 1000, "focal_distance", laser));
    b.i16(to_wire<std::int16_t>(l.focal_slope, 1000, "focal_slope", laser));
    b.u8(static_cast<std::uint8_t>(l.min_intensity));
    b.u8(static_cast<std::uint8_t>(l.max_intensity));
  }
  std::vector<std::uint8_t> laser_bytes;
  for (const StatusBytes& s : b.out) laser_bytes.push_back(s.value);

  const StatusTime& ct = config_.calibration_time;  // last4cyclesByte, cycle n+0
  b.cycle(kDigitTypes);
  b.u8(static_cast<std::uint8_t>(ct.year - 2000));
  b.u8(static_cast<std::uint8_t>(ct.month));
  b.u8(static_cast<std::uint8_t>(ct.day));
  b.u8(static_cast<std::uint8_t>(ct.hour));
  b.u8(static_cast<std::uint8_t>(ct.minute));
  b.u8(static_cast<std::uint8_t>(ct.second));
  b.u8(config_.humidity);
  b.cycle(kMotorTypes);  // n+1
  b.i16(static_cast<std::int16_t>(config_.motor_rpm));
  b.u16(config_.fov_start_raw);
  b.u16(config_.fov_end_raw);
  b.u8(0);               // real life time, low byte
  b.cycle(kDigitTypes);  // n+2
  b.u8(0);               // real life time, high byte
  for (std::uint8_t byte : config_.source_ip) b.u8(byte);
  b.u8(config_.destination_ip[0]);
  b.u8(config_.destination_ip[1]);
  b.cycle(kReturnTypes);  // n+3
  b.u8(config_.destination_ip[2]);
  b.u8(config_.destination_ip[3]);
  b.u8(return_status(config_.return_mode));
  b.u8(0);  // reserved
  b.u8(config_.power_level);
  b.u16(crc16(laser_bytes));
  rolling_ = std::move(b.out);
}

StatusBytes StatusCycleWriter::bytes_for_packet(std::uint64_t packet_index,
                                                const StatusTime& utc) const {
  const auto position = static_cast<std::size_t>(packet_index % kStatusCycleLength);
  switch (position) {
    case 0:
      return {'H', static_cast<std::uint8_t>(utc.hour)};
    case 1:
      return {'M', static_cast<std::uint8_t>(utc.minute)};
    case 2:
      return {'S', static_cast<std::uint8_t>(utc.second)};
    case 3:
      return {'D', static_cast<std::uint8_t>(utc.day)};
    case 4:
      return {'N', static_cast<std::uint8_t>(utc.month)};
    case 5:
      return {'Y', static_cast<std::uint8_t>(utc.year - 2000)};
    case 6:
      return {'G', config_.gps_status};
    case 7:
      return {'T', config_.temperature_c};
    case 8:
      return {'V', config_.firmware_version};
    default:
      break;
  }
  const auto cycle =
      static_cast<std::size_t>(packet_index / kStatusCycleLength % kStatusCyclesPerSequence);
  return rolling_[cycle * kStatusRollingBytes + position - kStatusFixedEntries];
}

std::optional<StatusTime> StatusCycleReader::time() const {
  for (int field : time_fields_) {
    if (field < 0) return std::nullopt;
  }
  StatusTime t;
  t.hour = time_fields_[0];
  t.minute = time_fields_[1];
  t.second = time_fields_[2];
  t.day = time_fields_[3];
  t.month = time_fields_[4];
  t.year = 2000 + time_fields_[5];
  return t;
}

void StatusCycleReader::lose_sync() {
  if (position_ >= 0) ++sync_losses_;
  position_ = -1;
  collecting_ = false;
  rolling_.clear();
}

void StatusCycleReader::feed(std::uint8_t type, std::uint8_t value) {
  if (position_ < 0 || (position_ < static_cast<int>(kStatusFixedEntries)
                            ? type != kFixedTypes[static_cast<std::size_t>(position_)]
                            : is_fixed_type(type))) {
    // Out of step (a dropped packet, or not yet synchronised): restart at an 'H'.
    if (position_ >= 0) lose_sync();
    if (type != 'H') return;
    position_ = 0;
  }
  const auto p = static_cast<std::size_t>(position_);
  if (p < kStatusFixedEntries) {
    switch (p) {
      case 6:
        gps_status_ = value;
        break;
      case 7:
        temperature_c_ = value;
        break;
      case 8:
        firmware_version_ = value;
        break;
      default:
        time_fields_[p] = value;
        break;
    }
  } else {
    cycle_bytes_[p - kStatusFixedEntries] = value;
  }
  if (++position_ == static_cast<int>(kStatusCycleLength)) {
    position_ = 0;
    end_of_cycle();
  }
}

void StatusCycleReader::end_of_cycle() {
  const bool marker = std::equal(kUnitMarker.begin(), kUnitMarker.end(), cycle_bytes_.begin());
  if (marker) {
    collecting_ = true;
    rolling_.clear();
  }
  if (!collecting_) return;
  rolling_.insert(rolling_.end(), cycle_bytes_.begin(), cycle_bytes_.end());
  if (rolling_.size() < kStatusCyclesPerSequence * kStatusRollingBytes) return;

  // A full sequence: decode it (VeloView HDL64LoadCorrectionsFromStreamData layout).
  constexpr double kRadPerCentiDeg = std::numbers::pi / 180.0 / 100.0;
  StatusUnitInfo info;
  info.calibration.source = "status cycle";
  info.calibration.distance_resolution_m = 0.002;
  info.upper_threshold = rolling_[5];
  info.lower_threshold = rolling_[6];
  bool valid = true;
  for (std::size_t id = 0; id < kStatusCalibratedLasers; ++id) {
    const std::uint8_t* r = rolling_.data() + id * kLaserCycles * kStatusRollingBytes;
    const std::uint8_t* a = r + 7;
    const std::uint8_t* bb = r + 14;
    const std::uint8_t* c = r + 21;
    if (a[0] != id) valid = false;  // channel number: a misplaced sequence is discarded
    LaserCalibration l;
    l.laser_id = static_cast<int>(id);
    l.vert_correction_rad = get_i16(a + 1) * kRadPerCentiDeg;
    l.rot_correction_rad = get_i16(a + 3) * kRadPerCentiDeg;
    l.dist_correction_m = get_i16(a + 5) / 1000.0;
    l.dist_correction_x_m = get_i16(bb) / 1000.0;
    l.dist_correction_y_m = get_i16(bb + 2) / 1000.0;
    l.vert_offset_correction_m = get_i16(bb + 4) / 1000.0;
    const std::uint8_t horiz[2] = {bb[6], c[0]};
    l.horiz_offset_correction_m = get_i16(horiz) / 1000.0;
    l.focal_distance_m = get_i16(c + 1) / 1000.0;
    l.focal_slope = get_i16(c + 3) / 1000.0;
    l.min_intensity = c[5];
    l.max_intensity = c[6];
    // As ROS gen_calibration.py: two-point correction when both X and Y are given.
    l.two_pt_correction_available = l.dist_correction_x_m != 0.0 && l.dist_correction_y_m != 0.0;
    info.calibration.lasers.push_back(l);
  }
  const std::uint8_t* t = rolling_.data() + kTailCycle * kStatusRollingBytes;
  info.calibration_time = {2000 + t[0], t[1], t[2], t[3], t[4], t[5]};
  info.humidity = t[6];
  info.motor_rpm = get_i16(t + 7);
  info.fov_start_raw = get_u16(t + 9);
  info.fov_end_raw = get_u16(t + 11);
  for (std::size_t i = 0; i < 4; ++i) info.source_ip[i] = t[15 + i];
  info.destination_ip = {t[19], t[20], t[21], t[22]};
  info.return_mode =
      t[23] == 1 ? ReturnMode::kLast : (t[23] == 2 ? ReturnMode::kDual : ReturnMode::kStrongest);
  info.power_level = t[25];
  info.calibration_crc = get_u16(t + 26);
  if (valid) {
    unit_info_ = std::move(info);
    ++sequences_decoded_;
  } else {
    ++sync_losses_;
  }
  collecting_ = false;
  rolling_.clear();
}

}  // namespace zenea::sensor
