#include "sim/mount.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "sensor_model/errors.hpp"

namespace zenea::sim {
namespace {
constexpr double kRadPerDeg = std::numbers::pi / 180.0;
}  // namespace

void MountConfig::validate() const {
  require_config(std::isfinite(x_m) && std::abs(x_m) <= 10, "mount.x_m", "in [-10, 10] m");
  require_config(std::isfinite(y_m) && std::abs(y_m) <= 5, "mount.y_m", "in [-5, 5] m");
  require_config(height_m >= 0.2 && height_m <= 10, "mount.height_m", "in [0.2, 10] m");
  require_config(tilt_deg >= 0 && tilt_deg <= 60, "mount.tilt_deg", "in [0, 60] deg");
  require_config(std::isfinite(tilt_azimuth_deg) && std::abs(tilt_azimuth_deg) <= 360,
                 "mount.tilt_azimuth_deg", "in [-360, 360] deg");
  require_config(std::isfinite(yaw_deg) && std::abs(yaw_deg) <= 360, "mount.yaw_deg",
                 "in [-360, 360] deg");
}

Eigen::Isometry3d mount_transform(const MountConfig& mount) {
  mount.validate();
  const double tilt = mount.tilt_deg * kRadPerDeg;
  const double azimuth_ccw = -mount.tilt_azimuth_deg * kRadPerDeg;
  const Eigen::Vector3d up_in_sensor(std::sin(tilt) * std::cos(azimuth_ccw),
                                     std::sin(tilt) * std::sin(azimuth_ccw), std::cos(tilt));
  const Eigen::Matrix3d R_sensor_vehicle =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), up_in_sensor).toRotationMatrix();
  // The yaw turns about the vehicle's up axis, which leaves up_in_sensor unchanged.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(mount.yaw_deg * kRadPerDeg, Eigen::Vector3d::UnitZ()) *
               R_sensor_vehicle.transpose();
  T.translation() = Eigen::Vector3d(mount.x_m, mount.y_m, mount.height_m);
  return T;
}

scenes::Scene vehicle_body_scene(const VehicleConfig& vehicle) {
  vehicle.validate();
  const Eigen::Vector3d size = vehicle.chassis_size_m;
  // The chassis is centred on the centre of mass, half a wheelbase ahead of the rear axle.
  const Eigen::Vector3d lo(vehicle.wheelbase_m / 2 - size.x() / 2, -size.y() / 2,
                           vehicle.ground_clearance_m);
  const Eigen::Vector3d hi = lo + size;
  scenes::Mesh mesh;
  mesh.name = "vehicle.body";
  for (int i = 0; i < 8; ++i)
    mesh.vertices_m.emplace_back(static_cast<float>((i & 1) ? hi.x() : lo.x()),
                                 static_cast<float>((i & 2) ? hi.y() : lo.y()),
                                 static_cast<float>((i & 4) ? hi.z() : lo.z()));
  // Two triangles per face, wound outwards.
  mesh.triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                    {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  mesh.material_of_triangle.assign(mesh.triangles.size(), 0);
  scenes::Scene scene;
  scene.materials.push_back({"car_paint", 0.5, false});
  scene.objects.push_back({"vehicle.own", scenes::SemanticClass::kVehicle, false});
  scene.meshes.push_back(std::move(mesh));
  scene.instances.push_back({0, 0, Eigen::Isometry3d::Identity()});
  return scene;
}

std::optional<SensorPlane> plane_under_sensor(const EmbreeScene& scene,
                                              const Eigen::Isometry3d& T_world_sensor) {
  const Eigen::Vector3d origin = T_world_sensor.translation();
  const SurfaceHit hit =
      scene.intersect(origin.cast<float>(), Eigen::Vector3f(0.0f, 0.0f, -1.0f), 0.0f, 100.0f);
  if (!hit.hit()) return std::nullopt;
  Eigen::Vector3d normal_world = hit.normal.cast<double>().normalized();
  if (normal_world.z() < 0) normal_world = -normal_world;
  const Eigen::Vector3d point =
      origin - static_cast<double>(hit.distance_m) * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d normal_sensor = T_world_sensor.linear().transpose() * normal_world;
  SensorPlane plane;
  plane.height_m = normal_world.dot(origin - point);
  plane.normal_angle_deg = std::acos(std::clamp(normal_sensor.z(), -1.0, 1.0)) / kRadPerDeg;
  double azimuth = std::atan2(-normal_sensor.y(), normal_sensor.x()) / kRadPerDeg;
  if (azimuth < 0) azimuth += 360.0;
  plane.normal_azimuth_deg = azimuth;
  plane.object = hit.object;
  return plane;
}

}  // namespace zenea::sim
