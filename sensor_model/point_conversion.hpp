#pragma once
// Packets -> points with the exact math of the ROS velodyne driver (velodyne_pointcloud
// rawdata.cc, RawData::unpack): two-point distance correction, focal intensity correction (with
// ROS's cm/m unit quirk reproduced), range filter on the distance before the two-point
// correction, single-precision float arithmetic and lookup tables as ROS computes them.
// ../shared/reference/hdl64e-format.md section 2.5, docs/packet-format.md.
// Frame of the output: ROS sensor frame (x forward, y left, z up). The Velodyne-native frame
// (y forward, x right) exists only inside this file's implementation.

#include <array>
#include <cstdint>
#include <vector>

#include "sensor_model/calibration.hpp"
#include "sensor_model/packet.hpp"
#include "sensor_model/point.hpp"

namespace zenea::sensor {

struct ConversionConfig {
  double min_range_m = 0.4;    // 64e_S3.launch default; applied to raw*res + dist_correction
  double max_range_m = 130.0;  // idem
  // Dual return: drop a second return identical (distance and intensity) to the first
  // (velodyne-rs / VeloView behaviour; ROS keeps both). See docs/packet-format.md.
  bool drop_duplicate_second_return = true;

  void validate() const;  // ConfigError: 0 <= min_range_m < max_range_m <= 200
};

/// One laser's corrections as ROS keeps them: float values and cached sin/cos.
struct LaserCorrectionF {
  float rot_correction = 0, vert_correction = 0;
  float dist_correction = 0, dist_correction_x = 0, dist_correction_y = 0;
  float vert_offset_correction = 0, horiz_offset_correction = 0;
  float focal_distance = 0, focal_slope = 0;
  float min_intensity = 0, max_intensity = 255;
  float cos_rot_correction = 1, sin_rot_correction = 0;
  float cos_vert_correction = 1, sin_vert_correction = 0;
  bool two_pt_correction_available = false;
};
LaserCorrectionF make_laser_correction(const LaserCalibration& laser);

/// ROS's cos/sin tables over rotation units (0.01 deg): float(radians(0.01f * r)), cosf/sinf.
struct RotationTables {
  std::array<float, kRotationUnitsPerTurn> cos_rot{};
  std::array<float, kRotationUnitsPerTurn> sin_rot{};
  static const RotationTables& instance();
};

/// The built-in calibrations of the other models, from the manuals' elevation tables
/// (no offsets, 2 mm resolution). HDL-32E user manual (63-9113) laser table; VLP-16 user
/// manual (63-9243) table 9-1. Lasers are indexed by channel.
Calibration hdl32e_calibration();
Calibration vlp16_calibration();

class PointConverter {
 public:
  /// Throws ConfigError if the calibration's laser count does not fit the model (64 for the
  /// HDL-64E, 32 for the HDL-32E, 16 for the VLP-16) or `config` is invalid.
  PointConverter(const Calibration& calibration, SensorModel model = SensorModel::kHdl64e,
                 ConversionConfig config = {});

  /// Appends the packet's valid returns to `out`. `packet_stamp_s` is the packet's time (for the
  /// 64E: of its last firing); each point gets packet_stamp_s + firing_time_offset_s(...).
  /// The return mode is detected per packet. Block ids not matching the model are skipped.
  void convert_packet(const DataPacket& packet, double packet_stamp_s,
                      std::vector<Point>& out) const;

  /// One return: false if raw == 0, the distance is outside the range window, the rotation is
  /// >= 36000 or the laser is not in the calibration. Fills x/y/z,
  /// intensity, laser and ring of `point` (not the stamp).
  bool convert_return(int laser, std::uint16_t rotation_raw, std::uint16_t distance_raw,
                      std::uint8_t intensity_raw, Point& point) const;

  SensorModel model() const { return model_; }
  const ConversionConfig& config() const { return config_; }
  std::size_t laser_count() const { return corrections_.size(); }

 private:
  void convert_hdl64e(const DataPacket& packet, double packet_stamp_s,
                      std::vector<Point>& out) const;
  void convert_hdl32e(const DataPacket& packet, double packet_stamp_s,
                      std::vector<Point>& out) const;
  void convert_vlp16(const DataPacket& packet, double packet_stamp_s,
                     std::vector<Point>& out) const;

  SensorModel model_;
  ConversionConfig config_;
  float distance_resolution_m_;
  float min_range_m_, max_range_m_;
  std::vector<LaserCorrectionF> corrections_;
  std::vector<std::uint16_t> ring_of_laser_;
};

}  // namespace zenea::sensor
