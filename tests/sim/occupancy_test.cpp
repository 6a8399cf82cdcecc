#include "sim/occupancy.hpp"

#include <gtest/gtest.h>

#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::sim {
namespace {

/// An axis-aligned box mesh from `lo` to `hi`.
scenes::Mesh box(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  scenes::Mesh mesh;
  for (int i = 0; i < 8; ++i)
    mesh.vertices_m.emplace_back((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                                 (i & 4) ? hi.z() : lo.z());
  mesh.triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                    {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  mesh.material_of_triangle.assign(12, 0);
  return mesh;
}

/// Ground 20 m x 20 m at z = 0 with a raised 0.15 m sidewalk strip (ground) for y > 6; a pillar
/// (building) 0.8 m square, 1.5 m tall at (3.1..3.9, 2.1..2.9); a balcony (building) 3..4 m above
/// the ground at (-6..-4, -6..-4); a 0.1 m curb stone (other) at (0..2, -8..-7.8).
scenes::Scene test_scene() {
  scenes::Scene scene;
  scene.materials.push_back({"concrete", 0.3, false});
  scene.objects.push_back({"ground.road", scenes::SemanticClass::kGround, true});
  scene.objects.push_back({"building.pillar", scenes::SemanticClass::kBuilding, false});
  scene.objects.push_back({"other.curb", scenes::SemanticClass::kOther, false});
  scene.meshes.push_back(box({-10, -10, -0.1f}, {10, 6, 0}));
  scene.meshes.push_back(box({-10, 6, -0.1f}, {10, 10, 0.15f}));
  scene.meshes.push_back(box({3.1f, 2.1f, 0}, {3.9f, 2.9f, 1.5f}));
  scene.meshes.push_back(box({-6, -6, 3}, {-4, -4, 4}));
  scene.meshes.push_back(box({0, -8, 0}, {2, -7.8f, 0.1f}));
  const std::uint32_t object_of_mesh[] = {0, 0, 1, 1, 2};
  for (std::uint32_t m = 0; m < 5; ++m)
    scene.instances.push_back({m, object_of_mesh[m], Eigen::Isometry3d::Identity()});
  return scene;
}

Cell cell_at(const OccupancyGrid& grid, double x, double y) {
  int row = 0, col = 0;
  EXPECT_TRUE(grid.cell_of({x, y}, row, col)) << x << ", " << y;
  return grid.at(row, col);
}

TEST(Occupancy, MarksObstaclesInTheHeightBandOnly) {
  OccupancyConfig config;
  config.resolution_m = 0.25;
  const auto grid = compute_occupancy(test_scene(), config);
  EXPECT_EQ(grid.width, 80);
  EXPECT_EQ(grid.height, 80);
  EXPECT_EQ(grid.origin_m, Eigen::Vector2d(-10, -10));
  EXPECT_EQ(cell_at(grid, 3.5, 2.5), Cell::kOccupied);   // inside the pillar (its top face)
  EXPECT_EQ(cell_at(grid, 3.15, 2.5), Cell::kOccupied);  // its west wall
  EXPECT_EQ(cell_at(grid, 2.5, 2.5), Cell::kFree);
  EXPECT_EQ(cell_at(grid, -5, -5), Cell::kFree);   // the balcony is above max_height_m
  EXPECT_EQ(cell_at(grid, 1, -7.9), Cell::kFree);  // the curb stone is below min_height_m
  EXPECT_EQ(cell_at(grid, 0, 8), Cell::kFree);     // the raised sidewalk is ground
  int occupied = 0;
  for (const auto c : grid.cells) occupied += c == Cell::kOccupied;
  EXPECT_EQ(occupied, 16);  // exactly the pillar's 4 x 4 cells
  config.max_height_m = 3.5;
  EXPECT_EQ(cell_at(compute_occupancy(test_scene(), config), -5, -5), Cell::kOccupied);
}

TEST(Occupancy, RowZeroIsTheTopOfTheMap) {
  OccupancyGrid grid;
  grid.width = 4;
  grid.height = 3;
  grid.resolution_m = 0.5;
  grid.origin_m = {10, 20};
  int row = 0, col = 0;
  ASSERT_TRUE(grid.cell_of({10.1, 20.1}, row, col));
  EXPECT_EQ(row, 2);
  EXPECT_EQ(col, 0);
  ASSERT_TRUE(grid.cell_of({11.9, 21.4}, row, col));
  EXPECT_EQ(row, 0);
  EXPECT_EQ(col, 3);
  EXPECT_FALSE(grid.cell_of({9.9, 20.1}, row, col));
}

TEST(Occupancy, WritesMapServerFiles) {
  const auto dir = test::scratch_dir();
  OccupancyConfig config;
  config.resolution_m = 0.5;
  const auto grid = compute_occupancy(test_scene(), config);
  write_occupancy(grid, dir / "map.yaml");
  const std::string yaml = test::read_text(dir / "map.yaml");
  EXPECT_NE(yaml.find("image: map.pgm"), std::string::npos);
  EXPECT_NE(yaml.find("resolution: 0.5"), std::string::npos);
  EXPECT_NE(yaml.find("origin: [-10, -10, 0.0]"), std::string::npos);
  const std::string pgm = test::read_text(dir / "map.pgm");
  const std::string header = "P5\n40 40\n255\n";
  ASSERT_EQ(pgm.size(), header.size() + 1600);
  EXPECT_EQ(pgm.substr(0, header.size()), header);
  // The pillar (x 3.1..3.9, y 2.1..2.9) is at columns 26..27, rows 40 - 1 - (24..25).
  const auto pixel = [&](int row, int col) {
    return static_cast<unsigned char>(
        pgm[header.size() + static_cast<std::size_t>(row * 40 + col)]);
  };
  EXPECT_EQ(pixel(40 - 1 - 24, 26), 0);
  EXPECT_EQ(pixel(0, 0), 254);
}

TEST(Occupancy, RejectsABadBand) {
  OccupancyConfig config;
  config.max_height_m = 0.1;
  EXPECT_THROW(config.validate(), ConfigError);
}

}  // namespace
}  // namespace zenea::sim
