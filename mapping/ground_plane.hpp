#pragma once
// Main (ground) plane of one revolution, paper section 1.1, and a robust alternative.
//
// Frames and angles (sensor frame = ROS velodyne frame: x forward, y left, z up, metres):
// - A return p = (x, y, z) has range r = |p|, azimuth theta = atan2(y, x) and, in the vertical
//   plane at theta, the angle phi_i = atan2(rho, -z) from the sensor's -z axis (the nadir),
//   rho = hypot(x, y). So phi_i = 90 deg + elevation: 65.1 deg for the HDL-64E's lowest beam
//   (-24.9 deg), 92 deg for its highest (+2 deg). With this choice eq. (1)'s row
//   [-1, r cos phi_i, r sin phi_i] is exactly [-1, -z, rho] and the eq. reads
//   r_i cos(phi_i - phi_0) = h: the projection of the return on the in-plane unit normal
//   (cos phi_0, sin phi_0) equals the plane's distance.
// - The paper's normal is the vector h from the LIDAR to the foot of its perpendicular on the
//   plane (figure 3). (theta, phi) are its spherical coordinates: theta its azimuth, phi its
//   angle from the sensor's -z axis, which equals the angle of the upward unit normal from +z.
//   The upward unit normal is therefore (-sin phi cos theta, -sin phi sin theta, cos phi).
//   phi >= 0 always (a negative phi_0 at bin theta is the same plane seen at theta + 180 deg).
// - Plane: normal_sensor . p + height_m = 0 for points on it; the signed distance
//   normal_sensor . p + height_m is positive above the ground (on the sensor's side).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "sensor_model/point.hpp"

namespace zenea::mapping {

enum class PlaneMethod { kPaper, kRobust };

/// How the paper's method turns the per-azimuth solutions of eq. (1) into one plane.
/// - kMinimumSigma: the paper as written, the bin of minimum sigma1 and its refinement. On a
///   perfect plane eq. (1) holds at EVERY azimuth (docs/mapping-plane-and-grids.md), so sigma1
///   is noise and the minimum picks an arbitrary bin; kept for comparison.
/// - kProfileFit (default): the paper's own geometry read off the whole profile of figure 4.
///   The line of bin theta, r cos(phi_i - phi(theta)) = h(theta), is the ground's section in
///   that vertical plane: it crosses the sensor's z axis at H = h(theta) / cos phi(theta) (the
///   same for every bin) with slope tan phi(theta) = a cos theta + b sin theta. A robust fit of
///   H, a, b over the bins gives the plane z = -H + a x + b y, whose normal is where phi(theta)
///   peaks and h(theta) is least: the paper's theta_0, phi_0 and h.
enum class PaperSelection { kMinimumSigma, kProfileFit };

struct GroundPlaneConfig {
  PlaneMethod method = PlaneMethod::kPaper;  // used by estimate_ground_plane()

  // Returns used at all (both methods): ranges outside are ignored.
  double min_range_m = 2.5;   // the car's own body and the blind zone under the head
  double max_range_m = 60.0;  // the paper's working range

  // --- The paper's method (eq. (1), figure 4) ---
  int azimuth_bins = 720;  // 0.5 deg: a few HDL-64E firings (0.09-0.17 deg apart) per bin
  // Rows of A: candidate returns in the vertical plane whose angle from the nadir is at most
  // this (i.e. elevation <= max_row_angle_deg - 90); 100 deg keeps all HDL-64E beams, so a
  // tilted head's uphill side can use beams above its horizon.
  double max_row_angle_deg = 100.0;
  double same_laser_deg = 0.15;  // without ring ids: returns of a bin closer than this in phi
                                 // are one laser's (one row), see estimate_ground_plane_paper
  int seed_rows = 6;             // the lowest beams' returns start the fit (nearest ground)
  double row_inlier_m = 0.06;    // rows farther than this from the fitted line are dropped
  int row_iterations = 4;        // refit / re-select rounds per bin
  int min_rows = 8;              // a bin needs this many inlier rows to count (at most a
                                 // third of the rings when ring ids are known: VLP-16 5)
  int min_valid_bins = 8;        // fewer valid bins: no reliable minimum, plane invalid
  double max_tilt_deg = 45.0;    // |phi_0| above this is a wall, not the main plane (also
                                 // the robust method's limit on the normal's tilt)

