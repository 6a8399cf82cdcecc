#include "tests/mapping/reference_icp.hpp"

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <map>
#include <optional>
#include <unordered_map>

namespace zenea::test {
namespace {

using Cell = std::array<int, 3>;

struct CellHash {
  std::size_t operator()(const Cell& c) const {
    return std::hash<long long>()((static_cast<long long>(c[0]) * 73856093) ^
                                  (static_cast<long long>(c[1]) * 19349663) ^
                                  (static_cast<long long>(c[2]) * 83492791));
  }
};

Cell cell_of(const Eigen::Vector3d& p, double size) {
  return {static_cast<int>(std::floor(p.x() / size)), static_cast<int>(std::floor(p.y() / size)),
          static_cast<int>(std::floor(p.z() / size))};
}

/// Voxel centroids of the points within the range limits, in a fixed (sorted) order.
std::vector<Eigen::Vector3d> downsample(const sensor::Revolution& revolution,
                                        const ReferenceIcpConfig& config) {
  std::map<Cell, std::pair<Eigen::Vector3d, int>> cells;
  for (const auto& point : revolution.points) {
    const Eigen::Vector3d p(point.x_m, point.y_m, point.z_m);
    const double range = p.norm();
    if (range < config.min_range_m || range > config.max_range_m) continue;
    auto& [sum, count] =
        cells.try_emplace(cell_of(p, config.voxel_m), Eigen::Vector3d::Zero(), 0).first->second;
    sum += p;
    ++count;
  }
  std::vector<Eigen::Vector3d> centroids;
  for (const auto& [cell, value] : cells) centroids.push_back(value.first / value.second);
  return centroids;
}

/// Nearest-neighbour queries on a grid of cells of `size` (the largest search radius).
class Grid {
 public:
  Grid(const std::vector<Eigen::Vector3d>& points, double size) : points_(points), size_(size) {
    for (std::size_t i = 0; i < points.size(); ++i) cells_[cell_of(points[i], size)].push_back(i);
  }
  /// Indices of the points within `radius` (<= size) of q.
  std::vector<std::size_t> within(const Eigen::Vector3d& q, double radius) const {
    std::vector<std::size_t> found;
    visit(q, [&](std::size_t i) {
      if ((points_[i] - q).squaredNorm() <= radius * radius) found.push_back(i);
    });
    return found;
  }
  /// The nearest point within `radius` (<= size) of q that `usable` accepts, if any.
  template <class Usable>
  std::optional<std::size_t> nearest(const Eigen::Vector3d& q, double radius,
                                     const Usable& usable) const {
    std::optional<std::size_t> best;
    double best2 = radius * radius;
    visit(q, [&](std::size_t i) {
      const double d2 = (points_[i] - q).squaredNorm();
      if (d2 <= best2 && usable(i)) best = i, best2 = d2;
    });
    return best;
  }

 private:
  template <class Visit>
  void visit(const Eigen::Vector3d& q, const Visit& f) const {
    const Cell c = cell_of(q, size_);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find({c[0] + dx, c[1] + dy, c[2] + dz});
          if (it == cells_.end()) continue;
          for (const std::size_t i : it->second) f(i);
        }
  }

  const std::vector<Eigen::Vector3d>& points_;
  double size_;
  std::unordered_map<Cell, std::vector<std::size_t>, CellHash> cells_;
};

}  // namespace

Eigen::Isometry3d reference_icp(const sensor::Revolution& target, const sensor::Revolution& source,
                                const Eigen::Isometry3d& guess, const ReferenceIcpConfig& config) {
  const auto target_points = downsample(target, config);
  const auto source_points = downsample(source, config);
  const Grid grid(target_points, config.normal_radius_m);

  // Target normals: the smallest principal axis of the nearest neighbours.
  std::vector<Eigen::Vector3d> normals(target_points.size(), Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < target_points.size(); ++i) {
    auto neighbours = grid.within(target_points[i], config.normal_radius_m);
    if (static_cast<int>(neighbours.size()) < 5) continue;
    std::sort(neighbours.begin(), neighbours.end(), [&](std::size_t a, std::size_t b) {
      return (target_points[a] - target_points[i]).squaredNorm() <
             (target_points[b] - target_points[i]).squaredNorm();
    });
    if (static_cast<int>(neighbours.size()) > config.normal_neighbours)
      neighbours.resize(config.normal_neighbours);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto k : neighbours) mean += target_points[k];
    mean /= static_cast<double>(neighbours.size());
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (const auto k : neighbours)
      covariance += (target_points[k] - mean) * (target_points[k] - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
    normals[i] = solver.eigenvectors().col(0);
  }

  Eigen::Isometry3d T = guess;
  for (const double max_distance : config.max_distances_m) {
    const Grid stage_grid(target_points, max_distance);
    for (int iteration = 0; iteration < config.iterations_per_stage; ++iteration) {
      // Low (2004): r = n.(R p + t - q) linearised in the small rotation (alpha, beta, gamma).
      Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
      for (const auto& p_source : source_points) {
        const Eigen::Vector3d p = T * p_source;
        const auto nearest =
            grid.nearest(p, max_distance, [&](std::size_t k) { return !normals[k].isZero(); });
        if (!nearest) continue;
        const std::size_t best = *nearest;
        const Eigen::Vector3d& n = normals[best];
        Eigen::Matrix<double, 6, 1> row;
        row << p.cross(n), n;
        A += row * row.transpose();
        b += row * n.dot(target_points[best] - p);
      }
      const Eigen::Matrix<double, 6, 1> x = A.ldlt().solve(b);
      Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
      step.linear() = (Eigen::AngleAxisd(x[2], Eigen::Vector3d::UnitZ()) *
                       Eigen::AngleAxisd(x[1], Eigen::Vector3d::UnitY()) *
                       Eigen::AngleAxisd(x[0], Eigen::Vector3d::UnitX()))
                          .toRotationMatrix();
      step.translation() = x.tail<3>();
      T = step * T;
      if (x.head<3>().norm() < 1e-5 && x.tail<3>().norm() < 1e-4) break;  // 0.6 mdeg, 0.1 mm
    }
  }
  return T;
}

}  // namespace zenea::test
