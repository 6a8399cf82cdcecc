#include "tools/evaluation/true_plane.hpp"

#include <algorithm>
#include <fstream>
#include <sstream>

#include "sensor_model/errors.hpp"

namespace zenea::evaluation {

mapping::GroundPlane in_sensor_frame(const WorldPlane& plane,
                                     const Eigen::Isometry3d& T_world_sensor) {
  // n . (R p + t) = d  <=>  (R^T n) . p + (n . t - d) = 0.
  mapping::GroundPlane sensor_plane;
  sensor_plane.valid = true;
  sensor_plane.normal_sensor = T_world_sensor.linear().transpose() * plane.normal;
  sensor_plane.height_m = plane.height_of(T_world_sensor.translation());
  return sensor_plane;
}

namespace {

/// ground_under_vehicle.txt: '#' header, then "stamp_s nx ny nz d" per line.
std::vector<std::pair<double, WorldPlane>> read_planes(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open");
  std::vector<std::pair<double, WorldPlane>> planes;
  std::string line;
  for (std::size_t number = 1; std::getline(in, line); ++number) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    double stamp_s = 0.0;
    WorldPlane plane;
    std::string rest;
    if (!(fields >> stamp_s >> plane.normal.x() >> plane.normal.y() >> plane.normal.z() >>
          plane.offset_m) ||
        (fields >> rest)) {
      throw InputError(path.string() + ":" + std::to_string(number) +
                       ": expected 5 numbers (stamp_s nx ny nz d)");
    }
    const double norm = plane.normal.norm();
    if (!(std::abs(norm - 1.0) < 1e-3) || plane.normal.z() <= 0.0) {
      throw InputError(path.string() + ":" + std::to_string(number) +
                       ": the normal must be a unit vector pointing up");
    }
    if (!planes.empty() && !(stamp_s > planes.back().first)) {
      throw InputError(path.string() + ":" + std::to_string(number) + ": stamps must increase");
    }
    plane.normal /= norm;
    planes.emplace_back(stamp_s, plane);
  }
  if (planes.empty()) throw InputError(path.string() + ": no planes");
  return planes;
}

}  // namespace

GroundUnderVehicle::GroundUnderVehicle(const RunInputs& inputs, double radius_m)
    : scene_(inputs.rays.get()), radius_m_(radius_m) {
  if (inputs.ground_under_vehicle.empty()) return;
  for (const auto& [stamp_s, plane] : read_planes(inputs.ground_under_vehicle))
    samples_.push_back({stamp_s, plane});
  const auto& poses = inputs.trajectory.poses();
  if (!poses.empty() && (samples_.back().stamp_s < poses.front().stamp_s ||
                         samples_.front().stamp_s > poses.back().stamp_s)) {
    throw InputError(inputs.ground_under_vehicle.string() +
                     ": its stamps do not overlap trajectory_sensor.txt's (both are on the "
                     "capture's clock, docs/ground-truth-format.md)");
  }
}

std::optional<WorldPlane> GroundUnderVehicle::at(
    double stamp_s, const Eigen::Isometry3d& T_world_sensor,
    const std::vector<Eigen::Vector3d>& ground_hits_world) const {
  if (!samples_.empty()) {
    // Linear between the samples around the stamp, clamped to the ends.
    const auto after =
        std::upper_bound(samples_.begin(), samples_.end(), stamp_s,
                         [](double stamp, const Sample& sample) { return stamp < sample.stamp_s; });
    if (after == samples_.begin()) return samples_.front().plane;
    if (after == samples_.end()) return samples_.back().plane;
    const auto& a = *(after - 1);
    const auto& b = *after;
    const double s = (stamp_s - a.stamp_s) / (b.stamp_s - a.stamp_s);
    WorldPlane plane;
    plane.normal = ((1.0 - s) * a.plane.normal + s * b.plane.normal).normalized();
    plane.offset_m = (1.0 - s) * a.plane.offset_m + s * b.plane.offset_m;
    return plane;
  }
  const Eigen::Vector3d origin = T_world_sensor.translation();
  if (scene_ != nullptr) {
    const auto hit =
        scene_->intersect(origin.cast<float>(), Eigen::Vector3f(0.0f, 0.0f, -1.0f), 0.0f, 100.0f);
    if (!hit.hit()) return std::nullopt;
    WorldPlane plane;
    plane.normal = hit.normal.cast<double>().normalized();
    if (plane.normal.z() < 0.0) plane.normal = -plane.normal;
    plane.offset_m =
        plane.normal.dot(origin - static_cast<double>(hit.distance_m) * Eigen::Vector3d::UnitZ());
    return plane;
  }
  std::vector<double> heights;
  for (const auto& hit : ground_hits_world)
    if ((hit - origin).head<2>().norm() <= radius_m_) heights.push_back(hit.z());
  if (heights.size() < 10) return std::nullopt;
  const auto middle = heights.begin() + static_cast<std::ptrdiff_t>(heights.size() / 2);
  std::nth_element(heights.begin(), middle, heights.end());
  return WorldPlane{Eigen::Vector3d::UnitZ(), *middle};
}

}  // namespace zenea::evaluation
