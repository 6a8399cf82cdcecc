#pragma once
// Procedural scenes: a garden square in the spirit of the paper's Zenea plaza in Queretaro, and
// a narrow street canyon unlike it. Seeded and deterministic (same config -> same Scene, hence
// the same glTF bytes). World frame: z up, origin at the scene centre, street level z = 0.
// Layout and object names in docs/scenes.md.

#include <cstdint>

#include "scenes/scene.hpp"

namespace zenea::scenes {

struct PlazaConfig {
  std::uint64_t seed = 1;
  double length_m = 100.0;       // the square (with its sidewalk ring) along x
  double width_m = 65.0;         // ... and along y
  double street_width_m = 10.0;  // curb to curb; a 2.5 m parking lane on the square's side
  double sidewalk_width_m = 3.0;
  double building_depth_m = 10.0;
  int tree_count = 40;
  int bench_count = 16;
  int lamp_count = 20;
  int pedestrian_count = 8;
  int manhole_count = 14;
  double parked_car_share = 0.6;  // of the parking bays
  double ground_cell_m = 0.25;    // resolution of the ground's material texture
  void validate() const;          // throws ConfigError naming the field and its range
};

Scene generate_plaza(const PlazaConfig& config);

struct StreetCanyonConfig {
  std::uint64_t seed = 1;
  double length_m = 120.0;
  double street_width_m = 7.0;  // curb to curb: a 2 m parking lane and a one-way lane
  double sidewalk_width_m = 2.5;
  double min_building_height_m = 15.0;
  double max_building_height_m = 30.0;
  int lamp_count = 8;
  int pedestrian_count = 6;
  int manhole_count = 6;
  double parked_car_share = 0.7;
  double ground_cell_m = 0.25;
  void validate() const;
};

Scene generate_street_canyon(const StreetCanyonConfig& config);

/// The parking lane of the plaza's streets and the lane centre the default route drives, both
/// measured from the square's curb into the street.
constexpr double kPlazaParkingLaneWidthM = 2.5;
double plaza_route_offset_m(const PlazaConfig& config);

}  // namespace zenea::scenes
