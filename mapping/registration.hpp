#pragma once
// Registration of consecutive local maps (paper section 2): Harris & Stephens corners on the
// intensity maps M_INT, correspondences by normalised correlation of the corners'
// neighbourhoods, false matches removed by geometric consensus (RANSAC over 2D rigid transforms
// from 2-point samples: "the majority of the correspondences agree"), then the least-squares
// rigid transform (x, y, yaw; Umeyama without scale) from the inliers. The paper calls the
// result affine; its motion model (and ours) is rigid.

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "mapping/local_maps.hpp"
#include "mapping/transform2d.hpp"

namespace zenea::mapping {

struct RegistrationConfig {
  // Harris corners (cv::goodFeaturesToTrack with the Harris detector).
  int harris_block_size = 5;           // cells; neighbourhood of the structure tensor
  double harris_k = 0.04;              // Harris & Stephens' k
  double harris_quality = 0.01;        // minimum response, relative to the strongest corner
  int max_corners = 400;               // strongest kept per map
  double min_corner_distance_m = 0.6;  // between two corners of one map
  double smoothing_sigma_cells = 1.0;  // Gaussian blur of M_INT before Harris (0 = none)
  // Correspondences by normalised cross-correlation of (2w+1)^2 neighbourhoods.
  int correlation_half_window = 6;  // w, cells
  double min_correlation = 0.5;     // NCC in [-1, 1]
  double search_radius_m = 3.0;     // around the predicted position of a corner
  // Beyond the paper (the `paper-rotation` variant): the paper correlates unrotated
  // neighbourhoods, so corners turned more than a few degrees between two maps do not match
  // (stop-and-go acquisitions turn 15-26 deg in a corner). > 0: the current map's
  // neighbourhoods are resampled turned by the guess's yaw + 0, +-1, +-2 ... rotation steps up
  // to this many degrees, each turn matched and its consensus found with the guess turned as
  // much; the turn with the most inliers is kept. 0 = the paper's unrotated correlation.
  double rotation_search_deg = 0.0;
  double rotation_step_deg = 5.0;  // of the search; NCC of 13 x 13 cells holds over ~+-3 deg
  // Geometric consensus.
  int ransac_iterations = 400;
  double inlier_tolerance_m = 0.4;  // residual |p_prev - T p_cur| to count as inlier
  int min_inliers = 6;
  unsigned ransac_seed = 1;  // fixed: same inputs -> same result

  void validate() const;  // throws ConfigError naming the field and the allowed range
};

struct RegistrationResult {
  bool ok = false;
  std::string failure;             // why not ok; empty when ok
  Transform2d T_previous_current;  // maps current plane-frame points into the previous one
  int corners_previous = 0;
  int corners_current = 0;
  int matches = 0;     // mutual best correlations above min_correlation
  int inliers = 0;     // of the final transform
  double rms_m = 0.0;  // RMS residual of the inliers
};

/// The Harris corners of one intensity map, each with its neighbourhood normalised to zero mean
/// and unit norm for the correlation. Detected once per revolution: a revolution is registered
/// as the current one, then as the previous one, with the same corners.
struct IntensityCorners {
  std::vector<Eigen::Vector2d> cells;   // column, row (sub-cell)
  std::vector<Eigen::Vector2d> metres;  // plane frame
  std::vector<float> patches;           // (2w+1)^2 values per corner, row-major, concatenated
  int patch_side = 0;                   // 2w+1
  // With a rotation search only: the map as correlated (blurred, CV_32F), to resample the
  // neighbourhoods turned, and its cell -> metres map.
  cv::Mat image;
  Eigen::Affine2d metres_from_cell = Eigen::Affine2d::Identity();
  int size() const { return int(cells.size()); }
};

/// A correspondence: a previous corner and the current corner it matches (plane frames).
struct CornerMatch {
  Eigen::Vector2d previous_m;
  Eigen::Vector2d current_m;
};

/// Harris corners of `intensity` (any single-channel type; blurred by smoothing_sigma_cells).
IntensityCorners detect_intensity_corners(const cv::Mat& intensity,
                                          const Eigen::Affine2d& metres_from_cell,
                                          const RegistrationConfig& config);

/// The corners of a local map's M_INT; none for the maps of an invalid plane.
IntensityCorners detect_intensity_corners(const LocalMaps& maps, const RegistrationConfig& config);

/// Correlation, consensus and least squares between the corners of two maps (same config).
/// `inliers` (may be null): the matches of the final transform, when ok.
RegistrationResult register_corners(const IntensityCorners& previous,
                                    const IntensityCorners& current,
                                    const RegistrationConfig& config,
                                    const Transform2d* initial_guess = nullptr,
                                    std::vector<CornerMatch>* inliers = nullptr);

/// Registers two intensity images of identical geometry. `metres_from_cell` maps a cell
/// position (column, row; cell centres at integers) to plane-frame metres. On failure `ok` is
/// false, `failure` says why and T_previous_current is the initial guess (identity if none):
/// never a NaN pose.
RegistrationResult register_intensity_images(const cv::Mat& previous_intensity,
                                             const cv::Mat& current_intensity,
                                             const Eigen::Affine2d& metres_from_cell,
                                             const RegistrationConfig& config,
                                             const Transform2d* initial_guess = nullptr);

/// The paper's registration of two consecutive local maps' M_INT. Throws ConfigError if the two
/// maps' grids differ. Maps of an invalid plane give a flagged result.
RegistrationResult register_intensity_maps(const LocalMaps& previous, const LocalMaps& current,
                                           const RegistrationConfig& config,
                                           const Transform2d* initial_guess = nullptr);

/// Least-squares rigid transform with T(source_i) ~ target_i (closed form, Umeyama without scale).
/// Needs >= 2 points; returns false (and leaves `T` alone) for degenerate input.
bool fit_rigid_transform(const std::vector<Eigen::Vector2d>& source,
                         const std::vector<Eigen::Vector2d>& target, Transform2d& T);

}  // namespace zenea::mapping
