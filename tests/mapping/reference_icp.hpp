#pragma once
// An independent reference registration for the tests: a plain scan-to-scan point-to-plane ICP
// as the textbooks write it (Chen and Medioni's residual, Low's linearisation), sharing no code
// with the mapper. Both clouds are downsampled to voxel centroids; the target's normals come
// from the principal axes of its nearest neighbours; correspondences are nearest neighbours
// within a distance that shrinks from coarse to fine.

#include <Eigen/Geometry>
#include <vector>

#include "sensor_model/point.hpp"

namespace zenea::test {

struct ReferenceIcpConfig {
  double min_range_m = 3.0;
  double max_range_m = 80.0;
  double voxel_m = 0.25;
  int normal_neighbours = 12;
  double normal_radius_m = 1.0;
  std::vector<double> max_distances_m{1.0, 0.5, 0.25};  // one stage each
  int iterations_per_stage = 30;
};

/// T_target_source: maps the source revolution's points onto the target's.
Eigen::Isometry3d reference_icp(const sensor::Revolution& target, const sensor::Revolution& source,
                                const Eigen::Isometry3d& guess,
                                const ReferenceIcpConfig& config = {});

}  // namespace zenea::test
