#include "scenes/plaza_generator.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "scenes/scene_writer.hpp"
#include "scenes/top_view.hpp"
#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::scenes {
namespace {

std::map<SemanticClass, int> objects_by_class(const Scene& scene) {
  std::map<SemanticClass, int> count;
  for (const auto& object : scene.objects) ++count[object.semantic];
  return count;
}

Eigen::AlignedBox3d bounds(const Scene& scene) {
  Eigen::AlignedBox3d box;
  for (const auto& instance : scene.instances) {
    for (const auto& v : scene.meshes[instance.mesh].vertices_m) {
      box.extend(instance.T_world_mesh * v.cast<double>());
    }
  }
  return box;
}

std::set<std::string> materials_of(const Scene& scene, const std::string& object_name) {
  std::set<std::string> names;
  for (const auto& instance : scene.instances) {
    if (scene.objects[instance.object].name != object_name) continue;
    for (auto m : scene.meshes[instance.mesh].material_of_triangle) {
      names.insert(scene.materials[m].name);
    }
  }
  return names;
}

std::string glb_bytes(const Scene& scene, const std::string& name) {
  const auto path = test::scratch_dir() / name;
  write_scene(scene, path);
  return test::read_text(path);
}

TEST(PlazaGenerator, SameSeedSameBytesOtherSeedOtherBytes) {
  PlazaConfig config;
  const std::string first = glb_bytes(generate_plaza(config), "a.glb");
  EXPECT_EQ(glb_bytes(generate_plaza(config), "b.glb"), first);
  config.seed = 2;
  EXPECT_NE(glb_bytes(generate_plaza(config), "c.glb"), first);
  // A few MB at most (measured in docs/scenes.md).
  EXPECT_LT(first.size(), 3u << 20);
}

TEST(PlazaGenerator, HasTheSquaresContentsAndSize) {
  const PlazaConfig config;
  const Scene scene = generate_plaza(config);
  auto count = objects_by_class(scene);
  EXPECT_EQ(count[SemanticClass::kVegetation], config.tree_count);
  EXPECT_EQ(count[SemanticClass::kPedestrian], config.pedestrian_count);
  EXPECT_GE(count[SemanticClass::kVehicle], 10);
  EXPECT_GE(count[SemanticClass::kBuilding], 20);  // facades and the kiosk
  EXPECT_GE(count[SemanticClass::kStreetFurniture], config.lamp_count + 10);
  EXPECT_EQ(count[SemanticClass::kGround], 4);
  int drivable = 0;
  for (const auto& object : scene.objects) {
    if (object.drivable) {
      ++drivable;
      EXPECT_EQ(object.name, "ground.road.drivable");
    }
  }
  EXPECT_EQ(drivable, 1);
  // 100 m x 65 m plus streets, sidewalks and buildings on every side.
  const auto box = bounds(scene);
  const double margin = config.street_width_m + config.sidewalk_width_m + config.building_depth_m;
  EXPECT_NEAR(box.sizes().x(), config.length_m + 2 * margin, 0.5);
  EXPECT_NEAR(box.sizes().y(), config.width_m + 2 * margin, 0.5);
  EXPECT_NEAR(box.min().z(), 0.0, 1e-6);
  EXPECT_GT(box.max().z(), 6.0);
}

TEST(PlazaGenerator, GroundCarriesAnIntensityTexture) {
  const Scene scene = generate_plaza({});
  EXPECT_THAT(materials_of(scene, "ground.road.drivable"),
              ::testing::IsSupersetOf({"asphalt", "asphalt_patch", "white_paint", "cast_iron"}));
  EXPECT_THAT(materials_of(scene, "ground.plaza.paving"),
              ::testing::IsSupersetOf({"stone_paving", "tile", "brick", "concrete_light"}));
  EXPECT_THAT(materials_of(scene, "ground.plaza.grass"),
              ::testing::IsSupersetOf({"grass", "concrete"}));
  EXPECT_THAT(materials_of(scene, "ground.sidewalk"),
              ::testing::IsSupersetOf({"concrete", "concrete_light"}));
}

TEST(PlazaGenerator, PaintMarksTheParkingBaysAndTheCentreLine) {
  const PlazaConfig config;
  const TopView view = top_view(generate_plaza(config), 0.25);
  const auto reflectivity_at = [&](double x, double y) {
    const int column = static_cast<int>(std::floor((x - view.extent_m.min().x()) / 0.25));
    const int row =
        view.height - 1 - static_cast<int>(std::floor((y - view.extent_m.min().y()) / 0.25));
    return view.reflectivity_905nm[view.index(column, row)];
  };
  // North street: bay lines every 5.5 m from 8 m after the square's west corner, 1.5 m from the
  // curb; asphalt halfway between two of them.
  const double curb_y = config.width_m / 2;
  for (int bay = 1; bay < 5; ++bay) {
    const double x = -config.length_m / 2 + 8.0 + 5.5 * bay;
    EXPECT_FLOAT_EQ(reflectivity_at(x, curb_y + 1.5), 0.70f) << "bay line " << bay;
  }
  // The parking lane's edge line, 2.5 m from the curb.
  EXPECT_FLOAT_EQ(reflectivity_at(-20.3, curb_y + kPlazaParkingLaneWidthM), 0.70f);
}

TEST(PlazaGenerator, CountsFollowTheConfigAndAreValidated) {
  PlazaConfig config;
  config.tree_count = 5;
  config.pedestrian_count = 0;
  auto count = objects_by_class(generate_plaza(config));
  EXPECT_EQ(count[SemanticClass::kVegetation], 5);
  EXPECT_EQ(count[SemanticClass::kPedestrian], 0);
  config.tree_count = -1;
  EXPECT_THAT([&] { config.validate(); },
              ::testing::ThrowsMessage<ConfigError>(::testing::HasSubstr("plaza.tree_count")));
  config = {};
  config.ground_cell_m = 0;
  EXPECT_THROW(generate_plaza(config), ConfigError);
}

TEST(StreetCanyon, IsDeterministicNarrowAndTall) {
  const StreetCanyonConfig config;
  const Scene scene = generate_street_canyon(config);
  EXPECT_EQ(glb_bytes(scene, "a.glb"), glb_bytes(generate_street_canyon(config), "b.glb"));
  auto count = objects_by_class(scene);
  EXPECT_GE(count[SemanticClass::kVehicle], 5);
  EXPECT_GE(count[SemanticClass::kBuilding], 10);
  EXPECT_EQ(count[SemanticClass::kPedestrian], config.pedestrian_count);
  const auto box = bounds(scene);
  EXPECT_NEAR(box.sizes().x(), config.length_m, 0.5);
  EXPECT_GE(box.max().z(), config.min_building_height_m);
  EXPECT_THAT(materials_of(scene, "ground.road.drivable"),
              ::testing::IsSupersetOf({"asphalt", "white_paint", "yellow_paint", "cast_iron"}));
  StreetCanyonConfig bad;
  bad.max_building_height_m = 10;  // below the minimum
  EXPECT_THROW(bad.validate(), ConfigError);
}

}  // namespace
}  // namespace zenea::scenes
