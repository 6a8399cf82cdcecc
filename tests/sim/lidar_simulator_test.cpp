#include "sim/lidar_simulator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "sensor_model/beam_geometry.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/packet_codec.hpp"
#include "sensor_model/point_conversion.hpp"
#include "tests/sim/analytic_scenes.hpp"
#include "tests/test_support.hpp"

namespace zenea::sim {
namespace {

using test::simulate;

using test::calibration;

struct DecodedReturn {
  sensor::Point point;
  std::uint16_t rotation_raw = 0;
  const ReturnTruth* truth = nullptr;
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
};

// Decodes every packet with the sensor model's PointConverter, return by return, pairing each
// point with its ground-truth record (same block order) and the pose at its laser's time.
std::vector<DecodedReturn> decode(const std::vector<SimulatedPacket>& packets) {
  sensor::ConversionConfig conversion;
  conversion.min_range_m = 0.0;
  conversion.max_range_m = 200.0;
  const sensor::PointConverter converter(calibration(), sensor::SensorModel::kHdl64e, conversion);
  std::vector<DecodedReturn> out;
  for (const auto& simulated : packets) {
    const sensor::DataPacket packet = sensor::decode_packet(simulated.bytes);
    const std::size_t firings = simulated.truth.firings.size();
    const std::size_t returns = simulated.truth.returns.size() / (firings * 64);
    for (std::size_t b = 0; b < sensor::kBlocksPerPacket; ++b) {
      const auto& block = packet.blocks[b];
      const std::size_t firing = b / (2 * returns), r = (b / 2) % returns;
      for (std::size_t j = 0; j < 32; ++j) {
        const int laser = static_cast<int>(j) + (block.block_id == sensor::kLowerBlockId ? 32 : 0);
        DecodedReturn d;
        d.rotation_raw = block.rotation_raw;
        d.truth = &simulated.truth.returns[(firing * returns + r) * 64 + laser];
        if (!converter.convert_return(laser, block.rotation_raw, block.returns[j].distance_raw,
                                      block.returns[j].intensity_raw, d.point))
          continue;
        const FiringPose& f0 = simulated.truth.firings[firing];
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.linear() = Eigen::Quaterniond(f0.quaternion_xyzw[3], f0.quaternion_xyzw[0],
                                        f0.quaternion_xyzw[1], f0.quaternion_xyzw[2])
                         .toRotationMatrix();
        T.translation() =
            Eigen::Vector3d(f0.translation_m[0], f0.translation_m[1], f0.translation_m[2]);
        d.T_world_sensor = T;
        out.push_back(d);
      }
    }
  }
  return out;
}

Eigen::Vector3d xyz(const sensor::Point& p) { return {p.x_m, p.y_m, p.z_m}; }

// 1 mm of rounding of the 2 mm distance quantum (times the locus slope, < 1.05 with the two-point
// correction) plus float error of the decoder's single-precision arithmetic.
double tolerance(double range_m) { return 1.05e-3 + 2.0e-6 * range_m + 1.0e-5; }

TEST(LidarSimulator, TiltedPlaneEveryDecodedPointOnThePlane) {
  scenes::Scene scene = test::empty_scene();
  const Eigen::Vector3d n = Eigen::Vector3d(0.15, -0.1, 1.0).normalized();
  const Eigen::Vector3d p0(0.0, 0.0, -1.9);
  test::add_plane(scene, p0, n, 400.0, 0, scenes::SemanticClass::kGround);
  scene.materials[0].reflectivity_905nm = 0.9;
  const LidarSimulator simulator(scene, calibration(), test::exact_config());
  const auto packets =
      simulate(simulator, test::static_trajectory(Eigen::Isometry3d::Identity()), 0.1);
  const auto decoded = decode(packets);
  ASSERT_GT(decoded.size(), 20000u);  // the lower beams see the plane all around
  double worst = 0.0;
  for (const auto& d : decoded) {
    const double error = std::abs(n.dot(xyz(d.point) - p0));
    worst = std::max(worst, error);
    ASSERT_LE(error, tolerance(xyz(d.point).norm())) << "laser " << d.point.laser;
    ASSERT_EQ(d.truth->reason, ReturnReason::kReturned);
    ASSERT_TRUE(d.truth->flags & kFlagGround);
  }
  RecordProperty("worst_error_m", std::to_string(worst));
}

TEST(LidarSimulator, BoxRoomEveryPulseReturnsOnAWall) {
  const Eigen::Vector3d lo(-12.0, -7.0, -2.0), hi(9.0, 8.0, 4.0);
  const scenes::Scene scene = test::box_room(lo, hi);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.5, -0.3, 0.2);
  const LidarSimulator simulator(scene, calibration(), test::exact_config());
  SimulationReport report;
  const auto packets = simulate(simulator, test::static_trajectory(T), 0.1, &report);
  const auto decoded = decode(packets);
  EXPECT_EQ(decoded.size(), report.pulses);  // closed room: every pulse comes back
  for (const auto& d : decoded) {
    const Eigen::Vector3d world = T * xyz(d.point);
    ASSERT_LE(test::distance_to_box(world, lo, hi), tolerance(xyz(d.point).norm()));
  }
}

TEST(LidarSimulator, SphereDecodedPointsOnTheMesh) {
  scenes::Scene scene = test::empty_scene();
  const double radius = 4.0;
  const int levels = 6;  // 81920 triangles
  scene.meshes.push_back(test::icosphere(radius, levels));
  scene.objects.push_back({"sphere", scenes::SemanticClass::kOther, false});
  scenes::Instance instance;
  instance.T_world_mesh.translation() = Eigen::Vector3d(9.0, 2.0, -1.0);
  scene.instances.push_back(instance);
  const LidarSimulator simulator(scene, calibration(), test::exact_config());
  const auto decoded =
      decode(simulate(simulator, test::static_trajectory(Eigen::Isometry3d::Identity()), 0.1));
  ASSERT_GT(decoded.size(), 500u);
  // Flat facets lie inside the sphere by at most the sagitta of the longest edge.
  const double edge = radius * 1.1071 / std::pow(2.0, levels) * 1.2;
  const double sagitta = radius - std::sqrt(radius * radius - edge * edge / 4.0);
  for (const auto& d : decoded) {
    const double r = (xyz(d.point) - instance.T_world_mesh.translation()).norm();
    ASSERT_LE(r, radius + tolerance(12.0));
    ASSERT_GE(r, radius - sagitta - tolerance(12.0));
  }
}

TEST(LidarSimulator, RangeNoiseMatchesTheModel) {
  const Eigen::Vector3d lo(-15.0, -15.0, -6.0), hi(15.0, 15.0, 6.0);
  const scenes::Scene scene = test::box_room(lo, hi);
  SimulatorConfig config = test::exact_config();
  config.noise_enabled = true;  // default sigma 5/3 cm
  const LidarSimulator simulator(scene, calibration(), config);
  const auto packets =
      simulate(simulator, test::static_trajectory(Eigen::Isometry3d::Identity()), 0.1);
  const auto decoded = decode(packets);  // points into `packets`
  ASSERT_GT(decoded.size(), 100000u);
  std::vector<double> errors;
  for (const auto& d : decoded) {
    const Eigen::Vector3d origin =
        sensor::beam_origin(calibration(), d.point.laser, d.rotation_raw);
    errors.push_back((xyz(d.point) - origin).norm() - d.truth->true_range_m);
  }
  const double n = static_cast<double>(errors.size());
  const double mean = std::accumulate(errors.begin(), errors.end(), 0.0) / n;
  double var = 0.0;
  std::size_t within = 0;
  for (double e : errors) {
    var += (e - mean) * (e - mean);
    within += std::abs(e) <= 0.05;
  }
  const double sigma = std::sqrt(var / (n - 1));
  const double expected = 0.05 / 3.0;
  EXPECT_NEAR(mean, 0.0, 5.0 * expected / std::sqrt(n) + 2e-4);
  // quantisation adds (2 mm)^2 / 12 to the variance
  EXPECT_NEAR(sigma, std::sqrt(expected * expected + 0.002 * 0.002 / 12.0), 0.01 * expected);
  const double share = static_cast<double>(within) / n;
  EXPECT_GE(share, 0.9973 - 5.0 * std::sqrt(0.0027 / n));
  EXPECT_LE(share, 0.9973 + 5.0 * std::sqrt(0.0027 / n));
}

// Mean decoded intensity of each laser (the ROS correction clamps to the laser's
// [min_intensity, max_intensity], up to [90, 220] in this calibration: the values below stay
// inside) for returns from straight ahead (|azimuth| < 2 deg).
std::vector<double> intensity_ahead(double reflectivity, double yaw_rad, double distance_m,
                                    std::vector<int>* counts = nullptr) {
  scenes::Scene scene = test::empty_scene();
  scene.materials[0].reflectivity_905nm = reflectivity;
  const Eigen::Vector3d n =
      Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) * Eigen::Vector3d(-1, 0, 0);
  test::add_plane(scene, {distance_m, 0, 0}, n, 60.0, 0);
  SimulatorConfig config = test::exact_config();
  config.start_rotation_deg = 345.0;  // rot_corrections reach -8.8 deg
  const LidarSimulator simulator(scene, calibration(), config);
  const auto decoded =
      decode(simulate(simulator, test::static_trajectory(Eigen::Isometry3d::Identity()), 0.011));
  std::vector<double> sum(64, 0.0);
  std::vector<int> count(64, 0);
  for (const auto& d : decoded) {
    const double azimuth = std::atan2(d.point.y_m, d.point.x_m);
    if (std::abs(azimuth) > 0.035) continue;
    sum[d.point.laser] += d.point.intensity;
    ++count[d.point.laser];
  }
  for (int l = 0; l < 64; ++l) sum[l] = count[l] ? sum[l] / count[l] : -1.0;
  if (counts) *counts = count;
  return sum;
}

