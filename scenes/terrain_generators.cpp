#include "scenes/terrain_generators.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <string>

#include "scenes/ground_raster.hpp"
#include "scenes/props.hpp"
#include "sensor_model/errors.hpp"

// The helpers live in their own namespace: the unity build compiles this file with
// plaza_generator.cpp, whose anonymous namespace has names of its own.
namespace zenea::scenes::terrain {
namespace {

constexpr double kPi = std::numbers::pi;
using P2 = Eigen::Vector2d;
using V3 = Eigen::Vector3d;

void check_range(const char* component, const char* field, double value, double lo, double hi) {
  if (!(value >= lo && value <= hi))
    throw ConfigError(std::string(component) + "." + field + " = " + std::to_string(value) +
                      " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}

enum Stream : std::uint64_t { kBuildings = 1, kTrees, kProps };

constexpr double kRoadHalfWidthM = 3.75;  // two 3.5 m lanes and 0.25 m shoulders
constexpr double kLaneOffsetM = 1.75;     // the right-hand lane's centre from the road's
constexpr double kLineWidthM = 0.15;
constexpr double kStraightMps = 5.0, kCornerMps = 3.0;

/// Signed distance from p to the rounded rectangle of half sizes (a, b) and corner radius r.
double rounded_rect_distance(const P2& p, double a, double b, double r) {
  const P2 q = p.cwiseAbs() - P2(a - r, b - r);
  return q.cwiseMax(0.0).norm() + std::min(std::max(q.x(), q.y()), 0.0) - r;
}

/// A point of a polyline with its arc length and left normal.
struct Sample {
  P2 p;
  double s_m = 0;
  P2 left;
  bool corner = false;
};

/// A counter-clockwise rounded rectangle (half sizes a, b, corner radius r), straights every
/// `step_m` or less and `corner_steps` per quarter circle, from (-a + r, -b) eastwards; closed
/// (the last sample is not the first).
std::vector<Sample> rounded_loop(double a, double b, double r, double step_m, int corner_steps) {
  std::vector<Sample> out;
  const auto straight = [&](const P2& from, const P2& to) {
    const int n = std::max(1, static_cast<int>(std::ceil((to - from).norm() / step_m)));
    const P2 left = P2(-(to - from).y(), (to - from).x()).normalized();
    for (int k = 0; k < n; ++k)
      out.push_back({from + (to - from) * (static_cast<double>(k) / n), 0, left, false});
  };
  const auto corner = [&](const P2& centre, double from_rad) {
    for (int k = 0; k < corner_steps; ++k) {
      const double angle = from_rad + (kPi / 2) * k / corner_steps;
      const P2 radial(std::cos(angle), std::sin(angle));
      out.push_back({centre + r * radial, 0, -radial, true});
    }
  };
  straight({-a + r, -b}, {a - r, -b});
  corner({a - r, -b + r}, -kPi / 2);
  straight({a, -b + r}, {a, b - r});
  corner({a - r, b - r}, 0);
  straight({a - r, b}, {-a + r, b});
  corner({-a + r, b - r}, kPi / 2);
  straight({-a, b - r}, {-a, -b + r});
  corner({-a + r, -b + r}, kPi);
  for (std::size_t i = 1; i < out.size(); ++i)
    out[i].s_m = out[i - 1].s_m + (out[i].p - out[i - 1].p).norm();
  return out;
}

/// The route on the loop (a, b, r): 5 m/s on the straights, `corner_mps` round the corners,
/// starting at the sample nearest `start`.
Route loop_route(double a, double b, double r, const P2& start, double corner_mps) {
  auto samples = rounded_loop(a, b, r, 2.0, 8);
  const auto nearest = std::min_element(samples.begin(), samples.end(), [&](auto& u, auto& v) {
    return (u.p - start).squaredNorm() < (v.p - start).squaredNorm();
  });
  std::rotate(samples.begin(), nearest, samples.end());
  Route route;
  route.closed = true;
  for (const auto& s : samples)
    route.waypoints.push_back({s.p.x(), s.p.y(), s.corner ? corner_mps : kStraightMps});
  route.waypoints.front().speed_mps = kStraightMps;
  route.validate();
  return route;
}

/// A road along `centre` (closed if `closed`): asphalt with white edge lines and, if
/// `centre_dash_m` > 0, a dashed centre line (dash and gap of that length; 0: continuous),
/// the asphalt split into strips at most `max_strip_m` wide so that it follows curved ground.
/// `z_of(c, p)` is the surface's height at p on the cross-section through the centre sample c.
struct RoadStyle {
  double centre_dash_m = 4.0;  // < 0: no centre line
  double max_strip_m = 1.0;
};

void road(MeshBuilder& mesh, SceneBuilder& builder, const std::vector<Sample>& centre, bool closed,
          const RoadStyle& style, const std::function<double(const Sample&, const P2&)>& z_of) {
  const auto asphalt = builder.material("asphalt"), paint = builder.material("white_paint");
  const double w = kRoadHalfWidthM, half_line = kLineWidthM / 2;
  std::vector<double> offsets = {-w, -w + kLineWidthM};
  const auto fill = [&](double to) {
    const double from = offsets.back();
    const int n = std::max(1, static_cast<int>(std::ceil((to - from) / style.max_strip_m)));
    for (int k = 1; k <= n; ++k) offsets.push_back(from + (to - from) * k / n);
  };
  const bool centre_line = style.centre_dash_m >= 0;
  std::size_t centre_band = 0;  // none: band 0 is an edge line
  if (centre_line) {
    fill(-half_line);
    centre_band = offsets.size() - 1;
    offsets.push_back(half_line);
  }
  fill(w - kLineWidthM);
  offsets.push_back(w);
  const std::size_t n = centre.size(), segments = closed ? n : n - 1;
  for (std::size_t i = 0; i < segments; ++i) {
    const Sample& c0 = centre[i];
    const Sample& c1 = centre[(i + 1) % n];
    const double s_mid = c0.s_m + 0.5 * (c1.p - c0.p).norm();
    const bool dash =
        centre_line && (style.centre_dash_m == 0 ||
                        std::fmod(s_mid, 2 * style.centre_dash_m) < style.centre_dash_m);
    for (std::size_t k = 0; k + 1 < offsets.size(); ++k) {
      const double o0 = offsets[k], o1 = offsets[k + 1];
      const bool edge = k == 0 || k + 2 == offsets.size();
      const auto material = edge || (k == centre_band && dash) ? paint : asphalt;
      const auto at = [&](const Sample& c, double o) {
        const P2 p = c.p + o * c.left;
        return V3(p.x(), p.y(), z_of(c, p));
      };
      // Counter-clockwise seen from above: right to left across, forward along.
      mesh.quad(at(c0, o0), at(c1, o0), at(c1, o1), at(c0, o1), material);
    }
  }
}

/// A heightfield z(x, y) over `box` in cells of `cell_m`, two triangles a cell, into `keep`'s
/// mesh for the cells `keep` returns an index for (-1: none), material `material_of(cell)`.
void heightfield(const Eigen::AlignedBox2d& box, double cell_m,
                 const std::function<double(double, double)>& z,
                 const std::function<std::uint32_t(const P2&)>& material_of, MeshBuilder& mesh) {
  const int nx = static_cast<int>(std::ceil(box.sizes().x() / cell_m));
  const int ny = static_cast<int>(std::ceil(box.sizes().y() / cell_m));
  const auto at = [&](int i, int j) {
    const double x = box.min().x() + i * cell_m, y = box.min().y() + j * cell_m;
    return V3(x, y, z(x, y));
  };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const P2 centre = box.min() + cell_m * P2(i + 0.5, j + 0.5);
      mesh.quad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1), material_of(centre));
    }
}

void place_at_identity(SceneBuilder& builder, MeshBuilder& mesh, SceneObject object) {
  builder.place(builder.add_mesh(mesh.take()), std::move(object), Eigen::Isometry3d::Identity());
}

// ---- Hills ----------------------------------------------------------------------------------

double hills_amplitude_x(const HillsConfig& c) {
  return c.max_grade_x * c.wavelength_x_m / (2 * kPi);
}
double hills_amplitude_y(const HillsConfig& c) {
  return c.max_grade_y * c.wavelength_y_m / (2 * kPi);
}

double hills_z(const HillsConfig& c, double x, double y) {
  return hills_amplitude_x(c) * std::cos(2 * kPi * x / c.wavelength_x_m) +
         hills_amplitude_y(c) * std::cos(2 * kPi * y / c.wavelength_y_m);
}

constexpr double kHillsCornerM = 12.0;
constexpr double kRoadAboveTerrainM = 0.03;
constexpr double kHillsRoadFacetM = 0.25;

Scene hills(const HillsConfig& config) {
  config.validate();
  SceneBuilder builder;
  Props props(builder, config.seed);
  // The route's lane lies on x = +-a and y = +-b, where the terrain has no cross-slope.
  const double a = config.wavelength_x_m, b = config.wavelength_y_m;
  const double ra = a - kLaneOffsetM, rb = b - kLaneOffsetM, rr = kHillsCornerM - kLaneOffsetM;
  const auto z = [&](double x, double y) { return hills_z(config, x, y); };
  MeshBuilder road_mesh("road");
  // Facets of kHillsRoadFacetM: the truth under the car is the mean of the facets' normals under
  // its wheels (docs/ground-truth-format.md), which on the 64 m crests of 1 m facets stepped by
  // 0.3-0.4 deg as a wheel crossed an edge (0.09 deg median from the smooth road's plane).
  road(road_mesh, builder,
       rounded_loop(ra, rb, rr, kHillsRoadFacetM, static_cast<int>(24 / kHillsRoadFacetM)), true,
       {.max_strip_m = kHillsRoadFacetM},
       [&](const Sample&, const P2& p) { return z(p.x(), p.y()) + kRoadAboveTerrainM; });
  place_at_identity(builder, road_mesh, {"ground.road.drivable", SemanticClass::kGround, true});
  const Eigen::AlignedBox2d extent(P2(-a - 30, -b - 30), P2(a + 30, b + 30));
  const auto grass = builder.material("grass"), soil = builder.material("soil");
  SplitMix patch_rng(config.seed, kProps);
  std::vector<std::pair<P2, double>> soil_patches;  // bare earth here and there
  for (int k = 0; k < 30; ++k) {
    const P2 c =
        patch_rng.point(extent.min().x(), extent.max().x(), extent.min().y(), extent.max().y());
    soil_patches.emplace_back(c, patch_rng.uniform(2.0, 6.0));
  }
  MeshBuilder terrain("terrain");
  heightfield(
      extent, config.ground_cell_m, z,
      [&](const P2& p) {
        for (const auto& [c, r] : soil_patches)
          if ((p - c).norm() < r) return soil;
        return grass;
      },
      terrain);
  place_at_identity(builder, terrain, {"ground.terrain", SemanticClass::kGround, false});

  // Houses beside the straights, facing the road, their base sunk below the lowest corner.
  const auto off_road = [&](const P2& p, double clearance) {
    return std::abs(rounded_rect_distance(p, ra, rb, rr)) > kRoadHalfWidthM + clearance;
  };
  std::vector<Eigen::AlignedBox2d> footprints;
  SplitMix building_rng(config.seed, kBuildings);
  for (int placed = 0, tries = 0; placed < config.building_count && tries < 1000; ++tries) {
    const bool along_x = building_rng.chance(0.5);
    const double side = building_rng.chance(0.5) ? 1.0 : -1.0;     // which straight
    const double outward = building_rng.chance(0.5) ? 1.0 : -1.0;  // outside or inside the loop
    const double along = building_rng.uniform(-0.7, 0.7) * (along_x ? ra : rb);
    const double depth = building_rng.uniform(7.0, 10.0), width = building_rng.uniform(8.0, 12.0);
    const double gap = building_rng.uniform(4.0, 8.0);
    const double height = building_rng.uniform(5.0, 10.0);
    const double near = (along_x ? rb : ra) + outward * (kRoadHalfWidthM + gap);
    const double far = near + outward * depth;
    const double across0 = side * std::min(near, far), across1 = side * std::max(near, far);
    const P2 lo = along_x ? P2(along - width / 2, std::min(across0, across1))
                          : P2(std::min(across0, across1), along - width / 2);
    const P2 hi = along_x ? P2(along + width / 2, std::max(across0, across1))
                          : P2(std::max(across0, across1), along + width / 2);
    const Eigen::AlignedBox2d footprint(lo, hi);
    bool clear = true;
    for (const auto& other : footprints) clear = clear && other.exteriorDistance(footprint) > 3.0;
    for (const auto& corner : {lo, hi, P2(lo.x(), hi.y()), P2(hi.x(), lo.y())})
      clear = clear && off_road(corner, 2.0) && extent.contains(corner);
    if (!clear) continue;
    double z_lo = 1e9, z_hi = -1e9;
    for (double u = 0; u <= 1.0; u += 0.25)
      for (double v = 0; v <= 1.0; v += 0.25) {
        const double h = z(lo.x() + u * (hi.x() - lo.x()), lo.y() + v * (hi.y() - lo.y()));
        z_lo = std::min(z_lo, h);
        z_hi = std::max(z_hi, h);
      }
    // The face towards the road: the road is towards -outward * side across the straight.
    const bool road_at_minus = side * outward > 0;
    const unsigned faces = along_x ? (road_at_minus ? kFaceMinusY : kFacePlusY)
                                   : (road_at_minus ? kFaceMinusX : kFacePlusX);
    props.building(footprint, height + (z_hi - z_lo) + 0.5, faces, building_rng, false, z_lo - 0.5);
    footprints.push_back(footprint);
    ++placed;
  }
  SplitMix tree_rng(config.seed, kTrees);
  for (int placed = 0, tries = 0; placed < config.tree_count && tries < 2000; ++tries) {
    const P2 p = tree_rng.point(extent.min().x() + 3, extent.max().x() - 3, extent.min().y() + 3,
                                extent.max().y() - 3);
    const double yaw = tree_rng.uniform(0, 2 * kPi);
    const int shape = tree_rng.below(Props::kTreeShapes);
    bool clear = off_road(p, 3.0);
    for (const auto& f : footprints) clear = clear && f.exteriorDistance(p) > 3.0;
    if (!clear) continue;
    props.tree(shape, pose_xy_yaw(p.x(), p.y(), z(p.x(), p.y()) - 0.1, yaw));
    ++placed;
  }
  return builder.take();
}

// ---- Tunnel ---------------------------------------------------------------------------------

constexpr double kWalkwayHeightM = 0.15;

Scene tunnel(const TunnelConfig& config) {
  config.validate();
  SceneBuilder builder;
  const double hl = config.length_m / 2, x_end = hl + config.approach_m;
  const double w = kRoadHalfWidthM, wall_y = w + config.walkway_width_m, h = config.height_m;
  // Road segments of one dash each when dashed (a segment is all paint or all asphalt).
  const double step_m = config.centre_dash_m > 0 ? config.centre_dash_m : 10.0;
  std::vector<Sample> centre;
  for (double x = -x_end; x <= x_end + 1e-9; x += step_m)
    centre.push_back({P2(x, 0), x + x_end, P2(0, 1), false});
  if (centre.back().p.x() < x_end - 1e-9)
    centre.push_back({P2(x_end, 0), 2 * x_end, P2(0, 1), false});
  MeshBuilder road_mesh("road");
  road(road_mesh, builder, centre, false, {.centre_dash_m = config.centre_dash_m},
       [](const Sample&, const P2&) { return 0.0; });
  place_at_identity(builder, road_mesh, {"ground.road.drivable", SemanticClass::kGround, true});

  const auto concrete = builder.material("concrete"), light = builder.material("concrete_light");
  const auto tile = builder.material("tile");
  MeshBuilder walkways("walkways"), shell("tunnel");
  for (double x = -hl; x < hl - 1e-9; x += 10.0) {
    const double x1 = std::min(hl, x + 10.0);
    for (const double side : {-1.0, 1.0}) {
      const double y0 = side * w, y1 = side * wall_y;
      // Walkway top and its kerb, facing the road.
      const auto top = [&](double px, double py) { return V3(px, py, kWalkwayHeightM); };
      const auto floor = [&](double px, double py) { return V3(px, py, 0.0); };
      if (side > 0) {
        walkways.quad(top(x, y0), top(x1, y0), top(x1, y1), top(x, y1), concrete);
        walkways.quad(floor(x, y0), floor(x1, y0), top(x1, y0), top(x, y0), concrete);
      } else {
        walkways.quad(top(x, y1), top(x1, y1), top(x1, y0), top(x, y0), concrete);
        walkways.quad(floor(x1, y0), floor(x, y0), top(x, y0), top(x1, y0), concrete);
      }
      // The wall, tiled to 2.5 m, then bare concrete, facing into the tunnel.
      for (const auto& [z0, z1, material] :
           {std::tuple{kWalkwayHeightM, 2.5, tile}, std::tuple{2.5, h, light}}) {
        const V3 a(x, y1, z0), b(x1, y1, z0), c(x1, y1, z1), d(x, y1, z1);
        if (side > 0)
          shell.quad(a, b, c, d, material);  // facing -y
        else
          shell.quad(b, a, d, c, material);  // facing +y
      }
    }
    // The ceiling, facing down.
    shell.quad(V3(x, -wall_y, h), V3(x, wall_y, h), V3(x1, wall_y, h), V3(x1, -wall_y, h),
               concrete);
  }
  // Portals: a wall round each opening, 1 m thick, outside the tunnel.
  constexpr double kPortalHalfWidthM = 20.0, kPortalTopM = 4.0;
  for (const double side : {-1.0, 1.0}) {
    const double x0 = side > 0 ? hl : -hl - 1.0, x1 = x0 + 1.0;
    shell.box(V3(x0, -kPortalHalfWidthM, 0), V3(x1, -wall_y, h + kPortalTopM), concrete);
    shell.box(V3(x0, wall_y, 0), V3(x1, kPortalHalfWidthM, h + kPortalTopM), concrete);
    shell.box(V3(x0, -wall_y, h), V3(x1, wall_y, h + kPortalTopM), concrete);
  }
  place_at_identity(builder, walkways, {"ground.walkway", SemanticClass::kGround, false});
  place_at_identity(builder, shell, {"building.tunnel", SemanticClass::kBuilding, false});
  // Grass beside the approaches, 2 cm below the road.
  const auto grass = builder.material("grass");
  MeshBuilder verge("verge");
  for (const double sx : {-1.0, 1.0}) {
    const double x0 = sx > 0 ? hl : -x_end, x1 = sx > 0 ? x_end : -hl;
    for (const double sy : {-1.0, 1.0}) {
      const double y0 = sy > 0 ? w : -40.0, y1 = sy > 0 ? 40.0 : -w;
      verge.quad(V3(x0, y0, -0.02), V3(x1, y0, -0.02), V3(x1, y1, -0.02), V3(x0, y1, -0.02), grass);
    }
  }
  place_at_identity(builder, verge, {"ground.verge", SemanticClass::kGround, false});
  return builder.take();
}

// ---- Open field -----------------------------------------------------------------------------

constexpr double kTrackA = 60.0, kTrackB = 40.0, kTrackCornerM = 12.0, kTrackHalfWidthM = 2.5;

Scene open_field(const OpenFieldConfig& config) {
  config.validate();
  SceneBuilder builder;
  Props props(builder, config.seed);
  const double hs = config.size_m / 2;
  const Eigen::AlignedBox2d extent(P2(-hs, -hs), P2(hs, hs));
  GroundRaster ground(extent, config.ground_cell_m,
                      {.layer = 0, .material = builder.material("grass"), .height_m = 0.0f});
  ground.paint(extent, {.material = builder.material("soil")}, [](const P2& p) {
    return std::abs(rounded_rect_distance(p, kTrackA, kTrackB, kTrackCornerM)) < kTrackHalfWidthM;
  });
  // Nothing is marked drivable: the field is found drivable by its geometry.
  ground.emit(builder, {{"ground.field", SemanticClass::kGround, false}});

  SplitMix rng(config.seed, kProps);
  std::vector<std::pair<P2, double>> taken;
  const auto free_spot = [&](const P2& p, double radius) {
    if (std::abs(rounded_rect_distance(p, kTrackA, kTrackB, kTrackCornerM)) <
        kTrackHalfWidthM + 3.0 + radius)
      return false;
    for (const auto& [q, r] : taken)
      if ((p - q).norm() < r + radius) return false;
    return true;
  };
  const auto place = [&](double radius, const std::function<void(const P2&, double)>& put) {
    for (int tries = 0; tries < 500; ++tries) {
      const P2 p = rng.point(-hs + 10, hs - 10, -hs + 10, hs - 10);
      const double yaw = rng.uniform(0, 2 * kPi);
      if (!free_spot(p, radius)) continue;
      taken.emplace_back(p, radius);
      put(p, yaw);
      return;
    }
  };
  // A shed inside the track, trees, hay bales and wooden posts scattered over the field.
  place(6.0, [&](const P2& p, double) {
    props.building(Eigen::AlignedBox2d(p - P2(4, 3), p + P2(4, 3)), 3.5, kFaceMinusY, rng);
  });
  for (int k = 0; k < config.tree_count; ++k)
    place(3.0, [&](const P2& p, double yaw) {
      props.tree(k % Props::kTreeShapes, pose_xy_yaw(p.x(), p.y(), 0, yaw));
    });
  const auto hay = builder.material("grass"), wood = builder.material("wood");
  MeshBuilder bale("hay_bale");
  bale.frustum(V3(0, -0.6, 0.75), V3(0, 0.6, 0.75), 0.75, 0.75, 12, hay);
  const auto bale_mesh = builder.add_mesh(bale.take());
  for (int k = 0; k < config.bale_count; ++k)
    place(1.5, [&](const P2& p, double yaw) {
      builder.place(bale_mesh, {"other.hay_bale." + std::to_string(k), SemanticClass::kOther},
                    pose_xy_yaw(p.x(), p.y(), 0, yaw));
    });
  MeshBuilder post("post");
  post.box(V3(-0.08, -0.08, 0), V3(0.08, 0.08, 1.3), wood);
  const auto post_mesh = builder.add_mesh(post.take());
  for (int k = 0; k < config.post_count; ++k)
    place(0.5, [&](const P2& p, double yaw) {
      builder.place(post_mesh,
                    {"street_furniture.post." + std::to_string(k), SemanticClass::kStreetFurniture},
                    pose_xy_yaw(p.x(), p.y(), 0, yaw));
    });
  return builder.take();
}

// ---- Interchange ----------------------------------------------------------------------------

constexpr double kLoopA = 90.0, kLoopB = 90.0, kLoopCornerM = 10.0;

double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

double ramp_z(const InterchangeConfig& c, double y) {
  const double from_deck = std::abs(y) - c.deck_length_m / 2;
  return c.deck_height_m * (1 - smoothstep(from_deck / c.ramp_length_m));
}

Scene interchange(const InterchangeConfig& config) {
  config.validate();
  SceneBuilder builder;
  Props props(builder, config.seed);
  const double ra = kLoopA - kLaneOffsetM, rb = kLoopB - kLaneOffsetM;
  const double rr = kLoopCornerM - kLaneOffsetM, w = kRoadHalfWidthM;
  const double west_x = -ra, H = config.deck_height_m;
  const double deck_y = config.deck_length_m / 2, ramp_end_y = deck_y + config.ramp_length_m;
  // The loop road, rising on its west side; the through road along y = 0 on the ground,
  // passing under the deck and meeting the loop's east side at grade (where the loop's road
  // covers the crossing).
  MeshBuilder roads("roads");
  road(roads, builder, rounded_loop(ra, rb, rr, 1.0, 16), true, {},
       [&](const Sample& c, const P2&) {
         return !c.corner && c.p.x() < 0 && std::abs(c.p.x() - west_x) < 1e-6
                    ? ramp_z(config, c.p.y())
                    : 0.0;
       });
  constexpr double kThroughEndM = 140.0;
  for (const auto& [x0, x1] : {std::pair{-kThroughEndM, ra - w}, std::pair{ra + w, kThroughEndM}}) {
    std::vector<Sample> centre;
    const int n = static_cast<int>(std::ceil((x1 - x0) / 10.0));
    for (int k = 0; k <= n; ++k) {
      const double x = x0 + (x1 - x0) * k / n;
      centre.push_back({P2(x, 0), x - x0, P2(0, 1), false});
    }
    road(roads, builder, centre, false, {}, [](const Sample&, const P2&) { return 0.0; });
  }
  place_at_identity(builder, roads, {"ground.road.drivable", SemanticClass::kGround, true});

  // Embankment walls with parapets along the ramps, the deck slab, its parapets, abutments and
  // piers.
  const auto concrete = builder.material("concrete"), light = builder.material("concrete_light");
  MeshBuilder bridge("overpass");
  constexpr double kWallM = 0.3, kParapetM = 1.0, kDeckThicknessM = 1.0;
  for (double y = -ramp_end_y; y < ramp_end_y - 1e-9; y += 2.0) {
    const double y1 = std::min(ramp_end_y, y + 2.0);
    const bool deck = std::abs(y + 1.0) < deck_y;
    const double top = std::max(ramp_z(config, y), ramp_z(config, y1)) + kParapetM;
    const double bottom = deck ? H - kDeckThicknessM : -0.05;
    for (const double side : {-1.0, 1.0}) {
      const double x_in = west_x + side * w, x_out = west_x + side * (w + kWallM);
      bridge.box(V3(std::min(x_in, x_out), y, bottom), V3(std::max(x_in, x_out), y1, top),
                 deck ? light : concrete);
    }
  }
  bridge.box(V3(west_x - w, -deck_y, H - kDeckThicknessM), V3(west_x + w, deck_y, H - 0.02), light);
  for (const double side : {-1.0, 1.0}) {  // abutments: the embankments' end faces
    const double y_face = side * deck_y, y_back = side * (deck_y + 0.5);
    bridge.box(V3(west_x - w - kWallM, std::min(y_face, y_back), -0.05),
               V3(west_x + w + kWallM, std::max(y_face, y_back), H - kDeckThicknessM), concrete);
    for (const double sx : {-1.0, 1.0})
      bridge.box(V3(west_x + sx * 2.5 - 0.6, side * 9.0 - 0.6, -0.05),
                 V3(west_x + sx * 2.5 + 0.6, side * 9.0 + 0.6, H - kDeckThicknessM), concrete);
  }
  place_at_identity(builder, bridge, {"building.overpass", SemanticClass::kBuilding, false});

  // Grass under everything, 5 cm below the roads.
  const auto grass = builder.material("grass");
  MeshBuilder lawn("grass");
  for (double x = -150; x < 150; x += 30)
    for (double y = -130; y < 130; y += 26)
      lawn.quad(V3(x, y, -0.05), V3(x + 30, y, -0.05), V3(x + 30, y + 26, -0.05),
                V3(x, y + 26, -0.05), grass);
  place_at_identity(builder, lawn, {"ground.grass", SemanticClass::kGround, false});

  // Lamp posts along the through road; trees and buildings on the grass, clear of the roads.
  for (double x = -130; x <= 130; x += 30)
    if (std::abs(x - west_x) > 12 && std::abs(x - ra) > 12)
      props.lamp(pose_xy_yaw(x, w + 1.5, 0, 0));
  const auto clear_of_roads = [&](const P2& p, double margin) {
    return std::abs(rounded_rect_distance(p, ra, rb, rr)) > w + kWallM + margin &&
           std::abs(p.y()) > w + margin;
  };
  std::vector<Eigen::AlignedBox2d> footprints;
  SplitMix building_rng(config.seed, kBuildings);
  for (int placed = 0, tries = 0; placed < config.building_count && tries < 1000; ++tries) {
    const P2 c = building_rng.point(-135, 135, -120, 120);
    const double half_y = building_rng.uniform(5, 10);  // drawn first, as SplitMix::point says
    const P2 half(building_rng.uniform(5, 10), half_y);
    const double height = building_rng.uniform(6, 18);
    const Eigen::AlignedBox2d footprint(c - half, c + half);
    bool clear = true;
    for (const P2& corner : {P2(c - half), P2(c + half), P2(c.x() - half.x(), c.y() + half.y()),
                             P2(c.x() + half.x(), c.y() - half.y())})
      clear = clear && clear_of_roads(corner, 4.0);
    clear = clear && clear_of_roads(c, half.norm() + 4.0);
    for (const auto& other : footprints) clear = clear && other.exteriorDistance(footprint) > 4;
    if (!clear) continue;
    props.building(footprint, height, kFaceMinusX | kFacePlusX | kFaceMinusY | kFacePlusY,
                   building_rng);
    footprints.push_back(footprint);
    ++placed;
  }
  SplitMix tree_rng(config.seed, kTrees);
  for (int placed = 0, tries = 0; placed < config.tree_count && tries < 2000; ++tries) {
    const P2 p = tree_rng.point(-140, 140, -125, 125);
    const double yaw = tree_rng.uniform(0, 2 * kPi);
    const int shape = tree_rng.below(Props::kTreeShapes);
    bool clear = clear_of_roads(p, 3.0);
    for (const auto& f : footprints) clear = clear && f.exteriorDistance(p) > 3.0;
    if (!clear) continue;
    props.tree(shape, pose_xy_yaw(p.x(), p.y(), -0.05, yaw));
    ++placed;
  }
  return builder.take();
}

}  // namespace
}  // namespace zenea::scenes::terrain

