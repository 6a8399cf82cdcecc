#pragma once
// Motion compensation ("deskew") of one revolution, point by point: the head turns for a tenth
// of a second while the vehicle moves, so each return is measured from a slightly different
// pose. Every point is moved to where it would have been measured from the sensor's pose at the
// revolution's reference time, assuming the sensor moved at a constant velocity (a body twist:
// linear and angular velocity in the sensor frame) during the revolution.
//
// A point's time is its firing stamp (sensor::Point::stamp_s). Scans without per-point times
// (KITTI .bin files, point clouds without a time field) take it from the azimuth: the head turns
// clockwise seen from above (the azimuth atan2(y, x) decreases with time) once per period, and
// such a scan starts and ends facing backwards, so the forward direction is its middle (KITTI's
// convention: the cameras are triggered as the head faces forward).

#include <Eigen/Geometry>
#include <vector>

#include "sensor_model/point.hpp"

namespace zenea::mapping {

/// A constant velocity of the sensor in its own frame: T_start_end over dt = exp(dt * twist).
struct SensorVelocity {
  Eigen::Vector3d linear_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_radps = Eigen::Vector3d::Zero();

  /// exp(dt_s * twist): the pose after dt_s in the frame of the pose before.
  Eigen::Isometry3d motion_over(double dt_s) const;
  /// The velocity that moves the sensor from T_world_a to T_world_b in dt_s (> 0): the SE(3)
  /// logarithm of T_a_b divided by dt_s.
  static SensorVelocity between(const Eigen::Isometry3d& T_world_a,
                                const Eigen::Isometry3d& T_world_b, double dt_s);
};

/// Exact SE(3) exponential and logarithm (twist = linear part first, then angular).
Eigen::Isometry3d se3_exp(const Eigen::Matrix<double, 6, 1>& twist);
Eigen::Matrix<double, 6, 1> se3_log(const Eigen::Isometry3d& T);

/// True when the revolution's points carry their own firing times (its stamps span an interval).
bool has_point_times(const sensor::Revolution& revolution);

/// Each point's time relative to `reference_stamp_s` [s]: its stamp, or, without per-point
/// times, (0.5 - fraction of the turn) * period_s from the azimuth (the middle of the turn,
/// facing forward, is time 0 relative to the scan's middle; see the header comment).
std::vector<float> point_time_offsets(const sensor::Revolution& revolution,
                                      double reference_stamp_s, double period_s);

/// Moves every point to the sensor frame at `reference_stamp_s` (see the header comment).
/// `period_s` is used only for scans without per-point times (their reference is their middle).
void deskew(sensor::Revolution& revolution, const SensorVelocity& velocity,
            double reference_stamp_s, double period_s);

}  // namespace zenea::mapping
