#pragma once
// The global map (paper section 2): every revolution is brought into the first one's frame by
// the product of the consecutive transforms (eq. 5, each of eq. 6's form), giving the sensor's
// trajectory, the global 2D obstacle and intensity maps and the global 3D point cloud.
//
// Frames:
// - map frame: the plane frame (X', Y', Z') of the first revolution (mapping/local_maps.hpp).
//   The 2D maps are in it; T_map_plane (a Transform2d) brings revolution k's plane frame into it.
// - world frame: the first revolution's sensor frame, so the trajectory starts at the identity
//   as KITTI and TUM trajectories do. T_world_sensor_k = T_plane_sensor_1^-1 *
//   lift(T_map_plane_k) * T_plane_sensor_k, where lift() is the planar motion in 3D (the vehicle
//   moves in a plane, so the 2D transform applies to the 3D cloud). The 3D map is in this frame.

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <unordered_map>
#include <vector>

#include "mapping/local_maps.hpp"
#include "mapping/segmentation.hpp"
#include "mapping/spill_file.hpp"
#include "mapping/transform2d.hpp"
#include "mapping/voxel_store.hpp"
#include "sensor_model/point.hpp"

namespace zenea::mapping {

/// eq. (5): T_1_k = T_1_2 * T_2_3 * ... * T_{k-1}_k for the consecutive T_{i-1}_i; the first
/// element of the result is the identity (the first revolution is the global reference).
std::vector<Transform2d> chain_to_first(const std::vector<Transform2d>& T_previous_current);

/// T_world_sensor_k (see the header comment).
Eigen::Isometry3d world_from_sensor(const Eigen::Isometry3d& T_plane_sensor_first,
                                    const Transform2d& T_map_plane,
                                    const Eigen::Isometry3d& T_plane_sensor);

/// The map-frame box bounding a local ROI of half extent `half_extent_m` (its four corners)
/// placed by `map_from_plane`: the cells of the map one revolution can touch.
Eigen::AlignedBox2d roi_bounds_in_map(double half_extent_m, const Eigen::Affine2d& map_from_plane);

struct GlobalMapConfig {
  double voxel_size_m = 0.10;    // 3D map: one point (centroid, mean intensity) per voxel; 0 = all
  double max_range_m = 60.0;     // 3D map: returns farther than this are left out (paper's range)
  int canvas_margin_cells = 64;  // the 2D canvas grows in steps of at least this many cells
  // Where the 3D map's and the 2D canvas's tiles away from the vehicle are spilled
  // (mapping/voxel_store.hpp), so that memory does not grow with the drive; empty keeps them
  // all in memory.
  std::filesystem::path spill_directory;
  int resident_revolutions = 10;  // a tile untouched for this many mapped revolutions is spilled
  void validate() const;          // throws ConfigError naming the field and the allowed range
};

/// One cell of the global 2D map: the revolutions that saw it, those in which it was an
/// obstacle (M_BI = 1), those with intensity there and their M_INT summed.
struct CanvasCell {
  std::int32_t hits = 0, seen = 0, intensity_seen = 0;
  float intensity_sum = 0.0f;
};

struct MapPoint {
  Eigen::Vector3f p_world;
  float intensity = 0.0f;
};

/// Accumulates local maps and clouds at their chained poses. The 2D canvas (same cell size as
/// the local maps, same top-view indexing: row grows against X', column against Y') grows as
/// revolutions arrive; its cells are held in tiles of kCanvasTileCells x kCanvasTileCells,
/// made when a revolution first touches them and, with a spill directory, spilled when none of
/// the last resident_revolutions revolutions touched them (read back when one does): memory
/// holds the tiles around the vehicle, not the drive's bounding box.
class GlobalMap {
 public:
  explicit GlobalMap(const GlobalMapConfig& config = {});

  /// Adds one revolution's maps at T_map_plane and its points at T_world_sensor, except those
  /// `labels` (segment_ground()'s, or empty) marks kOwnVehicleLabel. Invalid local maps are
  /// ignored (returns false).
  bool add(const LocalMaps& local, const Transform2d& T_map_plane,
           const Eigen::Isometry3d& T_world_sensor, const sensor::Revolution& revolution,
           const std::vector<std::uint8_t>& labels);
  /// The same with any affine map from the local maps' plane frame (x', y') to the map frame:
  /// a 3D pose projected on the map plane.
  bool add_projected(const LocalMaps& local, const Eigen::Affine2d& map_from_plane,
                     const Eigen::Isometry3d& T_world_sensor, const sensor::Revolution& revolution,
                     const std::vector<std::uint8_t>& labels);

