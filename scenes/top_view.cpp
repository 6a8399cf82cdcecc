#include "scenes/top_view.hpp"

#include <cmath>
#include <limits>

#include "sensor_model/errors.hpp"

namespace zenea::scenes {

TopView top_view(const Scene& scene, double resolution_m) {
  if (!(resolution_m >= 0.01 && resolution_m <= 10)) {
    throw ConfigError("top_view resolution_m = " + std::to_string(resolution_m) +
                      " is outside [0.01, 10]");
  }
  const Eigen::AlignedBox3d bounds = world_bounds(scene);
  TopView view;
  view.resolution_m = resolution_m;
  if (bounds.isEmpty()) return view;
  const Eigen::Vector2d size = bounds.sizes().head<2>();
  view.width = std::max(1, static_cast<int>(std::ceil(size.x() / resolution_m)));
  view.height = std::max(1, static_cast<int>(std::ceil(size.y() / resolution_m)));
  if (static_cast<double>(view.width) * view.height > 5e7) {
    throw ConfigError("top_view resolution_m = " + std::to_string(resolution_m) +
                      " gives more than 50 million cells for this scene");
  }
  view.extent_m.min() = bounds.min().head<2>();
  view.extent_m.max() =
      view.extent_m.min() + resolution_m * Eigen::Vector2d(view.width, view.height);
  const std::size_t cells = static_cast<std::size_t>(view.width) * view.height;
  view.height_m.assign(cells, std::numeric_limits<float>::quiet_NaN());
  view.semantic.assign(cells, TopView::kNone);
  view.reflectivity_905nm.assign(cells, 0.0f);

  const Eigen::Vector2d origin = view.extent_m.min();
  for (const auto& instance : scene.instances) {
    const Mesh& mesh = scene.meshes[instance.mesh];
    const auto semantic = static_cast<std::uint8_t>(scene.objects[instance.object].semantic);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      Eigen::Vector3d p[3];
      for (int c = 0; c < 3; ++c) {
        p[c] = instance.T_world_mesh * mesh.vertices_m[mesh.triangles[t][c]].cast<double>();
      }
      const Eigen::Vector2d a = p[0].head<2>(), b = p[1].head<2>(), c = p[2].head<2>();
      const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
      if (std::abs(area) < 1e-12) continue;  // seen edge-on
      const auto reflectivity =
          static_cast<float>(scene.materials[mesh.material_of_triangle[t]].reflectivity_905nm);
      const Eigen::Vector2d lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
      const int i0 =
          std::max(0, static_cast<int>(std::ceil((lo.x() - origin.x()) / resolution_m - 0.5)));
      const int i1 = std::min(
          view.width - 1, static_cast<int>(std::floor((hi.x() - origin.x()) / resolution_m - 0.5)));
      const int j0 =
          std::max(0, static_cast<int>(std::ceil((lo.y() - origin.y()) / resolution_m - 0.5)));
      const int j1 =
          std::min(view.height - 1,
                   static_cast<int>(std::floor((hi.y() - origin.y()) / resolution_m - 0.5)));
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i) {
          const Eigen::Vector2d q = origin + resolution_m * Eigen::Vector2d(i + 0.5, j + 0.5);
          // Barycentric coordinates of the cell centre.
          const double wb = ((q - a).x() * (c - a).y() - (q - a).y() * (c - a).x()) / area;
          const double wc = ((b - a).x() * (q - a).y() - (b - a).y() * (q - a).x()) / area;
          const double wa = 1.0 - wb - wc;
          if (wa < 0 || wb < 0 || wc < 0) continue;
          const auto z = static_cast<float>(wa * p[0].z() + wb * p[1].z() + wc * p[2].z());
          const int row = view.height - 1 - j;
          const std::size_t cell = view.index(i, row);
          if (!(z <= view.height_m[cell])) {  // also true where the cell is still NaN
            view.height_m[cell] = z;
            view.semantic[cell] = semantic;
            view.reflectivity_905nm[cell] = reflectivity;
          }
        }
      }
    }
  }
  return view;
}

}  // namespace zenea::scenes
