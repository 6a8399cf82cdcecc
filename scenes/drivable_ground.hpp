#pragma once
// The ground a car may drive on, found without naming conventions (docs/scenes.md, "Drivable
// ground"). In this order:
//   1. selectors: triangles of objects or materials whose names match a glob of
//      DrivableGroundConfig::selectors (scenario `scene.drivable:`), plus 2;
//   2. marked objects: SceneObject::drivable (the naming convention "ground.road.drivable", glTF
//      extras zenea_drivable);
//   3. geometry, when nothing is marked: upward-facing triangles no steeper than max_slope_deg,
//      of objects that are ground or unclassified, connected to the route's start across steps
//      no higher than max_step_m (kerbs stop the car) - overlapping levels (a road under an
//      overpass) stay apart unless a ramp joins them.

#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "scenes/scene.hpp"

namespace zenea::scenes {

struct DrivableGroundConfig {
  std::vector<std::string> selectors;  // globs (* and ?, case-insensitive) on object/material names
  double max_slope_deg = 35.0;         // steeper triangles are walls, not ground
  double max_step_m = 0.08;            // the highest step the car mounts
  double gap_m = 0.05;                 // triangles this close in xy touch
  void validate() const;               // throws ConfigError naming the field
};

struct DrivableGround {
  enum class Rule : std::uint8_t { kSelectors, kMarked, kGeometry };
  Rule rule = Rule::kGeometry;
  std::vector<WorldTriangle> triangles;  // world frame, for the physics
  double area_m2 = 0.0;                  // their surface area
  /// kGeometry: the connected regions of candidate triangles, largest first (area, m^2); the
  /// triangles above are the region under the start, or all regions without a start.
  std::vector<double> region_areas_m2;
  std::size_t candidate_triangles = 0;  // kGeometry: upward and not too steep
};

std::string to_string(DrivableGround::Rule rule);  // "selectors", "marked objects", "geometry"

/// Why `ground` (found with `config`) is empty and what to do about it, for error messages and
/// `zenea scene info`.
std::string nothing_drivable_hint(const DrivableGround& ground, const DrivableGroundConfig& config);

/// The drivable ground of `scene` by the rules above; `start_xy_m` (the route's first point)
/// picks the region the car starts on: the highest candidate surface above it. Empty when
/// nothing is drivable (the caller says what to do).
DrivableGround find_drivable_ground(const Scene& scene, const DrivableGroundConfig& config,
                                    const std::optional<Eigen::Vector2d>& start_xy_m = {});

}  // namespace zenea::scenes
