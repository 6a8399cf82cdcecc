#pragma once
// KITTI velodyne scans: little-endian float32 records (x, y, z, reflectance 0..1), 16 bytes a
// point, no header; KITTI's velodyne frame is the ROS sensor frame (x forward, y left, z up).

#include <filesystem>
#include <vector>

#include "sensor_model/point.hpp"

namespace zenea::mapping {

/// Reads one .bin scan; reflectance is scaled to the 0..255 intensity range. Throws InputError
/// naming the file if its size is not a multiple of 16 bytes or a value is not finite.
sensor::Revolution read_kitti_scan(const std::filesystem::path& path);
/// The .bin files of a folder, sorted by name; throws InputError if there are none.
std::vector<std::filesystem::path> list_kitti_scans(const std::filesystem::path& folder);

}  // namespace zenea::mapping
