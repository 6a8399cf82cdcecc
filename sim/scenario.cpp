#include "sim/scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>

#include "scenes/surface_index.hpp"
#include "sensor_model/atomic_file.hpp"
#include "sensor_model/calibration.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/firing_timing.hpp"
#include "sensor_model/pcap_io.hpp"
#include "sensor_model/run_directory.hpp"
#include "sensor_model/yaml_document.hpp"
#include "sim/embree_scene.hpp"
#include "sim/top_view.hpp"
#include "sim/vehicle_controller.hpp"

namespace zenea::sim {
namespace {

static_assert(std::is_same_v<std::uint64_t, std::size_t>, "the seed is read as a size_t");

constexpr double kPi = std::numbers::pi;

std::string return_mode_name(sensor::ReturnMode mode) {
  switch (mode) {
    case sensor::ReturnMode::kStrongest:
      return "strongest";
    case sensor::ReturnMode::kLast:
      return "last";
    case sensor::ReturnMode::kDual:
      return "dual";
  }
  return "strongest";
}

// ---- One description of every field, read from YAML or written to JSON (the manifest) -------

/// Reads a YAML map section by section; every key must be consumed, else "unknown field".
class YamlReader {
 public:
  YamlReader(const YAML::Node& node, std::string prefix, const std::filesystem::path& file)
      : node_(node), prefix_(std::move(prefix)), file_(file) {
    if (node_ && !node_.IsNull() && !node_.IsMap())
      fail(prefix_.empty() ? "(top level)" : prefix_, "expected a map of fields");
  }

  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw ConfigError(file_.string() + ": " + field + ": " + what);
  }
  std::string name(const std::string& key) const {
    return prefix_.empty() ? key : prefix_ + "." + key;
  }

  template <typename Body>
  void section(const std::string& key, Body body) {
    const YAML::Node child = take(key);
    YamlReader reader(child, name(key), file_);
    body(reader);
    reader.finish();
  }

  template <typename T>
  void field(const std::string& key, T& value) {
    const YAML::Node child = take(key);
    if (!child) return;
    convert(child, name(key), value);
  }

  YAML::Node take(const std::string& key) {
    consumed_.insert(key);
    if (!node_ || !node_.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node& map = node_;  // const access: never inserts the key
    return map[key];
  }

  void finish() const {
    if (!node_ || !node_.IsMap()) return;
    for (const auto& item : node_) {
      const auto key = item.first.as<std::string>();
      if (!consumed_.count(key)) fail(name(key), "unknown field");
    }
  }

  void convert(const YAML::Node& n, const std::string& field_name, double& v) const {
    if (!n.IsScalar()) fail(field_name, "expected a number");
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(field_name, "expected a number, got '" + n.Scalar() + "'");
    }
    if (!std::isfinite(v)) fail(field_name, "expected a finite number");
  }
  void convert(const YAML::Node& n, const std::string& field_name, bool& v) const {
    try {
      v = n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(field_name, "expected true or false");
    }
  }
  void convert(const YAML::Node& n, const std::string& field_name, long long& v) const {
    if (!n.IsScalar()) fail(field_name, "expected an integer");
    try {
      v = n.as<long long>();
    } catch (const YAML::Exception&) {
      fail(field_name, "expected an integer, got '" + n.Scalar() + "'");
    }
  }
  void convert(const YAML::Node& n, const std::string& field_name, int& v) const {
    long long x = 0;
    convert(n, field_name, x);
    if (x < -1000000000LL || x > 1000000000LL) fail(field_name, "integer out of range");
    v = static_cast<int>(x);
  }
  void convert(const YAML::Node& n, const std::string& field_name, std::size_t& v) const {
    long long x = 0;
    convert(n, field_name, x);
    if (x < 0) fail(field_name, "must be >= 0, got " + std::to_string(x));
    v = static_cast<std::size_t>(x);
  }
  void convert(const YAML::Node& n, const std::string& field_name, std::string& v) const {
    if (!n.IsScalar()) fail(field_name, "expected a string");
    v = n.Scalar();
  }
  void convert(const YAML::Node& n, const std::string& field_name, std::filesystem::path& v) const {
    std::string s;
    convert(n, field_name, s);
    v = s;
    if (v.is_relative()) v = file_.parent_path() / v;  // relative to the scenario file
    v = v.lexically_normal();
  }
  void convert(const YAML::Node& n, const std::string& field_name, Eigen::Vector3d& v) const {
    if (!n.IsSequence() || n.size() != 3) fail(field_name, "expected a list of 3 numbers");
    for (std::size_t i = 0; i < 3; ++i)
      convert(n[i], field_name + "[" + std::to_string(i) + "]", v[static_cast<Eigen::Index>(i)]);
  }
  void convert(const YAML::Node& n, const std::string& field_name, std::vector<double>& v) const {
    if (!n.IsSequence()) fail(field_name, "expected a list of numbers");
    v.assign(n.size(), 0.0);
    for (std::size_t i = 0; i < n.size(); ++i)
      convert(n[i], field_name + "[" + std::to_string(i) + "]", v[i]);
  }
  /// A list of strings, or one string.
  void convert(const YAML::Node& n, const std::string& field_name,
               std::vector<std::string>& v) const {
    v.clear();
    if (n.IsScalar()) {
      v.push_back(n.Scalar());
      return;
    }
    if (!n.IsSequence()) fail(field_name, "expected a list of names or glob patterns");
    for (std::size_t i = 0; i < n.size(); ++i) {
      std::string item;
      convert(n[i], field_name + "[" + std::to_string(i) + "]", item);
      v.push_back(item);
    }
  }
  /// A map of glob patterns to semantic classes, in the file's order.
  void convert(const YAML::Node& n, const std::string& field_name,
               std::vector<scenes::ClassRule>& v) const {
    if (!n.IsMap()) fail(field_name, "expected a map of name patterns to classes");
    v.clear();
    for (const auto& item : n) {
      const auto pattern = item.first.as<std::string>();
      std::string name;
      convert(item.second, field_name + "." + pattern, name);
      try {
        v.push_back({pattern, scenes::semantic_class_from_string(name)});
      } catch (const ConfigError& e) {
        fail(field_name + "." + pattern, e.what());
      }
    }
  }
  /// A map of glob patterns to table materials or reflectivities, in the file's order.
  void convert(const YAML::Node& n, const std::string& field_name,
               std::vector<scenes::MaterialRule>& v) const {
    if (!n.IsMap()) fail(field_name, "expected a map of name patterns to materials");
    v.clear();
    for (const auto& item : n) {
      const auto pattern = item.first.as<std::string>();
      std::string value;
      convert(item.second, field_name + "." + pattern, value);
      v.push_back({pattern, value});
    }
  }
  void convert(const YAML::Node& n, const std::string& field_name, sensor::ReturnMode& v) const {
    std::string s;
    convert(n, field_name, s);
    if (s == "strongest")
      v = sensor::ReturnMode::kStrongest;
    else if (s == "last")
      v = sensor::ReturnMode::kLast;
    else if (s == "dual")
      v = sensor::ReturnMode::kDual;
    else
      fail(field_name, "expected strongest, last or dual, got '" + s + "'");
  }
  void convert(const YAML::Node& n, const std::string& field_name, CaptureMode& v) const {
    std::string s;
    convert(n, field_name, s);
    if (s == "continuous")
      v = CaptureMode::kContinuous;
    else if (s == "acquisitions")
      v = CaptureMode::kAcquisitions;
    else
      fail(field_name, "expected continuous or acquisitions, got '" + s + "'");
  }
  void convert(const YAML::Node& n, const std::string& field_name, DriveFailurePolicy& v) const {
    std::string s;
    convert(n, field_name, s);
    if (s == "error")
      v = DriveFailurePolicy::kError;
    else if (s == "warning")
      v = DriveFailurePolicy::kWarning;
    else
      fail(field_name, "expected error or warning, got '" + s + "'");
  }
  void convert(const YAML::Node& n, const std::string& field_name, GroundTruthFormat& v) const {
    std::string s;
    convert(n, field_name, s);
    if (s == "full")
      v = GroundTruthFormat::kFull;
    else if (s == "compact")
      v = GroundTruthFormat::kCompact;
    else
      fail(field_name, "expected full or compact, got '" + s + "'");
  }
  void convert(const YAML::Node& n, const std::string& field_name, scenes::UpAxis& v) const {
    std::string s;
    convert(n, field_name, s);
    try {
      v = scenes::up_axis_from_string(s);
    } catch (const ConfigError& e) {
      fail(field_name, e.what());
    }
  }
  /// Waypoints: [x, y] or [x, y, speed_mps] each.
  void waypoints(const std::string& key, RouteSpec& route) {
    const YAML::Node n = take(key);
    if (!n) return;
    const std::string field_name = name(key);
    if (!n.IsSequence()) fail(field_name, "expected a list of [x, y] or [x, y, speed_mps]");
    route.waypoints_m.clear();
    route.speeds_mps.clear();
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string item = field_name + "[" + std::to_string(i) + "]";
      if (!n[i].IsSequence() || n[i].size() < 2 || n[i].size() > 3)
        fail(item, "expected [x, y] or [x, y, speed_mps]");
      Eigen::Vector2d p;
      convert(n[i][0], item + "[0]", p.x());
      convert(n[i][1], item + "[1]", p.y());
      double speed = -1.0;  // marks "route.speed_mps"
      if (n[i].size() == 3) {
        convert(n[i][2], item + "[2]", speed);
        if (speed <= 0) fail(item + "[2]", "speed must be > 0 m/s, got " + std::to_string(speed));
      }
      route.waypoints_m.push_back(p);
      route.speeds_mps.push_back(speed);
    }
  }

