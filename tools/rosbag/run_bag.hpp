#pragma once
// What zenea puts into ROS bags: a capture's revolutions, a simulated run's ground truth and a
// mapped trajectory, under REP-105 frame names (docs/rosbag.md). Stamps: the capture's clock,
// as every trajectory file of a run.

#include <filesystem>
#include <functional>
#include <string>

#include "sensor_model/revolution.hpp"
#include "sensor_model/trajectory.hpp"
#include "tools/rosbag/bag_file.hpp"

namespace zenea::rosbag {

struct BagNames {
  std::string cloud_topic = "/velodyne_points";
  std::string sensor_frame = "velodyne";
  std::string vehicle_frame = "base_link";
  std::string world_frame = "world";                   // the scene's frame (ground truth)
  std::string truth_topic = "/ground_truth/odometry";  // base_link in world
  std::string mapped_frame = "odom";  // the mapper's world frame: the first revolution's sensor
                                      // frame, where its chained trajectory starts
  std::string mapped_path_topic = "/zenea/path";
  std::string mapped_odometry_topic = "/zenea/odometry";  // velodyne in odom, per revolution
};

/// Called after each revolution with the fraction of the capture read and the revolutions so far.
using BagProgress = std::function<void(double fraction, std::uint64_t revolutions)>;

/// Every revolution `reader` gives, one PointCloud2 each on names.cloud_topic in
/// names.sensor_frame. Returns the number written.
std::uint64_t write_capture_clouds(sensor::CaptureReader& reader, BagWriter& bag,
                                   const BagNames& names = {}, const BagProgress& progress = {});

/// A capture as one bag at `bag_path`: the revolutions `reader` gives (write_capture_clouds)
/// and, when `capture_dir` (the capture's folder) is a simulated run's (has_ground_truth), the
/// run's ground truth. Returns the number of revolutions written.
std::uint64_t write_capture_bag(sensor::CaptureReader& reader,
                                const std::filesystem::path& capture_dir,
                                const std::filesystem::path& bag_path,
                                const BagProgress& progress = {});

/// True when `run_dir` holds a simulated run's ground truth (trajectory_vehicle.txt and
/// trajectory_sensor.txt).
bool has_ground_truth(const std::filesystem::path& run_dir);
/// The run's ground truth: per trajectory sample a nav_msgs/Odometry of base_link in world
/// (velocities by central differences, in base_link) and a /tf world -> base_link; the mount
/// base_link -> velodyne once on /tf_static. Throws InputError naming a file that is missing or
/// whose stamps do not match the other's.
void write_ground_truth(const std::filesystem::path& run_dir, BagWriter& bag,
                        const BagNames& names = {});

/// A mapped trajectory (T_world_sensor, world = the first revolution's sensor frame): one
/// nav_msgs/Odometry of velodyne in odom per revolution, then the whole nav_msgs/Path.
void write_mapped_trajectory(const sensor::Trajectory& trajectory, BagWriter& bag,
                             const BagNames& names = {});

}  // namespace zenea::rosbag
