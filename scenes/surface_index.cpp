#include "scenes/surface_index.hpp"

#include <algorithm>
#include <cmath>

namespace zenea::scenes {
namespace {

constexpr double kEdgeTolerance = 1e-9;  // barycentric slack: a point on a shared edge is in both

/// Twice the signed xy area of the triangle.
double xy_area2(const WorldTriangle& t) {
  return (t[1].x() - t[0].x()) * (t[2].y() - t[0].y()) -
         (t[2].x() - t[0].x()) * (t[1].y() - t[0].y());
}

}  // namespace

double uniform_grid_cell_m(double area_m2, double count, const Eigen::Vector2d& extent_m) {
  constexpr double kMaxCells = 4.0e6;
  return std::max({std::sqrt(area_m2 / count), std::sqrt(extent_m.prod() / kMaxCells), 1e-3});
}

SurfaceIndex::SurfaceIndex(const std::vector<WorldTriangle>& triangles) {
  for (const auto& t : triangles)
    if (std::abs(xy_area2(t)) > 1e-12) triangles_.push_back(t);
  if (triangles_.empty()) return;
  Eigen::Vector2d lo = triangles_.front()[0].head<2>(), hi = lo;
  double area = 0;
  for (const auto& t : triangles_) {
    for (const auto& v : t) {
      lo = lo.cwiseMin(v.head<2>());
      hi = hi.cwiseMax(v.head<2>());
    }
    area += std::abs(xy_area2(t)) / 2;
  }
  const Eigen::Vector2d size = (hi - lo).cwiseMax(1e-3);
  cell_m_ = uniform_grid_cell_m(area, static_cast<double>(triangles_.size()), size);
  origin_m_ = lo;
  nx_ = std::max(1, static_cast<int>(std::ceil(size.x() / cell_m_)));
  ny_ = std::max(1, static_cast<int>(std::ceil(size.y() / cell_m_)));
  const auto cell_range = [&](const WorldTriangle& t) {
    Eigen::Vector2d a = t[0].head<2>(), b = a;
    for (const auto& v : t) {
      a = a.cwiseMin(v.head<2>());
      b = b.cwiseMax(v.head<2>());
    }
    const auto clamp_x = [&](double v) { return std::clamp(static_cast<int>(v), 0, nx_ - 1); };
    const auto clamp_y = [&](double v) { return std::clamp(static_cast<int>(v), 0, ny_ - 1); };
    return std::array<int, 4>{
        clamp_x((a.x() - lo.x()) / cell_m_), clamp_x((b.x() - lo.x()) / cell_m_),
        clamp_y((a.y() - lo.y()) / cell_m_), clamp_y((b.y() - lo.y()) / cell_m_)};
  };
  const std::size_t cells = static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_);
  cell_start_.assign(cells + 1, 0);
  for (const auto& t : triangles_) {
    const auto r = cell_range(t);
    for (int j = r[2]; j <= r[3]; ++j)
      for (int i = r[0]; i <= r[1]; ++i)
        ++cell_start_[static_cast<std::size_t>(j) * nx_ + static_cast<std::size_t>(i) + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_triangles_.resize(cell_start_.back());
  std::vector<std::size_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t k = 0; k < triangles_.size(); ++k) {
    const auto r = cell_range(triangles_[k]);
    for (int j = r[2]; j <= r[3]; ++j)
      for (int i = r[0]; i <= r[1]; ++i)
        cell_triangles_[fill[static_cast<std::size_t>(j) * nx_ + static_cast<std::size_t>(i)]++] =
            k;
  }
}

std::vector<SurfaceIndex::Level> SurfaceIndex::at(const Eigen::Vector2d& p_m) const {
  std::vector<Level> levels;
  if (triangles_.empty()) return levels;
  const int i = static_cast<int>(std::floor((p_m.x() - origin_m_.x()) / cell_m_));
  const int j = static_cast<int>(std::floor((p_m.y() - origin_m_.y()) / cell_m_));
  // A point on the far edge of the bounds belongs to the last cell.
  const int ci = i == nx_ ? nx_ - 1 : i, cj = j == ny_ ? ny_ - 1 : j;
  if (ci < 0 || cj < 0 || ci >= nx_ || cj >= ny_) return levels;
  const std::size_t cell = static_cast<std::size_t>(cj) * nx_ + static_cast<std::size_t>(ci);
  for (std::size_t k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) {
    const WorldTriangle& t = triangles_[cell_triangles_[k]];
    const double area2 = xy_area2(t);
    const auto weight = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
      return ((b.x() - a.x()) * (p_m.y() - a.y()) - (p_m.x() - a.x()) * (b.y() - a.y())) / area2;
    };
    const double w0 = weight(t[1], t[2]), w1 = weight(t[2], t[0]), w2 = weight(t[0], t[1]);
    if (w0 < -kEdgeTolerance || w1 < -kEdgeTolerance || w2 < -kEdgeTolerance) continue;
    Eigen::Vector3d normal = (t[1] - t[0]).cross(t[2] - t[0]).normalized();
    if (normal.z() < 0) normal = -normal;
    levels.push_back({w0 * t[0].z() + w1 * t[1].z() + w2 * t[2].z(), normal, cell_triangles_[k]});
  }
  std::sort(levels.begin(), levels.end(), [](const Level& a, const Level& b) {
    return a.z_m != b.z_m ? a.z_m > b.z_m : a.triangle < b.triangle;
  });
  return levels;
}

}  // namespace zenea::scenes