 private:
  YAML::Node node_;
  std::string prefix_;
  std::filesystem::path file_;
  std::set<std::string> consumed_;
};

/// Writes the same fields to JSON (the effective configuration in the manifest).
class JsonWriter {
 public:
  explicit JsonWriter(nlohmann::json& out) : out_(out) {}
  template <typename Body>
  void section(const std::string& key, Body body) {
    JsonWriter child(out_[key] = nlohmann::json::object());
    body(child);
  }
  template <typename T>
  void field(const std::string& key, T& value) {
    out_[key] = to_json(value);
  }
  void waypoints(const std::string& key, RouteSpec& route) {
    auto& list = out_[key] = nlohmann::json::array();
    for (std::size_t i = 0; i < route.waypoints_m.size(); ++i)
      list.push_back({route.waypoints_m[i].x(), route.waypoints_m[i].y(), route.speeds_mps[i]});
  }

 private:
  template <typename T>
  static nlohmann::json to_json(const T& v) {
    if constexpr (std::is_same_v<T, std::filesystem::path>)
      return v.string();
    else if constexpr (std::is_same_v<T, Eigen::Vector3d>)
      return {v.x(), v.y(), v.z()};
    else if constexpr (std::is_same_v<T, sensor::ReturnMode>)
      return return_mode_name(v);
    else if constexpr (std::is_same_v<T, CaptureMode>)
      return v == CaptureMode::kContinuous ? "continuous" : "acquisitions";
    else if constexpr (std::is_same_v<T, std::vector<scenes::ClassRule>>) {
      auto rules = nlohmann::json::array();
      for (const auto& rule : v)
        rules.push_back({{rule.pattern, scenes::to_string(rule.semantic)}});
      return rules;
    } else if constexpr (std::is_same_v<T, std::vector<scenes::MaterialRule>>) {
      auto rules = nlohmann::json::array();
      for (const auto& rule : v) rules.push_back({{rule.pattern, rule.value}});
      return rules;
    } else if constexpr (std::is_same_v<T, GroundTruthFormat>)
      return v == GroundTruthFormat::kFull ? "full" : "compact";
    else if constexpr (std::is_same_v<T, DriveFailurePolicy>)
      return v == DriveFailurePolicy::kError ? "error" : "warning";
    else if constexpr (std::is_same_v<T, scenes::UpAxis>)
      return v == scenes::UpAxis::kY ? "y" : v == scenes::UpAxis::kZ ? "z" : "auto";
    else
      return v;
  }
  nlohmann::json& out_;
};

/// Makes the relative paths of a scenario's YAML absolute, resolved as YamlReader does, field by
/// field as visit() names them; "built-in" and empty values stay as they are.
class PathResolver {
 public:
  PathResolver(const YAML::Node& node, const std::filesystem::path& file)
      : node_(node), file_(file) {}
  template <typename Body>
  void section(const std::string& key, Body body) {
    if (const YAML::Node child = lookup(key); child && child.IsMap()) {
      PathResolver resolver(child, file_);
      body(resolver);
    }
  }
  template <typename T>
  void field(const std::string& key, T&) {
    if constexpr (std::is_same_v<T, std::filesystem::path>) {
      const YAML::Node child = lookup(key);
      if (!child || !child.IsScalar() || child.Scalar().empty() || child.Scalar() == "built-in")
        return;
      const std::filesystem::path path = child.Scalar();
      if (path.is_relative()) node_[key] = (file_.parent_path() / path).lexically_normal().string();
    }
  }
  void waypoints(const std::string&, RouteSpec&) {}

 private:
  YAML::Node lookup(const std::string& key) const {
    const YAML::Node& map = node_;  // const access: never inserts the key
    return map.IsMap() ? map[key] : YAML::Node(YAML::NodeType::Undefined);
  }
  YAML::Node node_;
  std::filesystem::path file_;
};

