#include "sim/vehicle_dynamics.hpp"

#include <btBulletDynamicsCommon.h>

#include <BulletDynamics/Vehicle/btRaycastVehicle.h>
#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <string>

#include "sensor_model/errors.hpp"

namespace zenea::sim {
namespace {

constexpr double kGravity_mps2 = 9.81;
constexpr double kDegPerRad = 180.0 / std::numbers::pi;
constexpr double kCrawlMps = 0.5;  // slowest target speed between stops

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
        (size.z() / 2 + 0.25) - config.centre_of_mass_height_m;  // 0.25 m ground clearance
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
    }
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

/// The path as arc-length-parameterised segments with a planned speed limit per vertex.
class PathGeometry {
 public:
  PathGeometry(const DrivePath& path, const ControllerConfig& controller) : path_(path) {
    points_ = path.points_m;
    speeds_ = path.speeds_mps;
    if (path.closed) {
      points_.push_back(points_.front());
      speeds_.push_back(speeds_.front());
    }
    arc_m_.assign(points_.size(), 0.0);
    for (std::size_t i = 1; i < points_.size(); ++i)
      arc_m_[i] = arc_m_[i - 1] + (points_[i] - points_[i - 1]).norm();
    // Curvature limit at each inner vertex: turning angle over the shorter adjacent segment.
    limit_mps_ = speeds_;
    for (std::size_t i = 0; i < points_.size(); ++i) {
      const bool inner = i > 0 && i + 1 < points_.size();
      if (!inner && !path.closed) continue;
      const std::size_t prev = i > 0 ? i - 1 : points_.size() - 2;
      const std::size_t next = i + 1 < points_.size() ? i + 1 : 1;
      const Eigen::Vector2d a = points_[i] - points_[prev];
      const Eigen::Vector2d b = points_[next] - points_[i];
      if (a.norm() < 1e-9 || b.norm() < 1e-9) continue;
      const double turn = std::abs(std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b)));
      const double curvature = turn / std::max(0.5, std::min(a.norm(), b.norm()));
      if (curvature > 1e-6)
        limit_mps_[i] =
            std::min(limit_mps_[i], std::sqrt(controller.max_lateral_accel_mps2 / curvature));
    }
  }

  double length_m() const { return arc_m_.back(); }
  bool closed() const { return path_.closed; }

  /// Arc length `s` folded onto one lap.
  double fold(double s) const {
    if (!path_.closed) return std::clamp(s, 0.0, length_m());
    const double lap = std::fmod(s, length_m());
    return lap < 0 ? lap + length_m() : lap;
  }

  std::size_t segment_at(double s_folded) const {
    const auto it = std::upper_bound(arc_m_.begin(), arc_m_.end(), s_folded);
    const auto i = static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, it - arc_m_.begin() - 1));
    return std::min(i, points_.size() - 2);
  }

  Eigen::Vector2d point_at(double s) const {
    const double f = fold(s);
    const std::size_t i = segment_at(f);
    const double length = arc_m_[i + 1] - arc_m_[i];
    const double t = length > 0 ? (f - arc_m_[i]) / length : 0.0;
    return points_[i] + t * (points_[i + 1] - points_[i]);
  }

  double heading_at(double s) const {
    const std::size_t i = segment_at(fold(s));
    const Eigen::Vector2d d = points_[i + 1] - points_[i];
    return std::atan2(d.y(), d.x());
  }

  /// Nearest point to `p` with arc length in [s_from, s_to] (unfolded); returns {s, distance}.
  std::pair<double, double> project(const Eigen::Vector2d& p, double s_from, double s_to) const {
    double best_s = s_from, best_d = std::numeric_limits<double>::infinity();
    const double step = 0.05;
    // Per segment projection over the window (segments are visited in unfolded order).
    double s = s_from;
    while (s <= s_to) {
      const double f = fold(s);
      const std::size_t i = segment_at(f);
      const double lap_start = s - f;
      const Eigen::Vector2d a = points_[i], b = points_[i + 1];
      const Eigen::Vector2d ab = b - a;
      const double len2 = ab.squaredNorm();
      const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
      const double cand_s = lap_start + arc_m_[i] + t * std::sqrt(len2);
      const double d = (a + t * ab - p).norm();
      if (cand_s >= s_from - 1e-9 && cand_s <= s_to + 1e-9 && d < best_d) {
        best_d = d;
        best_s = cand_s;
      }
      const double next = lap_start + arc_m_[i + 1];
      s = std::max(next, s + step) + 1e-9;
      if (!path_.closed && next >= length_m()) break;
    }
    return {best_s, best_d};
  }

  /// Speed allowed at unfolded arc length `s` so that every vertex limit ahead can be met with
  /// the planned deceleration (v^2 = v_i^2 + 2 a d).
  double allowed_speed(double s, double decel_mps2, double horizon_m) const {
    // The waypoint speeds hold when passing them, linear in between; a crawl floor keeps a
    // zero-speed waypoint (an open route's end) from stalling the car before it (the braking
    // curve into the end of the route brings it to rest).
    const double f = fold(s);
    const std::size_t k = segment_at(f);
    const double length = arc_m_[k + 1] - arc_m_[k];
    const double t = length > 0 ? std::clamp((f - arc_m_[k]) / length, 0.0, 1.0) : 0.0;
    double v = std::max(kCrawlMps, speeds_[k] + t * (speeds_[k + 1] - speeds_[k]));
    const double lap_start = s - fold(s);
    for (int lap = 0; lap < 2; ++lap) {
      const double base = lap_start + lap * length_m();
      for (std::size_t i = 0; i < points_.size(); ++i) {
        const double d = base + arc_m_[i] - s;
        if (d < 0 || d > horizon_m) continue;
        const double limit = std::max(kCrawlMps, limit_mps_[i]);
        v = std::min(v, std::sqrt(limit * limit + 2 * decel_mps2 * d));
      }
      if (!path_.closed) break;
    }
    return v;
  }

 private:
  const DrivePath& path_;
  std::vector<Eigen::Vector2d> points_;
  std::vector<double> speeds_, arc_m_, limit_mps_;
};

