#pragma once
// A planar rigid transform (x, y, yaw) between the plane frames of two revolutions: the motion
// model of the paper's section 2 ("translation in X and Y and a rotation about Z").
//
// Convention: yaw_rad is counter-clockwise about the plane's normal (z' up), so
//   T(p) = R(yaw) p + [x_m, y_m]^T,   R(yaw) = [cos -sin; sin cos].
// The paper's eq. (6) writes the same matrix as [cos θz  sin θz  Tx; -sin θz  cos θz  Ty; 0 0 1],
// i.e. with θz = -yaw_rad (its θz turns clockwise). T_a_b maps points of frame b into frame a.

#include <Eigen/Geometry>

namespace zenea::mapping {

struct Transform2d {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;  // wrapped to (-pi, pi]

  /// The homogeneous 3x3 matrix of eq. (6).
  Eigen::Matrix3d matrix() const;
  /// From a homogeneous matrix whose top-left 2x2 block is a rotation.
  static Transform2d from_matrix(const Eigen::Matrix3d& M);

  Eigen::Vector2d apply(const Eigen::Vector2d& p) const;
  /// Composition: (a * b)(p) = a(b(p)), so T_a_b * T_b_c = T_a_c (eq. 5's product).
  Transform2d operator*(const Transform2d& other) const;
  Transform2d inverse() const;
  /// The same motion in 3D: rotation about z' and translation in the plane (z' = 0).
  Eigen::Isometry3d to_isometry3d() const;

  bool is_finite() const;
};

/// Wraps an angle to (-pi, pi].
double wrap_angle_rad(double angle_rad);

}  // namespace zenea::mapping
