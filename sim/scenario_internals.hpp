#pragma once
// What the scenario's three files share, not part of the library's interface: scenario.cpp
// reads and resolves scenario files, scenario_preparation.cpp checks and builds what a run
// needs, scenario_run.cpp runs its stages and writes the manifest.

#include <filesystem>

#include "sensor_model/errors.hpp"
#include "sim/scenario.hpp"

namespace zenea::sim::scenario_internals {

/// A regular file at `path`; false where the system cannot tell either (a name too long, ...), so
/// that such a name reads as "no such file" instead of escaping as a filesystem_error.
inline bool is_file(const std::filesystem::path& path) {
  std::error_code unreadable;
  return std::filesystem::is_regular_file(path, unreadable);
}

/// Runs `check`, its ConfigError prefixed with the scenario file's name.
template <typename F>
void with_file(const std::filesystem::path& file, F&& check) {
  try {
    check();
  } catch (const ConfigError& e) {
    throw ConfigError(file.string() + ": " + e.what());
  }
}

// ---- One description of every field, read from YAML or written to JSON (the manifest) -------

/// Every field of a scenario in the file's layout. V is a reader (YAML), a writer (the
/// manifest's JSON) or the path resolver: v.section(key, body) opens a map, c.field(key, member)
/// visits one field.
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
      p.field("centre_dash_m", q.centre_dash_m);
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

}  // namespace zenea::sim::scenario_internals