/// Every field of a scenario, once. The names are the YAML keys of docs/scenarios.md.
template <typename V>
void visit(V& v, Scenario& s) {
  v.field("name", s.name);
  v.field("seed", s.seed);
  v.section("scene", [&](auto& c) {
    c.field("generator", s.scene.generator);
    c.field("file", s.scene.file);
    c.field("up_axis", s.scene.load.up_axis);
    c.field("scale_to_m", s.scene.load.scale_to_m);
    c.field("classes", s.scene.classes);
    c.field("materials", s.scene.load.materials);
    c.field("texture_cell_m", s.scene.load.texture_cell_m);
    c.field("drivable", s.scene.drivable.selectors);
    c.field("drivable_max_slope_deg", s.scene.drivable.max_slope_deg);
    c.field("drivable_max_step_m", s.scene.drivable.max_step_m);
    c.field("drivable_gap_m", s.scene.drivable.gap_m);
    c.section("plaza", [&](auto& p) {
      auto& q = s.scene.plaza;
      p.field("length_m", q.length_m);
      p.field("width_m", q.width_m);
      p.field("street_width_m", q.street_width_m);
      p.field("sidewalk_width_m", q.sidewalk_width_m);
      p.field("building_depth_m", q.building_depth_m);
      p.field("tree_count", q.tree_count);
      p.field("bench_count", q.bench_count);
      p.field("lamp_count", q.lamp_count);
      p.field("pedestrian_count", q.pedestrian_count);
      p.field("manhole_count", q.manhole_count);
      p.field("parked_car_share", q.parked_car_share);
      p.field("ground_cell_m", q.ground_cell_m);
    });
    c.section("street_canyon", [&](auto& p) {
      auto& q = s.scene.street_canyon;
      p.field("length_m", q.length_m);
      p.field("street_width_m", q.street_width_m);
      p.field("sidewalk_width_m", q.sidewalk_width_m);
      p.field("min_building_height_m", q.min_building_height_m);
      p.field("max_building_height_m", q.max_building_height_m);
      p.field("lamp_count", q.lamp_count);
      p.field("pedestrian_count", q.pedestrian_count);
      p.field("manhole_count", q.manhole_count);
      p.field("parked_car_share", q.parked_car_share);
      p.field("ground_cell_m", q.ground_cell_m);
    });
    c.section("hills", [&](auto& p) {
      auto& q = s.scene.hills;
      p.field("wavelength_x_m", q.wavelength_x_m);
      p.field("wavelength_y_m", q.wavelength_y_m);
      p.field("max_grade_x", q.max_grade_x);
      p.field("max_grade_y", q.max_grade_y);
      p.field("building_count", q.building_count);
      p.field("tree_count", q.tree_count);
      p.field("ground_cell_m", q.ground_cell_m);
    });
    c.section("tunnel", [&](auto& p) {
      auto& q = s.scene.tunnel;
      p.field("length_m", q.length_m);
      p.field("walkway_width_m", q.walkway_width_m);
      p.field("height_m", q.height_m);
      p.field("approach_m", q.approach_m);
    });
    c.section("open_field", [&](auto& p) {
      auto& q = s.scene.open_field;
      p.field("size_m", q.size_m);
      p.field("tree_count", q.tree_count);
      p.field("bale_count", q.bale_count);
      p.field("post_count", q.post_count);
      p.field("ground_cell_m", q.ground_cell_m);
    });
    c.section("interchange", [&](auto& p) {
      auto& q = s.scene.interchange;
      p.field("deck_height_m", q.deck_height_m);
      p.field("ramp_length_m", q.ramp_length_m);
      p.field("deck_length_m", q.deck_length_m);
      p.field("tree_count", q.tree_count);
      p.field("building_count", q.building_count);
    });
  });
  v.section("route", [&](auto& c) {
    c.field("source", s.route.source);
    c.field("file", s.route.file);
    c.waypoints("waypoints", s.route);
    c.field("closed", s.route.closed);
    c.field("speed_mps", s.route.speed_mps);
    c.field("max_speed_mps", s.route.max_speed_mps);
    c.section("stop_and_go", [&](auto& g) {
      g.field("spacing_m", s.route.stop_and_go.spacing_m);
      g.field("count", s.route.stop_and_go.count);
      g.field("first_at_m", s.route.stop_and_go.first_at_m);
      g.field("dwell_s", s.route.stop_and_go.dwell_s);
    });
  });
  v.section("run", [&](auto& c) {
    c.field("duration_s", s.run.duration_s);
    c.field("revolutions", s.run.revolutions);
    c.field("acquisitions", s.run.acquisitions);
    c.field("laps", s.run.laps);
    c.field("capture", s.run.capture);
    c.field("on_drive_failure", s.run.on_drive_failure);
  });
  v.section("vehicle", [&](auto& c) {
    auto& q = s.vehicle;
    c.field("mass_kg", q.mass_kg);
    c.field("chassis_size_m", q.chassis_size_m);
    c.field("centre_of_mass_height_m", q.centre_of_mass_height_m);
    c.field("wheelbase_m", q.wheelbase_m);
    c.field("track_m", q.track_m);
    c.field("wheel_radius_m", q.wheel_radius_m);
    c.field("suspension_rest_length_m", q.suspension_rest_length_m);
    c.field("suspension_travel_m", q.suspension_travel_m);
    c.field("suspension_stiffness_n_per_m", q.suspension_stiffness_n_per_m);
    c.field("suspension_compression_damping_ns_per_m", q.suspension_compression_damping_ns_per_m);
    c.field("suspension_relaxation_damping_ns_per_m", q.suspension_relaxation_damping_ns_per_m);
    c.field("tyre_friction", q.tyre_friction);
    c.field("roll_influence", q.roll_influence);
    c.field("max_engine_force_n", q.max_engine_force_n);
    c.field("max_brake_force_n", q.max_brake_force_n);
    c.field("max_steer_deg", q.max_steer_deg);
    c.field("physics_rate_hz", q.physics_rate_hz);
    c.field("ground_clearance_m", q.ground_clearance_m);
    c.field("start_drop_m", q.start_drop_m);
    c.field("body", s.vehicle_body);
  });
  v.section("controller", [&](auto& c) {
    auto& q = s.controller;
    c.field("lookahead_min_m", q.lookahead_min_m);
    c.field("lookahead_time_s", q.lookahead_time_s);
    c.field("min_pursuit_distance_m", q.min_pursuit_distance_m);
    c.field("speed_kp", q.speed_kp);
    c.field("speed_ki", q.speed_ki);
    c.field("max_accel_mps2", q.max_accel_mps2);
    c.field("max_decel_mps2", q.max_decel_mps2);
    c.field("max_lateral_accel_mps2", q.max_lateral_accel_mps2);
    c.field("curvature_min_segment_m", q.curvature_min_segment_m);
    c.field("crawl_speed_mps", q.crawl_speed_mps);
    c.field("speed_plan_horizon_m", q.speed_plan_horizon_m);
    c.field("feedforward_preview_m", q.feedforward_preview_m);
    c.field("stop_plan_decel_share", q.stop_plan_decel_share);
    c.field("stop_margin_m", q.stop_margin_m);
    c.field("stop_capture_radius_m", q.stop_capture_radius_m);
    c.field("stopped_speed_mps", q.stopped_speed_mps);
    c.field("stop_passed_m", q.stop_passed_m);
    c.field("settle_time_s", q.settle_time_s);
    c.field("route_end_margin_m", q.route_end_margin_m);
    c.field("progress_window_back_m", q.progress_window_back_m);
    c.field("progress_window_ahead_m", q.progress_window_ahead_m);
    c.field("moving_speed_mps", q.moving_speed_mps);
    c.field("max_cross_track_m", q.max_cross_track_m);
    c.field("max_off_route_s", q.max_off_route_s);
    c.field("stall_time_s", q.stall_time_s);
    c.field("stall_progress_m", q.stall_progress_m);
    c.field("climb_reserve_mps2", q.climb_reserve_mps2);
  });
  v.section("mount", [&](auto& c) {
    auto& q = s.mount;
    c.field("x_m", q.x_m);
    c.field("y_m", q.y_m);
    c.field("height_m", q.height_m);
    c.field("tilt_deg", q.tilt_deg);
    c.field("tilt_azimuth_deg", q.tilt_azimuth_deg);
    c.field("yaw_deg", q.yaw_deg);
  });
  v.section("sensor", [&](auto& c) {
    auto& q = s.sensor;
    c.field("calibration", s.calibration);
    c.field("rpm", q.rpm);
    c.field("return_mode", q.return_mode);
    c.field("min_range_m", q.min_range_m);
    c.field("max_range_m", q.max_range_m);
    c.field("sub_rays", q.sub_rays);
    c.field("beam_divergence_rad", q.beam_divergence_rad);
    c.field("echo_separation_m", q.echo_separation_m);
    c.field("start_rotation_deg", q.start_rotation_deg);
    c.field("threads", q.threads);
  });
  v.section("noise", [&](auto& c) {
    c.field("enabled", s.sensor.noise_enabled);
    c.field("sigma_m", s.sensor.noise.sigma_m);
    c.field("bias_m", s.sensor.noise.bias_m);
  });
  v.section("intensity", [&](auto& c) {
    auto& q = s.sensor.intensity;
    c.field("threshold_reflectivity", q.threshold_reflectivity);
    c.field("threshold_range_m", q.threshold_range_m);
    c.field("visibility_km", q.visibility_km);
    c.field("retroreflective_gain", q.retroreflective_gain);
    c.field("retroreflective_lobe_rad", q.retroreflective_lobe_rad);
    c.field("full_scale_reflectivity", q.full_scale_reflectivity);
    c.field("dropout_probability", q.dropout_probability);
    c.field("laser_gain", q.laser_gain);
  });
  v.section("outputs", [&](auto& c) {
    auto& q = s.outputs;
    c.field("pcap", q.pcap);
    c.field("ground_truth", q.ground_truth);
    c.field("ground_truth_csv", q.ground_truth_csv);
    c.field("ground_truth_format", q.ground_truth_format);
    c.field("occupancy", q.occupancy);
    c.field("occupancy_resolution_m", q.occupancy_config.resolution_m);
    c.field("occupancy_min_height_m", q.occupancy_config.min_height_m);
    c.field("occupancy_max_height_m", q.occupancy_config.max_height_m);
    c.field("top_view", q.top_view);
    c.field("top_view_resolution_m", q.top_view_resolution_m);
  });
}

