#include "mapping/mapper.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point& start) {
  const auto now = Clock::now();
  const double s = std::chrono::duration<double>(now - start).count();
  start = now;
  return s;
}

// The reference is across a gap when it lies more than this many revolution periods back.
constexpr double kGapPeriods = 1.5;

Transform2d scaled(const Transform2d& T, double factor) {
  return {T.x_m * factor, T.y_m * factor, T.yaw_rad * factor};
}

/// Across a gap the heading may have turned far from the prediction (a corner between two
/// stops): the predicted step turned by +-1, 2, ... gap_yaw_step_deg up to gap_yaw_search_deg.
std::vector<Transform2d> turned_seeds(const Transform2d& predicted, const IcpConfig& icp) {
  const double step = icp.gap_yaw_step_deg * std::numbers::pi / 180.0;
  const double search = icp.gap_yaw_search_deg * std::numbers::pi / 180.0;
  std::vector<Transform2d> seeds;
  for (double offset = step; offset <= search + 1e-9; offset += step)
    for (const double sign : {-1.0, 1.0}) {
      Transform2d seed = predicted;
      seed.yaw_rad += sign * offset;
      seeds.push_back(seed);
    }
  return seeds;
}

}  // namespace

void MapperConfig::validate() const {
  plane.validate();
  segmentation.validate();
  grids.validate();
  registration.validate();
  icp.validate();
  odometry.validate();
  global.validate();
  if (method == RegistrationMethod::kOdometry &&
      (refine != RefineMethod::kNone || motion_compensation)) {
    throw ConfigError(
        "mapper: the ICP refinement and motion compensation belong to the Harris registration; "
        "the odometry deskews and registers every revolution in 6-DoF itself");
  }
  if (!(nominal_period_s > 0.0)) throw ConfigError("mapper.nominal_period_s: must be > 0");
  if (reference_revolutions < 1 || reference_revolutions > 16)
    throw ConfigError("mapper.reference_revolutions: must be in [1, 16]");
}

Mapper::Mapper(const MapperConfig& config) : config_(config), global_(config.global) {
  config_.validate();
  if (config_.method == RegistrationMethod::kOdometry) {
    odometry_ = std::make_unique<LidarOdometry>(config_.odometry);
    if (config_.plane.method == PlaneMethod::kRegional && config_.plane.regional.memory.enabled)
      ground_memory_.emplace(config_.plane.regional);
  }
}

