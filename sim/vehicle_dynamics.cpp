#include "sim/vehicle_dynamics.hpp"

#include <btBulletDynamicsCommon.h>

#include <BulletDynamics/Vehicle/btRaycastVehicle.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numbers>
#include <string>

#include "sensor_model/errors.hpp"
#include "sim/printf_string.hpp"
#include "sim/vehicle_controller.hpp"

namespace zenea::sim {
namespace {

constexpr double kSettleOnPlaneS = 6.0;  // settled_rest_height_m: the body mode has died out

/// The Bullet objects of one simulation; members in construction order (destroyed in reverse).
struct PhysicsWorld {
  btDefaultCollisionConfiguration collision_configuration;
  btCollisionDispatcher dispatcher{&collision_configuration};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &collision_configuration};
  std::unique_ptr<btTriangleMesh> ground_mesh;
  std::unique_ptr<btCollisionShape> ground_shape;
  std::unique_ptr<btRigidBody> ground;
  std::unique_ptr<btBoxShape> chassis_box;
  std::unique_ptr<btCompoundShape> chassis_shape;
  std::unique_ptr<btDefaultMotionState> chassis_motion;
  std::unique_ptr<btRigidBody> chassis;
  std::unique_ptr<btDefaultVehicleRaycaster> raycaster;
  std::unique_ptr<btRaycastVehicle> vehicle;
  std::array<Eigen::Vector3d, 4> hardpoints_chassis_m;  // suspension tops, centre-of-mass frame
  double wheel_ray_m = 0.0;  // Bullet's wheel ray: suspension rest length + wheel radius

  PhysicsWorld() { world.setGravity(btVector3(0, 0, btScalar(-kGravity_mps2))); }
  ~PhysicsWorld() {
    if (vehicle) world.removeAction(vehicle.get());
    if (chassis) world.removeRigidBody(chassis.get());
    if (ground) world.removeRigidBody(ground.get());
  }

  void set_ground(std::unique_ptr<btCollisionShape> shape) {
    ground_shape = std::move(shape);
    btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, ground_shape.get());
    info.m_friction = 1.0;
    ground = std::make_unique<btRigidBody>(info);
    world.addRigidBody(ground.get());
  }