template <typename F>
void with_file(const std::filesystem::path& file, F&& check) {
  try {
    check();
  } catch (const ConfigError& e) {
    throw ConfigError(file.string() + ": " + e.what());
  }
}

/// ground_under_vehicle.txt (docs/ground-truth-format.md): per trajectory sample the plane
/// n . p = d the car stands on, stamped as trajectory_sensor.txt (the capture's clock, %.9f).
void write_ground_under_vehicle(const DriveResult& drive, double capture_clock_offset_s,
                                const std::filesystem::path& path) {
  sensor::write_file_atomically(path, [&](std::ostream& out) {
    out << "# stamp_s nx ny nz d (world frame: the plane n.p = d under the vehicle, n up)\n";
    char line[160];
    for (std::size_t i = 0; i < drive.vehicle.size(); ++i) {
      const auto& plane = drive.ground[i];
      std::snprintf(line, sizeof line, "%.9f %.15g %.15g %.15g %.15g\n",
                    drive.vehicle.poses()[i].stamp_s + capture_clock_offset_s, plane.normal.x(),
                    plane.normal.y(), plane.normal.z(), plane.offset_m);
      out << line;
    }
  });
}

double polyline_length(const std::vector<Eigen::Vector2d>& p, bool closed) {
  double length = 0;
  for (std::size_t i = 1; i < p.size(); ++i) length += (p[i] - p[i - 1]).norm();
  if (closed && p.size() > 1) length += (p.front() - p.back()).norm();
  return length;
}

}  // namespace

void Scenario::validate() const {
  with_file(file, [&] {
    const auto& names = scene_generators();
    if (scene.file.empty() && std::find(names.begin(), names.end(), scene.generator) == names.end())
      throw ConfigError(
          "scene.generator: expected plaza, street_canyon, hills, tunnel, "
          "open_field or interchange (or give scene.file), got '" +
          scene.generator + "'");
    if (!scene.file.empty() && !std::filesystem::is_regular_file(scene.file))
      throw ConfigError("scene.file: no such file: " + scene.file.string());
    scene.load.validate();
    scene.plaza.validate();
    scene.street_canyon.validate();
    scene.hills.validate();
    scene.tunnel.validate();
    scene.open_field.validate();
    scene.interchange.validate();
    if (route.source != "default" && route.source != "inline" && route.source != "file")
      throw ConfigError("route.source: expected default, inline or file, got '" + route.source +
                        "'");
    if (route.source == "inline" && route.waypoints_m.size() < 2)
      throw ConfigError("route.waypoints: a route needs at least 2 points, got " +
                        std::to_string(route.waypoints_m.size()));
    if (route.source == "file" && !std::filesystem::is_regular_file(route.file))
      throw ConfigError("route.file: no such file: " + route.file.string());
    if (route.source == "default" && !scene.file.empty())
      throw ConfigError(
          "route.source: a scene file has no default route; give route.waypoints or route.file");
    if (!(route.max_speed_mps >= 0 && route.max_speed_mps <= 40))
      throw ConfigError("route.max_speed_mps: must be in [0, 40] m/s (0 = no cap)");
    if (!(route.speed_mps > 0 && route.speed_mps <= 40))
      throw ConfigError("route.speed_mps: must be in (0, 40] m/s, got " +
                        std::to_string(route.speed_mps));
    const auto& g = route.stop_and_go;
    if (!(g.spacing_m >= 0 && g.spacing_m <= 1000))
      throw ConfigError("route.stop_and_go.spacing_m: must be in [0, 1000] m");
    if (g.spacing_m > 0 && g.count > 0)
      throw ConfigError("route.stop_and_go: give spacing_m or count, not both");
    if (!(g.first_at_m >= 0)) throw ConfigError("route.stop_and_go.first_at_m: must be >= 0 m");
    if (!(g.dwell_s >= 0 && g.dwell_s < 600))
      throw ConfigError("route.stop_and_go.dwell_s: must be in [0, 600) s");
    if (!(run.duration_s >= 0 && run.duration_s <= 36000))
      throw ConfigError("run.duration_s: must be in [0, 36000] s");
    if (run.duration_s > 0 && run.revolutions > 0)
      throw ConfigError("run: give duration_s or revolutions, not both");
    if (route.closed && run.laps == 0 && run.duration_s == 0 && run.revolutions == 0 &&
        run.acquisitions == 0)
      throw ConfigError(
          "run.laps: 0 drives a closed route until run.duration_s, run.revolutions or "
          "run.acquisitions ends the run, and none is given (the drive would never end)");
    if (run.capture == CaptureMode::kAcquisitions && g.spacing_m == 0 && g.count == 0 &&
        !route.file_stop_and_go)
      throw ConfigError("run.capture: 'acquisitions' needs route.stop_and_go.spacing_m or count");
    vehicle.validate();
    controller.validate();
    mount.validate();
    sensor.validate();
    outputs.occupancy_config.validate();
    if (!(outputs.top_view_resolution_m >= 0.02 && outputs.top_view_resolution_m <= 5))
      throw ConfigError("outputs.top_view_resolution_m: must be in [0.02, 5] m");
    if (!calibration.empty() && !std::filesystem::is_regular_file(calibration))
      throw ConfigError("sensor.calibration: no such file: " + calibration.string());
  });
}