const RevolutionResult& Mapper::add(const sensor::Revolution& input) {
  auto start = Clock::now();
  const auto begin = start;
  RevolutionResult result;
  result.index = input.index;
  result.points = input.points.size();
  // A revolution's pose is its middle's: its points are measured on average then, and motion
  // compensation moves them there (an error in the velocity then shears the revolution about
  // its middle instead of shifting it, which fed back into the next step's velocity).
  result.stamp_s = 0.5 * (input.start_stamp_s + input.end_stamp_s);
  if (!results_.empty() && !(result.stamp_s > results_.back().stamp_s)) {
    result.stamp_s = results_.back().stamp_s + config_.nominal_period_s;
  }
  if (odometry_) {
    add_by_odometry(input, result);
    result.times.total_s = std::chrono::duration<double>(Clock::now() - begin).count();
    if (!config_.keep_results) results_.clear();
    results_.push_back(std::move(result));
    return results_.back();
  }
  const double dt_s = have_reference_ ? result.stamp_s - reference_stamp_s_ : 0.0;
  // A gap in the capture (stop-and-go acquisitions, lost packets) separates the reference from
  // this revolution: the motion across it says nothing about the motion during a revolution.
  const double period_s =
      std::max(config_.nominal_period_s, input.end_stamp_s - input.start_stamp_s);
  // After a sensor-clock jump or reset the stamps say nothing about the time since the
  // reference: nothing is extrapolated across it, registration places the revolution from the
  // reference's pose (a new trajectory segment, sensor::Revolution::segment_start).
  const bool new_segment = have_reference_ && input.segment_start;
  const bool across_gap = have_reference_ && (new_segment || dt_s > kGapPeriods * period_s);
  const Transform2d predicted =
      new_segment ? Transform2d{} : predicted_motion(dt_s, across_gap, result.stamp_s);
  result.T_reference_predicted = predicted;

  // Motion compensation (beyond the paper): points moved to the revolution's middle.
  const sensor::Revolution* revolution = &input;
  sensor::Revolution deskewed;
  if (config_.motion_compensation && have_velocity_) {
    deskewed = input;
    deskew(deskewed, last_T_plane_sensor_, velocity_, result.stamp_s);
    revolution = &deskewed;
  }
  result.times.deskew_s = seconds_since(start);

  auto labels = ground_and_labels(*revolution, &ground_prior_, result);  // section 1.1
  if (result.plane.valid) ground_prior_ = result.plane;
  start = Clock::now();

  LocalMaps maps = build_local_maps(*revolution, result.plane, labels, config_.grids);  // 1.2
  result.times.grids_s = seconds_since(start);

  std::vector<Eigen::Vector2d> icp_samples;
  if (maps.valid && config_.refine == RefineMethod::kIcp) {
    icp_samples = icp_points(*revolution, labels, maps.T_plane_sensor, config_.icp);
  }

  // Section 2: the Harris corners of M_INT, once per revolution (registered as the current
  // revolution now, as the reference later).
  IntensityCorners corners;
  if (maps.valid) corners = detect_intensity_corners(maps, config_.registration);

  if (!maps.valid) {
    result.failure = "no ground plane: " + result.plane.failure;
  } else if (!have_reference_) {
    result.first = true;
    result.registered = true;
    T_plane_sensor_first_ = maps.T_plane_sensor;
    result.times.registration_s = seconds_since(start);
  } else {
    // Section 2: correlation, consensus, least squares.
    std::vector<CornerMatch> inliers;
    result.registration = register_corners(references_.back().corners, corners,
                                           config_.registration, &predicted, &inliers);
    result.T_reference_current = result.registration.T_previous_current;
    result.registered = result.registration.ok;
    if (result.registered && references_.size() > 1) {
      result.T_reference_current =
          registered_to_references(corners, result.T_reference_current, std::move(inliers));
    }
    result.times.registration_s = seconds_since(start);
    if (config_.refine == RefineMethod::kIcp) {
      std::vector<Transform2d> seeds;
      if (result.registered) seeds.push_back(result.T_reference_current);
      seeds.push_back(predicted);
      if (across_gap) {
        const auto turned = turned_seeds(predicted, config_.icp);
        seeds.insert(seeds.end(), turned.begin(), turned.end());
      }
      result.icp = refine_icp_from_seeds(reference_icp_points_, icp_samples, seeds, config_.icp);
      if (result.icp.ok) {
        result.T_reference_current = result.icp.T_previous_current;
        result.registered = true;
      }
      result.times.refinement_s = seconds_since(start);
    }
    if (!result.registered) {
      result.failure = "registration failed: " + result.registration.failure;
      if (config_.refine == RefineMethod::kIcp) result.failure += "; " + result.icp.failure;
      result.T_reference_current = predicted;
    }
  }
  seconds_since(start);

  // eq. (5): chain to the first revolution through the reference.
  if (have_reference_) {
    result.T_map_plane = reference_T_map_plane_ * result.T_reference_current;
  }
  const Eigen::Isometry3d T_plane_sensor = maps.valid ? maps.T_plane_sensor : last_T_plane_sensor_;
  result.T_world_sensor =
      world_from_sensor(T_plane_sensor_first_, result.T_map_plane, T_plane_sensor);
  if (maps.valid && result.registered) {
    result.in_global_map =
        global_.add(maps, result.T_map_plane, result.T_world_sensor, *revolution, labels);
    if (have_reference_ && dt_s > 0.0 && !new_segment) {
      if (across_gap) {
        gap_step_ = result.T_reference_current;
        gap_step_dt_s_ = dt_s;
        gap_step_stamp_s_ = result.stamp_s;
        have_gap_step_ = true;
      } else {
        velocity_ = scaled(result.T_reference_current, 1.0 / dt_s);
        have_velocity_ = true;
      }
    }
  }
  result.times.global_map_s = seconds_since(start);

  if (maps.valid) {
    have_reference_ = true;
    reference_T_map_plane_ = result.T_map_plane;
    reference_stamp_s_ = result.stamp_s;
    last_T_plane_sensor_ = maps.T_plane_sensor;
    reference_icp_points_ = std::move(icp_samples);
    references_.push_back({std::move(corners), result.T_map_plane});
    if (int(references_.size()) > config_.reference_revolutions) references_.pop_front();
  }
  if (config_.keep_local_maps) kept_local_maps_.push_back(maps);
  last_maps_ = std::move(maps);
  last_labels_ = std::move(labels);
  result.times.total_s = std::chrono::duration<double>(Clock::now() - begin).count();
  if (!config_.keep_results) results_.clear();
  results_.push_back(std::move(result));
  return results_.back();
}

