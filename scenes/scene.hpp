#pragma once
// A scene for the ray caster and the physics: meshes in metres (world frame z up), instances of
// them, materials with their 905 nm reflectivity, and objects with a semantic class.

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace zenea::scenes {

/// Near-infrared (905 nm) surface response; values and sources in docs/materials.md.
struct Material {
  std::string name;
  double reflectivity_905nm = 0.3;  // diffuse albedo at 905 nm, 0..1
  bool retroreflective = false;     // road signs, licence plates
};

enum class SemanticClass : std::uint8_t {
  kGround = 0,  // road, pavement, grass: what the mapper's plane should find
  kBuilding,
  kVegetation,
  kVehicle,
  kPedestrian,
  kStreetFurniture,
  kOther,
};

struct SceneObject {
  std::string name;
  SemanticClass semantic = SemanticClass::kOther;
  bool drivable = false;  // part of the surface the car may drive on
};

/// Triangles in the mesh's own frame; one material per triangle.
struct Mesh {
  std::string name;
  std::vector<Eigen::Vector3f> vertices_m;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<std::uint32_t> material_of_triangle;  // index into Scene::materials
};

/// A placed copy of a mesh (repeated trees, benches, cars share one mesh).
struct Instance {
  std::uint32_t mesh = 0;
  std::uint32_t object = 0;  // index into Scene::objects
  Eigen::Isometry3d T_world_mesh = Eigen::Isometry3d::Identity();
};

struct Scene {
  std::vector<Material> materials;
  std::vector<SceneObject> objects;
  std::vector<Mesh> meshes;
  std::vector<Instance> instances;
  std::vector<std::string> warnings;  // e.g. materials that fell back to the default
  /// Why each material has its value (the table by which word, a scenario rule, a texture), for
  /// `zenea scene info`: parallel to `materials` when the loader filled it, else empty.
  std::vector<std::string> material_origins;
};

}  // namespace zenea::scenes

namespace zenea::scenes {
std::string_view to_string(SemanticClass semantic);
/// Inverse of to_string; throws ConfigError naming the unknown class.
SemanticClass semantic_class_from_string(std::string_view name);
}  // namespace zenea::scenes

// Queries on a scene's world-frame geometry (scenes/scene_geometry.cpp).
namespace zenea::scenes {
using WorldTriangle = std::array<Eigen::Vector3d, 3>;
/// Every triangle of every instance in the world frame, in instance order.
std::vector<WorldTriangle> world_triangles(const Scene& scene);
/// The triangles of the drivable objects (SceneObject::drivable) in the world frame: the static
/// ground the physics drives on.
std::vector<WorldTriangle> drivable_triangles(const Scene& scene);
/// The axis-aligned world-frame bounds of all instances.
Eigen::AlignedBox3d world_bounds(const Scene& scene);
}  // namespace zenea::scenes