Scenario parse_scenario(const std::string& yaml_text, const std::filesystem::path& file) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(file.string() + ": not valid YAML: " + e.what());
  }
  if (const auto problem = sensor::yaml_document_problem(root); !problem.empty())
    throw ConfigError(file.string() + ": " + problem);
  Scenario s;
  s.file = file;
  s.name = file.stem().string();
  YamlReader reader(root, "", file);
  visit(reader, s);
  reader.finish();
  // Choices made by presence: a scene file replaces the generator, waypoints or a route file
  // replace the default route, "built-in" names the shipped calibration.
  const YAML::Node& r = root;
  if (r && r.IsMap() && r["scene"] && r["scene"]["file"] && !r["scene"]["generator"])
    s.scene.generator.clear();
  if (r && r.IsMap() && r["route"] && r["route"].IsMap() && !r["route"]["source"]) {
    if (r["route"]["waypoints"])
      s.route.source = "inline";
    else if (r["route"]["file"])
      s.route.source = "file";
  }
  if (r && r.IsMap() && r["sensor"] && r["sensor"].IsMap() && r["sensor"]["calibration"] &&
      r["sensor"]["calibration"].Scalar() == "built-in")
    s.calibration.clear();
  for (auto& speed : s.route.speeds_mps)
    if (speed < 0) speed = s.route.speed_mps;
  s.sensor.seed = s.seed;
  if (s.route.source == "file" && std::filesystem::is_regular_file(s.route.file)) {
    const scenes::Route route = scenes::load_route(s.route.file);  // errors name that file
    s.route.waypoints_m.clear();
    s.route.speeds_mps.clear();
    for (const auto& w : route.waypoints) {
      s.route.waypoints_m.emplace_back(w.x_m, w.y_m);
      s.route.speeds_mps.push_back(w.speed_mps);
    }
    s.route.closed = route.closed;
    s.route.file_stop_and_go = route.stop_and_go;
  }
  s.validate();
  return s;
}

std::string scenario_text_with_absolute_paths(const std::string& yaml_text,
                                              const std::filesystem::path& file) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(file.string() + ": not valid YAML: " + e.what());
  }
  Scenario unused;
  PathResolver resolver(root, std::filesystem::absolute(file));
  visit(resolver, unused);
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

Scenario load_scenario(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open the scenario file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_scenario(text.str(), std::filesystem::absolute(path).lexically_normal());
}

const std::vector<std::string>& scene_generators() {
  static const std::vector<std::string> names = {"plaza",  "street_canyon", "hills",
                                                 "tunnel", "open_field",    "interchange"};
  return names;
}

GeneratedScene generated_scene(const SceneSpec& spec, std::uint64_t seed, bool with_scene) {
  GeneratedScene out;
  const auto make = [&](auto config, auto generate, auto route) {
    config.seed = seed;
    if (with_scene) out.scene = generate(config);
    out.route = route(config);
  };
  const std::string& name = spec.generator;
  if (name == "street_canyon")
    make(spec.street_canyon, scenes::generate_street_canyon, scenes::default_street_canyon_route);
  else if (name == "hills")
    make(spec.hills, scenes::generate_hills, scenes::default_hills_route);
  else if (name == "tunnel")
    make(spec.tunnel, scenes::generate_tunnel, scenes::default_tunnel_route);
  else if (name == "open_field")
    make(spec.open_field, scenes::generate_open_field, scenes::default_open_field_route);
  else if (name == "interchange")
    make(spec.interchange, scenes::generate_interchange, scenes::default_interchange_route);
  else
    make(spec.plaza, scenes::generate_plaza, scenes::default_plaza_route);
  return out;
}

scenes::Scene build_scene(const Scenario& scenario) {
  scenes::Scene scene;
  if (!scenario.scene.file.empty()) {
    scene = scenes::load_scene(scenario.scene.file, scenario.scene.load);
  } else {
    scene = generated_scene(scenario.scene, scenario.seed).scene;
  }
  if (scenario.scene.file.empty())
    scenes::apply_material_rules(scene, scenario.scene.load.materials);
  scenes::apply_class_rules(scene, scenario.scene.classes);
  return scene;
}

DrivePath build_drive_path(const Scenario& scenario) {
  DrivePath path;
  const auto& route = scenario.route;
  std::optional<scenes::StopAndGo> route_stops = route.file_stop_and_go;
  if (route.source == "default") {
    const scenes::Route generated =
        generated_scene(scenario.scene, scenario.seed, /*with_scene=*/false).route;
    for (const auto& w : generated.waypoints) {
      path.points_m.emplace_back(w.x_m, w.y_m);
      path.speeds_mps.push_back(w.speed_mps);
    }
    path.closed = generated.closed;
    route_stops = generated.stop_and_go;
  } else {
    path.points_m = route.waypoints_m;
    path.speeds_mps = route.speeds_mps;
    path.closed = route.closed;
  }
  if (route.max_speed_mps > 0)
    for (auto& v : path.speeds_mps) v = std::min(v, route.max_speed_mps);
  const double length = polyline_length(path.points_m, path.closed);
  const auto& g = route.stop_and_go;
  double spacing = g.count > 0 ? length / static_cast<double>(g.count) : g.spacing_m;
  path.dwell_s = g.dwell_s;
  if (spacing == 0 && route_stops) {
    spacing = route_stops->interval_m;
    path.dwell_s = route_stops->dwell_s;
  }
  if (spacing > 0) {
    const double end = path.closed ? length - spacing / 2 : length;
    for (double s = g.first_at_m; s <= end + 1e-9; s += spacing) path.stops_at_m.push_back(s);
  }
  with_file(scenario.file, [&] { path.validate(); });
  return path;
}

