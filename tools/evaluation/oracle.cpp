#include "tools/evaluation/oracle.hpp"

#include <cmath>

#include "mapping/segmentation.hpp"

namespace zenea::evaluation {

Oracle::Oracle(const mapping::MapperConfig& config) : config_(config), global_(config.global) {
  config_.validate();
}

void Oracle::add(const sensor::Revolution& revolution, const std::vector<TrueReturn>& truth,
                 const std::vector<ReturnClass>& classes, const Eigen::Isometry3d& T_world_sensor,
                 const WorldPlane& level) {
  // A measured point p of a return that truly hit h (sensor frame at its firing) and h_world:
  // at the middle it is T_world_sensor^-1 h_world + (p - h) (the noise rotated by the little
  // the sensor turns in a revolution is left out: micrometres).
  const Eigen::Isometry3d T_sensor_world = T_world_sensor.inverse();
  revolution_ = revolution;
  labels_.resize(classes.size());
  for (std::size_t i = 0; i < revolution_.points.size(); ++i) {
    auto& point = revolution_.points[i];
    const Eigen::Vector3f noise =
        Eigen::Vector3f(point.x_m, point.y_m, point.z_m) - truth[i].hit_sensor_m;
    const Eigen::Vector3f p =
        (T_sensor_world * truth[i].hit_world_m.cast<double>()).cast<float>() + noise;
    point.x_m = p.x();
    point.y_m = p.y();
    point.z_m = p.z();
    labels_[i] = mapper_label(classes[i]);
  }
  plane_ = in_sensor_frame(level, T_world_sensor);
  segmentation_ = mapping::segment_ground(revolution_, plane_, config_.segmentation);
  maps_ = mapping::build_local_maps(revolution_, plane_, labels_, config_.grids);
  T_world_plane_ = T_world_sensor * maps_.T_plane_sensor.inverse();
  if (!started_) {
    T_world_map_ = T_world_plane_;
    T_world_first_sensor_ = T_world_sensor;
    started_ = true;
  }
  // Into the global map at the true pose: the plane frame's pose in the map frame projected on
  // the map plane, the points at the pose in the first revolution's sensor frame.
  map_from_plane_ = projected(T_world_map_.inverse() * T_world_plane_);
  global_.add_projected(maps_, map_from_plane_, T_world_first_sensor_.inverse() * T_world_sensor,
                        revolution_, labels_);
}

}  // namespace zenea::evaluation
