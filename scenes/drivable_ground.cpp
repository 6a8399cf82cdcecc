#include "scenes/drivable_ground.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <numeric>

#include "scenes/scene_rules.hpp"
#include "scenes/surface_index.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::scenes {
namespace {

struct Candidate {
  WorldTriangle t;
  Eigen::Vector2d lo, hi;  // xy bounds
  double z_lo, z_hi;
};

double area_of(const WorldTriangle& t) { return 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).norm(); }

/// Height of the plane through `t` at `p` (t must not be vertical).
double plane_z(const WorldTriangle& t, const Eigen::Vector2d& p) {
  const Eigen::Vector3d n = (t[1] - t[0]).cross(t[2] - t[0]);
  return t[0].z() - (n.x() * (p.x() - t[0].x()) + n.y() * (p.y() - t[0].y())) / n.z();
}

/// A's xy footprint clipped to B's grown by `gap_m` (Sutherland-Hodgman, both convex).
std::vector<Eigen::Vector2d> overlap(const WorldTriangle& a, const WorldTriangle& b, double gap_m) {
  std::vector<Eigen::Vector2d> polygon = {a[0].head<2>(), a[1].head<2>(), a[2].head<2>()};
  const Eigen::Vector2d b0 = b[0].head<2>(), b1 = b[1].head<2>(), b2 = b[2].head<2>();
  const bool ccw = (b1 - b0).x() * (b2 - b0).y() - (b1 - b0).y() * (b2 - b0).x() > 0;
  const std::array<Eigen::Vector2d, 3> corners =
      ccw ? std::array{b0, b1, b2} : std::array{b0, b2, b1};
  for (int e = 0; e < 3 && !polygon.empty(); ++e) {
    const Eigen::Vector2d &p = corners[e], &q = corners[(e + 1) % 3];
    const Eigen::Vector2d d = q - p;
    const double slack = gap_m * d.norm();
    const auto side = [&](const Eigen::Vector2d& x) {
      return d.x() * (x.y() - p.y()) - d.y() * (x.x() - p.x()) + slack;  // >= 0 inside
    };
    std::vector<Eigen::Vector2d> clipped;
    for (std::size_t i = 0; i < polygon.size(); ++i) {
      const Eigen::Vector2d& u = polygon[i];
      const Eigen::Vector2d& v = polygon[(i + 1) % polygon.size()];
      const double su = side(u), sv = side(v);
      if (su >= 0) clipped.push_back(u);
      if ((su >= 0) != (sv >= 0)) clipped.push_back(u + (v - u) * (su / (su - sv)));
    }
    polygon = std::move(clipped);
  }
  return polygon;
}

/// Whether the car can pass between A and B: their footprints touch (within gap_m) somewhere
/// where their heights differ by at most max_step_m.
bool touching(const Candidate& a, const Candidate& b, const DrivableGroundConfig& config) {
  if (std::max(b.z_lo - a.z_hi, a.z_lo - b.z_hi) > config.max_step_m) return false;
  const auto polygon = overlap(a.t, b.t, config.gap_m);
  if (polygon.empty()) return false;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& p : polygon) {
    const double dz = plane_z(a.t, p) - plane_z(b.t, p);
    lo = std::min(lo, dz);
    hi = std::max(hi, dz);
  }
  return (lo <= 0 && hi >= 0) || std::min(std::abs(lo), std::abs(hi)) <= config.max_step_m;
}

