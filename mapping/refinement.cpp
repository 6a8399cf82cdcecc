#include "mapping/refinement.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

#include "mapping/registration.hpp"
#include "mapping/segmentation.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::mapping {
namespace {

std::uint64_t cell_key(double x, double y, double cell) {
  const auto index = [&](double v) {
    return std::uint64_t(std::int64_t(std::floor(v / cell)) + (1 << 30)) & 0xFFFFFFFF;
  };
  return (index(x) << 32) | index(y);
}

/// Nearest neighbours within one cell of the grid hash (cell = the correspondence distance).
class GridIndex {
 public:
  GridIndex(const std::vector<Eigen::Vector2d>& points, double cell)
      : points_(points), cell_(cell) {
    for (std::size_t k = 0; k < points.size(); ++k) {
      cells_[cell_key(points[k].x(), points[k].y(), cell)].push_back(std::uint32_t(k));
    }
  }
  /// Index of the nearest point within `radius` (<= cell), or -1.
  int nearest(const Eigen::Vector2d& q, double radius) const {
    const double cx = std::floor(q.x() / cell_);
    const double cy = std::floor(q.y() / cell_);
    int best = -1;
    double best2 = radius * radius;
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        const auto it =
            cells_.find(cell_key((cx + dx + 0.5) * cell_, (cy + dy + 0.5) * cell_, cell_));
        if (it == cells_.end()) continue;
        for (const std::uint32_t k : it->second) {
          const double d2 = (points_[k] - q).squaredNorm();
          if (d2 < best2) {
            best2 = d2;
            best = int(k);
          }
        }
      }
    }
    return best;
  }

 private:
  const std::vector<Eigen::Vector2d>& points_;
  double cell_;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells_;
};

}  // namespace

void IcpConfig::validate() const {
  const auto require = [](bool ok, const char* field, const char* range) {
    if (!ok) throw ConfigError(std::string("icp.") + field + ": must be " + range);
  };
  require(sample_cell_m > 0.0, "sample_cell_m", "> 0");
  require(max_height_m > min_height_m, "max_height_m", "> min_height_m");
  require(max_range_m > 0.0, "max_range_m", "> 0");
  require(min_correspondence_m > 0.0, "min_correspondence_m", "> 0");
  require(max_correspondence_m >= min_correspondence_m, "max_correspondence_m",
          ">= min_correspondence_m");
  require(max_iterations >= 1, "max_iterations", ">= 1");
  require(convergence_m > 0.0, "convergence_m", "> 0");
  require(min_correspondences >= 3, "min_correspondences", ">= 3");
}

std::vector<Eigen::Vector2d> icp_points(const sensor::Revolution& revolution,
                                        const std::vector<std::uint8_t>& ground_labels,
                                        const Eigen::Isometry3d& T_plane_sensor,
                                        const IcpConfig& config) {
  struct Sum {
    Eigen::Vector2d xy = Eigen::Vector2d::Zero();
    int n = 0;
  };
  std::map<std::uint64_t, Sum> cells;  // ordered: deterministic output
  const double max_range2 = config.max_range_m * config.max_range_m;
  for (std::size_t k = 0; k < revolution.points.size(); ++k) {
    if (k < ground_labels.size() && ground_labels[k] == kGroundLabel) continue;
    const auto& point = revolution.points[k];
    const Eigen::Vector3d p = T_plane_sensor * Eigen::Vector3d(point.x_m, point.y_m, point.z_m);
    if (p.z() < config.min_height_m || p.z() > config.max_height_m) continue;
    if (p.head<2>().squaredNorm() > max_range2) continue;
    Sum& sum = cells[cell_key(p.x(), p.y(), config.sample_cell_m)];
    sum.xy += p.head<2>();
    ++sum.n;
  }
  std::vector<Eigen::Vector2d> points;
  points.reserve(cells.size());
  for (const auto& [key, sum] : cells) points.push_back(sum.xy / double(sum.n));
  return points;
}

IcpResult refine_icp(const std::vector<Eigen::Vector2d>& previous,
                     const std::vector<Eigen::Vector2d>& current, const Transform2d& guess,
                     const IcpConfig& config) {
  config.validate();
  IcpResult result;
  result.T_previous_current = guess;
  if (int(previous.size()) < config.min_correspondences ||
      int(current.size()) < config.min_correspondences) {
    result.failure = "too few points for ICP (" + std::to_string(previous.size()) + " previous, " +
                     std::to_string(current.size()) + " current)";
    return result;
  }
  const GridIndex index(previous, config.max_correspondence_m);
  Transform2d T = guess;
  std::vector<Eigen::Vector2d> source, target;
  double radius = config.max_correspondence_m;
  for (int iteration = 0; iteration < config.max_iterations; ++iteration) {
    source.clear();
    target.clear();
    for (const auto& p : current) {
      const Eigen::Vector2d q = T.apply(p);
      const int nn = index.nearest(q, radius);
      if (nn < 0) continue;
      source.push_back(p);
      target.push_back(previous[nn]);
    }
    result.iterations = iteration + 1;
    result.correspondences = int(source.size());
    if (result.correspondences < config.min_correspondences) break;
    Transform2d next;
    if (!fit_rigid_transform(source, target, next)) break;
    const double step_m = std::hypot(next.x_m - T.x_m, next.y_m - T.y_m);
    const double step_rad = std::abs(wrap_angle_rad(next.yaw_rad - T.yaw_rad));
    T = next;
    radius = std::max(config.min_correspondence_m, 0.7 * radius);
    if (step_m < config.convergence_m && step_rad < 1e-5 && radius == config.min_correspondence_m) {
      break;
    }
  }
  if (result.correspondences < config.min_correspondences || !T.is_finite()) {
    result.failure = "ICP lost its correspondences (" + std::to_string(result.correspondences) +
                     " within " + std::to_string(radius) + " m)";
    return result;
  }
  double sum2 = 0.0;
  for (std::size_t k = 0; k < source.size(); ++k) {
    sum2 += (target[k] - T.apply(source[k])).squaredNorm();
  }
  result.rms_m = std::sqrt(sum2 / double(source.size()));
  result.T_previous_current = T;
  result.ok = true;
  return result;
}

void deskew(sensor::Revolution& revolution, const Eigen::Isometry3d& T_plane_sensor,
            const Transform2d& velocity, double reference_stamp_s) {
  const Eigen::Isometry3d T_sensor_plane = T_plane_sensor.inverse();
  for (auto& point : revolution.points) {
    const double dt = point.stamp_s - reference_stamp_s;
    if (dt == 0.0) continue;
    // Pose at the firing relative to the reference pose, constant velocity (small motion).
    const Transform2d T_reference_firing{velocity.x_m * dt, velocity.y_m * dt,
                                         velocity.yaw_rad * dt};
    const Eigen::Vector3d p = T_sensor_plane * T_reference_firing.to_isometry3d() * T_plane_sensor *
                              Eigen::Vector3d(point.x_m, point.y_m, point.z_m);
    point.x_m = float(p.x());
    point.y_m = float(p.y());
    point.z_m = float(p.z());
  }
}

}  // namespace zenea::mapping
