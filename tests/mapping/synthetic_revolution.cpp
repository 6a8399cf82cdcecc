#include "tests/mapping/synthetic_revolution.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>

#include "tests/mapping/mapping_test_support.hpp"

namespace zenea::test {

std::vector<double> hdl64e_elevations_deg() {
  std::vector<double> elevations;
  for (int k = 0; k < 32; ++k) elevations.push_back(-24.9 + k * (24.9 - 8.87) / 31.0);
  for (int k = 0; k < 32; ++k) elevations.push_back(-8.33 + k * (10.33 / 31.0));
  return elevations;
}

Eigen::Isometry3d sensor_pose_over_ground(const Eigen::Vector3d& n_sensor, double h_m, double x_m,
                                          double y_m, double yaw_rad) {
  const Eigen::Quaterniond tilt =
      Eigen::Quaterniond::FromTwoVectors(n_sensor, Eigen::Vector3d::UnitZ());
  Eigen::Matrix3d R = tilt.toRotationMatrix();
  // Remove the yaw the tilt introduced so that the projected sensor x is the world x, then yaw.
  const Eigen::Vector3d x_world = R * Eigen::Vector3d::UnitX();
  const double yaw_of_x = std::atan2(x_world.y(), x_world.x());
  R = Eigen::AngleAxisd(yaw_rad - yaw_of_x, Eigen::Vector3d::UnitZ()) * R;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(x_m, y_m, h_m);
  return T;
}

namespace detail {
double ray_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const SyntheticBox& b) {
  double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d(a)) < 1e-12) {
      if (o(a) < b.min_m(a) || o(a) > b.max_m(a)) return -1.0;
      continue;
    }
    double ta = (b.min_m(a) - o(a)) / d(a), tb = (b.max_m(a) - o(a)) / d(a);
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return -1.0;
  }
  return t0 > 1e-9 ? t0 : -1.0;
}
double ray_pole(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const SyntheticPole& p) {
  const Eigen::Vector2d oc = o.head<2>() - p.center_m;
  const Eigen::Vector2d dd = d.head<2>();
  const double a = dd.squaredNorm(), b = 2.0 * oc.dot(dd),
               c = oc.squaredNorm() - p.radius_m * p.radius_m;
  const double disc = b * b - 4.0 * a * c;
  if (a < 1e-12 || disc < 0.0) return -1.0;
  const double t = (-b - std::sqrt(disc)) / (2.0 * a);
  if (t <= 1e-9) return -1.0;
  const double z = o.z() + t * d.z();
  return z >= 0.0 && z <= p.height_m ? t : -1.0;
}
double ray_terrain(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                   const std::function<double(double, double)>& terrain, double max_t) {
  // Steps of the height above the terrain over 2 (the terrain's slope is at most 1), so that no
  // step crosses it; then halving to 1 mm.
  const auto above = [&](double t) {
    const Eigen::Vector3d p = o + t * d;
    return p.z() - terrain(p.x(), p.y());
  };
  double t = 0.0;
  double h = above(t);
  if (h <= 0.0) return -1.0;
  while (t < max_t) {
    const double step = std::max(0.005, 0.5 * h);
    const double next = above(t + step);
    if (next <= 0.0) {
      double lo = t, hi = t + step;
      while (hi - lo > 1e-3) {
        const double mid = 0.5 * (lo + hi);
        (above(mid) > 0.0 ? lo : hi) = mid;
      }
      return 0.5 * (lo + hi);
    }
    t += step;
    h = next;
  }
  return -1.0;
}
}  // namespace detail

Eigen::Isometry3d pose_at(const SyntheticSensor& sensor, double tau_s) {
  // Constant body velocity: the closed-form exponential, rotation about w by |w| tau and the
  // translation integrated along the turning heading.
  const Eigen::Vector3d w = sensor.angular_radps * tau_s;
  const Eigen::Vector3d v = sensor.linear_mps * tau_s;
  const double theta = w.norm();
  Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
  if (theta < 1e-9) {
    motion.translation() = v;
  } else {
    const Eigen::Vector3d axis = w / theta;
    motion.linear() = Eigen::AngleAxisd(theta, axis).toRotationMatrix();
    const Eigen::Vector3d along = axis * axis.dot(v);
    const Eigen::Vector3d across = v - along;
    motion.translation() = along + (std::sin(theta) / theta) * across +
                           ((1.0 - std::cos(theta)) / theta) * axis.cross(across);
  }
  return sensor.T_world_sensor * motion;
}