struct UnionFind {
  std::vector<std::size_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::size_t find(std::size_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  }
  void join(std::size_t a, std::size_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

/// Joins every pair of touching candidates; a pair is tested once, in the grid cell holding the
/// lower corner of the overlap of their (grown) bounds.
void join_touching(const std::vector<Candidate>& c, const DrivableGroundConfig& config,
                   UnionFind& regions) {
  Eigen::Vector2d lo = c.front().lo, hi = c.front().hi;
  double area = 0;
  for (const auto& k : c) {
    lo = lo.cwiseMin(k.lo);
    hi = hi.cwiseMax(k.hi);
    area += (k.hi - k.lo).prod();
  }
  lo.array() -= config.gap_m;
  hi.array() += config.gap_m;
  const Eigen::Vector2d size = (hi - lo).cwiseMax(1e-3);
  const double cell = uniform_grid_cell_m(area, static_cast<double>(c.size()), size);
  const int nx = std::max(1, static_cast<int>(std::ceil(size.x() / cell)));
  const int ny = std::max(1, static_cast<int>(std::ceil(size.y() / cell)));
  const auto ix = [&](double x) {
    return std::clamp(static_cast<int>((x - lo.x()) / cell), 0, nx - 1);
  };
  const auto iy = [&](double y) {
    return std::clamp(static_cast<int>((y - lo.y()) / cell), 0, ny - 1);
  };
  std::vector<std::vector<std::size_t>> cells(static_cast<std::size_t>(nx) * ny);
  for (std::size_t k = 0; k < c.size(); ++k)
    for (int j = iy(c[k].lo.y() - config.gap_m); j <= iy(c[k].hi.y() + config.gap_m); ++j)
      for (int i = ix(c[k].lo.x() - config.gap_m); i <= ix(c[k].hi.x() + config.gap_m); ++i)
        cells[static_cast<std::size_t>(j) * nx + i].push_back(k);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const auto& members = cells[static_cast<std::size_t>(j) * nx + i];
      for (std::size_t u = 0; u < members.size(); ++u) {
        for (std::size_t v = u + 1; v < members.size(); ++v) {
          const Candidate& a = c[members[u]];
          const Candidate& b = c[members[v]];
          const Eigen::Vector2d corner =
              a.lo.cwiseMax(b.lo) - Eigen::Vector2d::Constant(config.gap_m);
          if (ix(corner.x()) != i || iy(corner.y()) != j) continue;  // tested in another cell
          if ((a.lo.array() > b.hi.array() + 2 * config.gap_m).any() ||
              (b.lo.array() > a.hi.array() + 2 * config.gap_m).any())
            continue;
          if (regions.find(members[u]) != regions.find(members[v]) && touching(a, b, config))
            regions.join(members[u], members[v]);
        }
      }
    }
  }
}

bool in_footprint(const WorldTriangle& t, const Eigen::Vector2d& p) {
  double signs[3];
  for (int e = 0; e < 3; ++e) {
    const Eigen::Vector3d& a = t[e];
    const Eigen::Vector3d& b = t[(e + 1) % 3];
    signs[e] = (b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x());
  }
  return (signs[0] >= 0 && signs[1] >= 0 && signs[2] >= 0) ||
         (signs[0] <= 0 && signs[1] <= 0 && signs[2] <= 0);
}

}  // namespace

void DrivableGroundConfig::validate() const {
  require_config(max_slope_deg > 0 && max_slope_deg < 80, "scene.drivable_max_slope_deg",
                 "in (0, 80) deg");
  require_config(max_step_m >= 0 && max_step_m <= 1, "scene.drivable_max_step_m", "in [0, 1] m");
  require_config(gap_m >= 0 && gap_m <= 1, "scene.drivable_gap_m", "in [0, 1] m");
  for (std::size_t i = 0; i < selectors.size(); ++i)
    require_config(!selectors[i].empty(), "scene.drivable[" + std::to_string(i) + "]",
                   "a non-empty glob");
}

std::string to_string(DrivableGround::Rule rule) {
  switch (rule) {
    case DrivableGround::Rule::kSelectors:
      return "selectors (scene.drivable)";
    case DrivableGround::Rule::kMarked:
      return "marked objects (the naming convention)";
    case DrivableGround::Rule::kGeometry:
      break;
  }
  return "geometry";
}

std::string nothing_drivable_hint(const DrivableGround& ground,
                                  const DrivableGroundConfig& config) {
  char text[600];
  if (ground.rule != DrivableGround::Rule::kGeometry) {
    std::snprintf(text, sizeof text,
                  "the %s hold no triangles there; check the names, or leave scene.drivable out "
                  "to find the ground from the geometry",
                  to_string(ground.rule).c_str());
  } else if (ground.candidate_triangles == 0) {
    std::snprintf(text, sizeof text,
                  "the scene has no upward-facing surface within %.0f deg of level "
                  "(scene.drivable_max_slope_deg) that is ground or unclassified; check the up "
                  "axis (scene.up_axis, --up) and the units (scene.scale_to_m, --scale), or name "
                  "the ground (scene.drivable: [\"Road*\"], or scene.classes)",
                  config.max_slope_deg);
  } else {
    std::snprintf(text, sizeof text,
                  "the scene has %zu upward surfaces in %zu regions (largest %.0f m^2), none "
                  "under the start; move the route's first waypoint onto one (zenea scene info "
                  "lists them), raise scene.drivable_max_step_m (now %.2f m) if kerbs split the "
                  "ground, or name the ground with scene.drivable",
                  ground.candidate_triangles, ground.region_areas_m2.size(),
                  ground.region_areas_m2.empty() ? 0.0 : ground.region_areas_m2.front(),
                  config.max_step_m);
  }
  return text;
}

