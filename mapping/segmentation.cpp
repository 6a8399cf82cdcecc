#include "mapping/segmentation.hpp"

#include <cmath>
#include <string>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {

void SegmentationConfig::validate() const {
  if (!(ground_threshold_m > 0.0 && ground_threshold_m <= 5.0)) {
    throw ConfigError("SegmentationConfig.ground_threshold_m = " +
                      std::to_string(ground_threshold_m) + ": must be in (0, 5] m");
  }
}

std::vector<std::uint8_t> segment_ground(const sensor::Revolution& revolution,
                                         const GroundPlane& plane,
                                         const SegmentationConfig& config) {
  config.validate();
  std::vector<std::uint8_t> labels(revolution.points.size(), kOtherLabel);
  if (!plane.valid) return labels;
  const Eigen::Vector3f n = plane.normal_sensor.cast<float>();
  const auto h = static_cast<float>(plane.height_m);
  const auto threshold = static_cast<float>(config.ground_threshold_m);
  for (std::size_t k = 0; k < labels.size(); ++k) {
    const sensor::Point& p = revolution.points[k];
    const float distance = n.x() * p.x_m + n.y() * p.y_m + n.z() * p.z_m + h;
    if (std::abs(distance) <= threshold) labels[k] = kGroundLabel;
  }
  return labels;
}

}  // namespace zenea::mapping
