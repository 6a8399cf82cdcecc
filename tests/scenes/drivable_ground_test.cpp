#include "scenes/drivable_ground.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "scenes/mesh_builder.hpp"
#include "scenes/scene_rules.hpp"
#include "scenes/surface_index.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::scenes {
namespace {

/// One object "<name>" of `semantic` holding `build`'s triangles, material `material`.
void add_object(Scene& scene, const std::string& name, SemanticClass semantic,
                const std::string& material, const std::function<void(MeshBuilder&)>& build) {
  scene.materials.push_back({material, 0.3, false});
  const auto m = static_cast<std::uint32_t>(scene.materials.size() - 1);
  MeshBuilder builder(name);
  build(builder);
  Mesh mesh = builder.take();
  mesh.material_of_triangle.assign(mesh.triangles.size(), m);
  scene.meshes.push_back(std::move(mesh));
  scene.objects.push_back({name, semantic, false});
  scene.instances.push_back({static_cast<std::uint32_t>(scene.meshes.size() - 1),
                             static_cast<std::uint32_t>(scene.objects.size() - 1),
                             Eigen::Isometry3d::Identity()});
}

/// An upward quad over [x0, x1] x [y0, y1] rising linearly from z0 (at x0) to z1 (at x1).
void ramp(MeshBuilder& b, double x0, double x1, double y0, double y1, double z0, double z1) {
  b.quad({x0, y0, z0}, {x1, y0, z1}, {x1, y1, z1}, {x0, y1, z0}, 0);
}

/// A street 10 m wide along x at z = 0, kerbs 0.15 m high to sidewalks on both sides, a wall
/// (a building), and a roof 6 m up: nothing named, one object each.
Scene street_with_kerbs() {
  Scene scene;
  add_object(scene, "Road", SemanticClass::kOther, "Asphalt",
             [](MeshBuilder& b) { ramp(b, -50, 50, -5, 5, 0, 0); });
  add_object(scene, "Walks", SemanticClass::kOther, "Concrete", [](MeshBuilder& b) {
    ramp(b, -50, 50, 5, 8, 0.15, 0.15);
    ramp(b, -50, 50, -8, -5, 0.15, 0.15);
    b.quad({-50, 5, 0}, {50, 5, 0}, {50, 5, 0.15}, {-50, 5, 0.15}, 0);  // kerb faces
  });
  add_object(scene, "House", SemanticClass::kOther, "Plaster", [](MeshBuilder& b) {
    b.box(Eigen::Vector3d(-10, 8, 0), Eigen::Vector3d(10, 18, 6), 0);
  });
  return scene;
}

TEST(DrivableGround, FromGeometryTheStreetWithoutItsKerbedSidewalksOrRoofs) {
  const Scene scene = street_with_kerbs();
  const auto ground = find_drivable_ground(scene, {}, Eigen::Vector2d(0, 0));
  EXPECT_EQ(ground.rule, DrivableGround::Rule::kGeometry);
  EXPECT_NEAR(ground.area_m2, 100 * 10, 1e-6);  // the road only: the 0.15 m kerbs stop the car
  // Regions: the road, the two sidewalks, the roof (the box's top), largest first.
  ASSERT_EQ(ground.region_areas_m2.size(), 4u);
  EXPECT_NEAR(ground.region_areas_m2.front(), 1000, 1e-6);
  // A car that mounts 0.2 m steps reaches the sidewalks too, not the roof.
  DrivableGroundConfig climber;
  climber.max_step_m = 0.2;
  EXPECT_NEAR(find_drivable_ground(scene, climber, Eigen::Vector2d(0, 0)).area_m2, 1600, 1e-6);
  // Started on the roof, the car has the roof only.
  EXPECT_NEAR(find_drivable_ground(scene, {}, Eigen::Vector2d(0, 12)).area_m2, 200, 1e-6);
}

TEST(DrivableGround, AnOverpassIsReachedByItsRampAndStaysApartFromTheRoadBelow) {
  Scene scene;
  // A road along x at z = 0; a bridge deck along y at z = 6 over it, reached by a ramp from
  // the south (y -60..-20, rising 15 %) off an approach road; the deck's underside faces down.
  add_object(scene, "Ground", SemanticClass::kOther, "Asphalt", [](MeshBuilder& b) {
    ramp(b, -100, 100, -5, 5, 0, 0);
    ramp(b, -5, 5, -100, -60, 0, 0);  // the approach
  });
  add_object(scene, "Bridge", SemanticClass::kOther, "Concrete", [](MeshBuilder& b) {
    b.quad({-5, -60, 0}, {5, -60, 0}, {5, -20, 6}, {-5, -20, 6}, 0);  // the ramp, along y
    b.quad({-5, -20, 6}, {5, -20, 6}, {5, 20, 6}, {-5, 20, 6}, 0);
    b.quad({-5, -20, 5}, {-5, 20, 5}, {5, 20, 5}, {5, -20, 5}, 0);  // underside, facing down
  });
  const auto levels_at = [&](const Eigen::Vector2d& start, const Eigen::Vector2d& p,
                             const DrivableGroundConfig& config = {}) {
    std::vector<double> z;
    for (const auto& level :
         SurfaceIndex(find_drivable_ground(scene, config, start).triangles).at(p))
      z.push_back(level.z_m);
    return z;
  };
  const Eigen::Vector2d road(-90, 1), approach(1, -80), crossing(2, 1);  // off the diagonals
  // The deck over the road does not join it (6 m apart): from the road only the road below,
  // from the approach only the deck above.
  EXPECT_EQ(levels_at(road, crossing), std::vector<double>{0.0});
  EXPECT_EQ(levels_at(approach, crossing), std::vector<double>{6.0});
  // A link from the road to the approach: one network, both levels over the crossing.
  add_object(scene, "Link", SemanticClass::kOther, "Asphalt", [](MeshBuilder& b) {
    b.quad({-5, -60, 0}, {5, -60, 0}, {5, -5, 0}, {-5, -5, 0}, 0);
  });
  EXPECT_EQ(levels_at(road, crossing), (std::vector<double>{6.0, 0.0}));
  const auto on_ramp =
      SurfaceIndex(find_drivable_ground(scene, {}, road).triangles).at(Eigen::Vector2d(2, -40));
  ASSERT_EQ(on_ramp.size(), 2u);
  EXPECT_NEAR(on_ramp.front().normal.z(), 1 / std::hypot(1, 0.15), 1e-9);
  // A ramp steeper than the slope limit is a wall: the deck is out of reach.
  DrivableGroundConfig flat_only;
  flat_only.max_slope_deg = 5;
  EXPECT_EQ(levels_at(road, crossing, flat_only), std::vector<double>{0.0});
}

TEST(DrivableGround, SelectorsAndMarkedObjectsComeBeforeTheGeometry) {
  Scene scene = street_with_kerbs();
  DrivableGroundConfig by_material;
  by_material.selectors = {"concrete*"};  // case-insensitive glob on material names
  auto ground = find_drivable_ground(scene, by_material, Eigen::Vector2d(0, 0));
  EXPECT_EQ(ground.rule, DrivableGround::Rule::kSelectors);
  EXPECT_NEAR(ground.area_m2, 600 + 15, 1e-6);  // both walks and the kerb face, as named
  DrivableGroundConfig by_object;
  by_object.selectors = {"ro?d"};
  EXPECT_NEAR(find_drivable_ground(scene, by_object).area_m2, 1000, 1e-6);
  scene.objects[2].drivable = true;  // the naming convention: "...drivable"
  ground = find_drivable_ground(scene, {});
  EXPECT_EQ(ground.rule, DrivableGround::Rule::kMarked);
  EXPECT_NEAR(ground.area_m2, 2 * (20 * 10 + 20 * 6 + 10 * 6), 1e-6);  // the whole house box
}

TEST(DrivableGround, BuildingsAndVegetationAreNeverGroundByGeometry) {
  Scene scene = street_with_kerbs();
  apply_class_rules(scene, {{"Road", SemanticClass::kBuilding}});
  const auto ground = find_drivable_ground(scene, {}, Eigen::Vector2d(0, 0));
  EXPECT_TRUE(ground.triangles.empty());
  EXPECT_GT(ground.candidate_triangles, 0u);  // the walks and the roof remain candidates
}

TEST(DrivableGround, RejectsBadLimitsNamingTheField) {
  DrivableGroundConfig config;
  config.max_step_m = -1;
  try {
    config.validate();
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.drivable_max_step_m"), std::string::npos);
  }
}

TEST(SurfaceIndex, FindsEveryLevelOverAPointHighestFirst) {
  const SurfaceIndex index({{Eigen::Vector3d(0, 0, 0), {10, 0, 0}, {0, 10, 0}},
                            {Eigen::Vector3d(0, 0, 5), {10, 0, 5}, {0, 10, 7}},
                            {Eigen::Vector3d(0, 0, 0), {0, 10, 0}, {0, 0, 3}}});  // a wall
  const auto levels = index.at(Eigen::Vector2d(2, 2));
  ASSERT_EQ(levels.size(), 2u);
  EXPECT_NEAR(levels[0].z_m, 5.4, 1e-9);
  EXPECT_NEAR(levels[1].z_m, 0.0, 1e-9);
  EXPECT_GT(levels[0].normal.z(), 0.9);
  EXPECT_TRUE(index.at(Eigen::Vector2d(8, 8)).empty());
  EXPECT_EQ(index.at(Eigen::Vector2d(5, 5)).size(), 2u);  // on the hypotenuse: edges included
}

TEST(SceneRules, GlobsMatchWholeNamesIgnoringCase) {
  EXPECT_TRUE(glob_match("Road*", "road_01"));
  EXPECT_TRUE(glob_match("*grass*", "GrassMaterial"));
  EXPECT_TRUE(glob_match("tree.??", "Tree.12"));
  EXPECT_FALSE(glob_match("tree.??", "tree.123"));
  EXPECT_FALSE(glob_match("Road", "Road2"));
  EXPECT_TRUE(glob_match("*", ""));
  EXPECT_TRUE(glob_match("a*b*c", "aXbYc"));
  EXPECT_FALSE(glob_match("a*b*c", "aXbY"));
}

TEST(SceneRules, ClassesByMaterialSplitAnObjectByItsMaterials) {
  // One object, as a single-group OBJ: the road and a tree crown by their materials.
  Scene scene;
  scene.materials = {{"Asphalt", 0.1, false}, {"LeavesGreen", 0.45, false}};
  MeshBuilder builder("everything");
  ramp(builder, 0, 10, 0, 10, 0, 0);
  builder.box(Eigen::Vector3d(2, 2, 3), Eigen::Vector3d(4, 4, 5), 0);
  Mesh mesh = builder.take();
  mesh.material_of_triangle.assign(mesh.triangles.size(), 1);
  mesh.material_of_triangle[0] = mesh.material_of_triangle[1] = 0;
  scene.meshes.push_back(mesh);
  scene.objects.push_back({"everything", SemanticClass::kOther, false});
  for (double x : {0.0, 20.0})
    scene.instances.push_back({0, 0, Eigen::Isometry3d(Eigen::Translation3d(x, 0, 0))});
  const auto matches = apply_class_rules(
      scene, {{"leaves*", SemanticClass::kVegetation}, {"asphalt", SemanticClass::kGround}});
  ASSERT_EQ(matches.size(), 2u);
  EXPECT_EQ(matches[0].triangles, 2u * 12u);  // the crown's box, in both placements
  ASSERT_EQ(scene.objects.size(), 2u * 1u + 1u);
  EXPECT_EQ(scene.objects[1].name, "everything/LeavesGreen");
  EXPECT_EQ(scene.objects[1].semantic, SemanticClass::kVegetation);
  EXPECT_EQ(scene.objects[0].semantic, SemanticClass::kGround);  // the rest: the road alone
  EXPECT_EQ(scene.meshes[0].triangles.size(), 2u);
  EXPECT_EQ(world_triangles(scene).size(), 2u * 14u);  // nothing lost, nothing doubled
}

}  // namespace
}  // namespace zenea::scenes
