#pragma once
// Routes for the simulated car: waypoints in the scene frame with target speeds, closed (a loop)
// or open, and an optional stop-and-go mode that halts every interval_m for dwell_s, as in the
// paper's 133 acquisitions about 2 m apart. YAML format in docs/scenes.md:
//
//   closed: true
//   stop_and_go: {interval_m: 2.0, dwell_s: 1.0}
//   waypoints:
//     - {x_m: 0.0, y_m: 36.9, speed_mps: 5.0}
//     - ...
//
// A waypoint's speed is the target speed when passing it; between waypoints it is interpolated
// linearly along the path.

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "scenes/plaza_generator.hpp"

namespace zenea::scenes {

struct Waypoint {
  double x_m = 0.0;
  double y_m = 0.0;
  double speed_mps = 0.0;
};

struct StopAndGo {
  double interval_m = 2.0;  // distance along the path between stops
  double dwell_s = 1.0;     // standing time at each stop
};

struct Route {
  std::vector<Waypoint> waypoints;
  bool closed = false;  // the last waypoint leads back to the first
  std::optional<StopAndGo> stop_and_go;
  /// Throws ConfigError naming the field: fewer than 2 waypoints, a non-finite coordinate, a
  /// negative or non-finite speed, all speeds 0, two consecutive equal waypoints, a stop interval
  /// <= 0 or a negative dwell.
  void validate() const;
};

/// Reads and validates a route file; errors name the file and the field (unknown fields too).
/// InputError if it is missing or not YAML, ConfigError for a bad field.
Route load_route(const std::filesystem::path& path);
/// The same from YAML text; `source` names it in errors.
Route parse_route(const std::string& yaml, const std::string& source);
std::string route_to_yaml(const Route& route);
void write_route(const Route& route, const std::filesystem::path& path);  // atomically

/// Length of the path through the waypoints (with the closing segment if closed).
double route_length_m(const Route& route);
/// The point at arc length s_m along the path (wrapped if closed, clamped if open).
Eigen::Vector2d route_point_at(const Route& route, double s_m);
/// Where a stop-and-go route stops: every interval_m from the first waypoint (empty otherwise).
std::vector<Eigen::Vector2d> stop_points(const Route& route);

/// A clockwise loop around the square in the lane beside the parking lane (so the square is on
/// the right), 5 m/s on the straights, 3 m/s round the corners (radius 6 m); drivable all along.
Route default_plaza_route(const PlazaConfig& config);
/// An open drive down the canyon's one-way lane at 5 m/s, stopping at the end.
Route default_street_canyon_route(const StreetCanyonConfig& config);

}  // namespace zenea::scenes
