#include "mapping/voxel_plane_map.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace zenea::mapping {
namespace {

// A ground plane (z ~ 0) over 20 x 20 m and a wall (x ~ 4) up to 3 m, sampled every 5 cm with a
// small deterministic ripple, and a vertical post at (-2.5, 2.5): planes, lines, empty voxels.
VoxelPlaneMap ground_wall_and_post() {
  std::vector<Eigen::Vector3d> points;
  for (int i = -200; i < 200; ++i)
    for (int j = -200; j < 200; ++j)
      points.emplace_back(0.05 * i, 0.05 * j, 0.002 * ((i * 7 + j * 3) % 5 - 2));
  for (int j = -200; j < 200; ++j)
    for (int k = 1; k < 60; ++k)
      points.emplace_back(4.0 + 0.002 * ((j + k) % 5 - 2), 0.05 * j, 0.05 * k);
  for (int k = 1; k < 60; ++k)
    for (int a = 0; a < 4; ++a)
      points.emplace_back(-2.5 + (a % 2 == 0 ? 0.05 : -0.05), 2.5 + (a < 2 ? 0.05 : -0.05),
                          0.05 * k + 0.001 * a);
  VoxelPlaneMap map;
  map.insert(points);
  return map;
}

// A registration keeps each sample's neighbourhood across its iterations: as the point moves,
// within its voxel and across into others, the kept neighbourhood must match what a fresh
// lookup matches.
TEST(VoxelPlaneMap, AKeptNeighbourhoodMatchesWhatAFreshOneMatches) {
  const VoxelPlaneMap map = ground_wall_and_post();
  // Along the ground to the wall, up it, through the air to the post, up the post, back down.
  const std::vector<Eigen::Vector3d> waypoints{{-6.0, -6.0, 0.05}, {3.8, -6.0, 0.05},
                                               {3.8, 0.0, 1.5},    {-2.4, 2.5, 1.5},
                                               {-2.4, 2.5, 2.4},   {-6.0, 6.0, 0.1}};
  VoxelPlaneMap::Neighbourhood kept;
  int planes = 0, lines = 0, neither = 0, steps = 0, voxel_changes = 0;
  for (std::size_t w = 0; w + 1 < waypoints.size(); ++w) {
    const Eigen::Vector3d step = waypoints[w + 1] - waypoints[w];
    const int n = int(step.norm() / 0.043);
    for (int s = 0; s < n; ++s, ++steps) {
      const Eigen::Vector3d p = waypoints[w] + step * (double(s) / n);
      const std::uint64_t before = kept.key;
      const VoxelMatch with_kept = map.match(p, 0.3, kept);
      VoxelPlaneMap::Neighbourhood fresh;
      const VoxelMatch with_fresh = map.match(p, 0.3, fresh);
      ASSERT_EQ(with_kept.plane, with_fresh.plane) << "step " << steps;
      ASSERT_EQ(with_kept.line, with_fresh.line) << "step " << steps;
      EXPECT_EQ(with_kept.distance_m, with_fresh.distance_m);
      EXPECT_EQ(with_kept.offset_m, with_fresh.offset_m);
      planes += with_kept.plane != nullptr;
      lines += with_kept.line != nullptr;
      neither += with_kept.plane == nullptr && with_kept.line == nullptr;
      voxel_changes += kept.key != before;
    }
  }
  // The walk meets planes, the post's line and nothing, and mostly stays in a voxel a step.
  EXPECT_GT(planes, 100);
  EXPECT_GT(lines, 5);
  EXPECT_GT(neither, 50);
  EXPECT_GT(voxel_changes, 20);
  EXPECT_LT(voxel_changes, steps / 4);
}

}  // namespace
}  // namespace zenea::mapping
