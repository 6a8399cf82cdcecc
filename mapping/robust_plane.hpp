#pragma once
// Beyond the paper: the main plane by RANSAC over 3-point planes and a least-squares
// refinement, preferring the lowest large plane (the road beside a raised pavement). Frames:
// mapping/plane.hpp.

#include "mapping/plane.hpp"
#include "sensor_model/point.hpp"

namespace zenea::mapping {

struct RobustPlaneConfig {
  int ransac_iterations = 200;
  double ransac_inlier_m = 0.10;  // point-to-plane distance of an inlier
  double seed_band_m = 0.40;      // with a valid seed: candidates within this of the seed plane
  double min_extent_m = 1.0;      // inliers must spread this far (RMS) across both plane axes
  int refine_iterations = 3;      // least-squares (PCA) refits on the inliers
  int min_inliers = 100;
  double min_inlier_fraction = 0.1;  // of the candidates: a plane that a random cloud or a
                                     // single ring on a wall would also give is not the ground
  unsigned ransac_seed = 1;          // fixed: same input -> same plane
  // The plane the car stands on: a pavement or a raised plaza beside the road can hold more
  // points than the road itself. After the fit, a plane among the points more than
  // level_separation_m below it, with at least level_min_fraction of its inliers, replaces it
  // (repeated): the lowest large plane, which is the road, not the kerb.
  double level_separation_m = 0.08;  // above the inlier band's noise, below a 10-15 cm kerb
  double level_min_fraction = 0.2;

  void validate() const;  // throws ConfigError naming the field and the allowed range
};

/// RANSAC plane on candidate ground points + least-squares refinement. A valid `seed` (may be
/// null or invalid) restricts the candidates to a band around it; if that gives no valid plane
/// the search is repeated without the seed. Keeps its buffers per thread between calls.
GroundPlane estimate_ground_plane_robust(const sensor::Revolution& revolution,
                                         const RobustPlaneConfig& config,
                                         const PlaneLimits& limits = {},
                                         const GroundPlane* seed = nullptr);

}  // namespace zenea::mapping
