#pragma once
// Timestamped trajectories: of the sensor (T_world_sensor) and of the car carrying it
// (T_world_vehicle), at increasing stamps, with interpolation (linear in translation, slerp in
// rotation) and the KITTI and TUM file formats. Shared by the simulator (ground truth), the mapper
// (estimate) and the evaluation.
//
// The vehicle frame is ROS base_link: x forward, y left, z up, its origin on the ground below
// the centre of the rear axle when the car stands at rest on flat ground (sim/vehicle_dynamics.hpp
// says how the simulated car defines it).

#include <Eigen/Geometry>
#include <filesystem>
#include <vector>

namespace zenea::sensor {

struct StampedPose {
  double stamp_s = 0.0;
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
};

/// The car's pose; a sensor mounted on it at T_vehicle_sensor is at T_world_vehicle *
/// T_vehicle_sensor.
struct StampedVehiclePose {
  double stamp_s = 0.0;
  Eigen::Isometry3d T_world_vehicle = Eigen::Isometry3d::Identity();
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

/// The car's trajectory (the simulator's drive, or a mapper's vehicle estimate).
class VehicleTrajectory {
 public:
  const std::vector<StampedVehiclePose>& poses() const { return poses_; }
  bool empty() const { return poses_.empty(); }
  std::size_t size() const { return poses_.size(); }
  void append(const StampedVehiclePose& pose);  // stamp must exceed the last one
  void reserve(std::size_t poses) { poses_.reserve(poses); }

  /// T_world_vehicle at `stamp_s`, clamped to the ends.
  Eigen::Isometry3d interpolate(double stamp_s) const;
  /// The trajectory of a sensor mounted at `T_vehicle_sensor`, at the same stamps.
  Trajectory sensor_trajectory(const Eigen::Isometry3d& T_vehicle_sensor) const;

 private:
  std::vector<StampedVehiclePose> poses_;
};

/// The same poses with every stamp moved by `offset_s`: the trajectory on another clock.
Trajectory shift_stamps(const Trajectory& trajectory, double offset_s);
VehicleTrajectory shift_stamps(const VehicleTrajectory& trajectory, double offset_s);

/// KITTI odometry: one line per pose, 12 numbers (row-major 3x4 [R|t]); stamps are not stored.
void write_kitti_poses(const Trajectory& trajectory, const std::filesystem::path& path);
/// TUM RGB-D: "stamp tx ty tz qx qy qz qw" per line; the stamp with 9 decimals (a Unix time
/// keeps its microseconds, a ROS stamp its nanoseconds), the rest with 15 significant digits.
void write_tum_poses(const Trajectory& trajectory, const std::filesystem::path& path);
void write_tum_poses(const VehicleTrajectory& trajectory, const std::filesystem::path& path);
/// Readers throw InputError naming the file and line. KITTI stamps come from `stamps_s` if
/// given (must have one per pose), else 0.1 s apart.
Trajectory read_kitti_poses(const std::filesystem::path& path,
                            const std::vector<double>& stamps_s = {});
Trajectory read_tum_poses(const std::filesystem::path& path);
VehicleTrajectory read_tum_vehicle_poses(const std::filesystem::path& path);

}  // namespace zenea::sensor
