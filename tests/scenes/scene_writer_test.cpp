#include "scenes/scene_writer.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>

#include "scenes/mesh_builder.hpp"
#include "scenes/plaza_generator.hpp"
#include "scenes/scene_loader.hpp"
#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::scenes {
namespace {

// Every triangle in the world frame with its object and material, rounded to 0.1 mm, in the
// order the glb keeps: instance by instance, each mesh's triangles grouped by material (stable).
using Key = std::tuple<std::string, int, bool, std::string, long, bool, std::array<long, 9>>;
std::vector<Key> keyed_triangles(const Scene& scene, bool group_by_material) {
  std::vector<Key> out;
  for (const auto& instance : scene.instances) {
    const Mesh& mesh = scene.meshes[instance.mesh];
    const SceneObject& object = scene.objects[instance.object];
    std::vector<std::size_t> order(mesh.triangles.size());
    std::iota(order.begin(), order.end(), 0);
    if (group_by_material) {
      std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return mesh.material_of_triangle[a] < mesh.material_of_triangle[b];
      });
    }
    for (std::size_t t : order) {
      const Material& material = scene.materials[mesh.material_of_triangle[t]];
      std::array<long, 9> corners{};
      for (int c = 0; c < 3; ++c) {
        const Eigen::Vector3d p =
            instance.T_world_mesh * mesh.vertices_m[mesh.triangles[t][c]].cast<double>();
        for (int k = 0; k < 3; ++k) corners[3 * c + k] = std::lround(p[k] * 1e4);
      }
      out.emplace_back(encode_object_name(object), static_cast<int>(object.semantic),
                       object.drivable, material.name.substr(0, material.name.find('@')),
                       std::lround(material.reflectivity_905nm * 1e9), material.retroreflective,
                       corners);
    }
  }
  return out;
}

// Equal up to 0.2 mm (float transforms), reported by the first difference rather than in full.
void expect_same(const std::vector<Key>& actual, const std::vector<Key>& expected) {
  ASSERT_EQ(actual.size(), expected.size());
  const auto close = [](const Key& a, const Key& e) {
    for (int c = 0; c < 9; ++c) {
      if (std::abs(std::get<6>(a)[c] - std::get<6>(e)[c]) > 2) return false;
    }
    return std::get<0>(a) == std::get<0>(e) && std::get<1>(a) == std::get<1>(e) &&
           std::get<2>(a) == std::get<2>(e) && std::get<3>(a) == std::get<3>(e) &&
           std::get<4>(a) == std::get<4>(e) && std::get<5>(a) == std::get<5>(e);
  };
  const auto [a, e] = std::mismatch(actual.begin(), actual.end(), expected.begin(), close);
  if (a == actual.end()) return;
  const auto describe = [](const Key& k) {
    std::string text = std::get<0>(k) + " " + std::get<3>(k);
    for (long c : std::get<6>(k)) text += " " + std::to_string(c);
    return text;
  };
  ADD_FAILURE() << "triangle " << (a - actual.begin()) << ": " << describe(*a) << " vs "
                << describe(*e);
}

TEST(SceneWriter, CustomMaterialsAndNamesRoundTripInGlb) {
  SceneBuilder builder;
  MeshBuilder mesh("thing");
  const auto asphalt = builder.material("asphalt");
  mesh.box({0, 0, 0}, {1, 2, 3}, asphalt);
  mesh.triangle({0, 0, 5}, {1, 0, 5}, {0, 1, 5}, 1);  // the custom material below
  builder.place(builder.add_mesh(mesh.take()), {"my car", SemanticClass::kVehicle, false},
                pose_xy_yaw(10, 20, 0.5, 0.7));
  Scene scene = builder.take();
  scene.materials.push_back({"panel", 0.4321, true});
  scene.objects.push_back({"road", SemanticClass::kGround, true});
  scene.instances.push_back({0, 1, pose_xy_yaw(-3, 0, 0, 0)});

  const auto path = test::scratch_dir() / "custom.glb";
  write_scene(scene, path);
  const Scene back = load_scene(path);
  expect_same(keyed_triangles(back, false), keyed_triangles(scene, true));
  EXPECT_EQ(back.meshes.size(), 1u) << "both instances share the mesh";
  ASSERT_EQ(back.objects.size(), 2u);
  EXPECT_EQ(back.objects[0].name, "vehicle.my car");
  EXPECT_TRUE(back.objects[1].drivable);
  EXPECT_TRUE(back.warnings.empty()) << back.warnings.front();
  // Rotation and translation come back within float precision.
  EXPECT_TRUE(back.instances[0].T_world_mesh.isApprox(scene.instances[0].T_world_mesh, 1e-6));
}

class SceneWriterFormat : public testing::TestWithParam<const char*> {};

TEST_P(SceneWriterFormat, PlazaRoundTripsGeometryMaterialsAndObjects) {
  const Scene scene = generate_plaza({});
  const auto dir = test::scratch_dir();
  const auto path = dir / (std::string("plaza") + GetParam());
  write_scene(scene, path);
  const Scene back = load_scene(path);
  EXPECT_EQ(back.instances.size(), scene.instances.size());
  EXPECT_EQ(back.materials.size(), scene.materials.size());
  EXPECT_TRUE(back.warnings.empty()) << back.warnings.front();
  expect_same(keyed_triangles(back, false), keyed_triangles(scene, true));
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().stem(), "plaza") << "no temporary left: " << entry.path();
  }
}

INSTANTIATE_TEST_SUITE_P(AssimpFormats, SceneWriterFormat,
                         testing::Values(".glb", ".gltf", ".obj", ".dae"),
                         [](const auto& format) { return std::string(format.param + 1); });

TEST(SceneWriter, RejectsOtherExtensionsAndBrokenScenes) {
  const auto dir = test::scratch_dir();
  EXPECT_THROW(write_scene(Scene{}, dir / "x.ply"), ConfigError);
  Scene broken;
  broken.meshes.push_back({"m", {{0, 0, 0}}, {{0, 1, 2}}, {0}});
  EXPECT_THROW(write_scene(broken, dir / "x.glb"), ConfigError);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.glb"));
}

}  // namespace
}  // namespace zenea::scenes
