#pragma once
// A 2.5D lookup of world triangles: which surfaces lie above or below a point of the xy plane,
// at which heights and with which normals. Several levels per point (a road under an
// overpass), any triangle sizes (a 2 km ground plane beside 5 cm kerbs). For the drivable-ground
// checks that run before a drive (scenes/drivable_ground.hpp, sim/scenario.cpp).

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "scenes/scene.hpp"

namespace zenea::scenes {

/// The side of the square cells of a uniform xy grid over `extent_m` holding `count` items of
/// total xy area `area_m2`: about one item per cell, at most 4 million cells, at least 1 mm.
double uniform_grid_cell_m(double area_m2, double count, const Eigen::Vector2d& extent_m);

class SurfaceIndex {
 public:
  /// Indexes `triangles` (world frame); those without an xy footprint (vertical walls) never
  /// appear in at().
  explicit SurfaceIndex(const std::vector<WorldTriangle>& triangles);

  struct Level {
    double z_m = 0.0;                                   // the triangle's height over the point
    Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, pointing up
    std::size_t triangle = 0;                           // index into triangles()
  };
  /// Every triangle whose xy footprint holds `p_m` (edges included), highest first.
  std::vector<Level> at(const Eigen::Vector2d& p_m) const;
  const std::vector<WorldTriangle>& triangles() const { return triangles_; }
  bool empty() const { return triangles_.empty(); }

 private:
  std::vector<WorldTriangle> triangles_;
  Eigen::Vector2d origin_m_ = Eigen::Vector2d::Zero();
  double cell_m_ = 1.0;
  int nx_ = 0, ny_ = 0;
  std::vector<std::size_t> cell_start_;  // CSR: triangles of cell c at [start[c], start[c+1])
  std::vector<std::size_t> cell_triangles_;
};

}  // namespace zenea::scenes
