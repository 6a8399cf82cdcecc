// Motion compensation (mapping/refinement.hpp deskew): a sensor that moves at a constant planar
// velocity during the revolution measures every point from where it was at that point's stamp;
// deskew must put each point where the sensor at the reference stamp would have measured it.

#include <gtest/gtest.h>

#include "mapping/refinement.hpp"

namespace zenea::mapping {
namespace {

TEST(Deskew, PointsOfAMovingSensorLandWhereTheReferencePoseSeesThem) {
  // Plane frame: the sensor 1.73 m above the ground, tilted 3 deg, moving 5 m/s forward while
  // turning 20 deg/s: T_plane_sensor(t) = M(t) * T_plane_sensor(0), M(t) = velocity * t.
  Eigen::Isometry3d T_plane_sensor = Eigen::Isometry3d::Identity();
  T_plane_sensor.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T_plane_sensor.translation() = Eigen::Vector3d(0.0, 0.0, 1.73);
  const Transform2d velocity{5.0, 0.3, 20.0 * M_PI / 180.0};
  const double start_s = 100.0;

  sensor::Revolution revolution;
  std::vector<Eigen::Vector3d> expected;  // in the sensor frame at start_s
  for (int k = 0; k < 360; ++k) {
    const double t = 0.1 * k / 360.0;
    const double azimuth = 2.0 * M_PI * k / 360.0;
    const Eigen::Vector3d world(12.0 * std::cos(azimuth), 12.0 * std::sin(azimuth), 0.5);
    const Transform2d M{velocity.x_m * t, velocity.y_m * t, velocity.yaw_rad * t};
    const Eigen::Isometry3d T_plane_sensor_t = M.to_isometry3d() * T_plane_sensor;
    const Eigen::Vector3d measured = T_plane_sensor_t.inverse() * world;
    sensor::Point point;
    point.x_m = float(measured.x());
    point.y_m = float(measured.y());
    point.z_m = float(measured.z());
    point.stamp_s = start_s + t;
    revolution.points.push_back(point);
    expected.push_back(T_plane_sensor.inverse() * world);
  }
  deskew(revolution, T_plane_sensor, velocity, start_s);
  double worst_m = 0.0;
  for (std::size_t k = 0; k < expected.size(); ++k) {
    const auto& p = revolution.points[k];
    worst_m = std::max(worst_m, (Eigen::Vector3d(p.x_m, p.y_m, p.z_m) - expected[k]).norm());
  }
  EXPECT_LT(worst_m, 1e-5);  // float coordinates
}

}  // namespace
}  // namespace zenea::mapping
