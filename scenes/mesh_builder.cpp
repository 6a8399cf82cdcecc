#include "scenes/mesh_builder.hpp"

#include <cmath>
#include <numbers>

#include "scenes/materials.hpp"

namespace zenea::scenes {

MeshBuilder::MeshBuilder(std::string name) { mesh_.name = std::move(name); }

int MeshBuilder::vertex(const Eigen::Vector3d& p) {
  const Eigen::Vector3f pf = p.cast<float>();
  const std::array<float, 3> key{pf.x(), pf.y(), pf.z()};
  const auto [it, inserted] = index_of_.emplace(key, static_cast<int>(mesh_.vertices_m.size()));
  if (inserted) mesh_.vertices_m.push_back(pf);
  return it->second;
}

void MeshBuilder::triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                           const Eigen::Vector3d& c, std::uint32_t material) {
  const Eigen::Vector3i t(vertex(a), vertex(b), vertex(c));
  if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return;  // degenerate after rounding
  mesh_.triangles.push_back(t);
  mesh_.material_of_triangle.push_back(material);
}

void MeshBuilder::quad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                       const Eigen::Vector3d& d, std::uint32_t material) {
  triangle(a, b, c, material);
  triangle(a, c, d, material);
}

void MeshBuilder::oriented_box(const Eigen::Isometry3d& T, const Eigen::Vector3d& half_m,
                               std::uint32_t material) {
  const auto p = [&](int ix, int iy, int iz) {
    return Eigen::Vector3d(T * Eigen::Vector3d(ix ? half_m.x() : -half_m.x(),
                                               iy ? half_m.y() : -half_m.y(),
                                               iz ? half_m.z() : -half_m.z()));
  };
  quad(p(0, 0, 0), p(0, 1, 0), p(1, 1, 0), p(1, 0, 0), material);
  quad(p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1), material);
  quad(p(0, 0, 0), p(1, 0, 0), p(1, 0, 1), p(0, 0, 1), material);
  quad(p(0, 1, 0), p(0, 1, 1), p(1, 1, 1), p(1, 1, 0), material);
  quad(p(0, 0, 0), p(0, 0, 1), p(0, 1, 1), p(0, 1, 0), material);
  quad(p(1, 0, 0), p(1, 1, 0), p(1, 1, 1), p(1, 0, 1), material);
}

void MeshBuilder::box(const Eigen::Vector3d& min_m, const Eigen::Vector3d& max_m,
                      std::uint32_t material) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = 0.5 * (min_m + max_m);
  oriented_box(T, 0.5 * (max_m - min_m), material);
}

void MeshBuilder::frustum(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r0,
                          double r1, int sides, std::uint32_t material) {
  const Eigen::Vector3d w = (p1 - p0).normalized();
  const Eigen::Vector3d helper =
      std::abs(w.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d u = helper.cross(w).normalized();
  const Eigen::Vector3d v = w.cross(u);  // u x v = w: angles turn counter-clockwise about w
  const auto ring = [&](const Eigen::Vector3d& centre, double r, int k) {
    const double a = 2.0 * std::numbers::pi * k / sides;
    return Eigen::Vector3d(centre + r * (std::cos(a) * u + std::sin(a) * v));
  };
  for (int k = 0; k < sides; ++k) {
    const Eigen::Vector3d b0 = ring(p0, r0, k), b1 = ring(p0, r0, k + 1);
    if (r1 > 0) {
      const Eigen::Vector3d t0 = ring(p1, r1, k), t1 = ring(p1, r1, k + 1);
      quad(b0, b1, t1, t0, material);
      triangle(p1, t0, t1, material);
    } else {
      triangle(b0, b1, p1, material);
    }
    if (r0 > 0) triangle(p0, b1, b0, material);
  }
}

void MeshBuilder::ellipsoid(const Eigen::Vector3d& centre, const Eigen::Vector3d& radii,
                            int subdivisions, std::uint32_t material,
                            const std::function<double(const Eigen::Vector3d&)>& radial_scale) {
  using Face = std::array<Eigen::Vector3d, 3>;
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(),
                        z = Eigen::Vector3d::UnitZ();
  std::vector<Face> faces = {{x, y, z},  {y, -x, z},  {-x, -y, z},  {-y, x, z},
                             {y, x, -z}, {-x, y, -z}, {-y, -x, -z}, {x, -y, -z}};
  for (int s = 0; s < subdivisions; ++s) {
    std::vector<Face> finer;
    for (const Face& f : faces) {
      const Eigen::Vector3d ab = (f[0] + f[1]).normalized(), bc = (f[1] + f[2]).normalized(),
                            ca = (f[2] + f[0]).normalized();
      finer.push_back({f[0], ab, ca});
      finer.push_back({ab, f[1], bc});
      finer.push_back({ca, bc, f[2]});
      finer.push_back({ab, bc, ca});
    }
    faces = std::move(finer);
  }
  const auto place = [&](const Eigen::Vector3d& unit) {
    const double scale = radial_scale ? radial_scale(unit) : 1.0;
    return Eigen::Vector3d(centre + scale * unit.cwiseProduct(radii));
  };
  for (const Face& f : faces) triangle(place(f[0]), place(f[1]), place(f[2]), material);
}

std::uint32_t SceneBuilder::material(std::string_view table_name) {
  if (auto found = materials_.find(table_name); found != materials_.end()) return found->second;
  scene_.materials.push_back(table_material(table_name));
  const auto index = static_cast<std::uint32_t>(scene_.materials.size() - 1);
  materials_.emplace(std::string(table_name), index);
  return index;
}

std::uint32_t SceneBuilder::add_mesh(Mesh mesh) {
  scene_.meshes.push_back(std::move(mesh));
  return static_cast<std::uint32_t>(scene_.meshes.size() - 1);
}

void SceneBuilder::place(std::uint32_t mesh, SceneObject object,
                         const Eigen::Isometry3d& T_world_mesh) {
  scene_.objects.push_back(std::move(object));
  scene_.instances.push_back(
      {mesh, static_cast<std::uint32_t>(scene_.objects.size() - 1), T_world_mesh});
}

Eigen::Isometry3d pose_xy_yaw(double x_m, double y_m, double z_m, double yaw_rad) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x_m, y_m, z_m);
  return T;
}

}  // namespace zenea::scenes
