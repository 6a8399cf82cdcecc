#include "sensor_model/trajectory.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::sensor {

namespace {

const Eigen::Isometry3d& transform_of(const StampedPose& pose) { return pose.T_world_sensor; }
const Eigen::Isometry3d& transform_of(const StampedVehiclePose& pose) {
  return pose.T_world_vehicle;
}

template <typename Pose>
void append_increasing(std::vector<Pose>& poses, const Pose& pose) {
  if (!poses.empty() && !(pose.stamp_s > poses.back().stamp_s)) {
    throw ConfigError("trajectory: stamps must increase (" + std::to_string(pose.stamp_s) +
                      " after " + std::to_string(poses.back().stamp_s) + ")");
  }
  poses.push_back(pose);
}

template <typename Pose>
Eigen::Isometry3d interpolate_poses(const std::vector<Pose>& poses, double stamp_s) {
  if (poses.empty()) throw ConfigError("trajectory: interpolate on an empty trajectory");
  if (stamp_s <= poses.front().stamp_s) return transform_of(poses.front());
  if (stamp_s >= poses.back().stamp_s) return transform_of(poses.back());
  const auto after =
      std::upper_bound(poses.begin(), poses.end(), stamp_s,
                       [](double stamp, const Pose& pose) { return stamp < pose.stamp_s; });
  const Eigen::Isometry3d& b = transform_of(*after);
  const Eigen::Isometry3d& a = transform_of(*(after - 1));
  const double s = (stamp_s - (after - 1)->stamp_s) / (after->stamp_s - (after - 1)->stamp_s);
  const Eigen::Quaterniond qa(a.rotation());
  const Eigen::Quaterniond qb(b.rotation());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = qa.slerp(s, qb).toRotationMatrix();
  T.translation() = (1.0 - s) * a.translation() + s * b.translation();
  return T;
}

}  // namespace

Trajectory::Trajectory(const std::vector<StampedPose>& poses) {
  poses_.reserve(poses.size());
  for (const auto& pose : poses) append(pose);
}

void Trajectory::append(const StampedPose& pose) { append_increasing(poses_, pose); }

Eigen::Isometry3d Trajectory::interpolate(double stamp_s) const {
  return interpolate_poses(poses_, stamp_s);
}

void VehicleTrajectory::append(const StampedVehiclePose& pose) { append_increasing(poses_, pose); }

Eigen::Isometry3d VehicleTrajectory::interpolate(double stamp_s) const {
  return interpolate_poses(poses_, stamp_s);
}

Trajectory VehicleTrajectory::sensor_trajectory(const Eigen::Isometry3d& T_vehicle_sensor) const {
  Trajectory sensor;
  sensor.reserve(poses_.size());
  for (const auto& pose : poses_)
    sensor.append({pose.stamp_s, pose.T_world_vehicle * T_vehicle_sensor});
  return sensor;
}

Trajectory shift_stamps(const Trajectory& trajectory, double offset_s) {
  Trajectory shifted;
  shifted.reserve(trajectory.size());
  for (const auto& pose : trajectory.poses())
    shifted.append({pose.stamp_s + offset_s, pose.T_world_sensor});
  return shifted;
}

VehicleTrajectory shift_stamps(const VehicleTrajectory& trajectory, double offset_s) {
  VehicleTrajectory shifted;
  shifted.reserve(trajectory.size());
  for (const auto& pose : trajectory.poses())
    shifted.append({pose.stamp_s + offset_s, pose.T_world_vehicle});
  return shifted;
}

namespace {

// `value` and then `separator` as a stream of that precision writes them (printf's %.{precision}g),
// ~10x faster than the stream: a simulated 10 s capture's TUM file has 35 000 lines.
void append_number(std::string& text, double value, int precision, char separator,
                   std::chars_format format = std::chars_format::general) {
  std::array<char, 64> digits;
  const auto written =
      std::to_chars(digits.data(), digits.data() + digits.size(), value, format, precision);
  text.append(digits.data(), written.ptr);
  text.push_back(separator);
}

}  // namespace