namespace zenea::scenes {

void HillsConfig::validate() const {
  terrain::check_range("hills", "wavelength_x_m", wavelength_x_m, 40, 400);
  terrain::check_range("hills", "wavelength_y_m", wavelength_y_m, 40, 400);
  terrain::check_range("hills", "max_grade_x", max_grade_x, 0, 0.6);
  terrain::check_range("hills", "max_grade_y", max_grade_y, 0, 0.6);
  terrain::check_range("hills", "building_count", building_count, 0, 200);
  terrain::check_range("hills", "tree_count", tree_count, 0, 1000);
  terrain::check_range("hills", "ground_cell_m", ground_cell_m, 0.25, 5);
}

Scene generate_hills(const HillsConfig& config) { return terrain::hills(config); }

double hills_height_m(const HillsConfig& config, double x_m, double y_m) {
  return terrain::hills_z(config, x_m, y_m);
}

Route default_hills_route(const HillsConfig& config) {
  config.validate();
  // The steepest climb of the south straight, eastwards: d/dx of A cos(2 pi x / L) is largest
  // at x = -L / 4.
  return terrain::loop_route(config.wavelength_x_m, config.wavelength_y_m, terrain::kHillsCornerM,
                             {-config.wavelength_x_m / 4, -config.wavelength_y_m},
                             terrain::kCornerMps);
}

void TunnelConfig::validate() const {
  terrain::check_range("tunnel", "length_m", length_m, 50, 2000);
  terrain::check_range("tunnel", "walkway_width_m", walkway_width_m, 0.5, 3);
  terrain::check_range("tunnel", "height_m", height_m, 4, 12);
  terrain::check_range("tunnel", "approach_m", approach_m, 20, 200);
  if (centre_dash_m != 0) terrain::check_range("tunnel", "centre_dash_m", centre_dash_m, 0.5, 10);
}

Scene generate_tunnel(const TunnelConfig& config) { return terrain::tunnel(config); }

Route default_tunnel_route(const TunnelConfig& config) {
  config.validate();
  const double x0 = -config.length_m / 2 - 15.0, x1 = config.length_m / 2 + 15.0;
  const double y = -terrain::kLaneOffsetM;
  Route route;
  const int n = static_cast<int>(std::ceil((x1 - x0) / 5.0));
  for (int k = 0; k <= n; ++k)
    route.waypoints.push_back({x0 + (x1 - x0) * k / n, y, k == n ? 0.0 : terrain::kStraightMps});
  route.validate();
  return route;
}

void OpenFieldConfig::validate() const {
  terrain::check_range("open_field", "size_m", size_m, 160, 1000);
  terrain::check_range("open_field", "tree_count", tree_count, 0, 100);
  terrain::check_range("open_field", "bale_count", bale_count, 0, 100);
  terrain::check_range("open_field", "post_count", post_count, 0, 100);
  terrain::check_range("open_field", "ground_cell_m", ground_cell_m, 0.25, 5);
}

Scene generate_open_field(const OpenFieldConfig& config) { return terrain::open_field(config); }

Route default_open_field_route(const OpenFieldConfig& config) {
  config.validate();
  return terrain::loop_route(terrain::kTrackA, terrain::kTrackB, terrain::kTrackCornerM,
                             {0, -terrain::kTrackB}, 4.0);
}

void InterchangeConfig::validate() const {
  terrain::check_range("interchange", "deck_height_m", deck_height_m, 5, 12);
  terrain::check_range("interchange", "ramp_length_m", ramp_length_m, 40, 60);
  terrain::check_range("interchange", "deck_length_m", deck_length_m, 20, 40);
  terrain::check_range("interchange", "tree_count", tree_count, 0, 200);
  terrain::check_range("interchange", "building_count", building_count, 0, 50);
}

Scene generate_interchange(const InterchangeConfig& config) { return terrain::interchange(config); }

double interchange_ramp_height_m(const InterchangeConfig& config, double y_m) {
  return terrain::ramp_z(config, y_m);
}

Route default_interchange_route(const InterchangeConfig& config) {
  config.validate();
  // On the north side, 10 m before the corner into the ramp down the west side.
  return terrain::loop_route(terrain::kLoopA, terrain::kLoopB, terrain::kLoopCornerM,
                             {-terrain::kLoopA + terrain::kLoopCornerM + 10, terrain::kLoopB},
                             terrain::kCornerMps);
}

}  // namespace zenea::scenes