TEST(LidarSimulator, IntensityRisesWithReflectivityForEachLaser) {
  std::vector<std::vector<double>> by_reflectivity;
  std::vector<int> counts;
  for (double rho : {0.45, 0.58, 0.71, 0.84})
    by_reflectivity.push_back(intensity_ahead(rho, 0.0, 3.0, &counts));
  for (int l = 0; l < 64; ++l) {
    ASSERT_GT(counts[l], 0) << "laser " << l << " never saw the wall";
    for (std::size_t k = 1; k < by_reflectivity.size(); ++k)
      EXPECT_GT(by_reflectivity[k][l], by_reflectivity[k - 1][l]) << "laser " << l;
  }
}

TEST(LidarSimulator, IntensityFallsWithIncidenceForEachLaser) {
  std::vector<std::vector<double>> by_yaw;
  for (double yaw_deg : {0.0, 30.0, 60.0})
    by_yaw.push_back(intensity_ahead(0.8, yaw_deg * M_PI / 180, 3.0));
  for (int l = 0; l < 64; ++l)
    for (std::size_t k = 1; k < by_yaw.size(); ++k)
      EXPECT_LT(by_yaw[k][l], by_yaw[k - 1][l]) << "laser " << l;
}

TEST(LidarSimulator, DetectionThresholdAndDropoutsWhereTheModelSays) {
  // A dark wall (reflectivity 0.1) from 20 to 90 m away: each return is detected exactly when
  // the documented power model says (rho cos i exp(-2 alpha r) / r^2 >= threshold).
  scenes::Scene scene = test::empty_scene();
  scene.materials[0].reflectivity_905nm = 0.1;
  test::add_plane(scene, {55.0, 0, 0}, Eigen::Vector3d(-1, 0.8, 0), 400.0, 0);
  SimulatorConfig config = test::exact_config();
  config.intensity.dropout_probability = 0.1;
  const LidarSimulator simulator(scene, calibration(), config);
  const auto packets =
      simulate(simulator, test::static_trajectory(Eigen::Isometry3d::Identity()), 0.1);
  const double alpha = sensor::atmospheric_extinction_per_m(config.intensity.visibility_km);
  const double threshold = 0.1 * std::exp(-2 * alpha * 50.0) / (50.0 * 50.0);
  std::vector<int> weak(64, 0), detected(64, 0), dropped(64, 0);
  for (const auto& p : packets)
    for (const auto& t : p.truth.returns) {
      if (t.reason == ReturnReason::kNoHit || t.reason == ReturnReason::kOutOfRange) continue;
      const double r = t.true_range_m;
      const double power = 0.1 * std::cos(t.incidence_rad) * std::exp(-2 * alpha * r) / (r * r);
      if (std::abs(power / threshold - 1.0) < 1e-4) continue;  // float rounding at the edge
      if (power < threshold) {
        ASSERT_EQ(t.reason, ReturnReason::kTooWeak) << "laser " << int{t.laser} << " r " << r;
        ++weak[t.laser];
      } else {
        ASSERT_TRUE(t.reason == ReturnReason::kReturned || t.reason == ReturnReason::kDropped);
        ++detected[t.laser];
        dropped[t.laser] += t.reason == ReturnReason::kDropped;
      }
    }
  int total_detected = 0, total_dropped = 0;
  for (int l = 0; l < 64; ++l) {
    EXPECT_GT(weak[l] + detected[l], 0) << "laser " << l;
    total_detected += detected[l];
    total_dropped += dropped[l];
  }
  EXPECT_GT(std::accumulate(weak.begin(), weak.end(), 0), 1000);
  ASSERT_GT(total_detected, 10000);
  const double share = static_cast<double>(total_dropped) / total_detected;
  EXPECT_NEAR(share, 0.1, 5 * std::sqrt(0.09 / total_detected));
}