  /// Chassis box centred above the centre of mass (ground clearance), wheels below it.
  void add_car(const VehicleConfig& config, const btTransform& T_world_chassis) {
    const auto& size = config.chassis_size_m;
    const btVector3 half(btScalar(size.x() / 2), btScalar(size.y() / 2), btScalar(size.z() / 2));
    chassis_box = std::make_unique<btBoxShape>(half);
    chassis_shape = std::make_unique<btCompoundShape>();
    const double box_centre_above_com_m =
        (size.z() / 2 + config.ground_clearance_m) - config.centre_of_mass_height_m;
    btTransform child;
    child.setIdentity();
    child.setOrigin(btVector3(0, 0, btScalar(box_centre_above_com_m)));
    chassis_shape->addChildShape(child, chassis_box.get());
    btVector3 inertia(0, 0, 0);
    chassis_box->calculateLocalInertia(btScalar(config.mass_kg), inertia);
    chassis_motion = std::make_unique<btDefaultMotionState>(T_world_chassis);
    btRigidBody::btRigidBodyConstructionInfo info(btScalar(config.mass_kg), chassis_motion.get(),
                                                  chassis_shape.get(), inertia);
    chassis = std::make_unique<btRigidBody>(info);
    chassis->setActivationState(DISABLE_DEACTIVATION);
    world.addRigidBody(chassis.get());

    // Bullet's suspension constants are per unit chassis mass (it multiplies the force by it).
    btRaycastVehicle::btVehicleTuning tuning;
    tuning.m_suspensionStiffness = btScalar(config.suspension_stiffness_n_per_m / config.mass_kg);
    tuning.m_suspensionCompression =
        btScalar(config.suspension_compression_damping_ns_per_m / config.mass_kg);
    tuning.m_suspensionDamping =
        btScalar(config.suspension_relaxation_damping_ns_per_m / config.mass_kg);
    tuning.m_maxSuspensionTravelCm = btScalar(config.suspension_travel_m * 100.0);
    tuning.m_frictionSlip = btScalar(config.tyre_friction);
    // Bullet clips each wheel's spring force here; four times the car's weight never binds.
    tuning.m_maxSuspensionForce = btScalar(4.0 * config.mass_kg * kGravity_mps2);
    raycaster = std::make_unique<btDefaultVehicleRaycaster>(&world);
    vehicle = std::make_unique<btRaycastVehicle>(tuning, chassis.get(), raycaster.get());
    vehicle->setCoordinateSystem(1, 2, 0);  // right = y (left, by index only), up = z, fwd = x
    world.addAction(vehicle.get());

    // Hardpoint height so that the centre of mass sits at its nominal height once sagged.
    const double sag_m =
        config.mass_kg * kGravity_mps2 / (4.0 * config.suspension_stiffness_n_per_m);
    const double hardpoint_z_m = config.suspension_rest_length_m - sag_m + config.wheel_radius_m -
                                 config.centre_of_mass_height_m;
    const btVector3 down(0, 0, -1);
    const btVector3 axle(0, 1, 0);
    for (int i = 0; i < 4; ++i) {
      const bool front = i < 2;
      const double x = front ? config.wheelbase_m / 2 : -config.wheelbase_m / 2;
      const double y = (i % 2 == 0) ? config.track_m / 2 : -config.track_m / 2;
      auto& wheel = vehicle->addWheel(btVector3(btScalar(x), btScalar(y), btScalar(hardpoint_z_m)),
                                      down, axle, btScalar(config.suspension_rest_length_m),
                                      btScalar(config.wheel_radius_m), tuning, front);
      wheel.m_rollInfluence = btScalar(config.roll_influence);
      hardpoints_chassis_m[static_cast<std::size_t>(i)] = Eigen::Vector3d(x, y, hardpoint_z_m);
    }
    wheel_ray_m = config.suspension_rest_length_m + config.wheel_radius_m;
  }

  struct GroundHit {
    Eigen::Vector3d point_m;
    Eigen::Vector3d normal;  // unit, facing the ray's origin
  };
  /// The drivable ground along the segment from -> to (the car's own body is not hit).
  std::optional<GroundHit> ground_hit(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
    struct GroundOnly : btCollisionWorld::ClosestRayResultCallback {
      using ClosestRayResultCallback::ClosestRayResultCallback;
      const btCollisionObject* ground = nullptr;
      bool needsCollision(btBroadphaseProxy* proxy) const override {
        return proxy->m_clientObject == ground;
      }
    };
    GroundOnly ray(btVector3(btScalar(from.x()), btScalar(from.y()), btScalar(from.z())),
                   btVector3(btScalar(to.x()), btScalar(to.y()), btScalar(to.z())));
    ray.ground = ground.get();
    world.rayTest(ray.m_rayFromWorld, ray.m_rayToWorld, ray);
    if (!ray.hasHit()) return std::nullopt;
    const btVector3& p = ray.m_hitPointWorld;
    const btVector3& n = ray.m_hitNormalWorld;
    return GroundHit{Eigen::Vector3d(p.x(), p.y(), p.z()),
                     Eigen::Vector3d(n.x(), n.y(), n.z()).normalized()};
  }

  /// The plane the car stands on (GroundPlane) with the chassis at T_world_chassis: the wheels'
  /// rays from their hardpoints along the chassis' down axis, as Bullet casts them.
  std::optional<GroundPlane> ground_under(const Eigen::Isometry3d& T_world_chassis) {
    const Eigen::Vector3d down = -T_world_chassis.linear().col(2);
    std::array<GroundHit, 4> hits;
    std::size_t n = 0;
    for (const auto& hardpoint : hardpoints_chassis_m) {
      const Eigen::Vector3d from = T_world_chassis * hardpoint;
      if (auto hit = ground_hit(from, from + wheel_ray_m * down)) hits[n++] = *hit;
    }
    if (n == 0) return std::nullopt;
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < n; ++i) normal += hits[i].normal;
    GroundPlane plane;
    plane.normal = normal.normalized();
    plane.offset_m = 0.0;
    for (std::size_t i = 0; i < n; ++i) plane.offset_m += plane.normal.dot(hits[i].point_m);
    plane.offset_m /= static_cast<double>(n);
    return plane;
  }
};

