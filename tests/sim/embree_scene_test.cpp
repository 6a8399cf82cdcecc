#include "sim/embree_scene.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/sim/analytic_scenes.hpp"

namespace zenea::sim {
namespace {

// A box room and one mesh placed three times, rotated so that the instance transform matters
// for the normal and the hit point.
scenes::Scene room_with_instanced_balls() {
  scenes::Scene scene = test::box_room({-20, -20, -2}, {20, 20, 8});
  scene.materials.push_back({"ball", 0.3, false});
  scenes::Mesh ball = test::icosphere(1.5, 2);
  ball.material_of_triangle.assign(ball.triangles.size(), 1);
  scene.meshes.push_back(ball);
  for (int k = 0; k < 3; ++k) {
    scene.objects.push_back({"ball", scenes::SemanticClass::kOther, false});
    scenes::Instance instance;
    instance.mesh = static_cast<std::uint32_t>(scene.meshes.size() - 1);
    instance.object = static_cast<std::uint32_t>(scene.objects.size() - 1);
    instance.T_world_mesh.linear() =
        Eigen::AngleAxisd(0.7 * k + 0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    instance.T_world_mesh.translation() =
        Eigen::Vector3d(6.0 * std::cos(2.1 * k), 6.0 * std::sin(2.1 * k), 0.5 * k);
    scene.instances.push_back(instance);
  }
  return scene;
}

TEST(EmbreeScene, SmallScenesAreFlattenedLargeOnesKeepTheirInstances) {
  const scenes::Scene scene = room_with_instanced_balls();
  const EmbreeScene flat(scene);
  EXPECT_EQ(flat.instance_geometry_count(), 0u);
  const EmbreeScene instanced(scene, /*max_flattened_triangles=*/0);
  EXPECT_EQ(instanced.instance_geometry_count(), 3u);  // the room's planes are used once each
  // Embree's memory monitor: at least the 12-byte index triple of every triangle.
  EXPECT_GT(flat.memory_bytes(), 12 * flat.triangle_count());
  EXPECT_GT(instanced.memory_bytes(), 12 * (12 + 320));  // the room, and the ball's mesh once
}

TEST(EmbreeScene, FlattenedAndInstancedScenesGiveTheSameHits) {
  const scenes::Scene scene = room_with_instanced_balls();
  const EmbreeScene flat(scene);
  const EmbreeScene instanced(scene, 0);
  int ball_hits = 0;
  for (int i = 0; i < 3600; ++i) {  // a spiral of directions over the whole sphere
    const double z = -1.0 + (i + 0.5) / 1800.0;
    const double azimuth = 2.39996323 * i;
    const double s = std::sqrt(1.0 - z * z);
    const Eigen::Vector3f d(static_cast<float>(s * std::cos(azimuth)),
                            static_cast<float>(s * std::sin(azimuth)), static_cast<float>(z));
    const SurfaceHit a = flat.intersect(Eigen::Vector3f::Zero(), d);
    const SurfaceHit b = instanced.intersect(Eigen::Vector3f::Zero(), d);
    ASSERT_TRUE(a.hit() && b.hit()) << "ray " << i;  // closed room
    // Float vertices transformed two ways: a ray grazing an edge may take the neighbour.
    if (a.triangle != b.triangle && std::abs(a.distance_m - b.distance_m) < 1e-4f) continue;
    ASSERT_EQ(a.instance, b.instance) << "ray " << i;
    ASSERT_EQ(a.object, b.object) << "ray " << i;
    ASSERT_EQ(a.triangle, b.triangle) << "ray " << i;
    ASSERT_EQ(a.material, b.material) << "ray " << i;
    ASSERT_NEAR(a.distance_m, b.distance_m, 1e-5f * a.distance_m + 1e-5f) << "ray " << i;
    ASSERT_LE((a.normal - b.normal).norm(), 1e-5f) << "ray " << i;
    ball_hits += a.material == 1;
  }
  EXPECT_GT(ball_hits, 50);  // the rotated instances were seen, not only the room
}

}  // namespace
}  // namespace zenea::sim