TEST(LidarSimulator, TimingAndEncoderFollowTheRpm) {
  const scenes::Scene scene = test::box_room({-10, -10, -3}, {10, 10, 3});
  for (double rpm : {300.0, 600.0, 1200.0}) {
    SimulatorConfig config = test::exact_config();
    config.rpm = rpm;
    const LidarSimulator simulator(scene, calibration(), config);
    const auto packets =
        simulate(simulator, test::static_trajectory(Eigen::Isometry3d::Identity()), 0.05);
    ASSERT_EQ(packets.size(), 173u);  // 0.05 s / 288 us: the data rate does not depend on rpm
    const double step = rpm / 60.0 * 36000.0 * 48e-6;  // rotation units per firing
    for (std::size_t p = 1; p < packets.size(); ++p) {
      const double dt = packets[p].truth.header.stamp_s - packets[p - 1].truth.header.stamp_s;
      ASSERT_NEAR(dt, 288e-6, 1e-9);
      const int a = packets[p - 1].truth.firings[5].rotation_raw;
      const int b = packets[p].truth.firings[0].rotation_raw;
      ASSERT_NEAR(std::fmod(b - a + 36000.0, 36000.0), step, 1.0);
    }
  }
}

TEST(LidarSimulator, DualReturnHasThreeFiringsAndTwoReturns) {
  const scenes::Scene scene = test::box_room({-10, -10, -3}, {10, 10, 3});
  SimulatorConfig config = test::exact_config();
  config.return_mode = sensor::ReturnMode::kDual;
  const LidarSimulator simulator(scene, calibration(), config);
  const auto packets =
      simulate(simulator, test::static_trajectory(Eigen::Isometry3d::Identity()), 0.01);
  ASSERT_FALSE(packets.empty());
  const sensor::DataPacket packet = sensor::decode_packet(packets[0].bytes);
  EXPECT_EQ(sensor::detect_return_mode(packet, sensor::SensorModel::kHdl64e),
            sensor::ReturnMode::kDual);
  EXPECT_EQ(packets[0].truth.firings.size(), 3u);
  EXPECT_NEAR(packets[1].truth.header.stamp_s - packets[0].truth.header.stamp_s, 172.8e-6, 1e-9);
}

