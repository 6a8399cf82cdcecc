#pragma once
// A timestamped trajectory of the sensor: T_world_sensor at increasing stamps, with
// interpolation (linear in translation, slerp in rotation) and the KITTI and TUM file formats.
// Shared by the simulator (ground truth), the mapper (estimate) and the evaluation.

#include <Eigen/Geometry>
#include <filesystem>
#include <vector>

namespace zenea::sensor {

struct StampedPose {
  double stamp_s = 0.0;
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
};

class Trajectory {
 public:
  Trajectory() = default;
  explicit Trajectory(
      const std::vector<StampedPose>& poses);  // throws ConfigError if not increasing

  const std::vector<StampedPose>& poses() const { return poses_; }
  bool empty() const { return poses_.empty(); }
  std::size_t size() const { return poses_.size(); }
  void append(const StampedPose& pose);  // stamp must exceed the last one
  void reserve(std::size_t poses) { poses_.reserve(poses); }

  /// T_world_sensor at `stamp_s`, clamped to the ends.
  Eigen::Isometry3d interpolate(double stamp_s) const;

 private:
  std::vector<StampedPose> poses_;
};

/// The same poses with every stamp moved by `offset_s`: the trajectory on another clock.
Trajectory shift_stamps(const Trajectory& trajectory, double offset_s);

/// KITTI odometry: one line per pose, 12 numbers (row-major 3x4 [R|t]); stamps are not stored.
void write_kitti_poses(const Trajectory& trajectory, const std::filesystem::path& path);
/// TUM RGB-D: "stamp tx ty tz qx qy qz qw" per line; the stamp with 9 decimals (a Unix time
/// keeps its microseconds, a ROS stamp its nanoseconds), the rest with 15 significant digits.
void write_tum_poses(const Trajectory& trajectory, const std::filesystem::path& path);
/// Readers throw InputError naming the file and line. KITTI stamps come from `stamps_s` if
/// given (must have one per pose), else 0.1 s apart.
Trajectory read_kitti_poses(const std::filesystem::path& path,
                            const std::vector<double>& stamps_s = {});
Trajectory read_tum_poses(const std::filesystem::path& path);

}  // namespace zenea::sensor
