#pragma once
// ROS 1 bags (format 2.0) through ROS's own rosbag_storage library: revolutions as
// sensor_msgs/PointCloud2, poses as nav_msgs/Odometry, nav_msgs/Path and tf2_msgs/TFMessage,
// and PointCloud2 topics read back as revolutions. The only zenea code that sees ROS: its
// headers stay inside bag_file.cpp (which is compiled as C++17, see CMakeLists.txt), so this
// header keeps to C++17 too. Stamps are seconds on the capture's clock; docs/rosbag.md.

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sensor_model/point.hpp"

namespace zenea::rosbag {

/// A pose of `child_frame` in `parent_frame` at `stamp_s`.
struct StampedTransform {
  double stamp_s = 0.0;
  std::string parent_frame, child_frame;
  Eigen::Isometry3d T_parent_child = Eigen::Isometry3d::Identity();
};

/// nav_msgs/Odometry: the pose, and the velocity in the child frame (ROS's convention).
struct Odometry {
  StampedTransform pose;
  Eigen::Vector3d linear_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_radps = Eigen::Vector3d::Zero();
};

/// Writes a bag under a temporary name beside `path` and renames it into place on close(): a
/// bag cut short by an error is never left under its final name.
class BagWriter {
 public:
  explicit BagWriter(const std::filesystem::path& path);  // throws InputError naming the path
  ~BagWriter();                                           // without close(): removes the bag
  BagWriter(const BagWriter&) = delete;
  BagWriter& operator=(const BagWriter&) = delete;

  /// sensor_msgs/PointCloud2 laid out as the ROS velodyne driver publishes its PointXYZIRT
  /// clouds: float32 x y z intensity at offsets 0 4 8 12, uint16 ring at 16, float32 time at 18
  /// (point_step 22). header.stamp = the revolution's start; time = each point's stamp minus it.
  void write_cloud(const std::string& topic, const std::string& frame_id,
                   const sensor::Revolution& revolution);
  void write_odometry(const std::string& topic, const Odometry& odometry);
  /// One tf2_msgs/TFMessage holding `transforms` (/tf, or /tf_static for fixed ones).
  void write_transforms(const std::string& topic, const std::vector<StampedTransform>& transforms);
  /// nav_msgs/Path of `child_frame` poses in `frame_id`, stamped with the last pose's stamp.
  void write_path(const std::string& topic, const std::vector<StampedTransform>& poses);
  void close();

 private:
  struct Bag;
  std::unique_ptr<Bag> bag_;
  std::filesystem::path path_, partial_path_;
};

/// A topic of a bag and its message type, e.g. {"/velodyne_points", "sensor_msgs/PointCloud2"}.
struct BagTopic {
  std::string name, type;
  std::uint64_t messages = 0;
};
std::vector<BagTopic> bag_topics(const std::filesystem::path& path);

struct BagCloudConfig {
  std::string topic = "/velodyne_points";
  /// Multiplies every intensity; empty = 255 if the first cloud's intensities all lie in
  /// [0, 1] (KITTI's reflectance, as kitti2bag writes it), else 1 (the Velodyne 0..255 scale).
  std::optional<double> intensity_scale;
  /// A cloud stamped before the one before it, or more than this after it, starts a new
  /// trajectory segment (sensor::Revolution::segment_start), as a sensor-clock jump does.
  double segment_gap_s = 1.0;
};

/// The sensor_msgs/PointCloud2 messages of one topic, in bag order, as revolutions: fields x y z
/// (any numeric type, either byte order) and, when present, intensity ("intensity", "i" or
/// "reflectance"), ring and time (seconds after header.stamp, as the velodyne driver writes
/// it). Points without time take the header stamp; points with a non-finite coordinate are
/// dropped (organised clouds mark missing returns so).
class BagCloudReader {
 public:
  /// Throws InputError naming the file if it is no bag, or if it has no such PointCloud2 topic
  /// (the message lists the ones it has).
  BagCloudReader(const std::filesystem::path& path, BagCloudConfig config = {});
  ~BagCloudReader();
  BagCloudReader(const BagCloudReader&) = delete;
  BagCloudReader& operator=(const BagCloudReader&) = delete;

  std::uint64_t size() const;  // the topic's messages
  /// The next cloud; false after the last. Throws InputError naming the file and the message
  /// if a cloud's fields or sizes are inconsistent.
  bool next(sensor::Revolution& revolution);
  double intensity_scale() const;  // the scale applied (decided on the first cloud when auto)

 private:
  struct View;
  std::unique_ptr<View> view_;
};

}  // namespace zenea::rosbag
