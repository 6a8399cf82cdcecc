#pragma once
// Analytic test scenes built in code: planes, a box room, a fine sphere, and helpers to run the
// simulator into memory and to measure distances to the true surfaces.

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "scenes/scene.hpp"
#include "sensor_model/calibration.hpp"
#include "sim/lidar_simulator.hpp"

namespace zenea::test {

/// The shipped HDL-64E calibration, which the simulator tests cast with.
inline const sensor::Calibration& calibration() { return sensor::default_hdl64e_calibration(); }

inline scenes::Scene empty_scene() {
  scenes::Scene scene;
  scene.materials.push_back({"test", 0.5, false});
  return scene;
}

/// A square of side `size_m` through `point` with unit `normal`, one object, material `material`.
inline void add_plane(scenes::Scene& scene, const Eigen::Vector3d& point,
                      const Eigen::Vector3d& normal, double size_m, std::uint32_t material,
                      scenes::SemanticClass semantic = scenes::SemanticClass::kBuilding) {
  const Eigen::Vector3d n = normal.normalized();
  const Eigen::Vector3d u = n.unitOrthogonal();
  const Eigen::Vector3d v = n.cross(u);
  scenes::Mesh mesh;
  mesh.name = "plane";
  const double h = 0.5 * size_m;
  for (const auto& [a, b] : {std::pair{-h, -h}, {h, -h}, {h, h}, {-h, h}})
    mesh.vertices_m.push_back((point + a * u + b * v).cast<float>());
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  mesh.material_of_triangle = {material, material};
  scene.meshes.push_back(mesh);
  scene.objects.push_back({"plane", semantic, semantic == scenes::SemanticClass::kGround});
  scenes::Instance instance;
  instance.mesh = static_cast<std::uint32_t>(scene.meshes.size() - 1);
  instance.object = static_cast<std::uint32_t>(scene.objects.size() - 1);
  scene.instances.push_back(instance);
}

/// The inside of an axis-aligned box [lo, hi] as 6 planes (each face its own object).
inline scenes::Scene box_room(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  scenes::Scene scene = empty_scene();
  const Eigen::Vector3d c = 0.5 * (lo + hi);
  const double size = 2.0 * (hi - lo).maxCoeff();
  for (int axis = 0; axis < 3; ++axis)
    for (double side : {-1.0, 1.0}) {
      Eigen::Vector3d p = c;
      p[axis] = side < 0 ? lo[axis] : hi[axis];
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n[axis] = -side;  // facing inwards
      add_plane(scene, p, n, size, 0,
                axis == 2 && side < 0 ? scenes::SemanticClass::kGround
                                      : scenes::SemanticClass::kBuilding);
    }
  return scene;
}

/// A flat drivable square of side `size_m` centred on the origin, at height `z_m`.
inline scenes::Scene flat_ground(double size_m, double z_m = 0.0) {
  scenes::Scene scene;
  scenes::Mesh mesh;
  const auto h = static_cast<float>(size_m / 2);
  const auto z = static_cast<float>(z_m);
  mesh.vertices_m = {{-h, -h, z}, {h, -h, z}, {h, h, z}, {-h, h, z}};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  mesh.material_of_triangle = {0, 0};
  scene.materials.push_back({"asphalt", 0.2, false});
  scene.objects.push_back({"ground.road.drivable", scenes::SemanticClass::kGround, true});
  scene.meshes.push_back(mesh);
  scene.instances.push_back({0, 0, Eigen::Isometry3d::Identity()});
  return scene;
}

/// Distance from p to the surface of the box [lo, hi] (p inside).
inline double distance_to_box(const Eigen::Vector3d& p, const Eigen::Vector3d& lo,
                              const Eigen::Vector3d& hi) {
  return std::min((p - lo).minCoeff(), (hi - p).minCoeff());
}

/// An icosphere subdivided `levels` times (20 * 4^levels triangles), vertices on the sphere.
inline scenes::Mesh icosphere(double radius_m, int levels) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int level = 0; level < levels; ++level) {
    std::vector<Eigen::Vector3i> next;
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return midpoint[key] = static_cast<int>(v.size() - 1);
    };
    for (const auto& tri : f) {
      const int ab = mid(tri[0], tri[1]), bc = mid(tri[1], tri[2]), ca = mid(tri[2], tri[0]);
      next.push_back({tri[0], ab, ca});
      next.push_back({tri[1], bc, ab});
      next.push_back({tri[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    f = next;
  }
  scenes::Mesh mesh;
  mesh.name = "sphere";
  for (const auto& p : v) mesh.vertices_m.push_back((radius_m * p).cast<float>());
  mesh.triangles = f;
  mesh.material_of_triangle.assign(f.size(), 0);
  return mesh;
}

/// Static sensor at T_world_sensor over [0, duration].
inline sensor::Trajectory static_trajectory(const Eigen::Isometry3d& T_world_sensor,
                                            double duration_s = 10.0) {
  sensor::Trajectory trajectory;
  trajectory.append({0.0, T_world_sensor});
  trajectory.append({duration_s, T_world_sensor});
  return trajectory;
}

inline std::vector<sim::SimulatedPacket> simulate(const sim::LidarSimulator& simulator,
                                                  const sensor::Trajectory& trajectory,
                                                  double duration_s,
                                                  sim::SimulationReport* report = nullptr) {
  std::vector<sim::SimulatedPacket> packets;
  const auto r = simulator.run(trajectory, 0.0, duration_s,
                               [&](const sim::SimulatedPacket& p) { packets.push_back(p); });
  if (report) *report = r;
  return packets;
}

inline sim::SimulatorConfig exact_config() {
  sim::SimulatorConfig config;
  config.noise_enabled = false;
  config.threads = 2;
  return config;
}

}  // namespace zenea::test
