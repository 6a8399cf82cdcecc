#include "sensor_model/point_conversion.hpp"

#include <cmath>
#include <string>

#include "sensor_model/errors.hpp"
#include "sensor_model/firing_timing.hpp"
#include "sensor_model/packet_codec.hpp"

namespace zenea::sensor {
namespace {

constexpr double kPi = 3.14159265358979323846;   // M_PI, as ROS angles::from_degrees uses
constexpr float kRosRotationResolution = 0.01f;  // rawdata.h ROTATION_RESOLUTION (float)

float sqr(float value) { return value * value; }

std::size_t expected_lasers(SensorModel model) {
  switch (model) {
    case SensorModel::kHdl64e:
      return 64;
    case SensorModel::kHdl32e:
      return 32;
    case SensorModel::kVlp16:
      return 16;
    case SensorModel::kUnknown:
      break;
  }
  throw ConfigError("point conversion: sensor model must be HDL-64E, HDL-32E or VLP-16");
}

Calibration calibration_from_elevations(const std::vector<double>& elevation_deg,
                                        const std::vector<double>& vert_offset_m,
                                        const std::string& source) {
  Calibration calibration;
  calibration.source = source;
  calibration.distance_resolution_m = 0.002;
  for (std::size_t i = 0; i < elevation_deg.size(); ++i) {
    LaserCalibration laser;
    laser.laser_id = static_cast<int>(i);
    laser.vert_correction_rad = elevation_deg[i] * kPi / 180.0;
    laser.vert_offset_correction_m = vert_offset_m.empty() ? 0.0 : vert_offset_m[i];
    calibration.lasers.push_back(laser);
  }
  return calibration;
}

}  // namespace

void ConversionConfig::validate() const {
  if (!(min_range_m >= 0.0 && min_range_m < 200.0)) {
    throw ConfigError("conversion.min_range_m = " + std::to_string(min_range_m) +
                      ": allowed [0, 200)");
  }
  if (!(max_range_m > min_range_m && max_range_m <= 200.0)) {
    throw ConfigError("conversion.max_range_m = " + std::to_string(max_range_m) +
                      ": allowed (min_range_m, 200]");
  }
}

LaserCorrectionF make_laser_correction(const LaserCalibration& laser) {
  // calibration.cc keeps every field as float and caches cosf/sinf of the float angles.
  LaserCorrectionF c;
  c.rot_correction = static_cast<float>(laser.rot_correction_rad);
  c.vert_correction = static_cast<float>(laser.vert_correction_rad);
  c.dist_correction = static_cast<float>(laser.dist_correction_m);
  c.dist_correction_x = static_cast<float>(laser.dist_correction_x_m);
  c.dist_correction_y = static_cast<float>(laser.dist_correction_y_m);
  c.vert_offset_correction = static_cast<float>(laser.vert_offset_correction_m);
  c.horiz_offset_correction = static_cast<float>(laser.horiz_offset_correction_m);
  c.focal_distance = static_cast<float>(laser.focal_distance_m);
  c.focal_slope = static_cast<float>(laser.focal_slope);
  c.min_intensity = static_cast<float>(laser.min_intensity);
  c.max_intensity = static_cast<float>(laser.max_intensity);
  c.cos_rot_correction = std::cos(c.rot_correction);
  c.sin_rot_correction = std::sin(c.rot_correction);
  c.cos_vert_correction = std::cos(c.vert_correction);
  c.sin_vert_correction = std::sin(c.vert_correction);
  c.two_pt_correction_available = laser.two_pt_correction_available;
  return c;
}

namespace {

// rawdata.cc's tables, computed as it computes them: at run time, with the C library's cosf and
// sinf. A function, not a lambda: a lambda is implicitly constexpr, and GCC then evaluated the
// loop at compile time with correctly rounded values, which differ from glibc's in ~1.3 % of the
// entries by one ulp (and from clang's build, which computed them at run time).
RotationTables computed_rotation_tables() {
  RotationTables t;
  for (std::uint16_t r = 0; r < kRotationUnitsPerTurn; ++r) {
    // rawdata.cc: float rotation = angles::from_degrees(ROTATION_RESOLUTION * rot_index);
    const float degrees = kRosRotationResolution * static_cast<float>(r);
    const auto rotation = static_cast<float>(static_cast<double>(degrees) * kPi / 180.0);
    t.cos_rot[r] = std::cos(rotation);
    t.sin_rot[r] = std::sin(rotation);
  }
  return t;
}

}  // namespace

const RotationTables& RotationTables::instance() {
  static const RotationTables tables = computed_rotation_tables();
  return tables;
}

Calibration hdl32e_calibration() {
  // HDL-32E user manual (63-9113), laser firing order and vertical angles, laser ids 0..31.
  return calibration_from_elevations(
      {-30.67, -9.33,  -29.33, -8.00,  -28.00, -6.67,  -26.67, -5.33,  -25.33, -4.00,  -24.00,
       -2.67,  -22.67, -1.33,  -21.33, 0.00,   -20.00, 1.33,   -18.67, 2.67,   -17.33, 4.00,
       -16.00, 5.33,   -14.67, 6.67,   -13.33, 8.00,   -12.00, 9.33,   -10.67, 10.67},
      {}, "built-in HDL-32E (user manual elevation table)");
}

Calibration vlp16_calibration() {
  // VLP-16 user manual (63-9243) table 9-1: vertical angle and vertical correction per laser.
  return calibration_from_elevations(
      {-15, 1, -13, 3, -11, 5, -9, 7, -7, 9, -5, 11, -3, 13, -1, 15},
      {0.0112, -0.0007, 0.0097, -0.0022, 0.0081, -0.0037, 0.0066, -0.0051, 0.0051, -0.0066, 0.0037,
       -0.0081, 0.0022, -0.0097, 0.0007, -0.0112},
      "built-in VLP-16 (user manual table 9-1)");
}

PointConverter::PointConverter(const Calibration& calibration, SensorModel model,
                               ConversionConfig config)
    : model_(model), config_(config) {
  config_.validate();
  const std::size_t lasers = expected_lasers(model);
  if (calibration.lasers.size() != lasers) {
    throw ConfigError("point conversion: calibration '" + calibration.source + "' has " +
                      std::to_string(calibration.lasers.size()) + " lasers, the " +
                      std::string(to_string(model)) + " needs " + std::to_string(lasers));
  }
  if (!(calibration.distance_resolution_m > 0.0)) {
    throw ConfigError("point conversion: calibration distance_resolution_m must be > 0");
  }
  distance_resolution_m_ = static_cast<float>(calibration.distance_resolution_m);
  corrections_.resize(lasers);
  for (const LaserCalibration& laser : calibration.lasers) {
    if (laser.laser_id < 0 || static_cast<std::size_t>(laser.laser_id) >= lasers) {
      throw ConfigError("point conversion: calibration laser id " + std::to_string(laser.laser_id) +
                        " out of range");
    }
    corrections_[static_cast<std::size_t>(laser.laser_id)] = make_laser_correction(laser);
  }
  const std::vector<int> rings = calibration.ring_of_laser();
  ring_of_laser_.assign(lasers, kUnknownLaser);
  for (std::size_t i = 0; i < calibration.lasers.size() && i < rings.size(); ++i) {
    ring_of_laser_[static_cast<std::size_t>(calibration.lasers[i].laser_id)] =
        static_cast<std::uint16_t>(rings[i]);
  }
  min_range_m_ = static_cast<float>(config_.min_range_m);
  max_range_m_ = static_cast<float>(config_.max_range_m);
  (void)RotationTables::instance();
}

// rawdata.cc RawData::unpack, statement for statement (float unless ROS promotes to double).
bool PointConverter::convert_return(int laser, std::uint16_t rotation_raw,
                                    std::uint16_t distance_raw, std::uint8_t intensity_raw,
                                    Point& point) const {
  if (distance_raw == 0 || rotation_raw >= kRotationUnitsPerTurn || laser < 0 ||
      static_cast<std::size_t>(laser) >= corrections_.size()) {
    return false;
  }
  const LaserCorrectionF& c = corrections_[static_cast<std::size_t>(laser)];
  float distance = static_cast<float>(distance_raw) * distance_resolution_m_;
  distance += c.dist_correction;
  // ROS compares the float distance with its double min_range/max_range.
  if (!(static_cast<double>(distance) >= config_.min_range_m &&
        static_cast<double>(distance) <= config_.max_range_m)) {
    return false;
  }
  const RotationTables& tables = RotationTables::instance();
  const float cos_rot_angle = tables.cos_rot[rotation_raw] * c.cos_rot_correction +
                              tables.sin_rot[rotation_raw] * c.sin_rot_correction;
  const float sin_rot_angle = tables.sin_rot[rotation_raw] * c.cos_rot_correction -
                              tables.cos_rot[rotation_raw] * c.sin_rot_correction;
  const float horiz_offset = c.horiz_offset_correction;
  const float vert_offset = c.vert_offset_correction;
  const float cos_vert_angle = c.cos_vert_correction;
  const float sin_vert_angle = c.sin_vert_correction;

  float xy_distance = distance * cos_vert_angle - vert_offset * sin_vert_angle;
  const float xx = std::fabs(xy_distance * sin_rot_angle - horiz_offset * cos_rot_angle);
  const float yy = std::fabs(xy_distance * cos_rot_angle + horiz_offset * sin_rot_angle);
  float distance_corr_x = 0;
  float distance_corr_y = 0;
  if (c.two_pt_correction_available) {
    // The literals are double in ROS, so these two lines are evaluated in double.
    distance_corr_x =
        static_cast<float>(static_cast<double>(c.dist_correction - c.dist_correction_x) *
                               (static_cast<double>(xx) - 2.4) / (25.04 - 2.4) +
                           static_cast<double>(c.dist_correction_x));
    distance_corr_x -= c.dist_correction;
    distance_corr_y =
        static_cast<float>(static_cast<double>(c.dist_correction - c.dist_correction_y) *
                               (static_cast<double>(yy) - 1.93) / (25.04 - 1.93) +
                           static_cast<double>(c.dist_correction_y));
    distance_corr_y -= c.dist_correction;
  }
  const float distance_x = distance + distance_corr_x;
  xy_distance = distance_x * cos_vert_angle - vert_offset * sin_vert_angle;
  const float x = xy_distance * sin_rot_angle - horiz_offset * cos_rot_angle;
  const float distance_y = distance + distance_corr_y;
  xy_distance = distance_y * cos_vert_angle - vert_offset * sin_vert_angle;
  const float y = xy_distance * cos_rot_angle + horiz_offset * sin_rot_angle;
  const float z = distance_y * sin_vert_angle + vert_offset * cos_vert_angle;

  // Intensity: focal_distance is in metres here but ROS divides by the manual's 13100 cm;
  // reproduced on purpose (format reference section 2.5).
  float intensity = intensity_raw;
  const float focal_offset = 256 * (1 - c.focal_distance / 13100) * (1 - c.focal_distance / 13100);
  intensity += c.focal_slope *
               std::fabs(focal_offset - 256 * sqr(1 - static_cast<float>(distance_raw) / 65535));
  intensity = intensity < c.min_intensity ? c.min_intensity : intensity;
  intensity = intensity > c.max_intensity ? c.max_intensity : intensity;

  // Velodyne-native (x right, y forward) -> ROS (x forward, y left).
  point.x_m = y;
  point.y_m = -x;
  point.z_m = z;
  point.intensity = intensity;
  point.laser = static_cast<std::uint16_t>(laser);
  point.ring = ring_of_laser_[static_cast<std::size_t>(laser)];
  return true;
}

void PointConverter::convert_packet(const DataPacket& packet, double packet_stamp_s,
                                    std::vector<Point>& out) const {
  switch (model_) {
    case SensorModel::kHdl64e:
      convert_hdl64e(packet, packet_stamp_s, out);
      break;
    case SensorModel::kHdl32e:
      convert_hdl32e(packet, packet_stamp_s, out);
      break;
    default:
      convert_vlp16(packet, packet_stamp_s, out);
      break;
  }
}

namespace {

// Per (mode, block, channel) time offsets: computed once, the table lookups are hot.
struct OffsetTable {
  std::array<std::array<std::array<double, kLasersPerBlock>, kBlocksPerPacket>, 2> offset_s{};
  explicit OffsetTable(SensorModel model) {
    for (std::size_t m = 0; m < 2; ++m) {
      const ReturnMode mode = m == 0 ? ReturnMode::kStrongest : ReturnMode::kDual;
      for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
        for (std::size_t j = 0; j < kLasersPerBlock; ++j) {
          offset_s[m][b][j] = firing_time_offset_s(model, mode, b, j);
        }
      }
    }
  }
  const std::array<std::array<double, kLasersPerBlock>, kBlocksPerPacket>& of(
      ReturnMode mode) const {
    return offset_s[mode == ReturnMode::kDual ? 1 : 0];
  }
};

bool same_return(const LaserReturnRaw& a, const LaserReturnRaw& b) {
  return a.distance_raw == b.distance_raw && a.intensity_raw == b.intensity_raw;
}

}  // namespace

