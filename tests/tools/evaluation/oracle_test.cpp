// The oracle on synthetic revolutions cast exactly (tests/mapping/synthetic_revolution.hpp): it
// moves each measured point to the revolution's middle with the true motion, keeping the
// measurement's noise, and its M_BI through the mapper's own grid code meets the observable
// truth.

#include "tools/evaluation/oracle.hpp"

#include <gtest/gtest.h>

#include "mapping/occupancy_raster.hpp"
#include "mapping/segmentation.hpp"
#include "tests/mapping/synthetic_revolution.hpp"
#include "tools/evaluation/metrics.hpp"

namespace zenea::evaluation {
namespace {

constexpr double kHeight_m = 1.73;

/// The exact hits of the revolution `sensor` casts, as the truth records them.
std::vector<TrueReturn> truth_of(const sensor::Revolution& exact,
                                 const Eigen::Isometry3d& T_world_sensor) {
  std::vector<TrueReturn> truth;
  for (const auto& p : exact.points) {
    TrueReturn r;
    r.hit_sensor_m = Eigen::Vector3f(p.x_m, p.y_m, p.z_m);
    r.hit_world_m = (T_world_sensor * r.hit_sensor_m.cast<double>()).cast<float>();
    r.flags = std::abs(r.hit_world_m.z()) < 1e-4f ? sim::kFlagGround : 0;
    truth.push_back(r);
  }
  return truth;
}

std::vector<ReturnClass> classes_of(const std::vector<TrueReturn>& truth) {
  std::vector<ReturnClass> classes;
  for (const auto& r : truth) classes.push_back(classify_return(r, WorldPlane{}, {}));
  return classes;
}

TEST(Oracle, ItsMBiMeetsTheObservableTruthOnAPlaza) {
  test::SyntheticSensor sensor;
  sensor.T_world_sensor.translation() = Eigen::Vector3d(0.0, 0.0, kHeight_m);
  sensor.noise_m = 0.03;
  const auto scene = test::plaza_scene();
  const auto measured = test::make_revolution(scene, sensor);
  sensor.noise_m = 0.0;
  const auto truth = truth_of(test::make_revolution(scene, sensor), sensor.T_world_sensor);
  ASSERT_EQ(truth.size(), measured.points.size());
  const auto classes = classes_of(truth);

  const mapping::MapperConfig config;
  Oracle oracle(config);
  oracle.add(measured, truth, classes, sensor.T_world_sensor, WorldPlane{});
  const auto& maps = oracle.last_local_maps();
  ASSERT_TRUE(maps.valid);
  EXPECT_NEAR(oracle.last_plane().height_m, kHeight_m, 1e-9);
  const cv::Mat true_cells = occupancy_of(local_evidence(
      maps, oracle.last_T_world_plane().inverse(), truth, classes, config.grids.tau));
  const auto scores = score_grid(maps.binary, true_cells);
  EXPECT_GT(scores.exact.true_positives, 400u);
  EXPECT_GT(scores.exact.iou(), 0.9) << scores.exact.precision() << " / " << scores.exact.recall();
  EXPECT_GT(scores.tolerant_iou(), 0.98);
  // The segmentation with the true plane on flat ground: all it misses is the foot of every box
  // and pole, within the 0.20 m threshold of the plane (the single-plane model's loss).
  std::vector<std::uint8_t> estimated, actual;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    estimated.push_back(oracle.last_segmentation()[i] == mapping::kGroundLabel);
    actual.push_back(truth[i].flags & sim::kFlagGround);
  }
  const auto segmentation = compare_labels(estimated, actual);
  EXPECT_GT(segmentation.recall(), 0.999);
  EXPECT_GT(segmentation.f1(), 0.95);
  EXPECT_EQ(oracle.global_map().revolutions(), 1);
}

TEST(Oracle, MovesEachPointToTheMiddleWithTheTrueMotionAndKeepsItsNoise) {
  // The sensor drove 0.5 m along x during the revolution: each return's true hit in the world
  // is its firing pose times its sensor-frame hit; the oracle puts it in the middle's frame.
  test::SyntheticSensor sensor;
  sensor.T_world_sensor.translation() = Eigen::Vector3d(0.0, 0.0, kHeight_m);
  sensor.noise_m = 0.0;
  const auto scene = test::plaza_scene();
  const auto exact = test::make_revolution(scene, sensor);
  std::vector<TrueReturn> truth = truth_of(exact, sensor.T_world_sensor);
  sensor::Revolution measured = exact;
  const double last_stamp_s = exact.points.back().stamp_s;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const double s = exact.points[i].stamp_s / last_stamp_s;  // 0 .. 1 through the revolution
    truth[i].hit_world_m += Eigen::Vector3f(float(0.5 * s), 0.0f, 0.0f);
    measured.points[i].x_m += 0.01f;  // the measurement's error
  }
  const Eigen::Isometry3d T_world_middle =
      Eigen::Translation3d(0.25, 0.0, kHeight_m) * Eigen::Isometry3d::Identity();
  Oracle oracle(mapping::MapperConfig{});
  oracle.add(measured, truth, classes_of(truth), T_world_middle, WorldPlane{});
  const auto& moved = oracle.last_revolution().points;
  for (std::size_t i : {std::size_t{0}, truth.size() / 2, truth.size() - 1}) {
    const Eigen::Vector3d expected =
        T_world_middle.inverse() * truth[i].hit_world_m.cast<double>() +
        Eigen::Vector3d(0.01, 0, 0);
    EXPECT_NEAR(moved[i].x_m, expected.x(), 1e-4) << i;
    EXPECT_NEAR(moved[i].y_m, expected.y(), 1e-4) << i;
    EXPECT_NEAR(moved[i].z_m, expected.z(), 1e-4) << i;
  }
}

}  // namespace
}  // namespace zenea::evaluation
