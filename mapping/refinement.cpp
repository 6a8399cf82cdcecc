#include "mapping/refinement.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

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
  /// Calls visit(k) for every point within `radius` (<= cell) of q.
  template <typename Visit>
  void for_each_within(const Eigen::Vector2d& q, double radius, Visit&& visit) const {
    const double cx = std::floor(q.x() / cell_);
    const double cy = std::floor(q.y() / cell_);
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        const auto it =
            cells_.find(cell_key((cx + dx + 0.5) * cell_, (cy + dy + 0.5) * cell_, cell_));
        if (it == cells_.end()) continue;
        for (const std::uint32_t k : it->second) {
          if ((points_[k] - q).squaredNorm() <= radius * radius) visit(k);
        }
      }
    }
  }
  /// Index of the nearest point within `radius` (<= cell), or -1.
  int nearest(const Eigen::Vector2d& q, double radius) const {
    int best = -1;
    double best2 = radius * radius;
    for_each_within(q, radius, [&](std::uint32_t k) {
      const double d2 = (points_[k] - q).squaredNorm();
      if (d2 < best2) {
        best2 = d2;
        best = int(k);
      }
    });
    return best;
  }

 private:
  const std::vector<Eigen::Vector2d>& points_;
  double cell_;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells_;
};

/// The unit normal of the line through the samples around each point, or zero where they do not
/// lie on a line (too few, or a blob).
std::vector<Eigen::Vector2d> line_normals(const std::vector<Eigen::Vector2d>& points,
                                          const GridIndex& index, const IcpConfig& config) {
  std::vector<Eigen::Vector2d> normals(points.size(), Eigen::Vector2d::Zero());
  for (std::size_t k = 0; k < points.size(); ++k) {
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    Eigen::Matrix2d sum2 = Eigen::Matrix2d::Zero();
    int n = 0;
    index.for_each_within(points[k], config.normal_radius_m, [&](std::uint32_t j) {
      sum += points[j];
      sum2 += points[j] * points[j].transpose();
      ++n;
    });
    if (n < 3) continue;
    const Eigen::Vector2d mean = sum / n;
    const Eigen::Matrix2d scatter = sum2 / n - mean * mean.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(scatter);
    const Eigen::Vector2d& lambda = eigen.eigenvalues();  // ascending
    if (lambda(0) < config.line_eigen_ratio * lambda(1)) normals[k] = eigen.eigenvectors().col(0);
  }
  return normals;
}

/// Accumulates one residual row a . delta = b of the Gauss-Newton step (delta = x, y, yaw).
void add_row(const Eigen::Vector2d& direction, const Eigen::Vector2d& q, double residual,
             Eigen::Matrix3d& AtA, Eigen::Vector3d& Atb) {
  const Eigen::Vector3d a(direction.x(), direction.y(),
                          direction.x() * -q.y() + direction.y() * q.x());
  AtA += a * a.transpose();
  Atb += a * residual;
}

}  // namespace

void IcpConfig::validate() const {
  const auto require = [](bool ok, const char* field, const char* range) {
    require_config(ok, std::string("icp.") + field, range);
  };
  require(sample_cell_m > 0.0, "sample_cell_m", "> 0");
  require(max_height_m > min_height_m, "max_height_m", "> min_height_m");
  require(min_vertical_extent_m >= 0.0, "min_vertical_extent_m", ">= 0");
  require(max_range_m > 0.0, "max_range_m", "> 0");
  require(min_correspondence_m > 0.0, "min_correspondence_m", "> 0");
  require(max_correspondence_m >= min_correspondence_m, "max_correspondence_m",
          ">= min_correspondence_m");
  require(max_iterations >= 1, "max_iterations", ">= 1");
  require(convergence_m > 0.0, "convergence_m", "> 0");
  require(min_correspondences >= 3, "min_correspondences", ">= 3");
  require(normal_radius_m > 0.0 && normal_radius_m <= max_correspondence_m, "normal_radius_m",
          "in (0, max_correspondence_m]");
  require(line_eigen_ratio > 0.0 && line_eigen_ratio < 1.0, "line_eigen_ratio", "in (0, 1)");
  require(gap_yaw_search_deg >= 0.0 && gap_yaw_search_deg <= 90.0, "gap_yaw_search_deg",
          "in [0, 90]");
  require(gap_yaw_step_deg > 0.0, "gap_yaw_step_deg", "> 0");
}