std::unique_ptr<btCollisionShape> drivable_mesh(const scenes::Scene& scene,
                                                std::unique_ptr<btTriangleMesh>& mesh) {
  mesh = std::make_unique<btTriangleMesh>(true, false);
  for (const auto& instance : scene.instances) {
    if (instance.object >= scene.objects.size() || !scene.objects[instance.object].drivable)
      continue;
    const auto& m = scene.meshes.at(instance.mesh);
    for (const auto& t : m.triangles) {
      btVector3 v[3];
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d w = instance.T_world_mesh * m.vertices_m.at(t[k]).cast<double>();
        v[k] = btVector3(btScalar(w.x()), btScalar(w.y()), btScalar(w.z()));
      }
      mesh->addTriangle(v[0], v[1], v[2], false);
    }
  }
  if (mesh->getNumTriangles() == 0)
    throw InputError("scene: no drivable surface (no object marked drivable has triangles)");
  return std::make_unique<btBvhTriangleMeshShape>(mesh.get(), true);
}

double pitch_deg_of(const Eigen::Matrix3d& R) {
  return -std::asin(std::clamp(R(2, 0), -1.0, 1.0)) * kDegPerRad;
}
double roll_deg_of(const Eigen::Matrix3d& R) {
  return std::asin(std::clamp(R(2, 1), -1.0, 1.0)) * kDegPerRad;
}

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
  for (int i = 0; i < static_cast<int>(6.0 * vehicle.physics_rate_hz); ++i) {
    for (int w = 0; w < 4; ++w)
      physics.vehicle->setBrake(btScalar(vehicle.max_brake_force_n / 4 * dt), w);
    physics.world.stepSimulation(dt, 0, dt);
  }
  return physics.chassis->getCenterOfMassPosition().z();
}

