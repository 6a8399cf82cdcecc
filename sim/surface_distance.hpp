#pragma once
// Distance from points to the true scene surface, by Embree closest-point queries
// (rtcPointQuery over a BVH of the scene's triangles, instances expanded to world frame).
// Used by the evaluation to measure the global 3D map against the scene geometry.

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <vector>

#include "scenes/scene.hpp"

namespace zenea::sim {

class SurfaceDistance {
 public:
  /// Throws InputError if the scene has no triangles.
  explicit SurfaceDistance(const scenes::Scene& scene);
  SurfaceDistance(const SurfaceDistance&) = delete;
  SurfaceDistance& operator=(const SurfaceDistance&) = delete;
  ~SurfaceDistance();

  /// Distance in metres from `point_world_m` to the nearest triangle; `max_distance_m` when none
  /// is nearer than that (a bounded search is much faster).
  double distance_m(const Eigen::Vector3d& point_world_m,
                    double max_distance_m = std::numeric_limits<double>::infinity()) const;

  /// distance_m for many points, in parallel; the result does not depend on thread count.
  std::vector<double> distances_m(const std::vector<Eigen::Vector3d>& points_world_m,
                                  double max_distance_m) const;

 private:
  struct Embree;
  std::unique_ptr<Embree> embree_;
};

}  // namespace zenea::sim
