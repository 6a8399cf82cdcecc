#include "mapping/local_maps.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "mapping/segmentation.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::mapping {

void LocalMapConfig::validate() const {
  if (!(half_extent_m > 0.0 && half_extent_m <= 1000.0)) {
    throw ConfigError("LocalMapConfig.half_extent_m = " + std::to_string(half_extent_m) +
                      ": must be in (0, 1000] m");
  }
  if (cells_x < 1 || cells_x > 20000) {
    throw ConfigError("LocalMapConfig.cells_x = " + std::to_string(cells_x) +
                      ": must be in [1, 20000]");
  }
  if (cells_y < 1 || cells_y > 20000) {
    throw ConfigError("LocalMapConfig.cells_y = " + std::to_string(cells_y) +
                      ": must be in [1, 20000]");
  }
  if (tau < 1) throw ConfigError("LocalMapConfig.tau = " + std::to_string(tau) + ": must be >= 1");
}

Eigen::Vector2d LocalMaps::cell_center_m(int row, int col) const {
  return {half_extent_m - (row + 0.5) * cell_size_x_m, half_extent_m - (col + 0.5) * cell_size_y_m};
}

Eigen::Affine2d LocalMaps::metres_from_cell() const {
  // x' = Delta - (row + 0.5) dx, y' = Delta - (col + 0.5) dy, input (col, row).
  Eigen::Affine2d T = Eigen::Affine2d::Identity();
  T.linear() << 0.0, -cell_size_x_m, -cell_size_y_m, 0.0;
  T.translation() << half_extent_m - 0.5 * cell_size_x_m, half_extent_m - 0.5 * cell_size_y_m;
  return T;
}

LocalMaps build_local_maps(const sensor::Revolution& revolution, const GroundPlane& plane,
                           const std::vector<std::uint8_t>& labels, const LocalMapConfig& config) {
  config.validate();
  if (labels.size() != revolution.points.size()) {
    throw std::invalid_argument("build_local_maps: " + std::to_string(labels.size()) +
                                " labels for " + std::to_string(revolution.points.size()) +
                                " points");
  }
  LocalMaps maps;
  maps.half_extent_m = config.half_extent_m;
  maps.cell_size_x_m = 2.0 * config.half_extent_m / config.cells_x;  // delta_j = 2 Delta / n
  maps.cell_size_y_m = 2.0 * config.half_extent_m / config.cells_y;  // delta_i = 2 Delta / m
  maps.tau = config.tau;
  maps.count = cv::Mat::zeros(config.cells_x, config.cells_y, CV_32S);
  maps.intensity_sum = cv::Mat::zeros(config.cells_x, config.cells_y, CV_64F);
  maps.intensity_count = cv::Mat::zeros(config.cells_x, config.cells_y, CV_32S);
  maps.intensity = cv::Mat::zeros(config.cells_x, config.cells_y, CV_8U);
  maps.binary = cv::Mat::zeros(config.cells_x, config.cells_y, CV_8U);
  if (!plane.valid) return maps;
  maps.T_plane_sensor = plane_from_sensor(plane);
  maps.valid = true;

  const Eigen::Matrix<double, 2, 3> R_xy = maps.T_plane_sensor.linear().topRows<2>();
  for (std::size_t k = 0; k < revolution.points.size(); ++k) {
    const sensor::Point& p = revolution.points[k];
    // Orthographic projection on the plane: (x', y') of the rotated point (translation is
    // along Z' only).
    const Eigen::Vector2d xy = R_xy * Eigen::Vector3d(p.x_m, p.y_m, p.z_m);
    int row = 0, col = 0;
    if (!maps.cell_of(xy.x(), xy.y(), row, col)) continue;  // outside the ROI
    if (labels[k] == kOwnVehicleLabel) continue;
    const bool ground = labels[k] == kGroundLabel;
    if (!ground) ++maps.count.at<int>(row, col);  // M_IN counts "the rest of the points"
    if (!ground || config.intensity_uses_ground_points) {
      maps.intensity_sum.at<double>(row, col) += p.intensity;  // eq. (3)
      ++maps.intensity_count.at<int>(row, col);
    }
  }

  double largest_mean = 0.0;
  for (int row = 0; row < config.cells_x; ++row) {
    for (int col = 0; col < config.cells_y; ++col) {
      maps.binary.at<std::uint8_t>(row, col) = maps.count.at<int>(row, col) >= config.tau;  // (2)
      const int n = maps.intensity_count.at<int>(row, col);
      if (n > 0) largest_mean = std::max(largest_mean, maps.intensity_sum.at<double>(row, col) / n);
    }
  }
  const double scale = config.stretch_intensity && largest_mean > 0.0 ? 255.0 / largest_mean : 1.0;
  for (int row = 0; row < config.cells_x; ++row) {
    for (int col = 0; col < config.cells_y; ++col) {
      const int n = maps.intensity_count.at<int>(row, col);
      if (n == 0) continue;  // eq. (4): 0 where no point
      // Rounded and saturated to 0..255 as cv::Mat::convertTo does.
      maps.intensity.at<std::uint8_t>(row, col) =
          cv::saturate_cast<std::uint8_t>(maps.intensity_sum.at<double>(row, col) / n * scale);
    }
  }
  return maps;
}

}  // namespace zenea::mapping
