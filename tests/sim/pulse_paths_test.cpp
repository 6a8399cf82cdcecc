// The per-pulse path's two ways of measuring pulses (sim/pulse/chunk_simulator.cpp) give the
// same packet and truth bytes: the lane path (one sub-ray: a laser's 16 pulses at once) and the
// general path (each pulse's sub-ray echoes merged and its returns chosen), in every return mode,
// at 1 and 2 threads.

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <tuple>

#include "scenes/plaza_generator.hpp"
#include "scenes/route.hpp"
#include "sim/lidar_simulator.hpp"
#include "sim/mount.hpp"
#include "tests/sim/analytic_scenes.hpp"

namespace zenea::sim {
// Named, so the helpers do not meet other tests' in a unity unit.
namespace pulse_paths_test {
namespace {

const scenes::Scene& plaza() {
  static const scenes::Scene scene = scenes::generate_plaza(scenes::PlazaConfig{});
  return scene;
}

// 0.2 s along the default route at 5 m/s, the sensor on the default car's mount.
const sensor::Trajectory& drive() {
  static const sensor::Trajectory trajectory = [] {
    const scenes::Route route = scenes::default_plaza_route(scenes::PlazaConfig{});
    const Eigen::Isometry3d T_vehicle_sensor = mount_transform(MountConfig{});
    sensor::Trajectory t;
    for (int k = 0; k <= 20; ++k) {
      const double stamp = 0.01 * k, s = 40.0 + 5.0 * stamp;
      const Eigen::Vector2d p = scenes::route_point_at(route, s);
      const Eigen::Vector2d ahead = scenes::route_point_at(route, s + 0.5) - p;
      Eigen::Isometry3d T_world_vehicle = Eigen::Isometry3d::Identity();
      T_world_vehicle.linear() =
          Eigen::AngleAxisd(std::atan2(ahead.y(), ahead.x()), Eigen::Vector3d::UnitZ())
              .toRotationMatrix();
      T_world_vehicle.translation() = Eigen::Vector3d(p.x(), p.y(), 0.0);
      t.append({stamp, T_world_vehicle * T_vehicle_sensor});
    }
    return t;
  }();
  return trajectory;
}

const VehicleBody& body() {
  static const VehicleBody vehicle{vehicle_body_scene(VehicleConfig{}),
                                   mount_transform(MountConfig{})};
  return vehicle;
}

// Every byte of the packets and of their in-memory truth records, packet after packet.
struct Outputs {
  std::string packets, truth;
  SimulationReport report;
};

template <class T>
void append_bytes(std::string& out, const T* data, std::size_t count) {
  out.append(reinterpret_cast<const char*>(data), count * sizeof(T));
}

// A run with every kind of return: noise, dropouts, the car's body, the open sky (rays along the
// locus's later pieces), retroreflective signs.
Outputs simulate(bool lane_path, sensor::ReturnMode mode, int threads) {
  SimulatorConfig config;
  config.return_mode = mode;
  config.threads = threads;
  config.lane_path = lane_path;
  config.seed = 7;
  config.intensity.dropout_probability = 0.02;
  const LidarSimulator simulator(plaza(), test::calibration(), config, &body());
  Outputs out;
  out.report = simulator.run(drive(), 0.0, 0.03, [&](const SimulatedPacket& packet) {
    append_bytes(out.packets, packet.bytes.data(), packet.bytes.size());
    append_bytes(out.truth, &packet.truth.header, 1);
    append_bytes(out.truth, packet.truth.firings.data(), packet.truth.firings.size());
    append_bytes(out.truth, &packet.truth.next_firing, 1);
    append_bytes(out.truth, packet.truth.returns.data(), packet.truth.returns.size());
  });
  return out;
}

using Case = std::tuple<bool, sensor::ReturnMode, int>;  // lane path, return mode, threads

class PulsePaths : public testing::TestWithParam<Case> {};

TEST_P(PulsePaths, SameBytesAsTheGeneralPathOnOneThread) {
  const auto [lane_path, mode, threads] = GetParam();
  const Outputs reference = simulate(false, mode, 1);
  // The run has every reason a return can have, so every branch of both paths is compared.
  for (std::size_t reason = 0; reason < reference.report.returns_by_reason.size(); ++reason)
    EXPECT_GT(reference.report.returns_by_reason[reason], 0u)
        << to_string(static_cast<ReturnReason>(reason));
  ASSERT_FALSE(reference.report.lane_path);

  const Outputs outputs = simulate(lane_path, mode, threads);
  EXPECT_EQ(outputs.report.lane_path, lane_path);
  ASSERT_GT(outputs.packets.size(), 100000u);
  EXPECT_TRUE(outputs.packets == reference.packets);
  EXPECT_TRUE(outputs.truth == reference.truth);
  EXPECT_EQ(outputs.report.returns_by_reason, reference.report.returns_by_reason);
}

std::string case_name(const testing::TestParamInfo<Case>& info) {
  const auto [lane_path, mode, threads] = info.param;
  static const std::map<sensor::ReturnMode, std::string> modes = {
      {sensor::ReturnMode::kStrongest, "Strongest"},
      {sensor::ReturnMode::kLast, "Last"},
      {sensor::ReturnMode::kDual, "Dual"}};
  return std::string(lane_path ? "Lanes" : "General") + modes.at(mode) + "Threads" +
         std::to_string(threads);
}

INSTANTIATE_TEST_SUITE_P(, PulsePaths,
                         testing::Combine(testing::Bool(),
                                          testing::Values(sensor::ReturnMode::kStrongest,
                                                          sensor::ReturnMode::kLast,
                                                          sensor::ReturnMode::kDual),
                                          testing::Values(1, 2)),
                         case_name);

}  // namespace
}  // namespace pulse_paths_test
}  // namespace zenea::sim