  /// Spills the 3D map's and the canvas's tiles away from the vehicle into `directory` from now
  /// on (as GlobalMapConfig::spill_directory does from the start).
  void spill_into(const std::filesystem::path& directory);

  int revolutions() const { return revolutions_; }
  bool empty() const { return revolutions_ == 0; }
  double cell_size_m() const { return cell_size_m_; }
  /// Map-frame (x', y') of the top-left corner of cell (0, 0).
  double top_x_m() const { return top_x_m_; }
  double left_y_m() const { return left_y_m_; }
  int rows() const { return rows_; }
  int cols() const { return cols_; }
  /// (col, row), cell centres at integers -> map-frame metres.
  Eigen::Affine2d metres_from_cell() const;

  /// Per cell: the fraction of the revolutions that saw the cell in which it was an obstacle
  /// (M_BI = 1); -1 where no revolution saw it (CV_32F).
  cv::Mat occupancy() const;
  /// Mean of the revolutions' M_INT where they saw the cell, 0 elsewhere (CV_8U).
  cv::Mat intensity() const;
  /// The revolutions in which a cell was an obstacle, and those that saw it (CV_32S).
  cv::Mat obstacle_hits() const;
  cv::Mat seen() const;
  static constexpr int kCanvasTileCells = 64;  // a canvas tile's edge in cells (12.8 m)
  /// Every cell of the canvas a revolution touched (row, col on the canvas), tile by tile
  /// (spilled tiles read back one at a time); cells not visited were never touched (all zero).
  void for_each_cell(const std::function<void(int row, int col, const CanvasCell&)>& visit) const;

  /// The 3D map in the world frame (voxel centroids in the order of their creation, or every
  /// point if voxel_size_m = 0).
  std::vector<MapPoint> points() const;
  /// The same, one point at a time (a spilled map is read back in blocks, never held whole).
  void for_each_point(const std::function<void(const MapPoint&)>& visit) const;
  std::size_t point_count() const;
  /// Bytes the 2D and 3D maps hold in memory now, and a bound on the most they held (the sum of
  /// each one's peak); the spilled tiles not counted.
  std::size_t resident_bytes() const;
  std::size_t peak_resident_bytes() const;

 private:
  struct CanvasTile {
    std::vector<CanvasCell> cells;  // kCanvasTileCells^2, row by row; empty while spilled
    std::uint64_t spill_offset = 0;
    bool spilled_once = false;
    int row = 0, col = 0;  // its top-left cell, counted from the first canvas's cell (0, 0)
    int last_revolution = 0;
  };

  void grow_to(double top_x_m, double bottom_x_m, double left_y_m, double right_y_m);
  /// The cells of the tile holding canvas cell (row, col), from it to the tile's right edge.
  CanvasCell* cells_from(int row, int col, int& cells_left);
  void spill_idle_canvas_tiles();
  void for_each_canvas_tile(const std::function<void(const CanvasTile&, const CanvasCell*)>&) const;

  GlobalMapConfig config_;
  int revolutions_ = 0;
  double cell_size_m_ = 0.0;
  double top_x_m_ = 0.0, left_y_m_ = 0.0;
  int rows_ = 0, cols_ = 0;
  int first_row_ = 0, first_col_ = 0;  // the canvas cell of the first canvas's cell (0, 0)
  std::vector<CanvasTile> canvas_tiles_;
  std::unordered_map<std::uint64_t, std::uint32_t> canvas_index_;  // tile (row, col) -> index
  SpillFile canvas_spill_;
  std::size_t canvas_bytes_ = 0, peak_canvas_bytes_ = 0;
  cv::Mat layers_, warped_;  // scratch of add(), kept: CV_8UC4

  std::unique_ptr<VoxelStore> voxels_;  // voxel_size_m > 0
  std::vector<MapPoint> all_points_;    // voxel_size_m = 0
};

}  // namespace zenea::mapping
