#include "scenes/top_view.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "scenes/mesh_builder.hpp"
#include "scenes/plaza_generator.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::scenes {
namespace {

TEST(TopView, ShowsTheHighestSurfaceOfEachCell) {
  SceneBuilder builder;
  MeshBuilder ground("ground"), box("box");
  ground.quad({0, 0, 0}, {10, 0, 0}, {10, 4, 0}, {0, 4, 0}, builder.material("asphalt"));
  box.box({-1, -1, 0}, {1, 1, 2}, builder.material("car_paint"));
  builder.place(builder.add_mesh(ground.take()), {"ground", SemanticClass::kGround, true},
                Eigen::Isometry3d::Identity());
  builder.place(builder.add_mesh(box.take()), {"car", SemanticClass::kVehicle, false},
                pose_xy_yaw(7, 2, 0, 0));
  const TopView view = top_view(builder.scene(), 0.5);
  ASSERT_EQ(view.width, 20);
  ASSERT_EQ(view.height, 8);
  // Column 2 (x 1.0..1.5), bottom row (y 0..0.5): asphalt at z 0.
  const auto road = view.index(2, view.height - 1);
  EXPECT_FLOAT_EQ(view.height_m[road], 0.0f);
  EXPECT_EQ(view.semantic[road], static_cast<std::uint8_t>(SemanticClass::kGround));
  EXPECT_FLOAT_EQ(view.reflectivity_905nm[road], 0.12f);
  // Column 14 (x 7.0..7.5), row 4 (y 1.5..2.0): the box's roof.
  const auto roof = view.index(14, 4);
  EXPECT_FLOAT_EQ(view.height_m[roof], 2.0f);
  EXPECT_EQ(view.semantic[roof], static_cast<std::uint8_t>(SemanticClass::kVehicle));
  EXPECT_THROW(top_view(builder.scene(), 0.0), ConfigError);
}

TEST(TopView, PlazaShowsEveryClassFromAbove) {
  const TopView view = top_view(generate_plaza({}), 0.5);
  std::set<std::uint8_t> classes(view.semantic.begin(), view.semantic.end());
  for (auto semantic :
       {SemanticClass::kGround, SemanticClass::kBuilding, SemanticClass::kVegetation,
        SemanticClass::kVehicle, SemanticClass::kPedestrian, SemanticClass::kStreetFurniture}) {
    EXPECT_TRUE(classes.count(static_cast<std::uint8_t>(semantic))) << to_string(semantic);
  }
  EXPECT_FALSE(classes.count(TopView::kNone)) << "the ground covers the whole scene";
}

}  // namespace
}  // namespace zenea::scenes
