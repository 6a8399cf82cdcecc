#include "mapping/deskew.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "mapping/plane.hpp"

namespace zenea::mapping {
namespace {

Eigen::Matrix3d hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d W;
  W << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
  return W;
}

/// V(w) of the SE(3) exponential: t = V(w) v.
Eigen::Matrix3d left_jacobian(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  const Eigen::Matrix3d W = hat(w);
  if (theta < 1e-6) return Eigen::Matrix3d::Identity() + 0.5 * W + W * W / 6.0;
  const double t2 = theta * theta;
  return Eigen::Matrix3d::Identity() + (1.0 - std::cos(theta)) / t2 * W +
         (theta - std::sin(theta)) / (t2 * theta) * W * W;
}

}  // namespace

Eigen::Isometry3d se3_exp(const Eigen::Matrix<double, 6, 1>& twist) {
  const Eigen::Vector3d v = twist.head<3>();
  const Eigen::Vector3d w = twist.tail<3>();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const double theta = w.norm();
  if (theta > 0.0) T.linear() = Eigen::AngleAxisd(theta, w / theta).toRotationMatrix();
  T.translation() = left_jacobian(w) * v;
  return T;
}

Eigen::Matrix<double, 6, 1> se3_log(const Eigen::Isometry3d& T) {
  const Eigen::AngleAxisd axis_angle(T.rotation());
  const Eigen::Vector3d w = axis_angle.angle() * axis_angle.axis();
  Eigen::Matrix<double, 6, 1> twist;
  twist.head<3>() = left_jacobian(w).inverse() * T.translation();
  twist.tail<3>() = w;
  return twist;
}

Eigen::Isometry3d SensorVelocity::motion_over(double dt_s) const {
  Eigen::Matrix<double, 6, 1> twist;
  twist << dt_s * linear_mps, dt_s * angular_radps;
  return se3_exp(twist);
}

SensorVelocity SensorVelocity::between(const Eigen::Isometry3d& T_world_a,
                                       const Eigen::Isometry3d& T_world_b, double dt_s) {
  const Eigen::Matrix<double, 6, 1> twist = se3_log(T_world_a.inverse() * T_world_b) / dt_s;
  return {twist.head<3>(), twist.tail<3>()};
}

bool has_point_times(const sensor::Revolution& revolution) {
  return revolution.end_stamp_s > revolution.start_stamp_s;
}

std::vector<float> point_time_offsets(const sensor::Revolution& revolution,
                                      double reference_stamp_s, double period_s) {
  std::vector<float> offsets(revolution.points.size());
  if (has_point_times(revolution)) {
    for (std::size_t i = 0; i < offsets.size(); ++i)
      offsets[i] = float(revolution.points[i].stamp_s - reference_stamp_s);
    return offsets;
  }
  // Clockwise from facing backwards: the fraction of the turn is 0.5 - atan2(y, x) / (2 pi).
  // The polynomial atan2's 1e-5 rad are 0.16 us of a 0.1 s turn (libm's atan2 was 3 % of the
  // refined revolution on KITTI's scans).
  const double seconds_per_rad = period_s / (2.0 * std::numbers::pi);
  for (std::size_t i = 0; i < offsets.size(); ++i) {
    const auto& p = revolution.points[i];
    offsets[i] = float(-fast_atan2(double(p.y_m), double(p.x_m)) * seconds_per_rad);
  }
  return offsets;
}

void deskew(sensor::Revolution& revolution, const SensorVelocity& velocity,
            double reference_stamp_s, double period_s) {
  if (velocity.linear_mps.isZero() && velocity.angular_radps.isZero()) return;
  const std::vector<float> offsets = point_time_offsets(revolution, reference_stamp_s, period_s);
  // The pose at time tau in the reference frame is exp(tau twist). Over a revolution the
  // rotation is small (0.05 rad at 1 rad/s), so the exponential's series to third order is
  // exact to 1e-7 rad: R = I + tau W + tau^2 W^2 / 2 + tau^3 W^3 / 6, t = V v tau with
  // V = I + tau W / 2 + tau^2 W^2 / 6 (+ tau^3 W^3 / 24).
  const Eigen::Matrix3d W = hat(velocity.angular_radps);
  const Eigen::Matrix3d W2 = W * W;
  const Eigen::Matrix3d W3 = W2 * W;
  const Eigen::Vector3d v = velocity.linear_mps;
  const Eigen::Vector3d Wv = W * v, W2v = W2 * v, W3v = W3 * v;
  for (std::size_t i = 0; i < offsets.size(); ++i) {
    const double tau = offsets[i];
    if (tau == 0.0) continue;
    auto& point = revolution.points[i];
    const Eigen::Vector3d p(point.x_m, point.y_m, point.z_m);
    const double t2 = tau * tau;
    const Eigen::Vector3d rotated =
        p + tau * (W * p) + (0.5 * t2) * (W2 * p) + (t2 * tau / 6.0) * (W3 * p);
    const Eigen::Vector3d translation =
        tau * v + (0.5 * t2) * Wv + (t2 * tau / 6.0) * W2v + (t2 * t2 / 24.0) * W3v;
    const Eigen::Vector3d q = rotated + translation;
    point.x_m = float(q.x());
    point.y_m = float(q.y());
    point.z_m = float(q.z());
  }
}

}  // namespace zenea::mapping
