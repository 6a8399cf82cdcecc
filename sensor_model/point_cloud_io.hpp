#pragma once
// Point cloud files: writers for one revolution (or a map) and readers for point cloud
// sequences. Points in the ROS sensor frame (x forward, y left, z up), metres. All writers go
// through write_file_atomically (temporary file, then rename). Formats: docs/pcap.md.
//  - PLY: binary little-endian, vertex properties float x y z intensity, uint16 ring,
//    double stamp (absolute seconds): CloudCompare, PCL and Open3D read it (Open3D skips a
//    ring spelt "ushort").
//  - PCD v0.7 binary: FIELDS x y z intensity ring time, TYPE F F F F U F, time = float seconds
//    since the cloud's time origin (the velodyne_pointcloud PointXYZIRT convention).
//  A cloud that is not one revolution's returns (a map's voxel centroids) has no ring and no
//  stamp: its files hold x y z intensity only (CloudContent).
//  - KITTI .bin: float32 x, y, z, intensity / 255 (0..1) per point, nothing else.
//  - CSV: header line, then one point per line.

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "sensor_model/point.hpp"

namespace zenea::sensor {

enum class CloudFormat { kPly, kPcd, kKitti, kCsv };

/// "ply", "pcd", "kitti", "csv"; throws ConfigError naming the allowed values otherwise.
CloudFormat parse_cloud_format(std::string_view name);
std::string_view file_extension(CloudFormat format);  // ".ply", ".pcd", ".bin", ".csv"

/// One numeric field of a binary point record (PCD, PLY, sensor_msgs/PointCloud2): `kind` 'i'
/// signed integer, 'u' unsigned or 'f' floating point, of `size` bytes (1, 2, 4 or 8).
struct RecordScalar {
  char kind = 'f';
  std::size_t size = 4;
};

/// The field's value at `p` as a double; `swap` reverses its bytes (data in the other byte order).
double load_record_scalar(const char* p, RecordScalar s, bool swap);

/// What a cloud file says about its points besides x y z intensity.
struct CloudContent {
  std::string frame = "ROS sensor frame";  // named in the file's header comment
  bool ring_and_stamp = true;  // a revolution's returns have them; a map's centroids have none
};

void write_ply(const std::vector<Point>& points, const std::filesystem::path& path,
               const CloudContent& content = {});
/// `time_origin_s` is subtracted from each stamp (recorded in a "# time_origin_s" comment line,
/// which read_pcd restores).
void write_pcd(const std::vector<Point>& points, const std::filesystem::path& path,
               double time_origin_s, const CloudContent& content = {});
/// A cloud too large to hold twice (a map), written as it is produced: `source(emit)` calls
/// emit once per point, `count` times, the same points in the same order on every call.
using PointSource = std::function<void(const std::function<void(const Point&)>& emit)>;
void write_ply(std::size_t count, const PointSource& source, const std::filesystem::path& path,
               const CloudContent& content = {});
void write_pcd(std::size_t count, const PointSource& source, const std::filesystem::path& path,
               double time_origin_s, const CloudContent& content = {});
void write_kitti_bin(const std::vector<Point>& points, const std::filesystem::path& path);
void write_csv(const std::vector<Point>& points, const std::filesystem::path& path);
/// Dispatches on `format`; the PCD time origin is the earliest stamp.
void write_point_cloud(const std::vector<Point>& points, const std::filesystem::path& path,
                       CloudFormat format);

/// PLY: ascii, binary_little_endian or binary_big_endian; a vertex element with float or
/// double x y z and optional intensity (also "scalar_intensity", "reflectance",
/// "scalar_Intensity"), ring, laser, stamp (also "time", "timestamp") of any scalar type; other
/// properties and elements (faces after the vertices, or list-free elements before) are skipped.
/// Throws InputError naming the file and the header line or vertex that is wrong.
std::vector<Point> read_ply(const std::filesystem::path& path);
/// PCD v0.7 (and 0.6 without VERSION checks): DATA ascii or binary (binary_compressed is
/// rejected), fields x y z [intensity] [ring] [time] [laser] of any TYPE/SIZE, COUNT 1 for those.
std::vector<Point> read_pcd(const std::filesystem::path& path);
/// KITTI .bin: float32 quadruples; intensity scaled back to 0..255.
std::vector<Point> read_kitti_bin(const std::filesystem::path& path);
/// By extension: .ply, .pcd, .bin.
std::vector<Point> read_point_cloud(const std::filesystem::path& path);

}  // namespace zenea::sensor