btTransform to_bt(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.rotation());
  return btTransform(
      btQuaternion(btScalar(q.x()), btScalar(q.y()), btScalar(q.z()), btScalar(q.w())),
      btVector3(btScalar(T.translation().x()), btScalar(T.translation().y()),
                btScalar(T.translation().z())));
}

Eigen::Isometry3d from_bt(const btTransform& T) {
  const btQuaternion q = T.getRotation();
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix();
  out.translation() = Eigen::Vector3d(T.getOrigin().x(), T.getOrigin().y(), T.getOrigin().z());
  return out;
}

std::unique_ptr<btCollisionShape> ground_shape(const std::vector<scenes::WorldTriangle>& triangles,
                                               std::unique_ptr<btTriangleMesh>& mesh) {
  if (triangles.empty())
    throw InputError("scene: no drivable ground (docs/scenes.md, \"Drivable ground\")");
  mesh = std::make_unique<btTriangleMesh>(true, false);
  for (const auto& t : triangles) {
    btVector3 v[3];
    for (int k = 0; k < 3; ++k)
      v[k] = btVector3(btScalar(t[k].x()), btScalar(t[k].y()), btScalar(t[k].z()));
    mesh->addTriangle(v[0], v[1], v[2], false);
  }
  return std::make_unique<btBvhTriangleMeshShape>(mesh.get(), true);
}

double pitch_deg_of(const Eigen::Matrix3d& R) {
  return -std::asin(std::clamp(R(2, 0), -1.0, 1.0)) * kDegPerRad;
}
double roll_deg_of(const Eigen::Matrix3d& R) {
  return std::asin(std::clamp(R(2, 1), -1.0, 1.0)) * kDegPerRad;
}

/// The message of a stall: where, the grade, and which limit to raise.
std::string stall_message(const DriveFailure& f, const VehicleConfig& vehicle,
                          const ControllerConfig& controller) {
  std::string text = printf_string(
      "the car stalled at (%.1f, %.1f, %.1f) m, %.1f m along the route, %.1f s into the drive "
      "(less than controller.stall_progress_m = %.2f m of progress in controller.stall_time_s = "
      "%.1f s), on a grade of %.1f %% (%.1f deg): ",
      f.position_m.x(), f.position_m.y(), f.position_m.z(), f.progress_m, f.stamp_s,
      controller.stall_progress_m, controller.stall_time_s, 100 * f.grade,
      std::atan(f.grade) * kDegPerRad);
  const double sin_slope = std::sin(std::atan(f.grade));
  const double needed_n = vehicle.mass_kg * (kGravity_mps2 * sin_slope + controller.max_accel_mps2);
  if (f.grade > 0.02 && needed_n > vehicle.max_engine_force_n) {
    text += printf_string(
        "climbing it and accelerating at controller.max_accel_mps2 needs about %.0f N: raise "
        "vehicle.max_engine_force_n (now %.0f N)",
        needed_n, vehicle.max_engine_force_n);
  } else if (f.grade > 0.02) {
    text += printf_string(
        "the engine's force (vehicle.max_engine_force_n = %.0f N) exceeds what the rear tyres "
        "can transmit: raise vehicle.tyre_friction (now %.2f) or lower the route's grade",
        vehicle.max_engine_force_n, vehicle.tyre_friction);
  } else {
    text += "the car is blocked (a step higher than it can mount, or an obstacle on its route)";
  }
  return text;
}