void Mapper::add_by_odometry(const sensor::Revolution& input, RevolutionResult& result) {
  auto start = Clock::now();
  const double period_s =
      std::max(config_.nominal_period_s, input.end_stamp_s - input.start_stamp_s);
  deskewed_ = input;
  result.odometry = odometry_->add(deskewed_, result.stamp_s, period_s, input.segment_start);
  result.first = result.odometry.first;
  result.registered = result.odometry.registered;
  result.T_world_sensor = result.odometry.T_world_sensor;
  if (!result.registered) result.failure = result.odometry.failure;
  result.times.registration_s = seconds_since(start);

  // The plane and the local maps of the deskewed revolution, on the ground under it. The
  // regional model's prior is the last plane moved by the odometry's motion since (seeded by
  // the pose), else the last plane as it was in the sensor frame.
  GroundSurface prior{ground_prior_, ground_surface_};
  if (prior.plane.valid && result.registered && have_prior_pose_)
    prior = moved(prior, T_world_prior_.inverse() * result.T_world_sensor);
  std::optional<Eigen::Isometry3d> T_map_registered;  // the ground memory's pose
  if (result.registered && T_map_world_) T_map_registered = *T_map_world_ * result.T_world_sensor;
  auto labels = ground_and_labels(deskewed_, &prior.plane, result,
                                  T_map_registered ? &*T_map_registered : nullptr, &prior);
  if (result.plane.valid) {
    ground_prior_ = result.plane;
    T_world_prior_ = result.T_world_sensor;
    have_prior_pose_ = result.registered;
  }
  start = Clock::now();
  LocalMaps maps = build_local_maps(deskewed_, result.plane, labels, config_.grids);
  result.times.grids_s = seconds_since(start);
  if (!maps.valid && result.failure.empty())
    result.failure = "no ground plane: " + result.plane.failure;

  // The map frame: the plane frame of the first revolution with a plane, horizontal for the
  // 2D maps. Each revolution's local maps go in by their full pose, projected on it: the
  // plane frame's (x', y') -> the map frame's (x, y), an affine map (a tilted revolution's
  // cells are foreshortened).
  if (maps.valid && !T_map_world_) {
    T_map_world_ = maps.T_plane_sensor * result.T_world_sensor.inverse();
    odometry_->set_world_up(result.T_world_sensor.linear() * result.plane.normal_sensor);
  }
  if (T_map_world_) {
    const Eigen::Isometry3d T_map_sensor = *T_map_world_ * result.T_world_sensor;
    const Eigen::Isometry3d T_map_plane =
        maps.valid ? T_map_sensor * maps.T_plane_sensor.inverse() : T_map_sensor;
    const Eigen::Matrix3d R = T_map_plane.linear();
    result.T_map_plane = {T_map_plane.translation().x(), T_map_plane.translation().y(),
                          std::atan2(R(1, 0), R(0, 0))};
    if (maps.valid && result.registered) {
      Eigen::Affine2d map_from_plane = Eigen::Affine2d::Identity();
      map_from_plane.linear() = R.topLeftCorner<2, 2>();
      map_from_plane.translation() = T_map_plane.translation().head<2>();
      result.in_global_map =
          global_.add_projected(maps, map_from_plane, result.T_world_sensor, deskewed_, labels);
    }
  }
  result.times.global_map_s = seconds_since(start);
  if (config_.keep_local_maps) kept_local_maps_.push_back(maps);
  last_maps_ = std::move(maps);
  last_labels_ = std::move(labels);
}