DriveResult drive(const scenes::Scene& scene, const DrivePath& path, const VehicleConfig& vehicle,
                  const ControllerConfig& controller, const DriveLimits& limits,
                  const std::function<void(double)>& progress) {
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
  physics.set_ground(drivable_mesh(scene, physics.ground_mesh));

  // Start: on the drivable surface under the first point, heading along the first segment.
  const Eigen::Vector2d start_xy = path.points_m.front();
  btCollisionWorld::ClosestRayResultCallback ray(
      btVector3(btScalar(start_xy.x()), btScalar(start_xy.y()), 1000),
      btVector3(btScalar(start_xy.x()), btScalar(start_xy.y()), -1000));
  physics.world.rayTest(ray.m_rayFromWorld, ray.m_rayToWorld, ray);
  if (!ray.hasHit())
    throw InputError("route: the first waypoint (" + std::to_string(start_xy.x()) + ", " +
                     std::to_string(start_xy.y()) + ") is not above a drivable surface");
  Eigen::Isometry3d T_world_vehicle0 = Eigen::Isometry3d::Identity();
  T_world_vehicle0.linear() =
      Eigen::AngleAxisd(geometry.heading_at(0.0), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  // Rear axle on the first point: the chassis is wheelbase/2 ahead of it; dropped from 2 cm.
  T_world_vehicle0.translation() =
      Eigen::Vector3d(start_xy.x(), start_xy.y(), ray.m_hitPointWorld.z() + 0.02);
  physics.add_car(vehicle, to_bt(T_world_vehicle0 * T_chassis_vehicle.inverse()));

  const double dt = 1.0 / vehicle.physics_rate_hz;
  const double hold_impulse = vehicle.max_brake_force_n / 4 * dt;
  enum class Mode { kDrive, kHold, kDone };
  Mode mode = Mode::kHold;  // settle on the suspension before moving
  double hold_since_s = 0.0;
  bool acquiring = false;
  std::size_t next_stop = 0;  // index into the unfolded stop sequence
  const std::size_t stops_per_lap = path.stops_at_m.size();
  const std::size_t laps = path.closed ? limits.laps : 1;
  const double end_s = path.closed ? (laps == 0 ? std::numeric_limits<double>::infinity()
                                                : static_cast<double>(laps) * geometry.length_m())
                                   : geometry.length_m();
  auto stop_arc = [&](std::size_t k) -> double {
    if (stops_per_lap == 0) return std::numeric_limits<double>::infinity();
    const double lap = static_cast<double>(k / stops_per_lap);
    const double s =
        lap * (path.closed ? geometry.length_m() : 0.0) + path.stops_at_m[k % stops_per_lap];
    if (!path.closed && k >= stops_per_lap) return std::numeric_limits<double>::infinity();
    return s;
  };
  // A stop at the very start is acquired during the initial settle.
  bool hold_is_stop = stop_arc(0) < 0.3;

  double s_progress = 0.0, speed_integral = 0.0;
  double sum_sq_cross = 0.0;
  std::size_t driving_steps = 0;
  Eigen::Vector3d last_position = T_world_vehicle0.translation();
  const double cross_window_back = 2.0, cross_window_ahead = 10.0;

  for (std::size_t step = 0; mode != Mode::kDone; ++step) {
    const double t = static_cast<double>(step) * dt;
    const Eigen::Isometry3d T_world_vehicle =
        from_bt(physics.chassis->getCenterOfMassTransform()) * T_chassis_vehicle;
    const Eigen::Vector3d velocity(physics.chassis->getLinearVelocity().x(),
                                   physics.chassis->getLinearVelocity().y(),
                                   physics.chassis->getLinearVelocity().z());
    const Eigen::Vector3d forward = T_world_vehicle.linear().col(0);
    const double speed = velocity.dot(forward);
    const Eigen::Vector2d rear = T_world_vehicle.translation().head<2>();
    const auto [s_near, cross] =
        geometry.project(rear, s_progress - cross_window_back, s_progress + cross_window_ahead);
    s_progress = std::max(s_progress, s_near);

    result.vehicle.append({t, T_world_vehicle});
    result.speed_mps.push_back(speed);
    result.pitch_deg.push_back(pitch_deg_of(T_world_vehicle.linear()));
    result.cross_track_m.push_back(cross);
    auto& stats = result.statistics;
    stats.steps++;
    stats.max_speed_mps = std::max(stats.max_speed_mps, std::abs(speed));
    stats.distance_m += (T_world_vehicle.translation() - last_position).norm();
    last_position = T_world_vehicle.translation();
    for (int w = 0; w < 4 && step > 0; ++w) {  // contacts exist after the first step
      if (!physics.vehicle->getWheelInfo(w).m_raycastInfo.m_isInContact) {
        stats.steps_off_surface++;
        break;
      }
    }
    if (mode == Mode::kDrive && std::abs(speed) > 0.2) {
      stats.cross_track_max_m = std::max(stats.cross_track_max_m, cross);
      sum_sq_cross += cross * cross;
      driving_steps++;
    }
    if (progress && step % 240 == 0) progress(t);
    if (limits.duration_s > 0 && t >= limits.duration_s) break;

    double engine_n = 0.0, brake_impulse = 0.0, steer_rad = 0.0;
    if (mode == Mode::kHold) {
      brake_impulse = hold_impulse;
      const double held_s = t - hold_since_s;
      if (hold_is_stop && !acquiring && held_s >= controller.settle_time_s) {
        acquiring = true;
        result.stops.push_back({result.stops.size(), t, t, T_world_vehicle});
      }
      const double release_s = controller.settle_time_s + (hold_is_stop ? path.dwell_s : 0.0);
      if (held_s >= release_s) {
        if (acquiring) {
          result.stops.back().end_s = t;
          acquiring = false;
          ++next_stop;
          if (limits.acquisitions > 0 && result.stops.size() >= limits.acquisitions) {
            mode = Mode::kDone;
            continue;
          }
        }
        mode = s_progress >= end_s - 0.5 ? Mode::kDone : Mode::kDrive;
        speed_integral = 0.0;
      }
    } else {
      // Stops already passed (e.g. beyond a skipped window) are dropped.
      while (stop_arc(next_stop) < s_progress - 1.0) ++next_stop;
      const double stop_s = std::min(stop_arc(next_stop), end_s);
      const double to_stop = stop_s - s_progress;
      // Target speed: route and curvature limits, and a braking curve into the next stop,
      // planned at 70 % of the deceleration limit so the loop keeps a margin to catch up.
      const double plan_decel = 0.7 * controller.max_decel_mps2;
      auto target_at = [&](double s_m) {
        const double v = geometry.allowed_speed(s_m, plan_decel, 40.0);
        return std::min(v, std::sqrt(2 * plan_decel * std::max(0.0, stop_s - s_m - 0.05)));
      };
      const double target = target_at(s_progress);
      // Feedforward: the acceleration that riding the speed profile needs, v dv/ds.
      const double feedforward =
          std::max(0.0, speed) * (target_at(s_progress + 0.2) - target) / 0.2;
      if (to_stop < 0.3 && std::abs(speed) < 0.15) {
        if (stop_arc(next_stop) > end_s + 1e-6) {  // the end of the route, not a stop
          mode = Mode::kDone;
          continue;
        }
        mode = Mode::kHold;
        hold_since_s = t;
        hold_is_stop = true;
        brake_impulse = hold_impulse;
      } else {
        // PI speed control (anti-windup: integrate only when not saturated).
        const double error = target - speed;
        double accel =
            feedforward + controller.speed_kp * error + controller.speed_ki * speed_integral;
        const double saturated =
            std::clamp(accel, -controller.max_decel_mps2, controller.max_accel_mps2);
        if (saturated == accel) speed_integral += error * dt;
        accel = saturated;
        if (to_stop < 0.05) accel = -controller.max_decel_mps2;  // at or past the station
        if (accel >= 0)
          engine_n = std::min(vehicle.max_engine_force_n, vehicle.mass_kg * accel);
        else
          brake_impulse = std::min(vehicle.max_brake_force_n, vehicle.mass_kg * -accel) / 4 * dt;
        // Pure pursuit on the rear axle: curvature 2 sin(alpha) / L to the lookahead point.
        const double lookahead =
            std::max(controller.lookahead_min_m, controller.lookahead_time_s * std::abs(speed));
        const Eigen::Vector2d goal = geometry.point_at(s_progress + lookahead);
        const Eigen::Vector3d goal_vehicle =
            T_world_vehicle.inverse() *
            Eigen::Vector3d(goal.x(), goal.y(), T_world_vehicle.translation().z());
        const double distance = std::max(0.5, goal_vehicle.head<2>().norm());
        const double alpha = std::atan2(goal_vehicle.y(), goal_vehicle.x());
        steer_rad = std::atan(2.0 * vehicle.wheelbase_m * std::sin(alpha) / distance);
        const double max_steer = vehicle.max_steer_deg / kDegPerRad;
        steer_rad = std::clamp(steer_rad, -max_steer, max_steer);
      }
    }
    for (int w = 0; w < 4; ++w) {
      const bool front = w < 2;
      physics.vehicle->setSteeringValue(front ? btScalar(steer_rad) : 0, w);
      // Bullet drives along axle x up = backwards for our left-pointing axle: negate.
      physics.vehicle->applyEngineForce(front ? 0 : btScalar(-engine_n / 2), w);
      physics.vehicle->setBrake(btScalar(brake_impulse), w);
    }
    physics.world.stepSimulation(btScalar(dt), 0, btScalar(dt));
  }
  if (acquiring) result.stops.back().end_s = result.vehicle.poses().back().stamp_s;
  auto& stats = result.statistics;
  stats.cross_track_rms_m =
      driving_steps > 0 ? std::sqrt(sum_sq_cross / static_cast<double>(driving_steps)) : 0.0;
  for (std::size_t i = 0; i < result.vehicle.size(); ++i) {
    const Eigen::Matrix3d R = result.vehicle.poses()[i].T_world_sensor.linear();
    stats.max_abs_pitch_deg = std::max(stats.max_abs_pitch_deg, std::abs(pitch_deg_of(R)));
    stats.max_abs_roll_deg = std::max(stats.max_abs_roll_deg, std::abs(roll_deg_of(R)));
  }
  return result;
}

}  // namespace zenea::sim
