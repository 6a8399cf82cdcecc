#pragma once
// Procedural scenes beyond flat streets (docs/scenes.md): rolling hills with buildings on them, a
// long tunnel (degenerate along its axis), an open field with sparse features and a two-level
// interchange (a ramp up onto an overpass above a road). Seeded and deterministic, z up, each
// with its default route. Their ground is meshed to follow the terrain, not the flat raster of
// the plaza.

#include <cstdint>

#include "scenes/route.hpp"
#include "scenes/scene.hpp"

namespace zenea::scenes {

/// Rolling hills: z = amplitude_x cos(2 pi x / wavelength_x) + amplitude_y cos(2 pi y /
/// wavelength_y), the amplitudes set so that the steepest grade along x is max_grade_x and along
/// y max_grade_y. A road loops round a rounded rectangle over them (on crests or troughs
/// crosswise, so without cross-slope on its straights); houses and trees stand on the slopes.
struct HillsConfig {
  std::uint64_t seed = 1;
  double wavelength_x_m = 80.0;
  double wavelength_y_m = 60.0;
  double max_grade_x = 0.20;  // rise over run: 20 % on the loop's x straights
  double max_grade_y = 0.15;
  int building_count = 14;
  int tree_count = 40;
  double ground_cell_m = 1.0;  // the terrain's grid
  void validate() const;
};

Scene generate_hills(const HillsConfig& config);
/// The terrain's height at (x, y) (the road lies 3 cm above it).
double hills_height_m(const HillsConfig& config, double x_m, double y_m);
/// A counter-clockwise loop on the road (one wavelength out along x and y from the centre),
/// starting on the steepest climb (20 % by default) at 5 m/s, 3 m/s in the corners.
Route default_hills_route(const HillsConfig& config);

/// A straight tunnel: a two-lane road (7.5 m) with continuous edge lines and a centre line,
/// raised walkways, vertical walls and a flat ceiling, the same all along its length
/// (registration along the axis is unconstrained inside, unless the centre line is dashed);
/// short approaches with portals at both ends.
struct TunnelConfig {
  std::uint64_t seed = 1;
  double length_m = 300.0;
  double centre_dash_m = 0.0;  // the centre line's dash and gap length; 0: continuous
  double walkway_width_m = 1.0;
  double height_m = 5.5;
  double approach_m = 25.0;  // open road before and after the portals
  void validate() const;
};

Scene generate_tunnel(const TunnelConfig& config);
/// Through the tunnel in its right-hand lane at 5 m/s, from 15 m before the entrance portal to
/// 15 m past the exit, stopping there.
Route default_tunnel_route(const TunnelConfig& config);

/// A flat field of grass with a dirt track, a shed, a few trees, hay bales and posts: sparse
/// features and nothing marked drivable (the drivable ground is found by its geometry).
struct OpenFieldConfig {
  std::uint64_t seed = 1;
  double size_m = 240.0;  // square
  int tree_count = 6;
  int bale_count = 5;
  int post_count = 8;
  double ground_cell_m = 2.0;
  void validate() const;
};

Scene generate_open_field(const OpenFieldConfig& config);
/// A counter-clockwise loop on the dirt track (120 m x 80 m, 12 m corners) at 5 m/s.
Route default_open_field_route(const OpenFieldConfig& config);

/// A two-level interchange: a loop road whose west side climbs a ramp (smoothstep profile) onto
/// an overpass deck `deck_height_m` up, crossing above a through road along x that passes under
/// it on the ground; embankment walls, parapets and piers; lamp posts, trees and a few buildings.
struct InterchangeConfig {
  std::uint64_t seed = 1;
  double deck_height_m = 6.0;  // road surface of the overpass
  double ramp_length_m = 60.0;
  double deck_length_m = 30.0;
  int tree_count = 20;
  int building_count = 6;
  void validate() const;
};

Scene generate_interchange(const InterchangeConfig& config);
/// The road surface's height along the loop's west side at y (0 away from the ramps).
double interchange_ramp_height_m(const InterchangeConfig& config, double y_m);
/// A counter-clockwise loop: along the ground, then up the ramp, over the deck above the through
/// road and down the other ramp, at 5 m/s (3 m/s in the corners); it starts on the ground before
/// the ramp.
Route default_interchange_route(const InterchangeConfig& config);

}  // namespace zenea::scenes