namespace {

/// Runs `f`; a ConfigError or InputError it throws comes out as a ConfigError
/// "<file>: <field>: <what>": whatever is wrong in what a scenario names makes it unrunnable.
template <typename F>
auto with_field(const std::filesystem::path& file, const std::string& field, F&& f) {
  try {
    return f();
  } catch (const ConfigError& e) {
    throw ConfigError(file.string() + ": " + field + ": " + e.what());
  } catch (const InputError& e) {
    throw ConfigError(file.string() + ": " + field + ": " + e.what());
  }
}

std::string format(const char* pattern, auto... values) {
  char text[600];
  std::snprintf(text, sizeof text, pattern, values...);
  return text;
}

/// The route's field that holds segment `segment` (from waypoint `segment` to the next).
std::string route_field(const Scenario& scenario, std::size_t segment, std::size_t waypoints) {
  const std::size_t to = (segment + 1) % waypoints;
  const std::string span = "[" + std::to_string(segment) + "]..[" + std::to_string(to) + "]";
  if (scenario.route.source == "inline") return "route.waypoints" + span;
  if (scenario.route.source == "file")
    return "route.file (" + scenario.route.file.string() + ") waypoints" + span;
  return "route (the generator's default route, waypoints" + span + ")";
}

/// The segment of `path` at arc length `s_m` of its first lap.
std::size_t segment_at(const DrivePath& path, double s_m) {
  double arc = 0;
  const std::size_t n = path.points_m.size();
  for (std::size_t i = 0; i + 1 < n + (path.closed ? 1 : 0); ++i) {
    arc += (path.points_m[(i + 1) % n] - path.points_m[i]).norm();
    if (s_m <= arc) return i;
  }
  return n - 2;
}

/// The route on the drivable ground, everywhere the rear wheels go, and no steeper than the
/// car climbs or descends (over a wheelbase), with no step it cannot mount.
void check_route(const Scenario& scenario, const DrivePath& path,
                 const scenes::DrivableGround& ground) {
  constexpr double kSampleM = 0.25;
  const scenes::SurfaceIndex index(ground.triangles);
  const PathGeometry geometry(path, scenario.controller);
  const ClimbLimits climb = climbable_grades(scenario.vehicle, scenario.controller);
  const double half_track = scenario.vehicle.track_m / 2;
  const double wheelbase = scenario.vehicle.wheelbase_m;
  const double max_step = scenario.scene.drivable.max_step_m;
  const auto fail = [&](double s_m, const std::string& what) {
    throw ConfigError(scenario.file.string() + ": " +
                      route_field(scenario, segment_at(path, s_m), path.points_m.size()) + ": " +
                      what);
  };
  const auto where = [&](const Eigen::Vector2d& p, double s_m) {
    return format("(%.2f, %.2f), %.1f m along the route", p.x(), p.y(), s_m);
  };
  std::vector<double> z_at;  // the ground under the route, every kSampleM
  const auto samples = static_cast<std::size_t>(std::ceil(geometry.length_m() / kSampleM));
  for (std::size_t k = 0; k <= samples; ++k) {
    const double s = std::min(geometry.length_m(), static_cast<double>(k) * kSampleM);
    const Eigen::Vector2d p = geometry.point_at(s);
    const double heading = geometry.heading_at(s);
    const Eigen::Vector2d left(-std::sin(heading), std::cos(heading));
    for (const double side : {0.0, -half_track, half_track}) {
      if (!index.at(p + side * left).empty()) continue;
      fail(s, (side == 0 ? "the route leaves the drivable ground at "
                         : "the car's wheels (the track is vehicle.track_m) leave the drivable "
                           "ground at ") +
                  where(p + side * left, s) + " (" + scenes::to_string(ground.rule) + " found " +
                  format("%.0f m^2", ground.area_m2) +
                  " of it): move the route onto it, or name the ground with scene.drivable");
    }
    const auto levels = index.at(p);
    // The level the car is on: the highest at the start (where it is placed), then the one
    // nearest the last.
    double z = levels.front().z_m;
    if (!z_at.empty()) {
      const double last = z_at.back();
      z = std::min_element(levels.begin(), levels.end(), [&](const auto& a, const auto& b) {
            return std::abs(a.z_m - last) < std::abs(b.z_m - last);
          })->z_m;
      const double step = std::abs(z - last) - climb.uphill_grade * kSampleM;
      if (step > max_step)
        fail(s, format("the ground steps by %.2f m at %s, more than the car mounts "
                       "(scene.drivable_max_step_m = %.2f m)",
                       std::abs(z - last), where(p, s).c_str(), max_step));
    }
    z_at.push_back(z);
    const auto back = static_cast<std::size_t>(std::lround(wheelbase / kSampleM));
    if (z_at.size() <= back) continue;
    const double grade =
        (z - z_at[z_at.size() - 1 - back]) / (static_cast<double>(back) * kSampleM);
    if (grade > climb.uphill_grade) {
      const auto& v = scenario.vehicle;
      const double needed_n = engine_force_for_grade_n(v, scenario.controller, grade);
      fail(s,
           format("the ground rises at %.1f %% over the wheelbase at %s; the car climbs at "
                  "most %.1f %% (%s): %s",
                  100 * grade, where(p, s).c_str(), 100 * climb.uphill_grade,
                  climb.uphill_engine_bound ? "its engine" : "its rear tyres' grip",
                  climb.uphill_engine_bound
                      ? format("raise vehicle.max_engine_force_n (now %.0f N) to at least "
                               "%.0f N",
                               v.max_engine_force_n, needed_n)
                            .c_str()
                      : format("raise vehicle.tyre_friction (now %.2f)", v.tyre_friction).c_str()));
    }
    if (-grade > climb.downhill_grade)
      fail(s, format("the ground falls at %.1f %% over the wheelbase at %s; the car brakes on "
                     "at most %.1f %%: raise vehicle.max_brake_force_n (now %.0f N) or "
                     "vehicle.tyre_friction (now %.2f)",
                     -100 * grade, where(p, s).c_str(), 100 * climb.downhill_grade,
                     scenario.vehicle.max_brake_force_n, scenario.vehicle.tyre_friction));
  }
}

/// The drivable ground the car starts on; an error saying what to do when there is none.
scenes::DrivableGround drivable_ground_of(const Scenario& scenario, const scenes::Scene& scene,
                                          const DrivePath& path) {
  const Eigen::Vector2d start = path.points_m.front();
  auto ground = with_field(scenario.file, "scene.drivable", [&] {
    return scenes::find_drivable_ground(scene, scenario.scene.drivable, start);
  });
  if (!ground.triangles.empty()) return ground;
  const std::string what =
      format("no drivable ground under the route's start (%.2f, %.2f): ", start.x(), start.y()) +
      scenes::nothing_drivable_hint(ground, scenario.scene.drivable);
  throw ConfigError(scenario.file.string() + ": " +
                    (scenario.scene.file.empty()
                         ? std::string("scene.generator")
                         : "scene.file (" + scenario.scene.file.string() + ")") +
                    ": " + what);
}

/// The outputs' sizes for this scene, before anything is drawn or allocated.
void check_output_sizes(const Scenario& scenario, const scenes::Scene& scene,
                        const DrivePath& path) {
  const auto& outputs = scenario.outputs;
  if (outputs.top_view) {
    TopViewConfig view;
    view.resolution_m = outputs.top_view_resolution_m;
    const TopViewFrame frame = top_view_frame(scene, path, view);
    if (frame.megapixels() > kTopViewMaxMegapixels)
      throw ConfigError(scenario.file.string() + ": outputs.top_view_resolution_m: " +
                        top_view_size_problem(frame, view) + " (or outputs.top_view: false)");
  }
  if (outputs.occupancy) {
    constexpr double kMaxCells = 100e6;
    const Eigen::AlignedBox3d box = scenes::world_bounds(scene);
    const double res = outputs.occupancy_config.resolution_m;
    const double cells =
        std::ceil(box.sizes().x() / res + 1) * std::ceil(box.sizes().y() / res + 1);
    if (cells > kMaxCells)
      throw ConfigError(scenario.file.string() +
                        format(": outputs.occupancy_resolution_m: the occupancy raster of "
                               "%.0f m x %.0f m at %g m per cell would have %.0f M cells, more "
                               "than %.0f M: make it at least %.2f m (or outputs.occupancy: "
                               "false)",
                               box.sizes().x(), box.sizes().y(), res, cells / 1e6, kMaxCells / 1e6,
                               std::ceil(res * std::sqrt(cells / kMaxCells) * 100) / 100));
  }
}

sensor::Calibration calibration_of(const Scenario& scenario) {
  if (scenario.calibration.empty()) return sensor::default_hdl64e_calibration();
  auto calibration = with_field(scenario.file, "sensor.calibration",
                                [&] { return sensor::load_calibration(scenario.calibration); });
  with_field(scenario.file, "sensor.calibration", [&] {
    if (calibration.lasers.size() != 64)
      throw ConfigError(scenario.calibration.string() + " has " +
                        std::to_string(calibration.lasers.size()) +
                        " lasers; the simulated HDL-64E has 64");
    for (const auto& laser : calibration.lasers)
      if (laser.laser_id < 0 || laser.laser_id >= 64)
        throw ConfigError(scenario.calibration.string() + " has laser id " +
                          std::to_string(laser.laser_id) + ", outside 0..63");
  });
  return calibration;
}

}  // namespace

