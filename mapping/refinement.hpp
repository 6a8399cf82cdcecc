#pragma once
// Beyond the paper (selectable; the paper's registration stays available unchanged):
// - a dense refinement of the Harris estimate: ICP in the plane between the obstacle points of
//   consecutive revolutions, projected to their plane frames (one centroid per sample cell with
//   vertical structure), nearest neighbours from a grid hash. Point-to-line where the previous
//   samples around the match lie on a line (walls, kerbs, car sides), point-to-point elsewhere
//   (poles, trunks): centroids on a wall sit on the sensor-fixed sample grid, so point-to-point
//   matches along a wall would pull the transform towards zero motion. Gauss-Newton steps;
// - motion compensation ("de-skew") of a revolution from the estimated velocity, using each
//   point's firing time stamp_s.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapping/transform2d.hpp"
#include "sensor_model/point.hpp"

namespace zenea::mapping {

enum class RefineMethod { kNone /* the paper */, kIcp };

struct IcpConfig {
  double sample_cell_m = 0.25;  // one centroid per cell of this size
  double min_height_m = 0.3;    // above the plane: skip kerb-level clutter and ground noise
  double max_height_m = 4.0;    // below: walls and poles, not overhanging trees
  // A sample cell is kept only if its points span at least this much height: vertical
  // structure (walls, poles, trunks, cars) seen by several lasers. A laser's ring on the ground
  // spans almost none, and with a slightly tilted plane estimate the far rings rise above
  // min_height_m: rings are fixed in the sensor frame and would pull ICP towards zero motion.
  double min_vertical_extent_m = 0.3;
  double max_range_m = 40.0;          // in the plane (the local maps' ROI)
  double max_correspondence_m = 1.0;  // first iteration; shrinks towards the minimum
  double min_correspondence_m = 0.3;
  int max_iterations = 30;
  double convergence_m = 1e-4;  // stop when an iteration moves less than this (and 1e-5 rad)
  int min_correspondences = 50;
  // Line fit of the previous samples within this radius of a match; it counts as a line when
  // the smaller eigenvalue of their scatter is below line_eigen_ratio times the larger one.
  double normal_radius_m = 0.6;
  double line_eigen_ratio = 0.1;
  // Across a gap in the capture (the mapper's stop-and-go case) ICP also starts from the
  // predicted heading +- multiples of gap_yaw_step_deg up to gap_yaw_search_deg: the paper's
  // acquisitions 2-3 m apart turn up to ~26 deg in a corner.
  double gap_yaw_search_deg = 24.0;
  double gap_yaw_step_deg = 6.0;
  void validate() const;  // throws ConfigError naming the field and the allowed range
};

struct IcpResult {
  bool ok = false;
  std::string failure;
  Transform2d T_previous_current;  // the guess when not ok
  int iterations = 0;
  int correspondences = 0;
  double rms_m = 0.0;
};

/// The plane-frame (x', y') sample points of a revolution's obstacle returns (labels from
/// segment_ground: only kOtherLabel is used), one per cell with vertical structure, sorted
/// deterministically.
std::vector<Eigen::Vector2d> icp_points(const sensor::Revolution& revolution,
                                        const std::vector<std::uint8_t>& labels,
                                        const Eigen::Isometry3d& T_plane_sensor,
                                        const IcpConfig& config);

/// ICP seeded by `guess` (T_previous_current): minimises |previous_nn - T current|^2.
IcpResult refine_icp(const std::vector<Eigen::Vector2d>& previous,
                     const std::vector<Eigen::Vector2d>& current, const Transform2d& guess,
                     const IcpConfig& config);

/// ICP from each seed (the first, then those not within 5 cm and 0.3 deg of it); keeps the
/// result with the larger support, or the tighter fit when the supports are within 10 %. The
/// mapper seeds it with the Harris estimate, which can sit in the wrong basin (it is pulled
/// towards zero motion by M_INT's sensor-fixed ring pattern, docs/mapping.md), and with the
/// constant-velocity prediction, which is wrong after a change of speed or heading.
IcpResult refine_icp_from_seeds(const std::vector<Eigen::Vector2d>& previous,
                                const std::vector<Eigen::Vector2d>& current,
                                const std::vector<Transform2d>& seeds, const IcpConfig& config);

/// Moves every point to where it would have been measured at `reference_stamp_s`, assuming the
/// sensor moved in its plane at constant `velocity` (x, y per second and yaw per second, in the
/// plane frame given by T_plane_sensor) during the revolution.
void deskew(sensor::Revolution& revolution, const Eigen::Isometry3d& T_plane_sensor,
            const Transform2d& velocity, double reference_stamp_s);

}  // namespace zenea::mapping
