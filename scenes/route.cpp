#include "scenes/route.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/yaml_document.hpp"

namespace zenea::scenes {

namespace {

std::string number(double value) {
  std::ostringstream out;
  out.precision(17);
  out << value;
  return out.str();
}

void check_keys(const YAML::Node& node, const std::set<std::string>& allowed,
                const std::string& where, const std::string& source) {
  for (const auto& entry : node) {
    const auto key = entry.first.Scalar();  // a word: yaml_document_problem refused other keys
    if (!allowed.count(key)) {
      std::string list;
      for (const auto& name : allowed) list += (list.empty() ? "" : ", ") + name;
      throw ConfigError(source + ": unknown field '" + where + key + "' (expected " + list + ")");
    }
  }
}

template <typename T>
T read(const YAML::Node& node, const std::string& field, const std::string& source) {
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw ConfigError(source + ": field '" + field + "' (line " +
                      std::to_string(node.Mark().line + 1) + ") must be a " +
                      (std::is_same_v<T, bool> ? "boolean" : "number"));
  }
}

double required(const YAML::Node& map, const std::string& key, const std::string& where,
                const std::string& source) {
  if (!map[key]) throw ConfigError(source + ": missing field '" + where + key + "'");
  return read<double>(map[key], where + key, source);
}

std::size_t segment_count(const Route& route) {
  return route.closed ? route.waypoints.size() : route.waypoints.size() - 1;
}

Eigen::Vector2d position(const Waypoint& w) { return {w.x_m, w.y_m}; }

}  // namespace

void Route::validate() const {
  if (waypoints.size() < 2) {
    throw ConfigError("route.waypoints has " + std::to_string(waypoints.size()) +
                      " point(s); at least 2 are needed");
  }
  bool moves = false;
  for (std::size_t i = 0; i < waypoints.size(); ++i) {
    const Waypoint& w = waypoints[i];
    const std::string field = "route.waypoints[" + std::to_string(i) + "]";
    if (!std::isfinite(w.x_m) || !std::isfinite(w.y_m)) {
      throw ConfigError(field + " has a non-finite coordinate");
    }
    if (!std::isfinite(w.speed_mps) || w.speed_mps < 0) {
      throw ConfigError(field + ".speed_mps = " + number(w.speed_mps) + " must be >= 0");
    }
    moves = moves || w.speed_mps > 0;
    const std::size_t next = (i + 1) % waypoints.size();
    if ((next != 0 || closed) && (position(w) - position(waypoints[next])).norm() < 1e-6) {
      throw ConfigError(field + " and route.waypoints[" + std::to_string(next) +
                        "] are the same point");
    }
  }
  if (!moves) throw ConfigError("route.waypoints: every speed_mps is 0; the car would not move");
  if (stop_and_go) {
    if (!std::isfinite(stop_and_go->interval_m) || stop_and_go->interval_m <= 0) {
      throw ConfigError("route.stop_and_go.interval_m = " + number(stop_and_go->interval_m) +
                        " must be > 0");
    }
    if (!std::isfinite(stop_and_go->dwell_s) || stop_and_go->dwell_s < 0) {
      throw ConfigError("route.stop_and_go.dwell_s = " + number(stop_and_go->dwell_s) +
                        " must be >= 0");
    }
  }
}

Route parse_route(const std::string& yaml, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw InputError(source + ": not valid YAML: " + e.what());
  }
  if (const auto problem = sensor::yaml_document_problem(root); !problem.empty())
    throw ConfigError(source + ": " + problem);
  if (!root.IsMap()) throw ConfigError(source + ": a route must be a YAML map");
  check_keys(root, {"closed", "stop_and_go", "waypoints"}, "", source);
  Route route;
  if (root["closed"]) route.closed = read<bool>(root["closed"], "closed", source);
  if (const auto node = root["stop_and_go"]) {
    if (!node.IsMap()) throw ConfigError(source + ": field 'stop_and_go' must be a map");
    check_keys(node, {"interval_m", "dwell_s"}, "stop_and_go.", source);
    StopAndGo stop;
    if (node["interval_m"]) {
      stop.interval_m = read<double>(node["interval_m"], "stop_and_go.interval_m", source);
    }
    if (node["dwell_s"])
      stop.dwell_s = read<double>(node["dwell_s"], "stop_and_go.dwell_s", source);
    route.stop_and_go = stop;
  }
  const auto points = root["waypoints"];
  if (!points) throw ConfigError(source + ": missing field 'waypoints'");
  if (!points.IsSequence()) throw ConfigError(source + ": field 'waypoints' must be a list");
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::string where = "waypoints[" + std::to_string(i) + "].";
    if (!points[i].IsMap()) throw ConfigError(source + ": '" + where + "' must be a map");
    check_keys(points[i], {"x_m", "y_m", "speed_mps"}, where, source);
    route.waypoints.push_back({required(points[i], "x_m", where, source),
                               required(points[i], "y_m", where, source),
                               required(points[i], "speed_mps", where, source)});
  }
  try {
    route.validate();
  } catch (const ConfigError& e) {
    throw ConfigError(source + ": " + e.what());
  }
  return route;
}

