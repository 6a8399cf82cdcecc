#include "scenes/scene.hpp"

namespace zenea::scenes {

namespace {
template <typename Keep>
std::vector<WorldTriangle> collect(const Scene& scene, Keep keep) {
  std::vector<WorldTriangle> out;
  for (const auto& instance : scene.instances) {
    if (!keep(scene.objects.at(instance.object))) continue;
    const Mesh& mesh = scene.meshes.at(instance.mesh);
    for (const auto& t : mesh.triangles) {
      out.push_back({instance.T_world_mesh * mesh.vertices_m[t[0]].cast<double>(),
                     instance.T_world_mesh * mesh.vertices_m[t[1]].cast<double>(),
                     instance.T_world_mesh * mesh.vertices_m[t[2]].cast<double>()});
    }
  }
  return out;
}
}  // namespace

std::vector<WorldTriangle> world_triangles(const Scene& scene) {
  return collect(scene, [](const SceneObject&) { return true; });
}

std::vector<WorldTriangle> drivable_triangles(const Scene& scene) {
  return collect(scene, [](const SceneObject& object) { return object.drivable; });
}

Eigen::AlignedBox3d world_bounds(const Scene& scene) {
  Eigen::AlignedBox3d box;
  for (const auto& instance : scene.instances) {
    for (const auto& v : scene.meshes.at(instance.mesh).vertices_m) {
      box.extend(instance.T_world_mesh * v.cast<double>());
    }
  }
  return box;
}

}  // namespace zenea::scenes