std::string left_route_message(const DriveFailure& f, const ControllerConfig& controller) {
  return printf_string(
      "the car left the route at (%.1f, %.1f, %.1f) m, %.1f m along it, %.1f s into the drive: "
      "its rear axle was %.2f m from the route, more than controller.max_cross_track_m = %.2f m "
      "for longer than controller.max_off_route_s = %.1f s, on a grade of %.1f %%: slow down "
      "where the route turns (route.max_speed_mps, controller.max_lateral_accel_mps2), keep the "
      "route on the drivable ground, or raise controller.max_cross_track_m",
      f.position_m.x(), f.position_m.y(), f.position_m.z(), f.progress_m, f.stamp_s,
      f.cross_track_m, controller.max_cross_track_m, controller.max_off_route_s, 100 * f.grade);
}

/// Watches the drive for a stall or a departure from the route.
class FailureMonitor {
 public:
  explicit FailureMonitor(const ControllerConfig& controller) : controller_(controller) {}

  std::optional<DriveFailure::Kind> check(double stamp_s, bool driving, double progress_m,
                                          double cross_track_m) {
    if (!driving || progress_m >= progress_at_m_ + controller_.stall_progress_m) {
      progress_since_s_ = stamp_s;
      progress_at_m_ = progress_m;
    }
    if (!driving || cross_track_m <= controller_.max_cross_track_m) off_route_since_s_ = stamp_s;
    if (stamp_s - progress_since_s_ > controller_.stall_time_s) return DriveFailure::Kind::kStalled;
    if (stamp_s - off_route_since_s_ > controller_.max_off_route_s)
      return DriveFailure::Kind::kLeftRoute;
    return std::nullopt;
  }

 private:
  const ControllerConfig& controller_;
  double progress_since_s_ = 0.0;  // the last time the car made progress (or was held)
  double progress_at_m_ = 0.0;
  double off_route_since_s_ = 0.0;  // the last time it was on the route (or held)
};

}  // namespace

void VehicleConfig::validate() const {
  require_config(mass_kg >= 100 && mass_kg <= 50000, "vehicle.mass_kg", "in [100, 50000]");
  require_config((chassis_size_m.array() > 0.2).all() && (chassis_size_m.array() < 30).all(),
                 "vehicle.chassis_size_m", "three sizes in (0.2, 30) m");
  require_config(centre_of_mass_height_m > 0.1 && centre_of_mass_height_m < 3,
                 "vehicle.centre_of_mass_height_m", "in (0.1, 3) m");
  require_config(wheelbase_m > 0.5 && wheelbase_m < chassis_size_m.x() + 1, "vehicle.wheelbase_m",
                 "in (0.5, chassis length + 1) m");
  require_config(track_m > 0.3 && track_m < chassis_size_m.y() + 1, "vehicle.track_m",
                 "in (0.3, chassis width + 1) m");
  require_config(wheel_radius_m > 0.05 && wheel_radius_m < 1.5, "vehicle.wheel_radius_m",
                 "in (0.05, 1.5) m");
  require_config(suspension_rest_length_m > 0.05 && suspension_rest_length_m < 1.5,
                 "vehicle.suspension_rest_length_m", "in (0.05, 1.5) m");
  require_config(suspension_travel_m > 0.01 && suspension_travel_m <= suspension_rest_length_m,
                 "vehicle.suspension_travel_m", "in (0.01, suspension_rest_length_m] m");
  require_config(suspension_stiffness_n_per_m > 0, "vehicle.suspension_stiffness_n_per_m", "> 0");
  const double sag_m = mass_kg * kGravity_mps2 / (4.0 * suspension_stiffness_n_per_m);
  require_config(sag_m < suspension_travel_m, "vehicle.suspension_stiffness_n_per_m",
                 "stiff enough that the static sag (" + std::to_string(sag_m) +
                     " m) is below suspension_travel_m");
  require_config(suspension_compression_damping_ns_per_m >= 0,
                 "vehicle.suspension_compression_damping_ns_per_m", ">= 0");
  require_config(suspension_relaxation_damping_ns_per_m >= 0,
                 "vehicle.suspension_relaxation_damping_ns_per_m", ">= 0");
  require_config(tyre_friction > 0 && tyre_friction <= 3, "vehicle.tyre_friction", "in (0, 3]");
  require_config(roll_influence >= 0 && roll_influence <= 1, "vehicle.roll_influence", "in [0, 1]");
  require_config(max_engine_force_n > 0, "vehicle.max_engine_force_n", "> 0");
  require_config(max_brake_force_n > 0, "vehicle.max_brake_force_n", "> 0");
  require_config(max_steer_deg > 1 && max_steer_deg < 60, "vehicle.max_steer_deg",
                 "in (1, 60) deg");
  require_config(physics_rate_hz >= 60 && physics_rate_hz <= 2000, "vehicle.physics_rate_hz",
                 "in [60, 2000] Hz");
  require_config(ground_clearance_m >= 0.05 && ground_clearance_m < chassis_size_m.z(),
                 "vehicle.ground_clearance_m", "in [0.05, chassis height) m");
  require_config(start_drop_m >= 0 && start_drop_m <= 0.5, "vehicle.start_drop_m", "in [0, 0.5] m");
}

