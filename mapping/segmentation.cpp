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
  if (!(own_vehicle_range_m >= 0.0 && own_vehicle_range_m <= 20.0)) {
    throw ConfigError("SegmentationConfig.own_vehicle_range_m = " +
                      std::to_string(own_vehicle_range_m) + ": must be in [0, 20] m");
  }
}

std::vector<std::uint8_t> segment_ground(const sensor::Revolution& revolution,
                                         const GroundPlane& plane,
                                         const SegmentationConfig& config) {
  config.validate();
  std::vector<std::uint8_t> labels(revolution.points.size(), kOtherLabel);
  const auto own_range2 =
      static_cast<float>(config.own_vehicle_range_m * config.own_vehicle_range_m);
  // An invalid plane puts nothing on the ground: n = 0 and h = threshold + 1.
  const Eigen::Vector3f n =
      plane.valid ? Eigen::Vector3f(plane.normal_sensor.cast<float>()) : Eigen::Vector3f::Zero();
  const auto threshold = static_cast<float>(config.ground_threshold_m);
  const auto h = plane.valid ? static_cast<float>(plane.height_m) : threshold + 1.0f;
  for (std::size_t k = 0; k < labels.size(); ++k) {
    const sensor::Point& p = revolution.points[k];
    const float distance = n.x() * p.x_m + n.y() * p.y_m + n.z() * p.z_m + h;
    if (std::abs(distance) <= threshold) {
      labels[k] = kGroundLabel;  // a tilted head sees the ground nearer than the car's roof
    } else if (p.x_m * p.x_m + p.y_m * p.y_m + p.z_m * p.z_m < own_range2) {
      labels[k] = kOwnVehicleLabel;
    }
  }
  return labels;
}

std::vector<std::uint8_t> segment_ground(const sensor::Revolution& revolution,
                                         const GroundModel& model,
                                         const SegmentationConfig& config) {
  if (!model.valid) return segment_ground(revolution, model.under_vehicle, config);
  config.validate();
  std::vector<std::uint8_t> labels(revolution.points.size(), kOtherLabel);
  const double own_range2 = config.own_vehicle_range_m * config.own_vehicle_range_m;
  // The model's regions of the returns when it is this revolution's.
  const bool regions_known = model.return_regions.size() == labels.size();
  for (std::size_t k = 0; k < labels.size(); ++k) {
    const sensor::Point& p = revolution.points[k];
    const Eigen::Vector3d q(p.x_m, p.y_m, p.z_m);
    const Eigen::Vector3d p_ground = model.T_ground_sensor * q;
    const int region =
        regions_known ? model.return_regions[k] : model.region_of(p_ground.x(), p_ground.y());
    if (std::abs(model.height_above_ground(p_ground, region)) <= config.ground_threshold_m) {
      labels[k] = kGroundLabel;
    } else if (q.squaredNorm() < own_range2) {
      labels[k] = kOwnVehicleLabel;
    }
  }
  return labels;
}

}  // namespace zenea::mapping
