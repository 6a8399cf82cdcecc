#pragma once
// 2D occupancy rasters in the ROS map_server convention, shared by the ground-truth raster the
// simulator writes and the mapper's global M_BI: image row 0 is the top (largest y), `origin_m`
// is the world position of the lower-left corner of the lower-left cell, cells are square.
// (map_server's map YAML: image, resolution, origin [x, y, yaw], negate, occupied_thresh,
// free_thresh; a pixel's occupancy probability is (255 - value) / 255 unless negate.)

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>

namespace zenea::mapping {

enum Occupancy : std::uint8_t { kFree = 0, kOccupied = 1, kUnknown = 2 };

struct OccupancyRaster {
  cv::Mat cells;  // CV_8U, one Occupancy value per cell
  double resolution_m = 0.2;
  Eigen::Vector2d origin_m = Eigen::Vector2d::Zero();

  /// World position of a cell's centre.
  Eigen::Vector2d cell_center_m(int row, int col) const;
  /// The cell holding a world position; false if it is outside the raster.
  bool cell_of(const Eigen::Vector2d& position_m, int& row, int& col) const;
};

/// Reads a map_server pair (the YAML names the image, relative to the YAML). Throws InputError
/// naming the file and the key or value that is wrong.
OccupancyRaster read_map_server(const std::filesystem::path& yaml_path);
/// Writes `<stem>.pgm` and `<stem>.yaml` (occupied black, free white, unknown grey 205).
void write_map_server(const OccupancyRaster& raster, const std::filesystem::path& yaml_path);

}  // namespace zenea::mapping