PreparedScenario prepare_scenario(const Scenario& scenario) {
  scenario.validate();
  PreparedScenario prepared;
  prepared.calibration = calibration_of(scenario);
  prepared.scene =
      with_field(scenario.file, scenario.scene.file.empty() ? "scene.generator" : "scene.file",
                 [&] { return build_scene(scenario); });
  prepared.path = build_drive_path(scenario);
  prepared.ground = drivable_ground_of(scenario, prepared.scene, prepared.path);
  check_route(scenario, prepared.path, prepared.ground);
  check_output_sizes(scenario, prepared.scene, prepared.path);
  return prepared;
}

namespace {

/// A stage's progress: `done` of `total` `unit`s (total 0: not counted).
using Report = std::function<void(const char* stage, double done, double total, const char* unit)>;

/// Writes a stage's wall time into the manifest's timings ("top view" -> "top_view_s").
class StageTimer {
 public:
  StageTimer(nlohmann::json& timings, std::string name)
      : timings_(timings), key_(std::move(name) + "_s") {
    std::replace(key_.begin(), key_.end(), ' ', '_');
  }
  StageTimer(const StageTimer&) = delete;
  StageTimer& operator=(const StageTimer&) = delete;
  ~StageTimer() {
    timings_[key_] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  nlohmann::json& timings_;
  std::string key_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

/// The drive: the car's and the sensor's trajectories and its stops.
struct DriveStage {
  DriveResult result;
  Eigen::Isometry3d T_vehicle_sensor = Eigen::Isometry3d::Identity();
  sensor::Trajectory sensor_trajectory;
  std::string warning;  // run.on_drive_failure: warning, the drive ended early: why
  nlohmann::json manifest;
};

// A stamp on the capture's clock, as every text file of a run writes it (docs/evaluation.md,
// "One clock").
std::string capture_stamp(double simulation_s, double capture_clock_s) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6f", simulation_s + capture_clock_s);
  return text;
}

DriveStage drive_stage(const Scenario& scenario, const PreparedScenario& prepared,
                       const std::filesystem::path& dir, const Report& report) {
  DriveLimits limits;
  limits.duration_s = scenario.run.duration_s;
  if (scenario.run.revolutions > 0)
    limits.duration_s = static_cast<double>(scenario.run.revolutions) * 60.0 / scenario.sensor.rpm;
  limits.acquisitions = scenario.run.acquisitions;
  limits.laps = scenario.run.laps;
  limits.on_failure = scenario.run.on_drive_failure;
  const double expected_s = limits.duration_s > 0 ? limits.duration_s : 0.0;
  DriveStage stage;
  with_file(scenario.file, [&] {
    stage.result =
        drive(prepared.ground.triangles, prepared.path, scenario.vehicle, scenario.controller,
              limits, [&](double stamp_s) { report("drive", stamp_s, expected_s, "s"); });
  });
  const DriveResult& drive_result = stage.result;
  if (drive_result.failure)
    stage.warning = scenario.file.string() + ": " + drive_result.failure->message;
  stage.T_vehicle_sensor = mount_transform(scenario.mount);
  stage.sensor_trajectory = drive_result.vehicle.sensor_trajectory(stage.T_vehicle_sensor);

  const double capture_clock_s = scenario.sensor.capture_clock_offset_s();
  sensor::write_tum_poses(sensor::shift_stamps(drive_result.vehicle, capture_clock_s),
                          dir / "trajectory_vehicle.txt");
  sensor::write_tum_poses(sensor::shift_stamps(stage.sensor_trajectory, capture_clock_s),
                          dir / "trajectory_sensor.txt");
  write_ground_under_vehicle(drive_result, capture_clock_s, dir / "ground_under_vehicle.txt");
  sensor::write_file_atomically(dir / "vehicle_state.csv", [&](std::ostream& out) {
    out << "stamp_s,speed_mps,pitch_deg,cross_track_m\n" << std::setprecision(9);
    for (std::size_t i = 0; i < drive_result.vehicle.size(); ++i)
      out << capture_stamp(drive_result.vehicle.poses()[i].stamp_s, capture_clock_s) << ','
          << drive_result.speed_mps[i] << ',' << drive_result.pitch_deg[i] << ','
          << drive_result.cross_track_m[i] << '\n';
  });
  const auto& d = drive_result.statistics;
  stage.manifest = {{"simulated_s", drive_result.vehicle.poses().back().stamp_s},
                    {"distance_m", d.distance_m},
                    {"acquisitions", drive_result.stops.size()},
                    {"cross_track_rms_m", d.cross_track_rms_m},
                    {"cross_track_max_m", d.cross_track_max_m},
                    {"max_abs_pitch_deg", d.max_abs_pitch_deg},
                    {"max_abs_roll_deg", d.max_abs_roll_deg},
                    {"max_speed_mps", d.max_speed_mps},
                    {"physics_steps", d.steps},
                    {"steps_off_surface", d.steps_off_surface},
                    {"max_abs_grade", d.max_abs_grade},
                    {"rest_height_m", drive_result.rest_height_m}};
  if (drive_result.failure) {
    const auto& f = *drive_result.failure;
    stage.manifest["failure"] = {
        {"kind", f.kind == DriveFailure::Kind::kStalled ? "stalled" : "left_route"},
        {"stamp_s", f.stamp_s},
        {"position_m", {f.position_m.x(), f.position_m.y(), f.position_m.z()}},
        {"progress_m", f.progress_m},
        {"grade", f.grade},
        {"cross_track_m", f.cross_track_m},
        {"message", f.message}};
  }
  return stage;
}

/// acquisitions.csv: every stop and the ground plane under the sensor there, measured in the
/// scene geometry. Its part of the manifest: the planes' means.
nlohmann::json acquisitions_stage(const Scenario& scenario, const PreparedScenario& prepared,
                                  const DriveStage& driven, const std::filesystem::path& dir) {
  const double capture_clock_s = scenario.sensor.capture_clock_offset_s();
  const EmbreeScene embree(prepared.scene);
  nlohmann::json plane_summary;
  sensor::write_file_atomically(dir / "acquisitions.csv", [&](std::ostream& out) {
    out << "index,start_s,end_s,x_m,y_m,yaw_deg,plane_height_m,plane_normal_angle_deg,"
           "plane_normal_azimuth_deg\n"
        << std::setprecision(9);
    double sum_h = 0, sum_phi = 0;
    std::size_t n = 0;
    for (const auto& stop : driven.result.stops) {
      const double mid_s = (stop.start_s + stop.end_s) / 2;
      const Eigen::Isometry3d T_ws = driven.sensor_trajectory.interpolate(mid_s);
      const auto plane = plane_under_sensor(embree, T_ws);
      const Eigen::Vector3d x_axis = stop.T_world_vehicle.linear().col(0);
      out << stop.index << ',' << capture_stamp(stop.start_s, capture_clock_s) << ','
          << capture_stamp(stop.end_s, capture_clock_s) << ','
          << stop.T_world_vehicle.translation().x() << ',' << stop.T_world_vehicle.translation().y()
          << ',' << std::atan2(x_axis.y(), x_axis.x()) * 180 / kPi << ',';
      if (plane) {
        out << plane->height_m << ',' << plane->normal_angle_deg << ','
            << plane->normal_azimuth_deg;
        sum_h += plane->height_m;
        sum_phi += plane->normal_angle_deg;
        ++n;
      } else {
        out << ",,";
      }
      out << '\n';
    }
    if (n > 0) {
      plane_summary["mean_height_m"] = sum_h / static_cast<double>(n);
      plane_summary["mean_normal_angle_deg"] = sum_phi / static_cast<double>(n);
    }
  });
  return plane_summary;
}

/// The ray caster over the drive (continuous) or over its stops (acquisitions): the unit's
/// calibration.yaml, capture.pcap, the ground truth and the sensor poses.
SimulationReport lidar_stage(const Scenario& scenario, const PreparedScenario& prepared,
                             const DriveStage& driven, const std::filesystem::path& dir,
                             const Report& report) {
  const sensor::Calibration& calibration = prepared.calibration;
  // The unit's calibration file, as a real unit ships with one: a capture of stops holds no
  // complete status-byte cycle, so `zenea map` needs it (--calib).
  sensor::write_ros_yaml(calibration, dir / "calibration.yaml");
  VehicleBody body{vehicle_body_scene(scenario.vehicle), driven.T_vehicle_sensor};
  const LidarSimulator simulator(prepared.scene, calibration, scenario.sensor,
                                 scenario.vehicle_body ? &body : nullptr);
  std::vector<TimeWindow> windows;
  if (scenario.run.capture == CaptureMode::kContinuous)
    windows.push_back({0.0, driven.result.vehicle.poses().back().stamp_s});
  else
    for (const auto& stop : driven.result.stops) windows.push_back({stop.start_s, stop.end_s});
  OutputOptions options;
  options.ground_truth = scenario.outputs.ground_truth;
  options.ground_truth_csv = scenario.outputs.ground_truth_csv;
  options.ground_truth_format = scenario.outputs.ground_truth_format;
  return simulate_to_directory(
      simulator, driven.sensor_trajectory, windows, dir, options, [&](const SimulationProgress& p) {
        report("lidar", double(p.packets_done), double(p.packets_total), "packets");
      });
}

void occupancy_stage(const Scenario& scenario, const PreparedScenario& prepared,
                     const std::filesystem::path& dir) {
  const OccupancyGrid grid = compute_occupancy(prepared.scene, scenario.outputs.occupancy_config);
  write_occupancy(grid, dir / "occupancy.yaml");  // and occupancy.pgm
}

void top_view_stage(const Scenario& scenario, const PreparedScenario& prepared,
                    const DriveStage& driven, const std::filesystem::path& dir) {
  TopViewConfig view;
  view.resolution_m = scenario.outputs.top_view_resolution_m;
  write_top_view(prepared.scene, prepared.path, driven.result, view, dir / "top_view.png");
}

}  // namespace

ScenarioResult run_scenario(const Scenario& scenario, const std::filesystem::path& out_dir,
                            const std::function<void(const ScenarioProgress&)>& progress,
                            bool replace_existing) {
  const auto wall_start = std::chrono::steady_clock::now();
  const Report report = [&](const char* stage, double done, double total, const char* unit) {
    if (progress)
      progress({stage, total > 0 ? std::min(1.0, done / total) : 0.0, done, total, unit});
  };
  nlohmann::json manifest;
  manifest["scenario_file"] = scenario.file.string();
  manifest["seed"] = scenario.seed;
  // capture clock - simulation clock
  manifest["capture_clock_offset_s"] = scenario.sensor.capture_clock_offset_s();
  Scenario effective = scenario;
  JsonWriter writer(manifest["config"] = nlohmann::json::object());
  visit(writer, effective);
  nlohmann::json& timings = manifest["timings"];
  // Runs one named stage: its progress starts at 0, its wall time goes into the timings.
  const auto stage = [&](const char* name, const auto& run) {
    report(name, 0.0, 0.0, "");
    const StageTimer timer(timings, name);
    return run();
  };

  // Everything is checked before the drive and before anything is written.
  const PreparedScenario prepared = stage("scene", [&] { return prepare_scenario(scenario); });
  sensor::OutputDirectory out(out_dir, replace_existing);
  const std::filesystem::path& dir = out.staging();
  ScenarioResult result;
  result.notices = out.notices();
  const DriveStage driven =
      stage("drive", [&] { return drive_stage(scenario, prepared, dir, report); });
  manifest["drive"] = driven.manifest;
  manifest["ground_plane_at_acquisitions"] =
      stage("acquisitions", [&] { return acquisitions_stage(scenario, prepared, driven, dir); });
  if (scenario.outputs.pcap)
    result.lidar =
        stage("lidar", [&] { return lidar_stage(scenario, prepared, driven, dir, report); });
  manifest["lidar"] = {{"packets", result.lidar.packets},
                       {"pulses", result.lidar.pulses},
                       {"rays", result.lidar.rays},
                       {"real_time_factor", result.lidar.real_time_factor()},
                       {"rays_per_s", result.lidar.rays_per_s()}};
  if (scenario.outputs.occupancy)
    stage("occupancy", [&] { occupancy_stage(scenario, prepared, dir); });
  if (scenario.outputs.top_view)
    stage("top view", [&] { top_view_stage(scenario, prepared, driven, dir); });

  report("manifest", 0.0, 0.0, "");  // the last point at which the run can stop without a trace
  result.drive = driven.result.statistics;
  result.drive_warning = driven.warning;
  result.acquisitions = driven.result.stops.size();
  result.simulated_s = driven.result.vehicle.poses().back().stamp_s;
  result.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  timings["total_s"] = result.wall_s;
  for (const auto& file : out.commit(manifest)) result.written.push_back(out.path() / file.name);
  result.written.push_back(out.path() / sensor::kManifestName);
  return result;
}

}  // namespace zenea::sim