void PointConverter::convert_hdl64e(const DataPacket& packet, double packet_stamp_s,
                                    std::vector<Point>& out) const {
  static const OffsetTable table(SensorModel::kHdl64e);
  const ReturnMode mode = detect_return_mode(packet, SensorModel::kHdl64e);
  const bool dual = mode == ReturnMode::kDual;
  const auto& offsets = table.of(mode);
  Point point;
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    const FiringBlock& block = packet.blocks[b];
    const int bank = block.block_id == kLowerBlockId ? 32 : 0;
    const std::uint8_t return_index = dual && b % 4 >= 2 ? 1 : 0;
    for (std::size_t j = 0; j < kLasersPerBlock; ++j) {
      const LaserReturnRaw& r = block.returns[j];
      if (return_index == 1 && config_.drop_duplicate_second_return &&
          same_return(r, packet.blocks[b - 2].returns[j])) {
        continue;
      }
      if (!convert_return(bank + static_cast<int>(j), block.rotation_raw, r.distance_raw,
                          r.intensity_raw, point)) {
        continue;
      }
      point.stamp_s = packet_stamp_s + offsets[b][j];
      point.return_index = return_index;
      point.block = static_cast<std::uint8_t>(b);
      out.push_back(point);
    }
  }
}

void PointConverter::convert_hdl32e(const DataPacket& packet, double packet_stamp_s,
                                    std::vector<Point>& out) const {
  static const OffsetTable table(SensorModel::kHdl32e);
  const ReturnMode mode = detect_return_mode(packet, SensorModel::kHdl32e);
  const bool dual = mode == ReturnMode::kDual;
  const auto& offsets = table.of(mode);
  Point point;
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    const FiringBlock& block = packet.blocks[b];
    if (block.block_id != kUpperBlockId) continue;
    const std::uint8_t return_index = dual && b % 2 == 1 ? 1 : 0;
    for (std::size_t j = 0; j < kLasersPerBlock; ++j) {
      const LaserReturnRaw& r = block.returns[j];
      if (return_index == 1 && config_.drop_duplicate_second_return &&
          same_return(r, packet.blocks[b - 1].returns[j])) {
        continue;
      }
      if (!convert_return(static_cast<int>(j), block.rotation_raw, r.distance_raw, r.intensity_raw,
                          point)) {
        continue;
      }
      point.stamp_s = packet_stamp_s + offsets[b][j];
      point.return_index = return_index;
      point.block = static_cast<std::uint8_t>(b);
      out.push_back(point);
    }
  }
}