void write_kitti_poses(const Trajectory& trajectory, const std::filesystem::path& path) {
  std::string text;
  for (const auto& pose : trajectory.poses()) {
    const Eigen::Matrix4d M = pose.T_world_sensor.matrix();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) append_number(text, M(r, c), 12, r == 2 && c == 3 ? '\n' : ' ');
  }
  write_file_atomically(path, [&](std::ostream& out) { out << text; });
}

namespace {

template <typename Pose>
void write_tum(const std::vector<Pose>& poses, const std::filesystem::path& path) {
  std::string text;
  for (const auto& pose : poses) {
    const Eigen::Isometry3d& T = transform_of(pose);
    const Eigen::Vector3d t = T.translation();
    const Eigen::Quaterniond q(T.rotation());
    append_number(text, pose.stamp_s, 9, ' ', std::chars_format::fixed);
    for (const double value : {t.x(), t.y(), t.z(), q.x(), q.y(), q.z()})
      append_number(text, value, 15, ' ');
    append_number(text, q.w(), 15, '\n');
  }
  write_file_atomically(path, [&](std::ostream& out) { out << text; });
}

}  // namespace

void write_tum_poses(const Trajectory& trajectory, const std::filesystem::path& path) {
  write_tum(trajectory.poses(), path);
}

void write_tum_poses(const VehicleTrajectory& trajectory, const std::filesystem::path& path) {
  write_tum(trajectory.poses(), path);
}

namespace {

std::vector<std::vector<double>> read_number_rows(const std::filesystem::path& path,
                                                  std::size_t columns) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open trajectory file");
  std::vector<std::vector<double>> rows;
  std::string line;
  for (std::size_t line_number = 1; std::getline(in, line); ++line_number) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::vector<double> row;
    double value = 0.0;
    while (fields >> value) row.push_back(value);
    if (!fields.eof() || row.size() != columns) {
      throw InputError(path.string() + ":" + std::to_string(line_number) + ": expected " +
                       std::to_string(columns) + " numbers");
    }
    rows.push_back(std::move(row));
  }
  if (rows.empty()) throw InputError(path.string() + ": no poses");
  return rows;
}

}  // namespace

Trajectory read_kitti_poses(const std::filesystem::path& path,
                            const std::vector<double>& stamps_s) {
  const auto rows = read_number_rows(path, 12);
  if (!stamps_s.empty() && stamps_s.size() != rows.size()) {
    throw InputError(path.string() + ": " + std::to_string(rows.size()) + " poses but " +
                     std::to_string(stamps_s.size()) + " timestamps");
  }
  Trajectory trajectory;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c)
        M(r, c) = rows[i][4 * static_cast<std::size_t>(r) + static_cast<std::size_t>(c)];
    StampedPose pose;
    pose.stamp_s = stamps_s.empty() ? 0.1 * static_cast<double>(i) : stamps_s[i];
    pose.T_world_sensor.matrix() = M;
    trajectory.append(pose);
  }
  return trajectory;
}

namespace {

Eigen::Isometry3d tum_transform(const std::vector<double>& row) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(row[1], row[2], row[3]);
  T.linear() = Eigen::Quaterniond(row[7], row[4], row[5], row[6]).normalized().toRotationMatrix();
  return T;
}

}  // namespace

Trajectory read_tum_poses(const std::filesystem::path& path) {
  Trajectory trajectory;
  for (const auto& row : read_number_rows(path, 8)) trajectory.append({row[0], tum_transform(row)});
  return trajectory;
}

VehicleTrajectory read_tum_vehicle_poses(const std::filesystem::path& path) {
  VehicleTrajectory trajectory;
  for (const auto& row : read_number_rows(path, 8)) trajectory.append({row[0], tum_transform(row)});
  return trajectory;
}

}  // namespace zenea::sensor
