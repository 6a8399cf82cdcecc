#include "sim/pulse_isa.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>

#include "sensor_model/errors.hpp"
#include "sim/lidar_simulator.hpp"
#include "tests/sim/analytic_scenes.hpp"
#include "tests/test_support.hpp"

namespace zenea::sim {
// Named, so the helpers do not meet other tests' in a unity unit.
namespace pulse_isa_test {
namespace {

// Sets ZENEA_PULSE_ISA for the scope, unset after it.
class ForcedIsa {
 public:
  explicit ForcedIsa(const std::string& name) { ::setenv("ZENEA_PULSE_ISA", name.c_str(), 1); }
  ~ForcedIsa() { ::unsetenv("ZENEA_PULSE_ISA"); }
  ForcedIsa(const ForcedIsa&) = delete;
  ForcedIsa& operator=(const ForcedIsa&) = delete;
};

scenes::Scene street() {
  scenes::Scene scene = test::box_room({-40, -12, -1.9}, {40, 14, 9});
  scene.materials.push_back({"sign", 0.5, true});
  test::add_plane(scene, {6, -4, 0.5}, {-1, 0.3, 0}, 1.5, 1,
                  scenes::SemanticClass::kStreetFurniture);
  return scene;
}

sensor::Trajectory drive() {
  sensor::Trajectory trajectory;
  for (int k = 0; k <= 10; ++k) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(5.0 * 0.01 * k, 0.3 * std::sin(k * 0.3), 0.0);
    trajectory.append({0.01 * k, T});
  }
  return trajectory;
}

struct Outputs {
  std::string pcap, truth;
  PulseIsa isa = PulseIsa::kPortable;
};

// Simulates `config` with the copy that ZENEA_PULSE_ISA names.
Outputs simulate_with(PulseIsa isa, const SimulatorConfig& config) {
  const ForcedIsa forced(to_string(isa));
  const LidarSimulator simulator(street(), test::calibration(), config);
  const auto dir = test::scratch_dir() / to_string(isa);
  const SimulationReport report =
      simulate_to_directory(simulator, drive(), std::vector<TimeWindow>{{0.0, 0.05}}, dir);
  return {test::read_text(dir / "capture.pcap"), test::read_text(dir / "ground_truth.bin"),
          report.pulse_isa};
}

TEST(PulseIsa, EveryCopyThisCpuRunsSimulatesThePortableBytes) {
  const std::vector<PulseIsa> isas = runnable_pulse_isas();
  ASSERT_EQ(isas.front(), PulseIsa::kPortable);
  if (isas.size() == 1) GTEST_SKIP() << "this build or CPU has the portable copy only";
  SimulatorConfig lanes;  // one sub-ray: the lane path
  lanes.intensity.dropout_probability = 0.01;
  SimulatorConfig general = lanes;  // sub-rays, dual return: the general path
  general.sub_rays = 3;
  general.return_mode = sensor::ReturnMode::kDual;
  for (const SimulatorConfig& config : {lanes, general}) {
    const Outputs portable = simulate_with(PulseIsa::kPortable, config);
    ASSERT_GT(portable.pcap.size(), 100000u);
    for (const PulseIsa isa : isas) {
      const Outputs outputs = simulate_with(isa, config);
      EXPECT_EQ(outputs.isa, isa);
      EXPECT_TRUE(outputs.pcap == portable.pcap) << to_string(isa);
      EXPECT_TRUE(outputs.truth == portable.truth) << to_string(isa);
    }
  }
}

TEST(PulseIsa, TheWidestCopyUnlessTheEnvironmentNamesOne) {
  ::unsetenv("ZENEA_PULSE_ISA");
  EXPECT_EQ(chosen_pulse_isa(), runnable_pulse_isas().back());
  const ForcedIsa forced("portable");
  EXPECT_EQ(chosen_pulse_isa(), PulseIsa::kPortable);
  EXPECT_EQ(LidarSimulator(street(), test::calibration()).pulse_isa(), PulseIsa::kPortable);
}

TEST(PulseIsa, AnUnknownNameIsAConfigErrorNamingIt) {
  const ForcedIsa forced("sse9");
  try {
    chosen_pulse_isa();
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("ZENEA_PULSE_ISA=sse9"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LidarSimulator(street(), test::calibration()), ConfigError);
}

TEST(PulseIsa, ACopyThisBuildOrCpuLacksIsAConfigError) {
  const std::vector<PulseIsa> runnable = runnable_pulse_isas();
  if (runnable.size() == 3) GTEST_SKIP() << "this build and CPU run every copy";
  for (const PulseIsa isa : {PulseIsa::kAvx2, PulseIsa::kAvx512}) {
    if (std::find(runnable.begin(), runnable.end(), isa) != runnable.end()) continue;
    const ForcedIsa forced(to_string(isa));
    EXPECT_THROW(chosen_pulse_isa(), ConfigError) << to_string(isa);
  }
}

}  // namespace
}  // namespace pulse_isa_test
}  // namespace zenea::sim
