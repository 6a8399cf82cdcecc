#pragma once
// The oracle (docs/evaluation.md, "Ceilings"): a mapper that knows the truth, run through the
// mapper's own grid and map code. Each revolution's decoded points are moved to its middle with
// the true motion (the noise of the measurement stays), labelled with the truth (obstacles as
// the occupancy truth defines them), projected on the true plane (build_local_maps) and added
// to a global map at the true poses (GlobalMap::add). Whatever it misses against the truth is
// lost by the grid and map code or unreachable by any mapper: the ceiling of each figure.

#include <Eigen/Geometry>
#include <vector>

#include "mapping/global_map.hpp"
#include "mapping/local_maps.hpp"
#include "mapping/mapper.hpp"
#include "sensor_model/point.hpp"
#include "tools/evaluation/observable_truth.hpp"
#include "tools/evaluation/true_plane.hpp"

namespace zenea::evaluation {

class Oracle {
 public:
  /// `config`'s segmentation, grids and global map settings are the mapper's under test.
  explicit Oracle(const mapping::MapperConfig& config);

  /// One revolution; T_world_sensor is the true pose at its middle (its stamp).
  void add(const sensor::Revolution& revolution, const std::vector<TrueReturn>& truth,
           const std::vector<ReturnClass>& classes, const Eigen::Isometry3d& T_world_sensor,
           const WorldPlane& level);

  /// The last revolution's: its points at the middle, the true plane and labels, its maps.
  const sensor::Revolution& last_revolution() const { return revolution_; }
  const mapping::GroundPlane& last_plane() const { return plane_; }
  const mapping::LocalMaps& last_local_maps() const { return maps_; }
  /// The mapper's segmentation (segment_ground) with the true plane: the segmentation ceiling.
  const std::vector<std::uint8_t>& last_segmentation() const { return segmentation_; }
  /// T_world_plane of the last revolution (its grid's frame in the world).
  const Eigen::Isometry3d& last_T_world_plane() const { return T_world_plane_; }
  /// Where its maps went into the global map: the true pose of its plane frame in the map
  /// frame, projected on the map plane (GlobalMap::add_projected).
  const Eigen::Affine2d& last_map_from_plane() const { return map_from_plane_; }

  const mapping::GlobalMap& global_map() const { return global_; }
  bool started() const { return started_; }
  /// The global map's frame (the first revolution's plane frame) in the world.
  const Eigen::Isometry3d& T_world_map() const { return T_world_map_; }
  /// The 3D map's frame (the first revolution's sensor frame at its middle) in the world.
  const Eigen::Isometry3d& T_world_first_sensor() const { return T_world_first_sensor_; }

 private:
  mapping::MapperConfig config_;
  mapping::GlobalMap global_;
  sensor::Revolution revolution_;
  mapping::GroundPlane plane_;
  mapping::LocalMaps maps_;
  std::vector<std::uint8_t> labels_, segmentation_;
  Eigen::Isometry3d T_world_plane_ = Eigen::Isometry3d::Identity();
  Eigen::Affine2d map_from_plane_ = Eigen::Affine2d::Identity();
  Eigen::Isometry3d T_world_map_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_world_first_sensor_ = Eigen::Isometry3d::Identity();
  bool started_ = false;
};

}  // namespace zenea::evaluation