void PointConverter::convert_vlp16(const DataPacket& packet, double packet_stamp_s,
                                   std::vector<Point>& out) const {
  static const OffsetTable table(SensorModel::kVlp16);
  const ReturnMode mode = detect_return_mode(packet, SensorModel::kVlp16);
  const bool dual = mode == ReturnMode::kDual;
  const std::size_t stride = dual ? 2 : 1;  // dual: block pairs share one azimuth
  const auto& offsets = table.of(mode);
  const double block_duration_us = 2 * kVlp16SequencePeriod_s * 1e6;  // VLP16_BLOCK_TDURATION
  Point point;
  int last_azimuth_diff = 0;
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    const FiringBlock& block = packet.blocks[b];
    if (block.block_id != kUpperBlockId || block.rotation_raw >= kRotationUnitsPerTurn) continue;
    // Azimuth advance over this block, interpolated per channel as ROS unpack_vlp16 does;
    // the last block(s) reuse the previous advance.
    const std::size_t next = b - b % stride + stride;
    int azimuth_diff = last_azimuth_diff;
    if (next < kBlocksPerPacket) {
      azimuth_diff =
          (packet.blocks[next].rotation_raw - block.rotation_raw + kRotationUnitsPerTurn) %
          kRotationUnitsPerTurn;
      last_azimuth_diff = azimuth_diff;
    }
    const std::uint8_t return_index = dual && b % 2 == 1 ? 1 : 0;
    for (std::size_t j = 0; j < kLasersPerBlock; ++j) {
      const LaserReturnRaw& r = block.returns[j];
      if (return_index == 1 && config_.drop_duplicate_second_return &&
          same_return(r, packet.blocks[b - 1].returns[j])) {
        continue;
      }
      const std::size_t firing = j / 16, dsr = j % 16;
      const double azimuth_f =
          block.rotation_raw + azimuth_diff *
                                   (static_cast<double>(dsr) * kVlp16ChannelPeriod_s * 1e6 +
                                    static_cast<double>(firing) * kVlp16SequencePeriod_s * 1e6) /
                                   block_duration_us;
      const auto azimuth = static_cast<std::uint16_t>(static_cast<int>(std::lround(azimuth_f)) %
                                                      kRotationUnitsPerTurn);
      if (!convert_return(static_cast<int>(dsr), azimuth, r.distance_raw, r.intensity_raw, point)) {
        continue;
      }
      point.stamp_s = packet_stamp_s + offsets[b][j];
      point.return_index = return_index;
      point.block = static_cast<std::uint8_t>(b);
      out.push_back(point);
    }
  }
}

}  // namespace zenea::sensor
