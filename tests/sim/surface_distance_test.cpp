#include "sim/surface_distance.hpp"

#include <gtest/gtest.h>

#include "sensor_model/errors.hpp"

namespace zenea::sim {
namespace {

/// A unit square in the z = 0 plane of its mesh, placed twice: at the origin and lifted 5 m.
scenes::Scene two_squares() {
  scenes::Scene scene;
  scene.materials.push_back({"concrete", 0.3, false});
  scene.objects.push_back({"ground", scenes::SemanticClass::kGround, true});
  scenes::Mesh square;
  square.vertices_m = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  square.triangles = {{0, 1, 2}, {0, 2, 3}};
  square.material_of_triangle = {0, 0};
  scene.meshes.push_back(square);
  scene.instances.push_back({0, 0, Eigen::Isometry3d::Identity()});
  scene.instances.push_back({0, 0, Eigen::Isometry3d(Eigen::Translation3d(0, 0, 5))});
  return scene;
}

TEST(SurfaceDistance, DistanceToFaceEdgeAndCorner) {
  const SurfaceDistance surface(two_squares());
  EXPECT_NEAR(surface.distance_m({0.5, 0.5, 0.3}), 0.3, 1e-6);    // above the face
  EXPECT_NEAR(surface.distance_m({0.5, 0.5, 4.0}), 1.0, 1e-6);    // below the lifted copy
  EXPECT_NEAR(surface.distance_m({1.3, 0.5, 0.4}), 0.5, 1e-6);    // beside an edge
  EXPECT_NEAR(surface.distance_m({-0.3, -0.4, 0.0}), 0.5, 1e-6);  // off a corner
}

TEST(SurfaceDistance, BoundedSearchStopsAtTheBound) {
  const SurfaceDistance surface(two_squares());
  EXPECT_DOUBLE_EQ(surface.distance_m({0.5, 0.5, 100.0}, 2.0), 2.0);
  const auto distances = surface.distances_m({{0.5, 0.5, 0.1}, {0.5, 0.5, 2.5}}, 10.0);
  ASSERT_EQ(distances.size(), 2u);
  EXPECT_NEAR(distances[0], 0.1, 1e-6);
  EXPECT_NEAR(distances[1], 2.5, 1e-6);
}

TEST(SurfaceDistance, EmptySceneIsAnError) {
  EXPECT_THROW(SurfaceDistance(scenes::Scene{}), InputError);
}

}  // namespace
}  // namespace zenea::sim
