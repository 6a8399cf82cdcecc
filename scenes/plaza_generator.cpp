#include "scenes/plaza_generator.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "scenes/ground_raster.hpp"
#include "scenes/props.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::scenes {

namespace {

constexpr double kPi = std::numbers::pi;
using Box2 = Eigen::AlignedBox2d;
using P2 = Eigen::Vector2d;

Box2 rect(double x0, double y0, double x1, double y1) {
  return Box2(P2(std::min(x0, x1), std::min(y0, y1)), P2(std::max(x0, x1), std::max(y0, y1)));
}

void check_range(const char* component, const char* field, double value, double lo, double hi) {
  if (!(value >= lo && value <= hi)) {
    throw ConfigError(std::string(component) + "." + field + " = " + std::to_string(value) +
                      " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
}

// Independent random streams, so that changing one count does not move the other props.
enum Stream : std::uint64_t {
  kPatches = 1,
  kTiles,
  kManholes,
  kTrees,
  kCars,
  kBuildings,
  kPeople,
  kBenches,
};

// Heights of the ground above the street (m).
constexpr float kStreetZ = 0.0f, kWalkZ = 0.15f, kGrassZ = 0.20f, kEdgeZ = 0.25f;
enum Layer : std::uint8_t { kRoad = 0, kSidewalk, kPaving, kGrass };

std::vector<SceneObject> ground_layers() {
  return {{"ground.road.drivable", SemanticClass::kGround, true},
          {"ground.sidewalk", SemanticClass::kGround, false},
          {"ground.plaza.paving", SemanticClass::kGround, false},
          {"ground.plaza.grass", SemanticClass::kGround, false}};
}

// A street beside a straight curb, in (along, from-curb) coordinates mapped into the world.
struct Street {
  P2 origin;  // on the curb, at along = 0
  P2 along;   // unit direction of the street
  P2 across;  // unit direction from the curb into the street
  P2 at(double a, double d) const { return origin + a * along + d * across; }
  Box2 box(double a0, double a1, double d0, double d1) const {
    Box2 b(at(a0, d0));
    b.extend(at(a1, d1));
    return b;
  }
  double yaw() const { return std::atan2(along.y(), along.x()); }
};

// Tiles of `tile_m` on `layer` inside `area`, a share of them in the other material.
void tiles(GroundRaster& ground, SplitMix& rng, std::uint8_t layer, const Box2& area, double tile_m,
           std::uint32_t other, double share) {
  for (double x = area.min().x(); x < area.max().x(); x += tile_m) {
    for (double y = area.min().y(); y < area.max().y(); y += tile_m) {
      if (!rng.chance(share)) continue;
      ground.paint_on(layer, rect(x, y, x + tile_m, y + tile_m), {.material = other});
    }
  }
}

void manhole(GroundRaster& ground, std::uint32_t iron, const P2& centre) {
  ground.paint(rect(centre.x() - 0.4, centre.y() - 0.4, centre.x() + 0.4, centre.y() + 0.4),
               {.material = iron}, [&](const P2& p) { return (p - centre).norm() <= 0.4; });
}

// Random rectangles of fresher asphalt on the road layer.
void asphalt_patches(GroundRaster& ground, SplitMix& rng, std::uint32_t patch, int count) {
  const Box2& e = ground.extent();
  for (int placed = 0, tries = 0; placed < count && tries < 100 * count; ++tries) {
    const P2 c = rng.point(e.min().x(), e.max().x(), e.min().y(), e.max().y());
    const double hx = rng.uniform(0.8, 3.0), hy = rng.uniform(0.8, 3.0);
    if (ground.layer_at(c) != kRoad) continue;
    ground.paint_on(kRoad, rect(c.x() - hx, c.y() - hy, c.x() + hx, c.y() + hy),
                    {.material = patch});
    ++placed;
  }
}

// A line of paint `width_m` wide (at least one cell) from along a0 to a1 at from-curb d.
void line(GroundRaster& ground, const Street& s, double a0, double a1, double d, double width_m,
          std::uint32_t paint, double cell_m) {
  const double half = std::max(width_m, cell_m) / 2;
  ground.paint_on(kRoad, s.box(a0, a1, d - half, d + half), {.material = paint});
}

void dashed(GroundRaster& ground, const Street& s, double a0, double a1, double d,
            std::uint32_t paint, double cell_m) {
  for (double a = a0; a + 3.0 <= a1; a += 8.0) line(ground, s, a, a + 3.0, d, 0.15, paint, cell_m);
}

// Zebra stripes across the whole street, centred at along = a.
void crosswalk(GroundRaster& ground, const Street& s, double a, double street_width_m,
               std::uint32_t paint) {
  for (double d = 0.5; d + 0.5 <= street_width_m - 0.3; d += 1.0) {
    ground.paint_on(kRoad, s.box(a - 1.5, a + 1.5, d, d + 0.5), {.material = paint});
  }
}

// Parking bays of 5.5 m along [a0, a1] in the lane [0, lane_m] from the curb, the bay lines
// painted and a share of the bays taken by parked cars.
void parking(GroundRaster& ground, Props& props, SplitMix& rng, const Street& s, double a0,
             double a1, double lane_m, double share, std::uint32_t paint, double cell_m) {
  constexpr double kBay = 5.5;
  line(ground, s, a0, a1, lane_m, 0.15, paint, cell_m);
  const double half = std::max(0.15, cell_m) / 2;
  double a = a0;
  for (; a + kBay <= a1 + 1e-9; a += kBay) {
    ground.paint_on(kRoad, s.box(a - half, a + half, 0.3, lane_m), {.material = paint});
    // Every bay draws the same numbers, taken or not, so the share moves no other car.
    const bool take = rng.chance(share);
    const int shape = rng.below(Props::kCarShapes), colour = rng.below(Props::kCarColours);
    const double flip = rng.chance(0.5) ? 0.0 : kPi;
    const double yaw = s.yaw() + flip + rng.uniform(-0.03, 0.03);
    const P2 mid = s.at(a + kBay / 2, lane_m / 2 + rng.uniform(-0.1, 0.1));
    if (take) props.car(shape, colour, pose_xy_yaw(mid.x(), mid.y(), 0.0, yaw));
  }
  ground.paint_on(kRoad, s.box(a - half, a + half, 0.3, lane_m), {.material = paint});
}

}  // namespace

void PlazaConfig::validate() const {
  check_range("plaza", "length_m", length_m, 40, 400);
  check_range("plaza", "width_m", width_m, 30, 400);
  check_range("plaza", "street_width_m", street_width_m, 8, 30);
  check_range("plaza", "sidewalk_width_m", sidewalk_width_m, 1.5, 10);
  check_range("plaza", "building_depth_m", building_depth_m, 3, 50);
  check_range("plaza", "tree_count", tree_count, 0, 500);
  check_range("plaza", "bench_count", bench_count, 0, 200);
  check_range("plaza", "lamp_count", lamp_count, 0, 200);
  check_range("plaza", "pedestrian_count", pedestrian_count, 0, 200);
  check_range("plaza", "manhole_count", manhole_count, 0, 200);
  check_range("plaza", "parked_car_share", parked_car_share, 0, 1);
  check_range("plaza", "ground_cell_m", ground_cell_m, 0.05, 1);
}

double plaza_route_offset_m(const PlazaConfig& config) {
  // The middle of the lane next to the parking lane.
  return kPlazaParkingLaneWidthM + (config.street_width_m - kPlazaParkingLaneWidthM) / 4;
}

Scene generate_plaza(const PlazaConfig& config) {
  config.validate();
  SceneBuilder builder;
  Props props(builder, config.seed);
  const double hx = config.length_m / 2, hy = config.width_m / 2, S = config.street_width_m,
               sw = config.sidewalk_width_m;
  const double X0 = hx + S, X1 = X0 + sw, X2 = X1 + config.building_depth_m;
  const double Y0 = hy + S, Y1 = Y0 + sw, Y2 = Y1 + config.building_depth_m;
  const double ix = hx - sw, iy = hy - sw;  // the garden inside the sidewalk ring
  const double cell = config.ground_cell_m;

  const auto asphalt = builder.material("asphalt"), concrete = builder.material("concrete");
  GroundRaster ground(rect(-X2, -Y2, X2, Y2), cell,
                      {.layer = kSidewalk, .material = concrete, .height_m = kWalkZ});
  // Streets around the square, continuing to the scene's edge.
  const GroundPaint road{.layer = kRoad, .material = asphalt, .height_m = kStreetZ};
  ground.paint(rect(-X2, hy, X2, Y0), road);
  ground.paint(rect(-X2, -Y0, X2, -hy), road);
  ground.paint(rect(hx, -Y2, X0, Y2), road);
  ground.paint(rect(-X0, -Y2, -hx, Y2), road);

  // The garden: paths (axes, diagonals, circles) of stone paving, raised grass beds between.
  const P2 fountain_at(0.6 * ix, 0), statue_at(-0.6 * ix, 0);
  const P2 diagonal = P2(ix, iy).normalized();
  const auto on_path = [&](const P2& p, double margin) {
    const double d1 = std::abs(p.x() * diagonal.y() - p.y() * diagonal.x());
    const double d2 = std::abs(p.x() * diagonal.y() + p.y() * diagonal.x());
    return std::abs(p.y()) < 2.5 + margin || std::abs(p.x()) < 2.5 + margin || d1 < 2.0 + margin ||
           d2 < 2.0 + margin || p.norm() < 12.0 + margin ||
           (p - fountain_at).norm() < 5.0 + margin || (p - statue_at).norm() < 4.0 + margin ||
           std::abs(p.x()) > ix - 1.0 - margin || std::abs(p.y()) > iy - 1.0 - margin;
  };
  const auto stone = builder.material("stone_paving"), tile = builder.material("tile");
  ground.paint(rect(-ix, -iy, ix, iy), {.layer = kPaving, .material = stone, .height_m = kWalkZ});
  const auto grass = builder.material("grass");
  ground.paint(rect(-ix, -iy, ix, iy), {.layer = kGrass, .material = grass, .height_m = kGrassZ},
               [&](const P2& p) { return !on_path(p, 0.0); });
  ground.paint_on(kGrass, rect(-ix, -iy, ix, iy), {.material = concrete, .height_m = kEdgeZ},
                  [&](const P2& p) { return on_path(p, 0.3); });  // the beds' kerbs
  // Paving texture: tile bands along the path edges, brick sectors and rings round the kiosk,
  // random lighter slabs, lighter tiles in the sidewalks.
  ground.paint_on(kPaving, rect(-ix, -iy, ix, iy), {.material = tile},
                  [&](const P2& p) { return !on_path(p, -0.5); });
  const auto brick = builder.material("brick"), light = builder.material("concrete_light");
  ground.paint_on(kPaving, rect(-12, -12, 12, 12), {.material = brick}, [&](const P2& p) {
    const double r = p.norm(), sector = std::floor((std::atan2(p.y(), p.x()) + kPi) / (kPi / 12));
    return (r > 6.0 && r < 8.5 && static_cast<int>(sector) % 2 == 0) || (r > 10.5 && r < 11.0);
  });
  SplitMix tile_rng(config.seed, kTiles);
  tiles(ground, tile_rng, kPaving, rect(-ix, -iy, ix, iy), 1.0, light, 0.12);
  tiles(ground, tile_rng, kSidewalk, rect(-X2, -Y2, X2, Y2), 1.0, light, 0.3);

  // Street texture, then the markings on top.
  SplitMix patch_rng(config.seed, kPatches);
  asphalt_patches(ground, patch_rng, builder.material("asphalt_patch"), 24);
  const auto paint = builder.material("white_paint"), iron = builder.material("cast_iron");
  // The four streets seen from the square's curb, each running along one side of the square.
  const Street streets[] = {{{-hx, hy}, {1, 0}, {0, 1}},
                            {{hx, -hy}, {-1, 0}, {0, -1}},
                            {{hx, hy}, {0, -1}, {1, 0}},
                            {{-hx, -hy}, {0, 1}, {-1, 0}}};
  SplitMix car_rng(config.seed, kCars);
  for (const Street& s : streets) {
    const double side = (s.along.x() != 0) ? 2 * hx : 2 * hy;   // the square's side
    const double outer = (s.along.x() != 0) ? 2 * X2 : 2 * Y2;  // the street to the scene edge
    const double beyond = (outer - side) / 2;
    const double centre_d = kPlazaParkingLaneWidthM + (S - kPlazaParkingLaneWidthM) / 2;
    dashed(ground, s, 8.0, side - 8.0, centre_d, paint, cell);
    dashed(ground, s, -beyond, -S - 2.0, S / 2, paint, cell);
    dashed(ground, s, side + S + 2.0, side + beyond, S / 2, paint, cell);
    crosswalk(ground, s, 4.0, S, paint);
    crosswalk(ground, s, side - 4.0, S, paint);
    for (double a = 10.0; a < side - 6.0; a += 20.0) {  // gullies at the curb
      ground.paint_on(kRoad, s.box(a, a + 1.0, 0.05, 0.5), {.material = iron});
    }
    parking(ground, props, car_rng, s, 8.0, side - 8.0, kPlazaParkingLaneWidthM,
            config.parked_car_share, paint, cell);
  }
  SplitMix manhole_rng(config.seed, kManholes);
  for (int placed = 0, tries = 0; placed < config.manhole_count && tries < 1000; ++tries) {
    const P2 c = manhole_rng.point(-X2, X2, -Y2, Y2);
    const auto layer = ground.layer_at(c);
    if (layer != kRoad && layer != kSidewalk) continue;
    if (ground.material_at(c) == paint) continue;
    manhole(ground, iron, c);
    ++placed;
  }
  ground.emit(builder, ground_layers());

  // Buildings beyond the outer sidewalks: four sides and four corners.
  SplitMix building_rng(config.seed, kBuildings);
  const auto row = [&](const Box2& area, bool along_x, unsigned faces, unsigned end_faces) {
    const double length = along_x ? area.sizes().x() : area.sizes().y();
    const double start = along_x ? area.min().x() : area.min().y();
    for (double u = 0; u < length - 1e-6;) {
      double width = building_rng.uniform(7.0, 14.0);
      if (length - (u + width) < 5.0) width = length - u;
      const Box2 lot = along_x ? rect(start + u, area.min().y(), start + u + width, area.max().y())
                               : rect(area.min().x(), start + u, area.max().x(), start + u + width);
      const unsigned ends = (u == 0 || u + width >= length - 1e-6) ? end_faces : 0;
      props.building(lot, building_rng.uniform(6.0, 16.0), faces | ends, building_rng);
      u += width;
    }
  };
  row(rect(-hx + sw, Y1, hx - sw, Y2), true, kFaceMinusY, kFaceMinusX | kFacePlusX);
  row(rect(-hx + sw, -Y2, hx - sw, -Y1), true, kFacePlusY, kFaceMinusX | kFacePlusX);
  row(rect(X1, -hy + sw, X2, hy - sw), false, kFaceMinusX, kFaceMinusY | kFacePlusY);
  row(rect(-X2, -hy + sw, -X1, hy - sw), false, kFacePlusX, kFaceMinusY | kFacePlusY);
  for (double sx : {-1.0, 1.0}) {
    for (double sy : {-1.0, 1.0}) {
      const unsigned faces =
          (sx > 0 ? kFaceMinusX : kFacePlusX) | (sy > 0 ? kFaceMinusY : kFacePlusY);
      props.building(rect(sx * X1, sy * Y1, sx * X2, sy * Y2), building_rng.uniform(6.0, 16.0),
                     faces, building_rng);
    }
  }

  // The garden's furniture.
  props.kiosk(pose_xy_yaw(0, 0, kWalkZ, 0));
  props.fountain(pose_xy_yaw(fountain_at.x(), fountain_at.y(), kWalkZ, 0));
  props.statue(pose_xy_yaw(statue_at.x(), statue_at.y(), kWalkZ, 0));
  std::vector<std::pair<P2, double>> taken = {{{0, 0}, 6.5}, {fountain_at, 3.5}, {statue_at, 1.5}};
  const auto free = [&](const P2& p, double radius) {
    for (const auto& [q, r] : taken) {
      if ((p - q).norm() < r + radius) return false;
    }
    return true;
  };
  SplitMix tree_rng(config.seed, kTrees);
  for (int placed = 0, tries = 0; placed < config.tree_count && tries < 500 * (placed + 1);
       ++tries) {
    const P2 p = tree_rng.point(-ix, ix, -iy, iy);
    bool inside_bed = ground.layer_at(p) == kGrass && ground.material_at(p) == grass;
    for (int k = 0; k < 8 && inside_bed; ++k) {
      const P2 q = p + 1.2 * P2(std::cos(k * kPi / 4), std::sin(k * kPi / 4));
      inside_bed = ground.layer_at(q) == kGrass && ground.material_at(q) == grass;
    }
    if (!inside_bed || !free(p, 2.5)) continue;
    taken.emplace_back(p, 2.5);
    const double yaw = tree_rng.uniform(0, 2 * kPi);  // before the shape: see SplitMix::point
    props.tree(tree_rng.below(Props::kTreeShapes), pose_xy_yaw(p.x(), p.y(), kGrassZ, yaw));
    ++placed;
  }
  // Benches at the edges of the axis paths, facing the path.
  std::vector<Eigen::Isometry3d> bench_slots;
  for (double a = 14.0; a < ix - 2.0; a += 6.0) {
    for (double sign : {-1.0, 1.0}) {
      for (double side : {-1.0, 1.0}) {
        bench_slots.push_back(pose_xy_yaw(sign * a, side * 2.05, kWalkZ, side > 0 ? kPi : 0));
      }
    }
  }
  for (double a = 14.0; a < iy - 2.0; a += 6.0) {
    for (double sign : {-1.0, 1.0}) {
      for (double side : {-1.0, 1.0}) {
        bench_slots.push_back(
            pose_xy_yaw(side * 2.05, sign * a, kWalkZ, side > 0 ? kPi / 2 : -kPi / 2));
      }
    }
  }
  SplitMix bench_rng(config.seed, kBenches);
  for (int placed = 0; placed < config.bench_count && !bench_slots.empty(); ++placed) {
    const std::size_t pick =
        static_cast<std::size_t>(bench_rng.below(static_cast<int>(bench_slots.size())));
    const Eigen::Isometry3d T = bench_slots[pick];
    bench_slots.erase(bench_slots.begin() + static_cast<std::ptrdiff_t>(pick));
    const P2 p = T.translation().head<2>();
    if (!free(p, 1.0)) continue;
    taken.emplace_back(p, 1.0);
    props.bench(T);
  }
  // Lamp posts round the square, 0.5 m inside its curb; road signs at its corners.
  const double perimeter = 4 * (hx + hy);
  for (int k = 0; k < config.lamp_count; ++k) {
    double u = std::fmod(5.0 + k * perimeter / config.lamp_count, perimeter);
    P2 p;
    if (u < 2 * hx)
      p = P2(-hx + u, hy - 0.5);
    else if ((u -= 2 * hx) < 2 * hy)
      p = P2(hx - 0.5, hy - u);
    else if ((u -= 2 * hy) < 2 * hx)
      p = P2(hx - u, -hy + 0.5);
    else
      p = P2(-hx + 0.5, -hy + (u - 2 * hx));
    taken.emplace_back(p, 0.5);
    props.lamp(pose_xy_yaw(p.x(), p.y(), kWalkZ, 0));
  }
  for (double sx : {-1.0, 1.0}) {
    for (double sy : {-1.0, 1.0}) {
      const P2 p(sx * (hx - 0.4), sy * (hy - 1.5));
      taken.emplace_back(p, 0.5);
      props.sign(pose_xy_yaw(p.x(), p.y(), kWalkZ, sx > 0 ? 0 : kPi));
    }
  }
  // Pedestrians on the paths and sidewalks.
  SplitMix people_rng(config.seed, kPeople);
  for (int placed = 0, tries = 0; placed < config.pedestrian_count && tries < 1000; ++tries) {
    const P2 p = people_rng.point(-X1, X1, -Y1, Y1);
    const auto layer = ground.layer_at(p);
    if ((layer != kPaving && layer != kSidewalk) || !free(p, 0.6)) continue;
    taken.emplace_back(p, 0.6);
    const double yaw = people_rng.uniform(0, 2 * kPi);  // before the shape: see SplitMix::point
    props.pedestrian(people_rng.below(Props::kPedestrianShapes),
                     pose_xy_yaw(p.x(), p.y(), ground.height_at(p), yaw));
    ++placed;
  }
  return builder.take();
}

void StreetCanyonConfig::validate() const {
  check_range("street_canyon", "length_m", length_m, 30, 500);
  check_range("street_canyon", "street_width_m", street_width_m, 5, 20);
  check_range("street_canyon", "sidewalk_width_m", sidewalk_width_m, 1.5, 8);
  check_range("street_canyon", "min_building_height_m", min_building_height_m, 3, 100);
  check_range("street_canyon", "max_building_height_m", max_building_height_m,
              min_building_height_m, 150);
  check_range("street_canyon", "lamp_count", lamp_count, 0, 100);
  check_range("street_canyon", "pedestrian_count", pedestrian_count, 0, 100);
  check_range("street_canyon", "manhole_count", manhole_count, 0, 100);
  check_range("street_canyon", "parked_car_share", parked_car_share, 0, 1);
  check_range("street_canyon", "ground_cell_m", ground_cell_m, 0.05, 1);
}

Scene generate_street_canyon(const StreetCanyonConfig& config) {
  config.validate();
  SceneBuilder builder;
  Props props(builder, config.seed);
  const double hx = config.length_m / 2, hs = config.street_width_m / 2;
  const double Y1 = hs + config.sidewalk_width_m, Y2 = Y1 + 12.0;
  const double cell = config.ground_cell_m;
  const auto asphalt = builder.material("asphalt"), concrete = builder.material("concrete");
  GroundRaster ground(rect(-hx, -Y2, hx, Y2), cell,
                      {.layer = kSidewalk, .material = concrete, .height_m = kWalkZ});
  ground.paint(rect(-hx, -hs, hx, hs), {.layer = kRoad, .material = asphalt, .height_m = kStreetZ});
  SplitMix tile_rng(config.seed, kTiles);
  tiles(ground, tile_rng, kSidewalk, rect(-hx, -Y2, hx, Y2), 0.5, builder.material("tile"), 0.25);
  SplitMix patch_rng(config.seed, kPatches);
  asphalt_patches(ground, patch_rng, builder.material("asphalt_patch"), 8);
  const auto paint = builder.material("white_paint"), yellow = builder.material("yellow_paint");
  const auto iron = builder.material("cast_iron");
  const Street south{{-hx, -hs}, {1, 0}, {0, 1}};
  const Street north{{hx, hs}, {-1, 0}, {0, -1}};
  constexpr double kLane = 2.0;
  SplitMix car_rng(config.seed, kCars);
  parking(ground, props, car_rng, south, 4.0, 2 * hx - 4.0, kLane, config.parked_car_share, paint,
          cell);
  line(ground, north, 2.0, 2 * hx - 2.0, 0.3, 0.15, yellow, cell);  // no parking on this side
  crosswalk(ground, south, hx + 12.0, config.street_width_m, paint);
  SplitMix manhole_rng(config.seed, kManholes);
  for (int placed = 0, tries = 0; placed < config.manhole_count && tries < 1000; ++tries) {
    const P2 c = manhole_rng.point(-hx, hx, -hs + kLane + 0.5, hs - 0.5);
    if (ground.material_at(c) == paint) continue;
    manhole(ground, iron, c);
    ++placed;
  }
  ground.emit(builder, ground_layers());

  // Tall, continuous facades with balconies on both sides.
  SplitMix building_rng(config.seed, kBuildings);
  for (double side : {-1.0, 1.0}) {
    for (double x = -hx; x < hx - 1e-6;) {
      double width = building_rng.uniform(8.0, 16.0);
      if (hx - (x + width) < 5.0) width = hx - x;
      props.building(
          rect(x, side * Y1, x + width, side * Y2),
          building_rng.uniform(config.min_building_height_m, config.max_building_height_m),
          side > 0 ? kFaceMinusY : kFacePlusY, building_rng, true);
      x += width;
    }
  }
  for (int k = 0; k < config.lamp_count; ++k) {
    const double x = -hx + (k + 0.5) * 2 * hx / config.lamp_count;
    props.lamp(pose_xy_yaw(x, hs + 0.5, kWalkZ, 0));
  }
  props.sign(pose_xy_yaw(hx - 12.0 - 2.5, -hs - 0.5, kWalkZ, kPi));
  SplitMix people_rng(config.seed, kPeople);
  for (int k = 0; k < config.pedestrian_count; ++k) {
    const double side = people_rng.chance(0.5) ? 1.0 : -1.0;
    const double x = people_rng.uniform(-hx + 2, hx - 2);
    const double y = side * (hs + people_rng.uniform(1.0, config.sidewalk_width_m - 0.4));
    const double yaw = people_rng.uniform(0, 2 * kPi);  // before the shape: see SplitMix::point
    props.pedestrian(people_rng.below(Props::kPedestrianShapes), pose_xy_yaw(x, y, kWalkZ, yaw));
  }
  return builder.take();
}

}  // namespace zenea::scenes