  PaperSelection selection = PaperSelection::kProfileFit;
  // kProfileFit: a bin is an inlier when its axis crossing H is within profile_band_m of the
  // plane's and its slope within profile_slope of the plane's along its azimuth.
  double profile_band_m = 0.06;  // a few times the spread of one bin's H (~1-2 cm); below kerbs
  double profile_slope = 0.02;   // tan of 1.15 deg
  int profile_iterations = 5;
  // Then, this many rounds of: each bin's rows = the returns within plane_rows_band_m of the
  // plane so far (the lasers that see it), eq. (1) on them, the profile fit again. The first
  // estimate averages bins that see different ground patches (a street is not one plane);
  // these rounds converge on the plane most returns lie on.
  int plane_rows_rounds = 6;
  double plane_rows_band_m = 0.06;  // 2-3 sigma of the HDL-64E's range noise
  // kMinimumSigma only: the paper's refinement.
  double refine_window_deg = 5.0;  // half-width of the neighbourhood of the minimum (refinement)
  bool refine = true;              // parabola in theta, phi(sigma) quadratic, h(sigma) line
  // The paper minimises sigma1 itself; sigma1^2 is the sum of the rows' squared residuals, so
  // it grows with the number of rows and favours bins that see little ground. true minimises
  // sigma1 / sqrt(rows) (the RMS residual) instead; false is the paper as written.
  bool residual_per_row = false;

  // --- Robust method: RANSAC plane + least-squares refinement ---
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

/// One azimuth bin of the paper's method (figure 4 plots sigma1, phi, h against theta).
struct PlaneProfileSample {
  double theta_rad = 0.0;  // bin centre
  bool valid = false;      // enough inlier rows and |phi_0| <= max_tilt
  int rows = 0;            // inlier rows in A
  double sigma1 = 0.0;     // smallest singular value of A
  double score = 0.0;      // what is minimised: sigma1, or sigma1 / sqrt(rows) (config)
  double phi_rad = 0.0;    // phi_0 of x (signed, in this bin's vertical plane)
  double h_m = 0.0;        // h of x
};

struct GroundPlane {
  bool valid = false;
  std::string failure;                           // why not valid; empty when valid
  Eigen::Vector3d normal_sensor{0.0, 0.0, 1.0};  // unit, pointing up (to the sensor's side)
  double height_m = 0.0;                         // sensor's distance to the plane
  double theta_rad = 0.0;  // azimuth of the paper's normal (sensor -> plane), see above
  double phi_rad = 0.0;    // its angle from -z = upward normal's angle from +z, >= 0
  double residual = 0.0;   // paper, minimum sigma: sigma1 at the minimum; profile fit: RMS of
                           // the inlier bins' H about the plane's (m); robust: RMS distance (m)
  int support = 0;         // paper: rows at the minimum / rows of the inlier bins; robust: inliers
  std::vector<PlaneProfileSample> profile;  // paper only: every azimuth bin

  /// normal . p + h: positive above the plane.
  double signed_distance(const Eigen::Vector3d& p_sensor) const {
    return normal_sensor.dot(p_sensor) + height_m;
  }
};

/// The paper's method as written (eq. (1) per azimuth, SVD, minimum of sigma1, refinement).
/// Degenerate input gives valid = false with a failure message, never NaN.
GroundPlane estimate_ground_plane_paper(const sensor::Revolution& revolution,
                                        const GroundPlaneConfig& config);

/// RANSAC plane on candidate ground points + least-squares refinement. A valid `seed` (may be
/// null or invalid) restricts the candidates to a band around it; if that gives no valid plane
/// the search is repeated without the seed.
GroundPlane estimate_ground_plane_robust(const sensor::Revolution& revolution,
                                         const GroundPlaneConfig& config,
                                         const GroundPlane* seed = nullptr);

/// config.method: kPaper, or kRobust seeded by the paper's estimate.
GroundPlane estimate_ground_plane(const sensor::Revolution& revolution,
                                  const GroundPlaneConfig& config);

/// Unit upward normal from the paper's spherical coordinates (see the header comment).
Eigen::Vector3d normal_from_spherical(double theta_rad, double phi_rad);

}  // namespace zenea::mapping
