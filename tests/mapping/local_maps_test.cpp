#include "mapping/local_maps.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

#include "mapping/segmentation.hpp"
#include "sensor_model/errors.hpp"
#include "tests/mapping/mapping_test_support.hpp"
#include "tests/mapping/synthetic_revolution.hpp"

namespace zenea::mapping {
namespace {

using test::kDeg;

GroundPlane level_plane(double h_m) {
  GroundPlane plane;
  plane.valid = true;
  plane.height_m = h_m;
  return plane;
}

void add_point(sensor::Revolution& revolution, std::vector<std::uint8_t>& labels, double x,
               double y, double z, float intensity, std::uint8_t label) {
  sensor::Point p;
  p.x_m = static_cast<float>(x);
  p.y_m = static_cast<float>(y);
  p.z_m = static_cast<float>(z);
  p.intensity = intensity;
  revolution.points.push_back(p);
  labels.push_back(label);
}

LocalMapConfig small_grid() {
  LocalMapConfig config;  // 10 x 10 cells of 1 m over +-5 m
  config.half_extent_m = 5.0;
  config.cells_x = 10;
  config.cells_y = 10;
  return config;
}

TEST(LocalMaps, CellIndexingIsATopViewWithForwardUpAndLeftLeft) {
  sensor::Revolution revolution;
  std::vector<std::uint8_t> labels;
  const LocalMaps maps = build_local_maps(revolution, level_plane(2.0), labels, small_grid());
  EXPECT_DOUBLE_EQ(maps.cell_size_x_m, 1.0);
  EXPECT_DOUBLE_EQ(maps.cell_size_y_m, 1.0);
  int row = -1, col = -1;
  ASSERT_TRUE(maps.cell_of(4.9, 4.9, row, col));  // ahead and left: top-left corner
  EXPECT_EQ(row, 0);
  EXPECT_EQ(col, 0);
  ASSERT_TRUE(maps.cell_of(-4.9, -4.9, row, col));  // behind and right: bottom-right
  EXPECT_EQ(row, 9);
  EXPECT_EQ(col, 9);
  ASSERT_TRUE(maps.cell_of(0.5, -2.5, row, col));
  EXPECT_EQ(row, 4);
  EXPECT_EQ(col, 7);
  EXPECT_EQ(maps.cell_center_m(4, 7), Eigen::Vector2d(0.5, -2.5));
  // Cells are half-open towards -Delta: x' = +Delta is row 0, x' = -Delta is outside.
  ASSERT_TRUE(maps.cell_of(5.0, 5.0, row, col));
  EXPECT_EQ(row, 0);
  EXPECT_EQ(col, 0);
  EXPECT_FALSE(maps.cell_of(-5.0, 0.0, row, col));
  EXPECT_FALSE(maps.cell_of(0.0, -5.0, row, col));
  EXPECT_FALSE(maps.cell_of(5.1, 0.0, row, col));
  // metres_from_cell maps (col, row) to the same centres.
  const Eigen::Affine2d T = maps.metres_from_cell();
  for (const auto& [r, c] : {std::pair{0, 0}, std::pair{4, 7}, std::pair{9, 2}}) {
    EXPECT_TRUE((T * Eigen::Vector2d(c, r)).isApprox(maps.cell_center_m(r, c)));
  }
  EXPECT_LT(T.linear().determinant(), 0.0);  // a reflection, as documented
}

TEST(LocalMaps, CountsBinaryAndIntensityOnAConstructedCase) {
  sensor::Revolution revolution;
  std::vector<std::uint8_t> labels;
  // Cell (row 4, col 7) = x' in [0, 1), y' in [-3, -2): 5 obstacle points, intensities 10..50.
  for (int k = 0; k < 5; ++k)
    add_point(revolution, labels, 0.5, -2.5, -1.0 + 0.1 * k, static_cast<float>(10 * (k + 1)),
              kOtherLabel);
  // Cell (row 0, col 0): 4 obstacle points (below tau = 5).
  for (int k = 0; k < 4; ++k) add_point(revolution, labels, 4.5, 4.5, 0.0, 100.0f, kOtherLabel);
  // Cell (row 9, col 9): ground points only, intensity 30 and 60.
  add_point(revolution, labels, -4.5, -4.5, -2.0, 30.0f, kGroundLabel);
  add_point(revolution, labels, -4.5, -4.5, -2.0, 60.0f, kGroundLabel);
  // Outside the ROI: ignored.
  add_point(revolution, labels, 7.0, 0.0, 0.0, 255.0f, kOtherLabel);
  const LocalMaps maps = build_local_maps(revolution, level_plane(2.0), labels, small_grid());
  ASSERT_TRUE(maps.valid);
  EXPECT_EQ(cv::sum(maps.count)[0], 9.0);  // obstacle points in the ROI, ground not counted
  EXPECT_EQ(maps.count.at<int>(4, 7), 5);
  EXPECT_EQ(maps.count.at<int>(0, 0), 4);
  EXPECT_EQ(maps.count.at<int>(9, 9), 0);
  // eq. (2) with tau = 5.
  EXPECT_EQ(maps.binary.at<std::uint8_t>(4, 7), 1);
  EXPECT_EQ(maps.binary.at<std::uint8_t>(0, 0), 0);
  EXPECT_EQ(cv::countNonZero(maps.binary), 1);
  // eqs. (3)-(4): sums and means; ground included by default (figure 8).
  EXPECT_DOUBLE_EQ(maps.intensity_sum.at<double>(4, 7), 150.0);
  EXPECT_EQ(maps.intensity.at<std::uint8_t>(4, 7), 30);
  EXPECT_EQ(maps.intensity.at<std::uint8_t>(0, 0), 100);
  EXPECT_EQ(maps.intensity.at<std::uint8_t>(9, 9), 45);
  EXPECT_EQ(maps.intensity.at<std::uint8_t>(5, 5), 0);  // no point: 0
}

TEST(LocalMaps, TauAndTheLiteralIntensityDefinition) {
  sensor::Revolution revolution;
  std::vector<std::uint8_t> labels;
  for (int k = 0; k < 3; ++k) add_point(revolution, labels, 0.5, 0.5, 0.0, 90.0f, kOtherLabel);
  add_point(revolution, labels, 0.5, 0.5, -2.0, 10.0f, kGroundLabel);
  LocalMapConfig config = small_grid();
  config.tau = 3;
  config.intensity_uses_ground_points = false;  // eqs. (3)-(4) literally: over M_IN's points
  LocalMaps maps = build_local_maps(revolution, level_plane(2.0), labels, config);
  EXPECT_EQ(maps.binary.at<std::uint8_t>(4, 4), 1);
  EXPECT_EQ(maps.intensity.at<std::uint8_t>(4, 4), 90);
  config.tau = 4;
  config.intensity_uses_ground_points = true;
  maps = build_local_maps(revolution, level_plane(2.0), labels, config);
  EXPECT_EQ(maps.binary.at<std::uint8_t>(4, 4), 0);      // 3 < tau
  EXPECT_EQ(maps.intensity.at<std::uint8_t>(4, 4), 70);  // (3 * 90 + 10) / 4
}

TEST(LocalMaps, StretchNormalisesTheLargestMeanTo255) {
  sensor::Revolution revolution;
  std::vector<std::uint8_t> labels;
  add_point(revolution, labels, 0.5, 0.5, 0.0, 40.0f, kOtherLabel);
  add_point(revolution, labels, 2.5, 0.5, 0.0, 20.0f, kOtherLabel);
  LocalMapConfig config = small_grid();
  config.stretch_intensity = true;
  const LocalMaps maps = build_local_maps(revolution, level_plane(2.0), labels, config);
  double low = 0.0, high = 0.0;
  cv::minMaxLoc(maps.intensity, &low, &high);
  EXPECT_EQ(high, 255.0);
  EXPECT_EQ(maps.intensity.at<std::uint8_t>(4, 4), 255);
  EXPECT_EQ(maps.intensity.at<std::uint8_t>(2, 4), 128);  // 20 * 255 / 40 = 127.5, rounded
}

TEST(LocalMaps, PlaneFrameOfATiltedPlane) {
  GroundPlane plane;
  plane.valid = true;
  plane.normal_sensor = normal_from_spherical(130.7 * kDeg, 18.82 * kDeg);
  plane.height_m = 1.745;
  const Eigen::Isometry3d T = plane_from_sensor(plane);
  EXPECT_TRUE(T.linear().isUnitary(1e-12));
  EXPECT_NEAR(T.linear().determinant(), 1.0, 1e-12);
  EXPECT_TRUE((T * Eigen::Vector3d::Zero()).isApprox(Eigen::Vector3d(0, 0, 1.745)));
  // The foot of the sensor on the plane is the origin; a point on the plane has z' = 0.
  const Eigen::Vector3d foot = -1.745 * plane.normal_sensor;
  EXPECT_LT((T * foot).norm(), 1e-12);
  // X' is the sensor's x projected on the plane: no Y' component, positive X'.
  const Eigen::Vector3d x_axis = T.linear() * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(x_axis.y(), 0.0, 1e-12);
  EXPECT_GT(x_axis.x(), 0.0);
}

TEST(LocalMaps, PolesOfASyntheticPlazaAreObstaclesAtTheirPositions) {
  // Tilted head like the paper's; the sensor's x projected on the ground is the world's x and
  // the head is at the world's origin, so plane-frame (x', y') = world (x, y).
  test::SyntheticSensor sensor;
  GroundPlane plane;
  plane.valid = true;
  plane.normal_sensor = normal_from_spherical(130.7 * kDeg, 18.82 * kDeg);
  plane.height_m = 1.745;
  sensor.T_world_sensor = test::sensor_pose_over_ground(plane.normal_sensor, plane.height_m);
  const test::SyntheticScene scene = test::plaza_scene();
  const sensor::Revolution revolution = test::make_revolution(scene, sensor);
  const std::vector<std::uint8_t> labels = segment_ground(revolution, plane, {});
  const LocalMaps maps = build_local_maps(revolution, plane, labels, {});
  ASSERT_TRUE(maps.valid);
  EXPECT_DOUBLE_EQ(maps.cell_size_x_m, 0.2);
  int seen = 0;
  for (const test::SyntheticPole& pole : scene.poles) {
    int row = 0, col = 0;
    ASSERT_TRUE(maps.cell_of(pole.center_m.x(), pole.center_m.y(), row, col));
    // The pole's returns lie on its near face, within its 0.12 m radius: this cell or one
    // neighbour.
    const cv::Rect window(col - 1, row - 1, 3, 3);
    seen += cv::countNonZero(maps.binary(window)) > 0;
  }
  EXPECT_EQ(seen, static_cast<int>(scene.poles.size()));
  // Open ground is navigable: 2 m ahead of the head (x' = 2, y' = 0) nothing stands.
  int row = 0, col = 0;
  ASSERT_TRUE(maps.cell_of(2.0, 0.0, row, col));
  EXPECT_EQ(maps.binary.at<std::uint8_t>(row, col), 0);
}

TEST(LocalMaps, InvalidPlaneAndBadInput) {
  sensor::Revolution revolution;
  std::vector<std::uint8_t> labels;
  add_point(revolution, labels, 0.5, 0.5, 0.0, 40.0f, kOtherLabel);
  GroundPlane invalid;
  const LocalMaps maps = build_local_maps(revolution, invalid, labels, small_grid());
  EXPECT_FALSE(maps.valid);
  EXPECT_EQ(cv::countNonZero(maps.count), 0);
  labels.push_back(kOtherLabel);
  EXPECT_THROW(build_local_maps(revolution, level_plane(2.0), labels, small_grid()),
               std::invalid_argument);
  LocalMapConfig config;
  config.tau = 0;
  EXPECT_THROW(config.validate(), ConfigError);
  config = {};
  config.cells_x = 0;
  EXPECT_THROW(config.validate(), ConfigError);
}

}  // namespace
}  // namespace zenea::mapping