TEST(LidarSimulator, MovingSensorUsesThePoseOfEachLaser) {
  // Driving at 20 m/s along x with a wall ahead: ground truth world points lie on the wall, and
  // the decoded points put back with the pose of their own laser's time do too.
  scenes::Scene scene = test::empty_scene();
  test::add_plane(scene, {30.0, 0, 0}, {-1, 0, 0}, 200.0, 0);
  sensor::Trajectory trajectory;
  for (int k = 0; k <= 10; ++k) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(20.0 * 0.01 * k, 0, 0);
    T.linear() = Eigen::AngleAxisd(0.3 * 0.01 * k, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    trajectory.append({0.01 * k, T});
  }
  const LidarSimulator simulator(scene, calibration(), test::exact_config());
  const auto packets = simulate(simulator, trajectory, 0.1);
  std::size_t checked = 0;
  for (const auto& p : packets)
    for (const auto& t : p.truth.returns) {
      if (t.reason != ReturnReason::kReturned) continue;
      ASSERT_NEAR(t.hit_world_m[0], 30.0, 1e-4);
      const Eigen::Isometry3d T = trajectory.interpolate(p.truth.header.stamp_s + t.time_offset_s);
      const Eigen::Vector3d world =
          T * Eigen::Vector3d(t.hit_sensor_m[0], t.hit_sensor_m[1], t.hit_sensor_m[2]);
      ASSERT_NEAR(world.x(), 30.0, 2e-4);
      ++checked;
    }
  EXPECT_GT(checked, 10000u);
}

