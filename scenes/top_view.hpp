#pragma once
// A top view of a scene: for every cell of a regular xy grid, the highest surface above the
// cell's centre (its height, semantic class and 905 nm reflectivity). No image library: plain
// arrays that the tools turn into pictures.

#include <vector>

#include "scenes/scene.hpp"

namespace zenea::scenes {

struct TopView {
  Eigen::AlignedBox2d extent_m;  // the grid's xy extent (a whole number of cells)
  double resolution_m = 0.0;
  int width = 0, height = 0;  // cells along x and y
  // Row-major, row 0 at the *top* of a picture (largest y), column 0 at the smallest x.
  std::vector<float> height_m;         // NaN where nothing is above the cell
  std::vector<std::uint8_t> semantic;  // SemanticClass, kNone where nothing is
  std::vector<float> reflectivity_905nm;
  static constexpr std::uint8_t kNone = 255;
  std::size_t index(int column, int row) const {
    return static_cast<std::size_t>(row) * width + column;
  }
};

/// Rasterises every triangle's xy projection at the cell centres (triangles seen edge-on, such
/// as walls, add nothing; their roofs do). Throws ConfigError if resolution_m is not in
/// [0.01, 10] or the grid would exceed 50 million cells.
TopView top_view(const Scene& scene, double resolution_m);

}  // namespace zenea::scenes