void ControllerConfig::validate() const {
  require_config(lookahead_min_m > 0.5 && lookahead_min_m < 50, "controller.lookahead_min_m",
                 "in (0.5, 50) m");
  require_config(lookahead_time_s >= 0 && lookahead_time_s < 10, "controller.lookahead_time_s",
                 "in [0, 10) s");
  require_config(speed_kp > 0 && speed_kp < 100, "controller.speed_kp", "in (0, 100) 1/s");
  require_config(speed_ki >= 0 && speed_ki < 100, "controller.speed_ki", "in [0, 100) 1/s^2");
  require_config(max_accel_mps2 > 0 && max_accel_mps2 < 10, "controller.max_accel_mps2",
                 "in (0, 10)");
  require_config(max_decel_mps2 > 0 && max_decel_mps2 < 10, "controller.max_decel_mps2",
                 "in (0, 10)");
  require_config(max_lateral_accel_mps2 > 0 && max_lateral_accel_mps2 < 10,
                 "controller.max_lateral_accel_mps2", "in (0, 10)");
  require_config(settle_time_s >= 0 && settle_time_s < 60, "controller.settle_time_s",
                 "in [0, 60) s");
  const auto positive = [](double value, double below, const char* field, const char* range) {
    require_config(value > 0 && value < below, std::string("controller.") + field, range);
  };
  positive(min_pursuit_distance_m, 50, "min_pursuit_distance_m", "in (0, 50) m");
  positive(curvature_min_segment_m, 50, "curvature_min_segment_m", "in (0, 50) m");
  positive(crawl_speed_mps, 10, "crawl_speed_mps", "in (0, 10) m/s");
  positive(speed_plan_horizon_m, 1000, "speed_plan_horizon_m", "in (0, 1000) m");
  positive(feedforward_preview_m, 10, "feedforward_preview_m", "in (0, 10) m");
  require_config(stop_plan_decel_share > 0 && stop_plan_decel_share <= 1,
                 "controller.stop_plan_decel_share", "in (0, 1]");
  require_config(stop_margin_m >= 0 && stop_margin_m < 1, "controller.stop_margin_m",
                 "in [0, 1) m");
  positive(stop_capture_radius_m, 5, "stop_capture_radius_m", "in (0, 5) m");
  positive(stopped_speed_mps, 2, "stopped_speed_mps", "in (0, 2) m/s");
  require_config(stop_passed_m > stop_capture_radius_m && stop_passed_m < 100,
                 "controller.stop_passed_m", "in (stop_capture_radius_m, 100) m");
  require_config(route_end_margin_m >= 0 && route_end_margin_m < 10,
                 "controller.route_end_margin_m", "in [0, 10) m");
  require_config(progress_window_back_m >= 0 && progress_window_back_m < 100,
                 "controller.progress_window_back_m", "in [0, 100) m");
  positive(progress_window_ahead_m, 100, "progress_window_ahead_m", "in (0, 100) m");
  require_config(moving_speed_mps >= 0 && moving_speed_mps < 10, "controller.moving_speed_mps",
                 "in [0, 10) m/s");
  positive(max_cross_track_m, 100, "max_cross_track_m", "in (0, 100) m");
  require_config(max_off_route_s >= 0 && max_off_route_s < 600, "controller.max_off_route_s",
                 "in [0, 600) s");
  positive(stall_time_s, 600, "stall_time_s", "in (0, 600) s");
  positive(stall_progress_m, 100, "stall_progress_m", "in (0, 100) m");
  require_config(climb_reserve_mps2 >= 0 && climb_reserve_mps2 < 10,
                 "controller.climb_reserve_mps2", "in [0, 10) m/s^2");
}

