#pragma once
// The mapper's outputs in formats the ecosystem reads. Every file is written atomically
// (sensor_model/atomic_file.hpp). Formats are described in docs/mapping.md.

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "mapping/global_map.hpp"
#include "mapping/local_maps.hpp"
#include "mapping/mapper.hpp"
#include "mapping/occupancy_raster.hpp"
#include "mapping/spill_file.hpp"
#include "sensor_model/trajectory.hpp"

namespace zenea::mapping {

/// Any 8-bit image as PNG.
void write_png(const cv::Mat& image, const std::filesystem::path& path);

/// M_BI as black obstacles on white, M_INT as its grey levels (top view: X' up, Y' left).
cv::Mat binary_map_image(const LocalMaps& maps);
/// The global occupancy: black occupied, white free, grey (205) unseen, map_server's levels.
cv::Mat occupancy_image(const GlobalMap& map);
/// The global intensity map with the trajectory (the sensor's position per revolution, its
/// T_map_plane: white circles as in the paper's figure 11b, joined by a red line) drawn over it
/// (BGR).
cv::Mat trajectory_image(const GlobalMap& map, const std::vector<Transform2d>& T_map_plane);

/// The global map in map_server's convention: occupied where the fraction of observing
/// revolutions that saw an obstacle is > occupied_thresh, free where < free_thresh (the ROS
/// defaults), unknown otherwise or unseen. Origin: the map frame's lower-left corner.
OccupancyRaster to_occupancy_raster(const GlobalMap& map, double occupied_thresh = 0.65,
                                    double free_thresh = 0.196);

/// The 3D map (world frame = first revolution's sensor frame) as binary PLY and PCD.
void write_global_cloud(const GlobalMap& map, const std::filesystem::path& path);

/// The JSON summary: configuration choices, per revolution plane (theta, phi, h, residual,
/// method), corners, matches, inliers, steps and poses, failure flags and stage timings, and
/// per-stage totals.
void write_summary_json(const Mapper& mapper, const std::filesystem::path& path);

/// One revolution's M_BI and M_INT as local/<index>_bi.png and _int.png in `folder`.
void write_local_maps(const LocalMaps& maps, std::uint64_t index,
                      const std::filesystem::path& folder);

/// Writes everything into `folder` (created if missing): local/<index>_bi.png and _int.png for
/// the kept local maps, global_occupancy.png, global_intensity.png, trajectory.png,
/// map.pgm + map.yaml, map.ply, map.pcd, trajectory_kitti.txt, trajectory_tum.txt,
/// summary.json.
void export_all(const Mapper& mapper, const std::filesystem::path& folder);

/// Stage names and their total seconds over all revolutions, in pipeline order.
std::vector<std::pair<std::string, double>> stage_totals(
    const std::vector<RevolutionResult>& results);
std::vector<std::pair<std::string, double>> stage_totals(const StageTimes& sum);

/// export_all's files written as the mapper goes, so that nothing of a revolution stays in
/// memory but its pose (the trajectories and trajectory.png need them): each revolution's
/// summary.json entry goes to an unnamed scratch file in the folder as it is mapped, and with
/// `local_maps` its local/<index>_bi.png and _int.png are written then; finish() writes the
/// rest. The files are the same bytes as export_all's.
class MapExport {
 public:
  MapExport(const std::filesystem::path& folder, const MapperConfig& config, bool local_maps);
  /// After each Mapper::add: its result and local maps (Mapper::last_local_maps()).
  void add(const RevolutionResult& result, const LocalMaps& local);
  /// The global maps, the trajectories and summary.json.
  void finish(const GlobalMap& map) const;
  /// summary.json alone, at `path`.
  void write_summary(const GlobalMap& map, const std::filesystem::path& path) const;

  std::size_t revolutions() const { return revolutions_; }
  std::size_t flagged() const { return flagged_; }
  /// The first revolution's failure (empty if it was mapped).
  const std::string& first_failure() const { return first_failure_; }
  const sensor::Trajectory& trajectory() const { return trajectory_; }
  const StageTimes& stage_sums() const { return stage_sums_; }
  const Transform2d& last_T_map_plane() const { return T_map_plane_.back(); }

 private:
  std::filesystem::path folder_;
  MapperConfig config_;
  bool local_maps_ = false;
  SpillFile revolutions_json_;  // the summary's "revolutions" array as written so far
  std::size_t revolutions_ = 0, flagged_ = 0;
  int registered_steps_ = 0;
  std::string first_failure_;
  StageTimes stage_sums_;
  sensor::Trajectory trajectory_;
  std::vector<Transform2d> T_map_plane_;
};

}  // namespace zenea::mapping
