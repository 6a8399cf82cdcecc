#pragma once
// The true main plane of a revolution: the ground under the vehicle (docs/evaluation.md, "The
// true plane"). It is the truth of the plane metrics, the level the occupancy truth measures
// heights from, and the oracle's plane. One class holds where it comes from, so that its source
// changes in one place.

#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "mapping/ground_plane.hpp"
#include "sensor_model/trajectory.hpp"
#include "tools/evaluation/run_inputs.hpp"

namespace zenea::evaluation {

/// A plane in the world frame: normal . p = offset_m, the normal a unit vector pointing up.
struct WorldPlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset_m = 0.0;
  /// Signed height of a world point above the plane.
  double height_of(const Eigen::Vector3d& p_world) const { return normal.dot(p_world) - offset_m; }
};

/// The plane in a sensor frame, as the mapper states its planes: normal_sensor . p + height_m
/// = 0 on the plane, height_m the sensor's height above it (mapping/ground_plane.hpp).
mapping::GroundPlane in_sensor_frame(const WorldPlane& plane,
                                     const Eigen::Isometry3d& T_world_sensor);

class GroundUnderVehicle {
 public:
  /// From the run's ground_under_vehicle.txt when it has one (the plane the simulated vehicle
  /// stands on, per trajectory sample: docs/ground-truth-format.md), else from the scene: the
  /// surface straight below the sensor, with its triangle's normal; without the scene, the
  /// horizontal plane at the median height of the true ground hits within `radius_m`.
  GroundUnderVehicle(const RunInputs& inputs, double radius_m = 15.0);

  /// The plane at `stamp_s` (capture clock), the sensor then at T_world_sensor;
  /// `ground_hits_world` are the revolution's true ground hits (the last resort above).
  std::optional<WorldPlane> at(double stamp_s, const Eigen::Isometry3d& T_world_sensor,
                               const std::vector<Eigen::Vector3d>& ground_hits_world) const;

 private:
  struct Sample {
    double stamp_s;
    WorldPlane plane;
  };
  std::vector<Sample> samples_;  // from ground_under_vehicle.txt, by stamp
  const sim::EmbreeScene* scene_ = nullptr;
  double radius_m_;
};

}  // namespace zenea::evaluation
