#pragma once
// A decoded LIDAR return and a revolution of them: the one type the mapper reads, whether the
// points came from packets (real or simulated), KITTI scans or point cloud files.
// Frame: the ROS velodyne driver's sensor frame (x forward, y left, z up), metres.

#include <cstdint>
#include <limits>
#include <vector>

namespace zenea::sensor {

inline constexpr std::uint16_t kUnknownLaser = std::numeric_limits<std::uint16_t>::max();

struct Point {
  float x_m = 0.0f;
  float y_m = 0.0f;
  float z_m = 0.0f;
  float intensity = 0.0f;               // corrected intensity, 0..255
  double stamp_s = 0.0;                 // time of this laser's firing (unwrapped, seconds)
  std::uint16_t laser = kUnknownLaser;  // laser id as in the calibration
  std::uint16_t ring = kUnknownLaser;   // rank by elevation, 0 = lowest beam
  std::uint8_t return_index = 0;        // 0 = first/strongest, 1 = second return (dual mode)
  std::uint8_t block = 0;               // firing block within its packet (0..11)
  std::uint32_t packet = 0;  // index of its data packet in the stream: with block and laser it
                             // names the return, e.g. to match it with simulated ground truth
};

/// One turn of the head (or one scan of a file sequence).
struct Revolution {
  std::uint64_t index = 0;
  double start_stamp_s = 0.0;
  double end_stamp_s = 0.0;
  std::vector<Point> points;
  std::size_t packets = 0;          // packets that contributed
  std::size_t dropped_packets = 0;  // gaps detected inside this revolution
  /// The first revolution after a sensor-clock jump or reset (revolution.hpp): it starts a new
  /// trajectory segment, and the time since the revolution before says nothing about the motion.
  bool segment_start = false;
};

}  // namespace zenea::sensor