ClimbLimits climbable_grades(const VehicleConfig& vehicle, const ControllerConfig& controller) {
  const double weight_n = vehicle.mass_kg * kGravity_mps2;
  const double reserve_n = vehicle.mass_kg * controller.climb_reserve_mps2;
  const auto grade_of_sin = [](double sin_slope) {
    if (sin_slope <= 0) return 0.0;
    if (sin_slope >= 1) return std::numeric_limits<double>::infinity();
    return sin_slope / std::sqrt(1 - sin_slope * sin_slope);
  };
  ClimbLimits limits;
  const double engine = grade_of_sin((vehicle.max_engine_force_n - reserve_n) / weight_n);
  // Rear grip: m g sin = mu m g (cos / 2 + sin h / L)  ->  tan = mu / (2 (1 - mu h / L)).
  const double lever =
      vehicle.tyre_friction * vehicle.centre_of_mass_height_m / vehicle.wheelbase_m;
  const double grip = lever < 1 ? vehicle.tyre_friction / (2 * (1 - lever))
                                : std::numeric_limits<double>::infinity();
  limits.uphill_grade = std::min(engine, grip);
  limits.uphill_engine_bound = engine <= grip;
  limits.downhill_grade = std::min(grade_of_sin((vehicle.max_brake_force_n - reserve_n) / weight_n),
                                   vehicle.tyre_friction);
  return limits;
}

double engine_force_for_grade_n(const VehicleConfig& vehicle, const ControllerConfig& controller,
                                double grade) {
  return vehicle.mass_kg *
         (kGravity_mps2 * std::sin(std::atan(grade)) + controller.climb_reserve_mps2);
}

void DrivePath::validate() const {
  require_config(points_m.size() >= 2, "route.waypoints", "at least 2 points");
  require_config(speeds_mps.size() == points_m.size(), "route.speeds", "one per waypoint");
  for (std::size_t i = 0; i < speeds_mps.size(); ++i)
    require_config(std::isfinite(speeds_mps[i]) && speeds_mps[i] >= 0 && speeds_mps[i] <= 40,
                   "route.waypoints[" + std::to_string(i) + "].speed_mps", "in [0, 40] m/s");
  require_config(std::any_of(speeds_mps.begin(), speeds_mps.end(), [](double v) { return v > 0; }),
                 "route.waypoints", "not all at speed 0");
  for (std::size_t i = 1; i < stops_at_m.size(); ++i)
    require_config(stops_at_m[i] > stops_at_m[i - 1], "route.stops", "increasing arc lengths");
  require_config(dwell_s >= 0 && dwell_s < 600, "route.dwell_s", "in [0, 600) s");
}

double settled_rest_height_m(const VehicleConfig& vehicle) {
  vehicle.validate();
  PhysicsWorld physics;
  physics.set_ground(std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)));
  btTransform start;
  start.setIdentity();
  start.setOrigin(btVector3(0, 0, btScalar(vehicle.centre_of_mass_height_m + 0.05)));
  physics.add_car(vehicle, start);
  const btScalar dt = btScalar(1.0 / vehicle.physics_rate_hz);
  for (int i = 0; i < static_cast<int>(kSettleOnPlaneS * vehicle.physics_rate_hz); ++i) {
    for (int w = 0; w < 4; ++w)
      physics.vehicle->setBrake(btScalar(vehicle.max_brake_force_n / 4 * dt), w);
    physics.world.stepSimulation(dt, 0, dt);
  }
  return physics.chassis->getCenterOfMassPosition().z();
}

