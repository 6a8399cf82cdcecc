#pragma once
// The paper's main plane (section 1.1, eq. (1), figure 4): per azimuth bin, the lasers' returns
// in that vertical plane are the rows of A x = 0, solved by SVD; the plane is read off the
// per-bin solutions. Frames and angles: mapping/plane.hpp.

#include "mapping/plane.hpp"
#include "sensor_model/point.hpp"

namespace zenea::mapping {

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

struct PaperPlaneConfig {
  int azimuth_bins = 720;  // 0.5 deg: a few HDL-64E firings (0.09-0.17 deg apart) per bin
  // Rows of A: candidate returns in the vertical plane whose angle from the nadir is at most
  // this (i.e. elevation <= max_row_angle_deg - 90); 100 deg keeps all HDL-64E beams, so a
  // tilted head's uphill side can use beams above its horizon.
  double max_row_angle_deg = 100.0;
  double same_laser_deg = 0.15;  // without ring ids: returns of a bin closer than this in phi
                                 // are one laser's (one row), see prepare_rows
  int seed_rows = 6;             // the lowest beams' returns start the fit (nearest ground)
  double row_inlier_m = 0.06;    // rows farther than this from the fitted line are dropped
  int row_iterations = 4;        // refit / re-select rounds per bin
  int min_rows = 8;              // a bin needs this many inlier rows to count (at most a
                                 // third of the rings when ring ids are known: VLP-16 5)
  int min_valid_bins = 8;        // fewer valid bins: no reliable minimum, plane invalid

  PaperSelection selection = PaperSelection::kProfileFit;

  struct ProfileFit {
    // A bin is an inlier when its axis crossing H is within band_m of the plane's and its
    // slope within slope of the plane's along its azimuth.
    double band_m = 0.06;  // a few times the spread of one bin's H (~1-2 cm); below kerbs
    double slope = 0.02;   // tan of 1.15 deg
    int iterations = 5;
    // Then, this many rounds of: each bin's rows = the returns within plane_rows_band_m of the
    // plane so far (the lasers that see it), eq. (1) on them, the profile fit again. The first
    // estimate averages bins that see different ground patches (a street is not one plane);
    // these rounds converge on the plane most returns lie on.
    int plane_rows_rounds = 6;
    double plane_rows_band_m = 0.06;  // 2-3 sigma of the HDL-64E's range noise
  } profile;

  struct MinimumSigma {
    double refine_window_deg = 5.0;  // half-width of the neighbourhood of the minimum
    bool refine = true;              // parabola in theta, phi(sigma) quadratic, h(sigma) line
    // The paper minimises sigma1 itself; sigma1^2 is the sum of the rows' squared residuals,
    // so it grows with the number of rows and favours bins that see little ground. true
    // minimises sigma1 / sqrt(rows) (the RMS residual) instead; false is the paper as written.
    bool residual_per_row = false;
  } minimum_sigma;

  void validate() const;  // throws ConfigError naming the field and the allowed range
};

/// The paper's method (eq. (1) per azimuth, SVD, then config.selection). Degenerate input gives
/// valid = false with a failure message, never NaN. Keeps its buffers per thread between calls.
GroundPlane estimate_ground_plane_paper(const sensor::Revolution& revolution,
                                        const PaperPlaneConfig& config,
                                        const PlaneLimits& limits = {});

}  // namespace zenea::mapping