sensor::Revolution make_revolution(const SyntheticScene& scene, const SyntheticSensor& sensor) {
  const std::vector<double> elevations = hdl64e_elevations_deg();
  std::mt19937 rng(sensor.seed);
  std::uniform_real_distribution<double> noise(-sensor.noise_m, sensor.noise_m);
  sensor::Revolution revolution;
  const int firings = static_cast<int>(std::lround(360.0 / sensor.azimuth_step_deg));
  const bool moving = !sensor.linear_mps.isZero() || !sensor.angular_radps.isZero();
  if (sensor.period_s > 0.0) {
    revolution.start_stamp_s = sensor.start_stamp_s;
    revolution.end_stamp_s = sensor.start_stamp_s + sensor.period_s * (firings - 1) / firings;
  }
  for (int f = 0; f < firings; ++f) {
    const double stamp_s =
        sensor.period_s > 0.0 ? sensor.start_stamp_s + sensor.period_s * f / firings : f * 1e-4;
    // Relative to the middle of the first and last stamps (the mapper's revolution stamp).
    const double tau_s =
        sensor.period_s > 0.0 ? sensor.period_s * (f - 0.5 * (firings - 1)) / firings : 0.0;
    const Eigen::Isometry3d T_world_firing =
        moving ? pose_at(sensor, tau_s) : sensor.T_world_sensor;
    const Eigen::Vector3d o = T_world_firing.translation();
    const Eigen::Matrix3d R = T_world_firing.linear();
    // Timed: clockwise seen from above from facing backwards, as the HDL-64E turns and KITTI
    // cuts its scans (mapping/deskew.hpp).
    const double azimuth = sensor.period_s > 0.0
                               ? std::numbers::pi - f * sensor.azimuth_step_deg * kDeg
                               : f * sensor.azimuth_step_deg * kDeg;
    for (int ring = 0; ring < 64; ++ring) {
      const double e = elevations[ring] * kDeg;
      const Eigen::Vector3d d_sensor(std::cos(e) * std::cos(azimuth),
                                     std::cos(e) * std::sin(azimuth), std::sin(e));
      const Eigen::Vector3d d = R * d_sensor;
      double t = std::numeric_limits<double>::infinity();
      float intensity = 0.0f;
      if (scene.ground && scene.terrain) {
        const double tt = detail::ray_terrain(o, d, scene.terrain, sensor.max_range_m);
        if (tt > 0.0) t = tt, intensity = scene.ground_intensity;
      } else if (scene.ground && d.z() < 0.0) {
        t = -o.z() / d.z();
        intensity = scene.ground_intensity;
      }
      for (const SyntheticBox& box : scene.boxes) {
        const double tb = detail::ray_box(o, d, box);
        if (tb > 0.0 && tb < t) t = tb, intensity = box.intensity;
      }
      for (const SyntheticPole& pole : scene.poles) {
        const double tp = detail::ray_pole(o, d, pole);
        if (tp > 0.0 && tp < t) t = tp, intensity = pole.intensity;
      }
      const double r = t + noise(rng);  // drawn for every beam: same sequence whatever is hit
      if (!(t <= sensor.max_range_m)) continue;
      const Eigen::Vector3d p = r * d_sensor;
      sensor::Point point;
      point.x_m = static_cast<float>(p.x());
      point.y_m = static_cast<float>(p.y());
      point.z_m = static_cast<float>(p.z());
      point.intensity = intensity;
      point.stamp_s = stamp_s;
      if (sensor.with_rings) point.laser = point.ring = static_cast<std::uint16_t>(ring);
      revolution.points.push_back(point);
    }
  }
  return revolution;
}

SyntheticScene plaza_scene() {
  SyntheticScene scene;
  scene.boxes = {
      {{6.0, -3.0, 0.0}, {10.5, -1.2, 1.5}, 180.0f},    // a parked car ahead right
      {{-9.0, 2.0, 0.0}, {-4.5, 3.8, 1.6}, 150.0f},     // one behind left
      {{-3.0, -12.0, 0.0}, {3.0, -11.0, 3.0}, 120.0f},  // a kiosk on the right
      {{15.0, -20.0, 0.0}, {16.0, 20.0, 6.0}, 90.0f},   // a building wall ahead
      {{-20.0, 9.0, 0.0}, {10.0, 10.0, 2.5}, 100.0f},   // a long wall on the left
      {{2.0, 4.0, 0.0}, {2.6, 4.6, 0.8}, 220.0f},       // a small bin close by
  };
  for (int k = 0; k < 8; ++k) {
    scene.poles.push_back({{-12.0 + 3.5 * k, -6.0}, 0.12, 4.0, 240.0f});
  }
  return scene;
}

}  // namespace zenea::test