TEST(LidarSimulator, OwnVehicleBodyBlocksTheBeams) {
  const scenes::Scene scene = test::box_room({-20, -20, -2}, {20, 20, 5});
  VehicleBody body;  // a car roof 0.3 m below the sensor, 4 m x 4 m
  body.scene = test::empty_scene();
  test::add_plane(body.scene, {0, 0, -0.3}, {0, 0, 1}, 4.0, 0, scenes::SemanticClass::kVehicle);
  body.scene.materials[0].reflectivity_905nm = 0.6;
  const LidarSimulator simulator(scene, calibration(), test::exact_config(), &body);
  const auto packets =
      simulate(simulator, test::static_trajectory(Eigen::Isometry3d::Identity()), 0.1);
  std::size_t own = 0;
  for (const auto& p : packets)
    for (const auto& t : p.truth.returns)
      if (t.object == kOwnVehicleObject) {
        ++own;
        ASSERT_TRUE(t.flags & kFlagOwnVehicle);
        ASSERT_LE(t.hit_sensor_m[2], -0.3 + 1e-3);
      }
  EXPECT_GT(own, 10000u);
}

TEST(LidarSimulator, BadInputErrors) {
  scenes::Scene scene = test::empty_scene();
  EXPECT_THROW(LidarSimulator(scene, calibration()), InputError);  // no triangles
  test::add_plane(scene, {5, 0, 0}, {-1, 0, 0}, 10.0, 0);
  scene.meshes[0].vertices_m[1].x() = std::nanf("");
  EXPECT_THROW(LidarSimulator(scene, calibration()), InputError);
  scene.meshes[0].vertices_m[1].x() = 1.0f;
  scene.meshes[0].triangles[0][2] = 7;
  EXPECT_THROW(LidarSimulator(scene, calibration()), InputError);
  scene.meshes[0].triangles[0][2] = 2;
  scene.meshes[0].material_of_triangle[0] = 3;
  EXPECT_THROW(LidarSimulator(scene, calibration()), InputError);
  scene.meshes[0].material_of_triangle[0] = 0;
  SimulatorConfig config;
  config.rpm = 1500;
  EXPECT_THROW(LidarSimulator(scene, calibration(), config), ConfigError);
  config.rpm = 600;
  config.max_range_m = 150;
  EXPECT_THROW(LidarSimulator(scene, calibration(), config), ConfigError);
}

}  // namespace
}  // namespace zenea::sim