std::vector<Eigen::Vector2d> icp_points(const sensor::Revolution& revolution,
                                        const std::vector<std::uint8_t>& labels,
                                        const Eigen::Isometry3d& T_plane_sensor,
                                        const IcpConfig& config) {
  struct Sum {
    Eigen::Vector2d xy = Eigen::Vector2d::Zero();
    int n = 0;
    double min_z_m = 1e300, max_z_m = -1e300;
  };
  std::map<std::uint64_t, Sum> cells;  // ordered: deterministic output
  const double max_range2 = config.max_range_m * config.max_range_m;
  for (std::size_t k = 0; k < revolution.points.size(); ++k) {
    if (k < labels.size() && labels[k] != kOtherLabel) continue;  // ground, own vehicle
    const auto& point = revolution.points[k];
    const Eigen::Vector3d p = T_plane_sensor * Eigen::Vector3d(point.x_m, point.y_m, point.z_m);
    if (p.z() < config.min_height_m || p.z() > config.max_height_m) continue;
    if (p.head<2>().squaredNorm() > max_range2) continue;
    Sum& sum = cells[cell_key(p.x(), p.y(), config.sample_cell_m)];
    sum.xy += p.head<2>();
    ++sum.n;
    sum.min_z_m = std::min(sum.min_z_m, p.z());
    sum.max_z_m = std::max(sum.max_z_m, p.z());
  }
  std::vector<Eigen::Vector2d> points;
  points.reserve(cells.size());
  for (const auto& [key, sum] : cells) {
    if (sum.max_z_m - sum.min_z_m >= config.min_vertical_extent_m)
      points.push_back(sum.xy / double(sum.n));
  }
  return points;
}

