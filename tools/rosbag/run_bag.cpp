#include "tools/rosbag/run_bag.hpp"

#include <cmath>

#include "sensor_model/errors.hpp"

namespace zenea::rosbag {
namespace {

const char* const kVehicleTrajectory = "trajectory_vehicle.txt";
const char* const kSensorTrajectory = "trajectory_sensor.txt";

/// poses[k] with its velocity in its own (child) frame, by central differences (one-sided at
/// the ends); zero where the neighbours share its stamp.
Odometry odometry_at(const std::vector<StampedTransform>& poses, std::size_t k) {
  Odometry odometry;
  odometry.pose = poses[k];
  if (poses.size() < 2) return odometry;
  const auto& before = poses[k == 0 ? 0 : k - 1];
  const auto& after = poses[k + 1 == poses.size() ? k : k + 1];
  const double dt_s = after.stamp_s - before.stamp_s;
  if (!(dt_s > 0.0)) return odometry;  // poses without stamps (scan folders): no velocity
  const Eigen::Matrix3d R_parent_child = poses[k].T_parent_child.linear();
  const Eigen::Vector3d v_parent =
      (after.T_parent_child.translation() - before.T_parent_child.translation()) / dt_s;
  const Eigen::AngleAxisd turn(before.T_parent_child.linear().transpose() *
                               after.T_parent_child.linear());
  odometry.linear_mps = R_parent_child.transpose() * v_parent;
  odometry.angular_radps = turn.axis() * (turn.angle() / dt_s);
  return odometry;
}

}  // namespace

std::uint64_t write_capture_clouds(sensor::CaptureReader& reader, BagWriter& bag,
                                   const BagNames& names, const BagProgress& progress) {
  std::uint64_t written = 0;
  double fraction = 0.0;
  reader.set_progress_callback([&](std::uint64_t done, std::uint64_t total) {
    fraction = total > 0 ? double(done) / double(total) : 1.0;
  });
  sensor::Revolution revolution;
  while (reader.next(revolution)) {
    bag.write_cloud(names.cloud_topic, names.sensor_frame, revolution);
    ++written;
    if (progress) progress(fraction, written);
  }
  return written;
}

std::uint64_t write_capture_bag(sensor::CaptureReader& reader,
                                const std::filesystem::path& capture_dir,
                                const std::filesystem::path& bag_path,
                                const BagProgress& progress) {
  BagWriter bag(bag_path);
  const std::uint64_t revolutions = write_capture_clouds(reader, bag, {}, progress);
  if (has_ground_truth(capture_dir)) write_ground_truth(capture_dir, bag);
  bag.close();
  return revolutions;
}

bool has_ground_truth(const std::filesystem::path& run_dir) {
  return std::filesystem::is_regular_file(run_dir / kVehicleTrajectory) &&
         std::filesystem::is_regular_file(run_dir / kSensorTrajectory);
}

void write_ground_truth(const std::filesystem::path& run_dir, BagWriter& bag,
                        const BagNames& names) {
  const sensor::VehicleTrajectory vehicle =
      sensor::read_tum_vehicle_poses(run_dir / kVehicleTrajectory);
  const sensor::Trajectory sensor = sensor::read_tum_poses(run_dir / kSensorTrajectory);
  if (vehicle.empty() || vehicle.size() != sensor.size() ||
      vehicle.poses().front().stamp_s != sensor.poses().front().stamp_s)
    throw InputError((run_dir / kSensorTrajectory).string() + ": its " +
                     std::to_string(sensor.size()) + " poses are not stamped as the " +
                     std::to_string(vehicle.size()) + " of " + kVehicleTrajectory);
  // The mount is fixed: any sample gives it.
  const Eigen::Isometry3d T_vehicle_sensor =
      vehicle.poses().front().T_world_vehicle.inverse() * sensor.poses().front().T_world_sensor;
  bag.write_transforms("/tf_static", {{vehicle.poses().front().stamp_s, names.vehicle_frame,
                                       names.sensor_frame, T_vehicle_sensor}});
  std::vector<StampedTransform> poses;
  poses.reserve(vehicle.size());
  for (const auto& pose : vehicle.poses())
    poses.push_back({pose.stamp_s, names.world_frame, names.vehicle_frame, pose.T_world_vehicle});
  for (std::size_t k = 0; k < poses.size(); ++k) {
    bag.write_odometry(names.truth_topic, odometry_at(poses, k));
    bag.write_transforms("/tf", {poses[k]});
  }
}

void write_mapped_trajectory(const sensor::Trajectory& trajectory, BagWriter& bag,
                             const BagNames& names) {
  std::vector<StampedTransform> poses;
  poses.reserve(trajectory.size());
  for (const auto& pose : trajectory.poses())
    poses.push_back({pose.stamp_s, names.mapped_frame, names.sensor_frame, pose.T_world_sensor});
  for (std::size_t k = 0; k < poses.size(); ++k)
    bag.write_odometry(names.mapped_odometry_topic, odometry_at(poses, k));
  bag.write_path(names.mapped_path_topic, poses);
}

}  // namespace zenea::rosbag