Route load_route(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("route file " + path.string() + ": cannot be opened");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_route(text.str(), "route file " + path.string());
}

std::string route_to_yaml(const Route& route) {
  std::ostringstream out;
  out << "# zenea route: waypoints in the scene frame (m, z up), target speeds (m/s)\n";
  out << "closed: " << (route.closed ? "true" : "false") << "\n";
  if (route.stop_and_go) {
    out << "stop_and_go: {interval_m: " << number(route.stop_and_go->interval_m)
        << ", dwell_s: " << number(route.stop_and_go->dwell_s) << "}\n";
  }
  out << "waypoints:\n";
  for (const auto& w : route.waypoints) {
    out << "  - {x_m: " << number(w.x_m) << ", y_m: " << number(w.y_m)
        << ", speed_mps: " << number(w.speed_mps) << "}\n";
  }
  return out.str();
}

void write_route(const Route& route, const std::filesystem::path& path) {
  route.validate();
  const std::string text = route_to_yaml(route);
  sensor::write_file_atomically(path, [&](std::ostream& out) { out << text; });
}

double route_length_m(const Route& route) {
  double length = 0;
  for (std::size_t i = 0; i < segment_count(route); ++i) {
    length +=
        (position(route.waypoints[(i + 1) % route.waypoints.size()]) - position(route.waypoints[i]))
            .norm();
  }
  return length;
}

Eigen::Vector2d route_point_at(const Route& route, double s_m) {
  const double length = route_length_m(route);
  s_m = route.closed ? s_m - length * std::floor(s_m / length) : std::clamp(s_m, 0.0, length);
  for (std::size_t i = 0; i < segment_count(route); ++i) {
    const Eigen::Vector2d a = position(route.waypoints[i]);
    const Eigen::Vector2d b = position(route.waypoints[(i + 1) % route.waypoints.size()]);
    const double segment = (b - a).norm();
    if (s_m <= segment) return a + (b - a) * (s_m / segment);
    s_m -= segment;
  }
  return position(route.closed ? route.waypoints.front() : route.waypoints.back());
}

std::vector<Eigen::Vector2d> stop_points(const Route& route) {
  std::vector<Eigen::Vector2d> stops;
  if (!route.stop_and_go) return stops;
  const double length = route_length_m(route);
  const double step = route.stop_and_go->interval_m;
  const double end = route.closed ? length - 1e-9 : length + 1e-9;
  for (int k = 0; k * step < end; ++k) stops.push_back(route_point_at(route, k * step));
  return stops;
}

Route default_plaza_route(const PlazaConfig& config) {
  config.validate();
  constexpr double kRadius = 6.0, kStraightMps = 5.0, kCornerMps = 3.0, kStep = 2.0;
  const double d = plaza_route_offset_m(config);
  const double a = config.length_m / 2 + d - kRadius, b = config.width_m / 2 + d - kRadius;
  Route route;
  route.closed = true;
  const auto straight = [&](const Eigen::Vector2d& from, const Eigen::Vector2d& to) {
    const int n = static_cast<int>(std::ceil((to - from).norm() / kStep));
    for (int k = 0; k < n; ++k) {  // the end point is the next piece's start
      const Eigen::Vector2d p = from + (to - from) * (static_cast<double>(k) / n);
      route.waypoints.push_back({p.x(), p.y(), k == 0 ? kCornerMps : kStraightMps});
    }
  };
  const auto corner = [&](Eigen::Vector2d centre, double from_rad) {
    constexpr int n = 6;  // 1.6 m steps on a 6 m radius
    for (int k = 0; k < n; ++k) {
      const double angle = from_rad - (std::numbers::pi / 2) * k / n;  // clockwise
      route.waypoints.push_back({centre.x() + kRadius * std::cos(angle),
                                 centre.y() + kRadius * std::sin(angle), kCornerMps});
    }
  };
  const double R = kRadius;
  // North street eastwards, east street southwards, south westwards, west northwards.
  straight({0, b + R}, {a, b + R});
  corner({a, b}, std::numbers::pi / 2);
  straight({a + R, b}, {a + R, -b});
  corner({a, -b}, 0);
  straight({a, -b - R}, {-a, -b - R});
  corner({-a, -b}, -std::numbers::pi / 2);
  straight({-a - R, -b}, {-a - R, b});
  corner({-a, b}, std::numbers::pi);
  straight({-a, b + R}, {0, b + R});
  route.waypoints.front().speed_mps = kStraightMps;
  route.validate();
  return route;
}

Route default_street_canyon_route(const StreetCanyonConfig& config) {
  config.validate();
  constexpr double kParkingLane = 2.0;  // as generate_street_canyon lays it out
  const double y =
      -config.street_width_m / 2 + kParkingLane + (config.street_width_m - kParkingLane) / 2;
  Route route;
  const double x0 = -config.length_m / 2 + 5.0, x1 = config.length_m / 2 - 5.0;
  const int n = static_cast<int>(std::ceil((x1 - x0) / 2.0));
  for (int k = 0; k <= n; ++k) {
    route.waypoints.push_back({x0 + (x1 - x0) * k / n, y, k == n ? 0.0 : 5.0});
  }
  route.validate();
  return route;
}

}  // namespace zenea::scenes
