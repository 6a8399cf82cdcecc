#include "scenes/route.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>

#include "scenes/plaza_generator.hpp"
#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::scenes {
namespace {

using ::testing::HasSubstr;

std::string config_error(const std::string& yaml) {
  try {
    parse_route(yaml, "r.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no ConfigError";
}

constexpr const char* kSquare = R"(
closed: true
stop_and_go: {interval_m: 2.5, dwell_s: 0.5}
waypoints:
  - {x_m: 0, y_m: 0, speed_mps: 2}
  - {x_m: 10, y_m: 0, speed_mps: 2}
  - {x_m: 10, y_m: 10, speed_mps: 2}
  - {x_m: 0, y_m: 10, speed_mps: 2}
)";

TEST(Route, ParsesAClosedStopAndGoRoute) {
  const Route route = parse_route(kSquare, "square");
  EXPECT_TRUE(route.closed);
  ASSERT_EQ(route.waypoints.size(), 4u);
  EXPECT_DOUBLE_EQ(route.waypoints[2].y_m, 10);
  ASSERT_TRUE(route.stop_and_go);
  EXPECT_DOUBLE_EQ(route.stop_and_go->dwell_s, 0.5);
  EXPECT_DOUBLE_EQ(route_length_m(route), 40);
  const auto stops = stop_points(route);
  ASSERT_EQ(stops.size(), 16u);  // 40 m / 2.5 m, the start not repeated at the end
  EXPECT_TRUE(stops[5].isApprox(Eigen::Vector2d(10, 2.5)));
  EXPECT_TRUE(route_point_at(route, 45).isApprox(Eigen::Vector2d(5, 0)));  // wraps round
}

TEST(Route, WritesAndReadsBackExactly) {
  const Route route = default_plaza_route({});
  const auto path = test::scratch_dir() / "route.yaml";
  write_route(route, path);
  const Route back = load_route(path);
  ASSERT_EQ(back.waypoints.size(), route.waypoints.size());
  for (std::size_t i = 0; i < route.waypoints.size(); ++i) {
    EXPECT_EQ(back.waypoints[i].x_m, route.waypoints[i].x_m);
    EXPECT_EQ(back.waypoints[i].y_m, route.waypoints[i].y_m);
    EXPECT_EQ(back.waypoints[i].speed_mps, route.waypoints[i].speed_mps);
  }
  EXPECT_EQ(back.closed, route.closed);
}

TEST(Route, BadFilesNameTheFileAndTheField) {
  EXPECT_THAT(config_error("waypoints:\n  - {x_m: 0, y_m: 0, speed_mps: 1}\n"),
              HasSubstr("r.yaml: route.waypoints has 1 point(s); at least 2 are needed"));
  EXPECT_THAT(config_error("waypoints:\n  - {x_m: 0, y_m: 0, speed_mps: 1}\n"
                           "  - {x_m: 1, y_m: 0, speed_mps: -2}\n"),
              HasSubstr("r.yaml: route.waypoints[1].speed_mps = -2 must be >= 0"));
  EXPECT_THAT(config_error("colsed: true\nwaypoints: []\n"),
              HasSubstr("r.yaml: unknown field 'colsed'"));
  EXPECT_THAT(config_error("waypoints:\n  - {x_m: 0, y_m: 0, speed: 1}\n"),
              HasSubstr("unknown field 'waypoints[0].speed'"));
  EXPECT_THAT(config_error("waypoints:\n  - {x_m: 0, y_m: 0}\n"),
              HasSubstr("missing field 'waypoints[0].speed_mps'"));
  EXPECT_THAT(config_error("waypoints:\n  - {x_m: zero, y_m: 0, speed_mps: 1}\n"),
              HasSubstr("field 'waypoints[0].x_m' (line 2) must be a number"));
  EXPECT_THAT(
      config_error("stop_and_go: {interval_m: 0}\nwaypoints:\n"
                   "  - {x_m: 0, y_m: 0, speed_mps: 1}\n  - {x_m: 1, y_m: 0, speed_mps: 1}\n"),
      HasSubstr("stop_and_go.interval_m = 0 must be > 0"));
  EXPECT_THAT(config_error("waypoints:\n  - {x_m: 0, y_m: 0, speed_mps: 0}\n"
                           "  - {x_m: 1, y_m: 0, speed_mps: 0}\n"),
              HasSubstr("every speed_mps is 0"));
  EXPECT_THAT(config_error("closed: true\nclosed: false\n"),
              HasSubstr("r.yaml: line 2: key 'closed' given twice (first on line 1)"));
  EXPECT_THAT(config_error(""), HasSubstr("r.yaml: empty file"));
  // Found by route_fuzz: a complex key escaped as yaml-cpp's bad conversion.
  EXPECT_THAT(config_error("closed: true\n? [1, 2]\n: 3\n"),
              HasSubstr("r.yaml: line 2: a field named by a list or a map ('?' key), not a word"));
  EXPECT_THAT(config_error("waypoints:\n  - {x_m: 0, y_m: 0, speed_mps: 1, ? {a: 1}: 2}\n"),
              HasSubstr("r.yaml: line 2: a field named by a list or a map"));
  EXPECT_THROW(parse_route("waypoints: [", "r.yaml"), InputError);
  EXPECT_THAT([] { load_route("/nonexistent/route.yaml"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("/nonexistent/route.yaml")));
}

// Items bucketed by the 2 m cells their xy bounds touch, for fast neighbourhood queries.
class Buckets {
 public:
  void add(const Eigen::AlignedBox2d& box, std::size_t item) {
    for (long i = cell(box.min().x()); i <= cell(box.max().x()); ++i) {
      for (long j = cell(box.min().y()); j <= cell(box.max().y()); ++j)
        cells_[{i, j}].push_back(item);
    }
  }
  const std::vector<std::size_t>& at(const Eigen::Vector2d& p) const {
    static const std::vector<std::size_t> kNone;
    const auto found = cells_.find({cell(p.x()), cell(p.y())});
    return found == cells_.end() ? kNone : found->second;
  }

 private:
  static long cell(double v) { return static_cast<long>(std::floor(v / 2.0)); }
  std::map<std::pair<long, long>, std::vector<std::size_t>> cells_;
};

// True if the xy point lies inside the xy projection of one of the triangles.
bool inside(const WorldTriangle& t, const Eigen::Vector2d& p) {
  const auto cross = [&](int i, int j) {
    const Eigen::Vector2d a = t[i].head<2>() - p, b = t[j].head<2>() - p;
    return a.x() * b.y() - a.y() * b.x();
  };
  const double c0 = cross(0, 1), c1 = cross(1, 2), c2 = cross(2, 0);
  return (c0 >= 0 && c1 >= 0 && c2 >= 0) || (c0 <= 0 && c1 <= 0 && c2 <= 0);
}

void expect_drivable_and_clear(const Scene& scene, const Route& route) {
  const auto drivable = drivable_triangles(scene);
  ASSERT_FALSE(drivable.empty());
  Buckets triangles;
  for (std::size_t k = 0; k < drivable.size(); ++k) {
    Eigen::AlignedBox2d box;
    for (const auto& v : drivable[k]) {
      EXPECT_NEAR(v.z(), 0.0, 1e-6);  // the street is flat at z = 0
      box.extend(v.head<2>());
    }
    triangles.add(box, k);
  }
  // The car's footprint (1.8 m wide) stays on the drivable surface all along.
  const double length = route_length_m(route);
  std::vector<Eigen::Vector2d> path;
  Buckets near_path;
  for (double s = 0; s < length; s += 0.5) {
    const Eigen::Vector2d p = route_point_at(route, s);
    const Eigen::Vector2d ahead = route_point_at(route, s + 0.1) - p;
    const Eigen::Vector2d left = Eigen::Vector2d(-ahead.y(), ahead.x()).normalized();
    for (double lateral : {-1.0, 0.0, 1.0}) {
      const Eigen::Vector2d q = p + lateral * left;
      const auto& candidates = triangles.at(q);
      ASSERT_TRUE(std::any_of(candidates.begin(), candidates.end(),
                              [&](std::size_t k) { return inside(drivable[k], q); }))
          << "s = " << s << " m";
    }
    near_path.add(Eigen::AlignedBox2d(p.array() - 1.5, p.array() + 1.5), path.size());
    path.push_back(p);
  }
  // No obstacle below 2.5 m within 1.5 m of the path.
  for (const auto& instance : scene.instances) {
    if (scene.objects[instance.object].semantic == SemanticClass::kGround) continue;
    for (const auto& v : scene.meshes[instance.mesh].vertices_m) {
      const Eigen::Vector3d w = instance.T_world_mesh * v.cast<double>();
      if (w.z() > 2.5) continue;
      for (std::size_t k : near_path.at(w.head<2>())) {
        ASSERT_GT((path[k] - w.head<2>()).norm(), 1.5) << scene.objects[instance.object].name;
      }
    }
  }
}

TEST(Route, DefaultPlazaRouteDrivesRoundTheSquareOnTheStreet) {
  const PlazaConfig config;
  const Route route = default_plaza_route(config);
  EXPECT_TRUE(route.closed);
  const double d = plaza_route_offset_m(config);
  // A rectangle round the square with 6 m corner arcs.
  const double expected = 2 * (config.length_m + 2 * d) + 2 * (config.width_m + 2 * d) - 8 * 6.0 +
                          2 * std::numbers::pi * 6.0;
  EXPECT_NEAR(route_length_m(route), expected, 0.5);
  expect_drivable_and_clear(generate_plaza(config), route);
}

TEST(Route, DefaultStreetCanyonRouteStaysInItsLane) {
  const StreetCanyonConfig config;
  const Route route = default_street_canyon_route(config);
  EXPECT_FALSE(route.closed);
  EXPECT_EQ(route.waypoints.back().speed_mps, 0.0);
  expect_drivable_and_clear(generate_street_canyon(config), route);
}

TEST(Route, ShippedRoutesAreTheGeneratorsDefaults) {
  // `zenea scene generate plaza|street --route` wrote them; regenerate them if this fails.
  EXPECT_EQ(test::read_text(test::source_dir("scenes/data/plaza_route.yaml")),
            route_to_yaml(default_plaza_route({})));
  EXPECT_EQ(test::read_text(test::source_dir("scenes/data/street_canyon_route.yaml")),
            route_to_yaml(default_street_canyon_route({})));
}

}  // namespace
}  // namespace zenea::scenes
