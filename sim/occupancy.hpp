#pragma once
// The ground-truth occupancy raster of a scene, for the evaluation of the mapper's M_BI (paper
// eq. (2)): a cell is occupied when scene geometry that is not ground lies between min_height_m
// and max_height_m above the local ground. Computed from the triangles (not from a simulated
// scan): the ground height per cell from the ground triangles, then every other triangle is
// sampled at a spacing finer than the cell. Written in the ROS map_server convention (the same
// as mapping/occupancy_raster.hpp): image row 0 is the largest y, `origin_m` the world position
// of the lower-left corner of the lower-left cell, x to the right, y up. Cells without ground
// under them are unknown. Details: docs/scenarios.md, "Occupancy raster".

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "scenes/scene.hpp"

namespace zenea::sim {

struct OccupancyConfig {
  double resolution_m = 0.2;
  double min_height_m = 0.2;  // above the ground: curbs below this are not obstacles
  double max_height_m = 2.0;  // tree crowns and balconies above this are not obstacles
  void validate() const;
};

enum class Cell : std::uint8_t { kFree = 0, kOccupied = 1, kUnknown = 2 };

struct OccupancyGrid {
  int width = 0, height = 0;  // columns (x), rows (y)
  double resolution_m = 0.2;
  Eigen::Vector2d origin_m = Eigen::Vector2d::Zero();
  std::vector<Cell> cells;  // row-major, row 0 = top (largest y)
  Cell at(int row, int col) const { return cells[static_cast<std::size_t>(row * width + col)]; }
  /// The cell holding a world position; false outside.
  bool cell_of(const Eigen::Vector2d& position_m, int& row, int& col) const;
};

/// The raster over the scene's bounding box in xy.
OccupancyGrid compute_occupancy(const scenes::Scene& scene, const OccupancyConfig& config);

/// Writes <yaml_path> and the PGM beside it (same stem): occupied 0, free 254, unknown 205.
void write_occupancy(const OccupancyGrid& grid, const std::filesystem::path& yaml_path);

}  // namespace zenea::sim