namespace {

/// The previous revolution's samples prepared for ICP: grid index and line normals, built once
/// for all seeds.
struct IcpReference {
  IcpReference(const std::vector<Eigen::Vector2d>& samples, const IcpConfig& config)
      : points(samples),
        index(samples, config.max_correspondence_m),
        normals(line_normals(samples, index, config)) {}
  const std::vector<Eigen::Vector2d>& points;
  GridIndex index;
  std::vector<Eigen::Vector2d> normals;
};

IcpResult too_few_points(const std::vector<Eigen::Vector2d>& previous,
                         const std::vector<Eigen::Vector2d>& current, const Transform2d& guess) {
  IcpResult result;
  result.T_previous_current = guess;
  result.failure = "too few points for ICP (" + std::to_string(previous.size()) + " previous, " +
                   std::to_string(current.size()) + " current)";
  return result;
}

bool enough_points(const std::vector<Eigen::Vector2d>& previous,
                   const std::vector<Eigen::Vector2d>& current, const IcpConfig& config) {
  return int(previous.size()) >= config.min_correspondences &&
         int(current.size()) >= config.min_correspondences;
}

IcpResult refine_icp(const IcpReference& reference, const std::vector<Eigen::Vector2d>& current,
                     const Transform2d& guess, const IcpConfig& config) {
  IcpResult result;
  result.T_previous_current = guess;
  const std::vector<Eigen::Vector2d>& previous = reference.points;
  const GridIndex& index = reference.index;
  const std::vector<Eigen::Vector2d>& normals = reference.normals;
  Transform2d T = guess;
  double radius = config.max_correspondence_m;
  double sum2 = 0.0;  // squared residuals at the last correspondences
  int rows = 0;
  for (int iteration = 0; iteration < config.max_iterations; ++iteration) {
    Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
    int matched = 0;
    sum2 = 0.0;
    rows = 0;
    for (const auto& p : current) {
      const Eigen::Vector2d q = T.apply(p);
      const int nn = index.nearest(q, radius);
      if (nn < 0) continue;
      ++matched;
      const Eigen::Vector2d error = previous[nn] - q;
      const Eigen::Vector2d& n = normals[nn];
      if (n.squaredNorm() > 0.0) {  // point-to-line
        add_row(n, q, n.dot(error), AtA, Atb);
        sum2 += n.dot(error) * n.dot(error);
        ++rows;
      } else {  // point-to-point
        add_row(Eigen::Vector2d::UnitX(), q, error.x(), AtA, Atb);
        add_row(Eigen::Vector2d::UnitY(), q, error.y(), AtA, Atb);
        sum2 += error.squaredNorm();
        rows += 2;
      }
    }
    result.iterations = iteration + 1;
    result.correspondences = matched;
    if (matched < config.min_correspondences) break;
    // A little damping: a direction no row constrains (a straight corridor) keeps its guess.
    AtA += 1e-6 * (AtA.trace() + 1.0) * Eigen::Matrix3d::Identity();
    const Eigen::Vector3d delta = AtA.ldlt().solve(Atb);
    if (!delta.allFinite()) break;
    T = Transform2d{delta.x(), delta.y(), delta.z()} * T;  // the step after the current estimate
    radius = std::max(config.min_correspondence_m, 0.7 * radius);
    if (delta.head<2>().norm() < config.convergence_m && std::abs(delta.z()) < 1e-5 &&
        radius == config.min_correspondence_m) {
      break;
    }
  }
  if (result.correspondences < config.min_correspondences || !T.is_finite()) {
    result.failure = "ICP lost its correspondences (" + std::to_string(result.correspondences) +
                     " within " + std::to_string(radius) + " m)";
    return result;
  }
  result.rms_m = rows > 0 ? std::sqrt(sum2 / double(rows)) : 0.0;
  result.T_previous_current = T;
  result.ok = true;
  return result;
}

bool better_icp(const IcpResult& a, const IcpResult& b) {
  if (!b.ok) return a.ok;
  if (!a.ok) return false;
  // Comparable support (within 10 %): the tighter fit; otherwise the larger support.
  if (10 * a.correspondences >= 9 * b.correspondences &&
      10 * b.correspondences >= 9 * a.correspondences) {
    return a.rms_m < b.rms_m;
  }
  return a.correspondences > b.correspondences;
}

}  // namespace

IcpResult refine_icp(const std::vector<Eigen::Vector2d>& previous,
                     const std::vector<Eigen::Vector2d>& current, const Transform2d& guess,
                     const IcpConfig& config) {
  config.validate();
  if (!enough_points(previous, current, config)) return too_few_points(previous, current, guess);
  return refine_icp(IcpReference(previous, config), current, guess, config);
}

IcpResult refine_icp_from_seeds(const std::vector<Eigen::Vector2d>& previous,
                                const std::vector<Eigen::Vector2d>& current,
                                const std::vector<Transform2d>& seeds, const IcpConfig& config) {
  config.validate();
  IcpResult best;
  if (seeds.empty()) {
    best.failure = "ICP: no seed";
    return best;
  }
  if (!enough_points(previous, current, config)) return too_few_points(previous, current, seeds[0]);
  const IcpReference reference(previous, config);  // shared by every seed
  for (std::size_t k = 0; k < seeds.size(); ++k) {
    // A seed within 5 cm and 0.3 deg of the first lands in the same basin.
    const bool repeated =
        k > 0 && std::hypot(seeds[k].x_m - seeds[0].x_m, seeds[k].y_m - seeds[0].y_m) < 0.05 &&
        std::abs(seeds[k].yaw_rad - seeds[0].yaw_rad) < 0.005;
    if (repeated) continue;
    IcpResult result = refine_icp(reference, current, seeds[k], config);
    if (k == 0 || better_icp(result, best)) best = std::move(result);
  }
  return best;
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
