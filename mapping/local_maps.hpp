#pragma once
// Local 2D maps of one revolution on its main plane (paper section 1.2): the count map M_IN,
// the binary obstacle map M_BI (eq. (2)), the intensity sum T_INT (eq. (3)) and the mean
// intensity map M_INT (eq. (4)).
//
// Plane frame (X', Y', Z'): Z' = the plane's upward normal; X' = the sensor's x axis projected
// onto the plane (so consecutive revolutions' maps share the yaw convention of the sensor);
// Y' = Z' x X'. Origin: the foot of the sensor on the plane ("the plane's centre is the LIDAR's
// position"), so ground points have z' ~ 0 and the sensor sits at (0, 0, h).
//
// Cell indexing (images seen from above, X' up, Y' to the left, like a map of the ROS frame):
//   row = floor((Delta - x') / cell_size_x_m),  0 <= row < cells_x   (row 0 = farthest ahead)
//   col = floor((Delta - y') / cell_size_y_m),  0 <= col < cells_y   (col 0 = farthest left)
// Cells are half-open: a cell holds (x'_top - dx, x'_top] x (y'_left - dy, y'_left], so the ROI is
// -Delta < x', y' <= Delta (the paper's closed intervals would count a boundary point twice).
// The paper's lateral index i (m cells) is our column, its depth index j (n cells) our row; its
// P'' = P' + [Delta Delta] offset is the same shift, mirrored so that the image is a top view.
// Note that (col, row) -> (x', y') is a reflection (det -1): a yaw psi in metres is a rotation
// by -psi in pixel coordinates. Use metres_from_cell() to convert.

#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "mapping/plane.hpp"
#include "sensor_model/point.hpp"

namespace zenea::mapping {

struct LocalMapConfig {
  // ROI -Delta <= x', y' <= Delta. 40 m: inside the HDL-64E's reliable range, and wide enough
  // that consecutive revolutions ~2 m apart (the paper's spacing) overlap almost entirely.
  double half_extent_m = 40.0;
  // m = n = 400 cells of 0.2 m: a few times the +-5 cm range noise, fine enough for corners of
  // kerbs, poles and road markings to register to a fraction of a metre, 160,000 cells a map.
  int cells_x = 400;  // along X' (image rows)
  int cells_y = 400;  // along Y' (image columns)
  int tau = 5;        // eq. (2): M_BI = 1 where M_IN >= tau (the paper's value)
  // eqs. (3)-(4) read literally average the same points M_IN counts (the non-ground ones,
  // denominator M_IN). The paper's figure 8 however shows the ground's intensity (road
  // markings, pavement texture), which is also what gives Harris corners on open ground. true:
  // T_INT sums every point in the ROI, ground included, divided by the number summed
  // (intensity_count); false: the literal eqs. (3)-(4).
  bool intensity_uses_ground_points = true;
  // M_INT "normalised to 0..255": the mean of sensor::Point::intensity, already on 0..255, is
  // kept on that absolute scale (false), so consecutive maps compare directly; true stretches
  // each map so that its largest mean is 255.
  bool stretch_intensity = false;

  void validate() const;  // throws ConfigError naming the field and the allowed range
};

struct LocalMaps {
  cv::Mat count;               // CV_32S, M_IN: non-ground points per cell
  cv::Mat binary;              // CV_8U 0/1, M_BI (eq. (2))
  cv::Mat intensity_sum;       // CV_64F, T_INT (eq. (3)) over the points chosen by the config
  cv::Mat intensity_count;     // CV_32S, the points summed in T_INT
  cv::Mat intensity;           // CV_8U 0..255, M_INT (eq. (4)), 0 where no point
  double cell_size_x_m = 0.0;  // along X' (rows)
  double cell_size_y_m = 0.0;  // along Y' (columns)
  double half_extent_m = 0.0;
  int tau = 0;
  Eigen::Isometry3d T_plane_sensor = Eigen::Isometry3d::Identity();  // p_plane = T * p_sensor
  bool valid = false;  // false if the plane was invalid (maps are then all zero)

  int rows() const { return count.rows; }
  int cols() const { return count.cols; }
  /// Plane-frame (x', y') of the centre of cell (row, col).
  Eigen::Vector2d cell_center_m(int row, int col) const;
  /// The cell containing plane-frame (x', y'); false if outside the ROI. Inline: it runs once
  /// per point of every revolution.
  bool cell_of(double x_m, double y_m, int& row, int& col) const {
    const double u = (half_extent_m - x_m) / cell_size_x_m;
    const double v = (half_extent_m - y_m) / cell_size_y_m;
    if (!(u >= 0.0 && v >= 0.0 && u < rows() && v < cols())) return false;
    row = static_cast<int>(u);
    col = static_cast<int>(v);
    return true;
  }
  /// (col, row) with cell centres at integer positions -> plane-frame (x', y') metres.
  Eigen::Affine2d metres_from_cell() const;
};

/// Builds M_IN, M_BI, T_INT and M_INT. `labels` is segment_ground()'s output (one per
/// point); throws std::invalid_argument if its size differs from the revolution's.
LocalMaps build_local_maps(const sensor::Revolution& revolution, const GroundPlane& plane,
                           const std::vector<std::uint8_t>& labels, const LocalMapConfig& config);

}  // namespace zenea::mapping
