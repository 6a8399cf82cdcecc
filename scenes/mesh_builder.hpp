#pragma once
// Building scenes in code: meshes from primitives (boxes, frusta, ellipsoids) with shared
// vertices, and a Scene assembled from materials of the 905 nm table, meshes and placed objects.
// Used by the generators and by tests that need analytic scenes.

#include <functional>
#include <map>
#include <string_view>

#include "scenes/scene.hpp"

namespace zenea::scenes {

/// Faces are wound counter-clockwise seen from outside (normals point out).
class MeshBuilder {
 public:
  explicit MeshBuilder(std::string name);

  void triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                std::uint32_t material);
  /// a, b, c, d counter-clockwise seen from the front.
  void quad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
            const Eigen::Vector3d& d, std::uint32_t material);
  void box(const Eigen::Vector3d& min_m, const Eigen::Vector3d& max_m, std::uint32_t material);
  /// A box of half extents `half_m` centred at the origin of `T`, placed by `T`.
  void oriented_box(const Eigen::Isometry3d& T, const Eigen::Vector3d& half_m,
                    std::uint32_t material);
  /// A capped frustum of `sides` facets from p0 (radius r0) to p1 (radius r1; 0 makes a cone).
  void frustum(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r0, double r1,
               int sides, std::uint32_t material);
  /// An ellipsoid from an octahedron subdivided `subdivisions` times (8 * 4^n triangles);
  /// `radial_scale(unit direction)` may roughen it (e.g. a tree canopy).
  void ellipsoid(const Eigen::Vector3d& centre, const Eigen::Vector3d& radii, int subdivisions,
                 std::uint32_t material,
                 const std::function<double(const Eigen::Vector3d&)>& radial_scale = {});

  std::size_t triangle_count() const { return mesh_.triangles.size(); }
  Mesh take() { return std::move(mesh_); }

 private:
  int vertex(const Eigen::Vector3d& p);
  Mesh mesh_;
  std::map<std::array<float, 3>, int> index_of_;
};

class SceneBuilder {
 public:
  /// The index of a material of the 905 nm table, added on first use.
  std::uint32_t material(std::string_view table_name);
  std::uint32_t add_mesh(Mesh mesh);
  /// Places `mesh` as a new object (one object per instance).
  void place(std::uint32_t mesh, SceneObject object, const Eigen::Isometry3d& T_world_mesh);
  const Scene& scene() const { return scene_; }
  Scene take() { return std::move(scene_); }

 private:
  Scene scene_;
  std::map<std::string, std::uint32_t, std::less<>> materials_;
};

/// A rigid placement: translation and a rotation of yaw_rad about z.
Eigen::Isometry3d pose_xy_yaw(double x_m, double y_m, double z_m, double yaw_rad);

}  // namespace zenea::scenes