std::vector<std::uint8_t> Mapper::ground_and_labels(const sensor::Revolution& revolution,
                                                    const GroundPlane* prior,
                                                    RevolutionResult& result,
                                                    const Eigen::Isometry3d* T_map_sensor,
                                                    const GroundSurface* prior_surface) {
  auto start = Clock::now();
  GroundModel ground;
  if (config_.plane.method == PlaneMethod::kRegional) {
    const bool remember = ground_memory_ && T_map_sensor != nullptr;
    GroundPlane remembered;
    if (remember && prior != nullptr && prior->valid)
      remembered = ground_memory_->plane_under(*T_map_sensor, *prior, result.stamp_s);
    ground = estimate_ground_model(revolution, config_.plane.regional, config_.plane.limits, prior,
                                   &remembered, prior_surface);
    if (ground.valid) ground_surface_ = ground.surface.coefficients;
    if (remember && ground.valid)
      ground_memory_->add(ground.vehicle_returns, *T_map_sensor, result.stamp_s);
    result.plane = ground.under_vehicle;
  } else {
    result.plane = estimate_ground_plane(revolution, config_.plane);
    result.plane.profile.clear();
  }
  result.times.plane_s = seconds_since(start);
  auto labels = ground.valid ? segment_ground(revolution, ground, config_.segmentation)
                             : segment_ground(revolution, result.plane, config_.segmentation);
  for (const auto label : labels) result.ground_points += label == kGroundLabel ? 1 : 0;
  result.times.segmentation_s = seconds_since(start);
  return labels;
}

Transform2d Mapper::predicted_motion(double dt_s, bool across_gap, double stamp_s) const {
  if (!config_.predict_motion) return {};
  // Stop-and-go: the car rests at each stop (velocity ~0) and drives about the same step
  // between stops, so the last gap's step, if recent, predicts this one.
  if (across_gap && have_gap_step_ && stamp_s - gap_step_stamp_s_ < 3.0 * dt_s)
    return scaled(gap_step_, dt_s / gap_step_dt_s_);
  return have_velocity_ ? scaled(velocity_, dt_s) : Transform2d{};
}

Transform2d Mapper::registered_to_references(const IntensityCorners& corners,
                                             const Transform2d& T_reference_current,
                                             std::vector<CornerMatch> reference_inliers) const {
  // The older references are registered from the reference's result: the rotation is known,
  // so a rotation search correlates only the neighbourhoods turned as the guess turns them.
  RegistrationConfig older = config_.registration;
  if (older.rotation_search_deg > 0.0) older.rotation_search_deg = 0.5 * older.rotation_step_deg;
  const Transform2d T_map_current = reference_T_map_plane_ * T_reference_current;
  std::vector<Eigen::Vector2d> current_m, map_m;
  const auto pool = [&](const std::vector<CornerMatch>& matches, const Transform2d& T_map_plane) {
    for (const auto& match : matches) {
      current_m.push_back(match.current_m);
      map_m.push_back(T_map_plane.apply(match.previous_m));
    }
  };
  pool(reference_inliers, reference_T_map_plane_);
  for (std::size_t k = 0; k + 1 < references_.size(); ++k) {
    const Reference& reference = references_[k];
    const Transform2d guess = reference.T_map_plane.inverse() * T_map_current;
    if (register_corners(reference.corners, corners, older, &guess, &reference_inliers).ok)
      pool(reference_inliers, reference.T_map_plane);
  }
  // The paper's least squares (step 4) over every reference's inliers, in the map frame.
  Transform2d T_map_fitted = T_map_current;
  if (!fit_rigid_transform(current_m, map_m, T_map_fitted)) return T_reference_current;
  return reference_T_map_plane_.inverse() * T_map_fitted;
}

sensor::Trajectory Mapper::trajectory() const {
  sensor::Trajectory trajectory;
  for (const auto& result : results_) trajectory.append({result.stamp_s, result.T_world_sensor});
  return trajectory;
}

}  // namespace zenea::mapping