DriveResult drive(const std::vector<scenes::WorldTriangle>& drivable_ground, const DrivePath& path,
                  const VehicleConfig& vehicle, const ControllerConfig& controller,
                  const DriveLimits& limits, const std::function<void(double)>& progress) {
  vehicle.validate();
  controller.validate();
  path.validate();
  DriveResult result;
  result.rest_height_m = settled_rest_height_m(vehicle);
  Eigen::Isometry3d T_chassis_vehicle = Eigen::Isometry3d::Identity();
  T_chassis_vehicle.translation() =
      Eigen::Vector3d(-vehicle.wheelbase_m / 2, 0, -result.rest_height_m);

  const PathGeometry geometry(path, controller);
  PhysicsWorld physics;
  physics.set_ground(ground_shape(drivable_ground, physics.ground_mesh));

  // Start: rear axle on the drivable ground under the first point, heading along the first
  // segment, lying on the ground under the wheels (tilted with it on a slope).
  const Eigen::Vector2d start_xy = path.points_m.front();
  const auto start_hit = physics.ground_hit(Eigen::Vector3d(start_xy.x(), start_xy.y(), 1000),
                                            Eigen::Vector3d(start_xy.x(), start_xy.y(), -1000));
  if (!start_hit)
    throw InputError("route: the first waypoint (" + std::to_string(start_xy.x()) + ", " +
                     std::to_string(start_xy.y()) + ") is not above the drivable ground");
  Eigen::Isometry3d T_world_vehicle0 = Eigen::Isometry3d::Identity();
  T_world_vehicle0.linear() =
      Eigen::AngleAxisd(geometry.heading_at(0.0), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_world_vehicle0.translation() =
      Eigen::Vector3d(start_xy.x(), start_xy.y(), start_hit->point_m.z() + vehicle.start_drop_m);
  physics.add_car(vehicle, to_bt(T_world_vehicle0 * T_chassis_vehicle.inverse()));
  const auto plane0 = physics.ground_under(T_world_vehicle0 * T_chassis_vehicle.inverse());
  if (plane0 && plane0->normal != Eigen::Vector3d::UnitZ()) {
    T_world_vehicle0.linear() =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), plane0->normal)
            .toRotationMatrix() *
        T_world_vehicle0.linear();
    physics.chassis->setCenterOfMassTransform(
        to_bt(T_world_vehicle0 * T_chassis_vehicle.inverse()));
    physics.chassis_motion->setWorldTransform(
        to_bt(T_world_vehicle0 * T_chassis_vehicle.inverse()));
  }

  const double dt = 1.0 / vehicle.physics_rate_hz;
  StopScheduler scheduler(path, geometry, controller, limits);
  FailureMonitor monitor(controller);
  ControllerState memory;
  double s_progress = 0.0;
  double sum_sq_cross = 0.0;
  std::size_t driving_steps = 0;
  Eigen::Vector3d last_position = T_world_vehicle0.translation();
  GroundPlane ground;

  for (std::size_t step = 0; !scheduler.done(); ++step) {
    const double t = static_cast<double>(step) * dt;
    const Eigen::Isometry3d T_world_chassis = from_bt(physics.chassis->getCenterOfMassTransform());
    const Eigen::Isometry3d T_world_vehicle = T_world_chassis * T_chassis_vehicle;
    const Eigen::Vector3d velocity(physics.chassis->getLinearVelocity().x(),
                                   physics.chassis->getLinearVelocity().y(),
                                   physics.chassis->getLinearVelocity().z());
    const Eigen::Vector3d forward = T_world_vehicle.linear().col(0);
    const double speed = velocity.dot(forward);
    const Eigen::Vector2d rear = T_world_vehicle.translation().head<2>();
    const auto [s_near, cross] =
        geometry.project(rear, s_progress - controller.progress_window_back_m,
                         s_progress + controller.progress_window_ahead_m);
    s_progress = std::max(s_progress, s_near);
    if (const auto plane = physics.ground_under(T_world_chassis)) ground = *plane;
    const double grade = grade_along_heading(T_world_vehicle, ground.normal);

    result.vehicle.append({t, T_world_vehicle});
    result.speed_mps.push_back(speed);
    result.pitch_deg.push_back(pitch_deg_of(T_world_vehicle.linear()));
    result.cross_track_m.push_back(cross);
    result.ground.push_back(ground);
    auto& stats = result.statistics;
    stats.steps++;
    stats.max_speed_mps = std::max(stats.max_speed_mps, std::abs(speed));
    stats.max_abs_grade = std::max(stats.max_abs_grade, std::abs(grade));
    stats.distance_m += (T_world_vehicle.translation() - last_position).norm();
    last_position = T_world_vehicle.translation();
    for (int w = 0; w < 4 && step > 0; ++w) {  // contacts exist after the first step
      if (!physics.vehicle->getWheelInfo(w).m_raycastInfo.m_isInContact) {
        stats.steps_off_surface++;
        break;
      }
    }
    if (scheduler.phase() == StopScheduler::Phase::kDrive &&
        std::abs(speed) > controller.moving_speed_mps) {
      stats.cross_track_max_m = std::max(stats.cross_track_max_m, cross);
      sum_sq_cross += cross * cross;
      driving_steps++;
    }
    if (progress && step % 240 == 0) progress(t);
    if (limits.duration_s > 0 && t >= limits.duration_s) break;

    const auto decision = scheduler.update(t, s_progress, speed, T_world_vehicle);
    if (decision.phase == StopScheduler::Phase::kDone) continue;
    const bool driving = decision.phase == StopScheduler::Phase::kDrive;
    if (const auto kind = monitor.check(t, driving, s_progress, cross)) {
      DriveFailure failure{*kind, t, T_world_vehicle.translation(), s_progress, grade, cross, ""};
      failure.message = *kind == DriveFailure::Kind::kStalled
                            ? stall_message(failure, vehicle, controller)
                            : left_route_message(failure, controller);
      if (limits.on_failure == DriveFailurePolicy::kError) throw DriveError(failure);
      result.failure = failure;
      break;
    }

    ControlCommand command;
    if (!driving) {
      command.brake_force_n = vehicle.max_brake_force_n;
      if (decision.reset_controller) memory = {};
    } else {
      const VehicleState state{T_world_vehicle, speed, ground.normal, s_progress};
      const auto control =
          drive_command(state, memory, decision.stop_at_m, geometry, controller, vehicle, dt);
      command = control.command;
      memory = control.next;
    }
    for (int w = 0; w < 4; ++w) {
      const bool front = w < 2;
      physics.vehicle->setSteeringValue(front ? btScalar(command.steer_rad) : 0, w);
      // Bullet drives along axle x up = backwards for our left-pointing axle: negate.
      physics.vehicle->applyEngineForce(front ? 0 : btScalar(-command.engine_force_n / 2), w);
      // Bullet's brakes are impulses per wheel: F dt.
      physics.vehicle->setBrake(btScalar(command.brake_force_n / 4 * dt), w);
    }
    physics.world.stepSimulation(btScalar(dt), 0, btScalar(dt));
  }
  scheduler.finish(result.vehicle.poses().back().stamp_s);
  result.stops = scheduler.stops();
  auto& stats = result.statistics;
  stats.cross_track_rms_m =
      driving_steps > 0 ? std::sqrt(sum_sq_cross / static_cast<double>(driving_steps)) : 0.0;
  for (std::size_t i = 0; i < result.vehicle.size(); ++i) {
    const Eigen::Matrix3d R = result.vehicle.poses()[i].T_world_vehicle.linear();
    stats.max_abs_pitch_deg = std::max(stats.max_abs_pitch_deg, std::abs(pitch_deg_of(R)));
    stats.max_abs_roll_deg = std::max(stats.max_abs_roll_deg, std::abs(roll_deg_of(R)));
  }
  return result;
}

}  // namespace zenea::sim
