#include "scenes/terrain_generators.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "scenes/drivable_ground.hpp"
#include "scenes/surface_index.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::scenes {
namespace {

TEST(TerrainGenerators, SameSeedSameSceneOtherSeedOtherScene) {
  HillsConfig hills;
  const auto a = world_triangles(generate_hills(hills));
  EXPECT_EQ(a, world_triangles(generate_hills(hills)));
  hills.seed = 2;
  EXPECT_NE(a, world_triangles(generate_hills(hills)));
  InterchangeConfig interchange;
  EXPECT_EQ(world_triangles(generate_interchange(interchange)),
            world_triangles(generate_interchange(interchange)));
  OpenFieldConfig field;
  EXPECT_EQ(world_triangles(generate_open_field(field)),
            world_triangles(generate_open_field(field)));
}

// The hills route climbs grades up to 20 % (over a wheelbase, the terrain's formula), no more.
TEST(TerrainGenerators, HillsRouteMeetsGradesUpToTwentyPercent) {
  const HillsConfig config;
  const Route route = default_hills_route(config);
  const double length = route_length_m(route);
  double steepest = 0;
  for (double s = 0; s < length; s += 0.5) {
    const auto p = route_point_at(route, s), q = route_point_at(route, s + 2.7);
    const double rise = hills_height_m(config, q.x(), q.y()) - hills_height_m(config, p.x(), p.y());
    steepest = std::max(steepest, std::abs(rise) / (q - p).norm());
  }
  EXPECT_GT(steepest, 0.19);
  EXPECT_LT(steepest, 0.2001);
  // It starts on the steepest climb, eastwards.
  const auto start = route_point_at(route, 0), ahead = route_point_at(route, 2.7);
  EXPECT_GT((hills_height_m(config, ahead.x(), ahead.y()) -
             hills_height_m(config, start.x(), start.y())) /
                2.7,
            0.19);
}

// Nothing is marked in the field: its drivable ground comes from the geometry, the whole field.
TEST(TerrainGenerators, OpenFieldIsDrivableByItsGeometry) {
  const OpenFieldConfig config;
  const Route route = default_open_field_route(config);
  const auto ground =
      find_drivable_ground(generate_open_field(config), {},
                           Eigen::Vector2d(route.waypoints[0].x_m, route.waypoints[0].y_m));
  EXPECT_EQ(ground.rule, DrivableGround::Rule::kGeometry);
  EXPECT_NEAR(ground.area_m2, config.size_m * config.size_m, 1.0);
}

// The tunnel is the same all along its length: inside it no surface faces along its axis.
TEST(TerrainGenerators, TunnelIsUniformAlongItsAxis) {
  const TunnelConfig config;
  std::size_t inside = 0;
  for (const auto& t : world_triangles(generate_tunnel(config))) {
    const Eigen::Vector3d centre = (t[0] + t[1] + t[2]) / 3;
    if (std::abs(centre.x()) > config.length_m / 2 - 1) continue;
    ++inside;
    EXPECT_LT(std::abs((t[1] - t[0]).cross(t[2] - t[0]).normalized().x()), 1e-6);
  }
  EXPECT_GT(inside, 100u);
}

// The painted length of the road's centre line (|y| < 0.1 m), from its triangles' areas.
double centre_line_paint_m(const Scene& scene) {
  double area_m2 = 0;
  for (const auto& mesh : scene.meshes)
    for (std::size_t k = 0; k < mesh.triangles.size(); ++k) {
      if (scene.materials[mesh.material_of_triangle[k]].name != "white_paint") continue;
      const auto& t = mesh.triangles[k];
      const Eigen::Vector3d a = mesh.vertices_m[t[0]].cast<double>();
      const Eigen::Vector3d b = mesh.vertices_m[t[1]].cast<double>();
      const Eigen::Vector3d c = mesh.vertices_m[t[2]].cast<double>();
      if (std::abs((a + b + c).y() / 3) > 0.1) continue;
      area_m2 += 0.5 * (b - a).cross(c - a).norm();
    }
  return area_m2 / 0.15;  // the line is 0.15 m wide
}

// The centre line is continuous by default; dashed, half of it is paint.
TEST(TerrainGenerators, TunnelCentreLineIsDashedWhenAsked) {
  TunnelConfig config;
  const double road_m = config.length_m + 2 * config.approach_m;
  EXPECT_NEAR(centre_line_paint_m(generate_tunnel(config)), road_m, 1e-3);
  config.centre_dash_m = 3.0;
  EXPECT_NEAR(centre_line_paint_m(generate_tunnel(config)), road_m / 2, config.centre_dash_m);
  config.centre_dash_m = 0.2;
  EXPECT_THROW(config.validate(), ConfigError);
}

// Two drivable levels over the through road: the road itself and the deck 6 m above it, joined
// by the ramps into one drivable region.
TEST(TerrainGenerators, InterchangeHasTwoDrivableLevelsJoinedByTheRamps) {
  const InterchangeConfig config;
  const Route route = default_interchange_route(config);
  const auto ground =
      find_drivable_ground(generate_interchange(config), {},
                           Eigen::Vector2d(route.waypoints[0].x_m, route.waypoints[0].y_m));
  const SurfaceIndex index(ground.triangles);
  std::vector<double> levels;  // distinct heights (triangles meeting at the point repeat them)
  for (const auto& level : index.at(Eigen::Vector2d(-88.25, 0.3)))
    if (std::none_of(levels.begin(), levels.end(),
                     [&](double z) { return std::abs(z - level.z_m) < 0.01; }))
      levels.push_back(level.z_m);
  std::sort(levels.begin(), levels.end());
  ASSERT_EQ(levels.size(), 2u);
  EXPECT_NEAR(levels[0], 0.0, 1e-6);
  EXPECT_NEAR(levels[1], config.deck_height_m, 1e-6);
  EXPECT_NEAR(interchange_ramp_height_m(config, 0.0), config.deck_height_m, 1e-12);
  EXPECT_NEAR(interchange_ramp_height_m(config, 80.0), 0.0, 1e-12);
}

}  // namespace
}  // namespace zenea::scenes