DrivableGround find_drivable_ground(const Scene& scene, const DrivableGroundConfig& config,
                                    const std::optional<Eigen::Vector2d>& start_xy_m) {
  config.validate();
  DrivableGround ground;
  const auto selected = [&](std::string_view name) {
    return std::any_of(config.selectors.begin(), config.selectors.end(),
                       [&](const std::string& glob) { return glob_match(glob, name); });
  };
  const bool any_marked = std::any_of(scene.objects.begin(), scene.objects.end(),
                                      [](const SceneObject& o) { return o.drivable; });
  ground.rule = !config.selectors.empty() ? DrivableGround::Rule::kSelectors
                : any_marked              ? DrivableGround::Rule::kMarked
                                          : DrivableGround::Rule::kGeometry;
  const double min_up = std::cos(config.max_slope_deg * std::numbers::pi / 180.0);
  std::vector<Candidate> candidates;
  for (const auto& instance : scene.instances) {
    const SceneObject& object = scene.objects.at(instance.object);
    const Mesh& mesh = scene.meshes.at(instance.mesh);
    const bool object_selected = object.drivable || selected(object.name);
    const bool may_be_ground =
        object.semantic == SemanticClass::kGround || object.semantic == SemanticClass::kOther;
    for (std::size_t k = 0; k < mesh.triangles.size(); ++k) {
      const auto& tri = mesh.triangles[k];
      const WorldTriangle t = {instance.T_world_mesh * mesh.vertices_m[tri[0]].cast<double>(),
                               instance.T_world_mesh * mesh.vertices_m[tri[1]].cast<double>(),
                               instance.T_world_mesh * mesh.vertices_m[tri[2]].cast<double>()};
      if (ground.rule != DrivableGround::Rule::kGeometry) {
        const bool by_material = ground.rule == DrivableGround::Rule::kSelectors &&
                                 selected(scene.materials.at(mesh.material_of_triangle.at(k)).name);
        if (object_selected || by_material) ground.triangles.push_back(t);
        continue;
      }
      const Eigen::Vector3d n = (t[1] - t[0]).cross(t[2] - t[0]);
      if (!may_be_ground || n.norm() < 1e-12 || n.z() < min_up * n.norm()) continue;
      Candidate c{t, t[0].head<2>(), t[0].head<2>(), t[0].z(), t[0].z()};
      for (const auto& v : t) {
        c.lo = c.lo.cwiseMin(v.head<2>());
        c.hi = c.hi.cwiseMax(v.head<2>());
        c.z_lo = std::min(c.z_lo, v.z());
        c.z_hi = std::max(c.z_hi, v.z());
      }
      candidates.push_back(c);
    }
  }
  if (ground.rule == DrivableGround::Rule::kGeometry && !candidates.empty()) {
    ground.candidate_triangles = candidates.size();
    UnionFind regions(candidates.size());
    join_touching(candidates, config, regions);
    std::vector<double> region_area(candidates.size(), 0.0);
    for (std::size_t k = 0; k < candidates.size(); ++k)
      region_area[regions.find(k)] += area_of(candidates[k].t);
    for (std::size_t k = 0; k < candidates.size(); ++k)
      if (regions.find(k) == k) ground.region_areas_m2.push_back(region_area[k]);
    std::sort(ground.region_areas_m2.rbegin(), ground.region_areas_m2.rend());
    std::optional<std::size_t> start_region;
    if (start_xy_m) {
      double best_z = -std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k < candidates.size(); ++k) {
        if (!in_footprint(candidates[k].t, *start_xy_m)) continue;
        const double z = plane_z(candidates[k].t, *start_xy_m);
        if (z > best_z) {
          best_z = z;
          start_region = regions.find(k);
        }
      }
    }
    for (std::size_t k = 0; k < candidates.size(); ++k)
      if (!start_xy_m || (start_region && regions.find(k) == *start_region))
        ground.triangles.push_back(candidates[k].t);
  }
  for (const auto& t : ground.triangles) ground.area_m2 += area_of(t);
  return ground;
}

}  // namespace zenea::scenes
