#include "mapping/global_map.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>

#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::mapping {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(Transform2d, MatrixIsEquationSixWithClockwiseThetaZ) {
  const Transform2d T{2.0, -1.0, 0.3};
  const Eigen::Matrix3d M = T.matrix();
  // eq. (6): [cos θz  sin θz  Tx; -sin θz  cos θz  Ty; 0 0 1] with θz = -yaw.
  const double theta_z = -0.3;
  EXPECT_DOUBLE_EQ(M(0, 0), std::cos(theta_z));
  EXPECT_DOUBLE_EQ(M(0, 1), std::sin(theta_z));
  EXPECT_DOUBLE_EQ(M(1, 0), -std::sin(theta_z));
  EXPECT_DOUBLE_EQ(M(1, 1), std::cos(theta_z));
  EXPECT_DOUBLE_EQ(M(0, 2), 2.0);
  EXPECT_DOUBLE_EQ(M(1, 2), -1.0);
  EXPECT_EQ(M.row(2), Eigen::RowVector3d(0, 0, 1));
  // A point ahead of the sensor, yawed left by 90 degrees, ends up on the left.
  const Eigen::Vector2d p = Transform2d{0, 0, kPi / 2}.apply({1.0, 0.0});
  EXPECT_NEAR(p.x(), 0.0, 1e-15);
  EXPECT_NEAR(p.y(), 1.0, 1e-15);
}

TEST(Transform2d, CompositionAndInverseMatchTheMatrices) {
  const Transform2d a{1.0, 2.0, 0.4};
  const Transform2d b{-3.0, 0.5, -1.1};
  const Eigen::Matrix3d product = a.matrix() * b.matrix();
  EXPECT_TRUE((a * b).matrix().isApprox(product, 1e-12));
  EXPECT_TRUE((a * a.inverse()).matrix().isApprox(Eigen::Matrix3d::Identity(), 1e-12));
  EXPECT_TRUE(a.inverse().matrix().isApprox(a.matrix().inverse(), 1e-12));
  const Transform2d round_trip = Transform2d::from_matrix(a.matrix());
  EXPECT_NEAR(round_trip.yaw_rad, a.yaw_rad, 1e-15);
  // Yaw stays wrapped to (-pi, pi].
  EXPECT_NEAR((Transform2d{0, 0, 3.0} * Transform2d{0, 0, 0.5}).yaw_rad, 3.5 - 2 * kPi, 1e-12);
}

TEST(GlobalMap, ChainingIsTheProductOfEquationFive) {
  // A car driving a square: four 90-degree left turns after 10 m each closes the loop.
  const Transform2d step{10.0, 0.0, kPi / 2};
  const auto T_first_k = chain_to_first({step, step, step, step});
  ASSERT_EQ(T_first_k.size(), 5u);
  EXPECT_EQ(T_first_k[0].x_m, 0.0);
  EXPECT_NEAR(T_first_k[1].x_m, 10.0, 1e-12);
  EXPECT_NEAR(T_first_k[2].x_m, 10.0, 1e-12);
  EXPECT_NEAR(T_first_k[2].y_m, 10.0, 1e-12);
  EXPECT_NEAR(T_first_k[3].x_m, 0.0, 1e-12);
  EXPECT_NEAR(T_first_k[3].y_m, 10.0, 1e-12);
  EXPECT_NEAR(T_first_k[4].x_m, 0.0, 1e-12);
  EXPECT_NEAR(T_first_k[4].y_m, 0.0, 1e-12);
  EXPECT_NEAR(std::abs(T_first_k[4].yaw_rad), 0.0, 1e-12);
  // Each element is the matrix product of eq. (5).
  Eigen::Matrix3d product = Eigen::Matrix3d::Identity();
  for (int k = 1; k <= 4; ++k) {
    product = product * step.matrix();
    EXPECT_TRUE(T_first_k[k].matrix().isApprox(product, 1e-12)) << k;
  }
}

TEST(GlobalMap, RoiBoundsHoldTheRotatedRoisCorners) {
  // A 10 m half-extent ROI turned by 45 deg and moved to (3, -2): its corners reach 10 sqrt(2) m
  // from the centre along both axes.
  Eigen::Affine2d map_from_plane(Eigen::Rotation2Dd(kPi / 4.0));
  map_from_plane.pretranslate(Eigen::Vector2d(3.0, -2.0));
  const Eigen::AlignedBox2d bounds = roi_bounds_in_map(10.0, map_from_plane);
  const double reach = 10.0 * std::sqrt(2.0);
  EXPECT_NEAR(bounds.min().x(), 3.0 - reach, 1e-12);
  EXPECT_NEAR(bounds.max().x(), 3.0 + reach, 1e-12);
  EXPECT_NEAR(bounds.min().y(), -2.0 - reach, 1e-12);
  EXPECT_NEAR(bounds.max().y(), -2.0 + reach, 1e-12);
}

TEST(GlobalMap, WorldPoseComposesThePlaneFrames) {
  // A sensor 1.7 m above flat ground, pitched by 2 degrees: its plane frame rotates the pitch
  // away and puts the origin at the sensor's foot.
  Eigen::Isometry3d T_plane_sensor = Eigen::Isometry3d::Identity();
  T_plane_sensor.linear() =
      Eigen::AngleAxisd(2.0 * kPi / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T_plane_sensor.translation() = Eigen::Vector3d(0, 0, 1.7);
  // The first pose is the identity whatever the plane frame.
  EXPECT_TRUE(world_from_sensor(T_plane_sensor, {}, T_plane_sensor)
                  .isApprox(Eigen::Isometry3d::Identity(), 1e-12));
  // Moving 5 m forward on the plane, same mounting: the sensor moved 5 m along the plane's
  // X', which the first sensor frame sees pitched by 2 degrees.
  const Eigen::Isometry3d T =
      world_from_sensor(T_plane_sensor, Transform2d{5.0, 0.0, 0.0}, T_plane_sensor);
  const Eigen::Vector3d expected = T_plane_sensor.linear().transpose() * Eigen::Vector3d(5, 0, 0);
  EXPECT_TRUE(T.translation().isApprox(expected, 1e-12));
  EXPECT_TRUE(T.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-12));
}

LocalMaps square_maps(double half_extent_m, int cells) {
  LocalMaps maps;
  maps.count = cv::Mat::zeros(cells, cells, CV_32S);
  maps.binary = cv::Mat::zeros(cells, cells, CV_8U);
  maps.intensity_count = cv::Mat::zeros(cells, cells, CV_32S);
  maps.intensity = cv::Mat::zeros(cells, cells, CV_8U);
  maps.intensity_sum = cv::Mat::zeros(cells, cells, CV_64F);
  maps.cell_size_x_m = maps.cell_size_y_m = 2.0 * half_extent_m / cells;
  maps.half_extent_m = half_extent_m;
  maps.valid = true;
  return maps;
}

TEST(GlobalMap, AnObstacleLandsAtItsChainedPosition) {
  LocalMaps maps = square_maps(10.0, 100);  // 0.2 m cells
  // An obstacle 3 m ahead of the sensor, seen in every cell of the ROI.
  maps.intensity_count.setTo(1);
  int row = 0, col = 0;
  ASSERT_TRUE(maps.cell_of(3.0, 0.0, row, col));
  maps.count.at<int>(row, col) = 9;
  maps.binary.at<std::uint8_t>(row, col) = 1;
  sensor::Revolution revolution;
  revolution.points.push_back({3.0f, 0.0f, 0.5f, 100.0f});

  GlobalMap map;
  ASSERT_TRUE(map.add(maps, {}, Eigen::Isometry3d::Identity(), revolution, {}));
  // The second revolution is 4 m to the left and turned by 90 degrees: its obstacle 3 m ahead
  // is at (0, 4) + R(90) (3, 0) = (0, 7) in the map frame.
  const Transform2d T_map_plane{0.0, 4.0, kPi / 2};
  ASSERT_TRUE(map.add(maps, T_map_plane, T_map_plane.to_isometry3d(), revolution, {}));
  EXPECT_EQ(map.revolutions(), 2);

  const cv::Mat occupancy = map.occupancy();
  const Eigen::Affine2d cell_from_metres = map.metres_from_cell().inverse();
  const auto probability_at = [&](double x, double y) {
    const Eigen::Vector2d cell = cell_from_metres * Eigen::Vector2d(x, y);
    return occupancy.at<float>(int(std::lround(cell.y())), int(std::lround(cell.x())));
  };
  const Eigen::Vector2d obstacle = maps.cell_center_m(row, col);  // ~(3, 0)
  const Eigen::Vector2d moved = T_map_plane.apply(obstacle);      // ~(0, 7)
  EXPECT_NEAR(moved.y(), 7.0, 0.2);
  // An obstacle in one of the two revolutions that saw the cell.
  EXPECT_FLOAT_EQ(probability_at(obstacle.x(), obstacle.y()), 0.5f);
  EXPECT_FLOAT_EQ(probability_at(moved.x(), moved.y()), 0.5f);
  EXPECT_FLOAT_EQ(probability_at(1.0, 1.0), 0.0f);     // seen twice, free
  EXPECT_FLOAT_EQ(probability_at(0.0, -13.0), -1.0f);  // never seen (outside both ROIs)

  const auto points = map.points();
  ASSERT_EQ(points.size(), 2u);  // one voxel each
  EXPECT_NEAR(points[1].p_world.x(), 0.0, 1e-5);
  EXPECT_NEAR(points[1].p_world.y(), 7.0, 1e-5);
}

TEST(GlobalMap, VoxelsAreCentroidsInOrderOfCreationAcrossRevolutions) {
  // 20,000 distinct voxels (the voxel table regrows many times), each hit by two points of one
  // revolution and one of the next; the 3D map has one centroid per voxel in creation order.
  const LocalMaps maps = square_maps(10.0, 100);
  const GlobalMapConfig config;  // 0.1 m voxels
  sensor::Revolution first, second;
  const auto centre = [&](int k) {
    return Eigen::Vector3f(0.05f + 0.1f * float(k % 200 - 100), 0.05f + 0.1f * float(k / 200 - 50),
                           0.05f + 0.1f * float(k % 7));
  };
  constexpr int kVoxels = 20000;
  for (int k = 0; k < kVoxels; ++k) {
    const Eigen::Vector3f c = centre(k);
    first.points.push_back({c.x() - 0.02f, c.y(), c.z(), 10.0f});
    first.points.push_back({c.x() + 0.02f, c.y(), c.z(), 20.0f});
    second.points.push_back({c.x(), c.y() - 0.03f, c.z(), 60.0f});
  }
  GlobalMap map(config);
  ASSERT_TRUE(map.add(maps, {}, Eigen::Isometry3d::Identity(), first, {}));
  ASSERT_TRUE(map.add(maps, {}, Eigen::Isometry3d::Identity(), second, {}));
  const auto points = map.points();
  ASSERT_EQ(points.size(), std::size_t(kVoxels));
  for (int k = 0; k < kVoxels; k += 997) {
    const Eigen::Vector3f c = centre(k);
    EXPECT_NEAR(points[k].p_world.x(), c.x(), 1e-5) << k;
    EXPECT_NEAR(points[k].p_world.y(), c.y() - 0.01f, 1e-5) << k;
    EXPECT_NEAR(points[k].p_world.z(), c.z(), 1e-5) << k;
    EXPECT_NEAR(points[k].intensity, 30.0f, 1e-4) << k;
  }
}

TEST(GlobalMap, TheOwnVehicleStaysOutOfThe3dMap) {
  LocalMaps maps = square_maps(10.0, 100);
  sensor::Revolution revolution;
  revolution.points.push_back({1.5f, 0.0f, -0.3f, 10.0f});  // the roof
  revolution.points.push_back({8.0f, 2.0f, 0.5f, 40.0f});   // a pole
  GlobalMap map;
  ASSERT_TRUE(map.add(maps, {}, Eigen::Isometry3d::Identity(), revolution,
                      {kOwnVehicleLabel, kOtherLabel}));
  const auto points = map.points();
  ASSERT_EQ(points.size(), 1u);
  EXPECT_NEAR(points[0].p_world.x(), 8.0f, 1e-5);
  EXPECT_THROW(map.add(maps, {}, Eigen::Isometry3d::Identity(), revolution, {kOtherLabel}),
               std::invalid_argument);
}

struct MappedDrive {
  std::size_t peak_bytes = 0;
  cv::Mat occupancy, intensity;
  std::vector<MapPoint> points;
};

// `laps` laps of a circle of 30 m radius, 40 revolutions a lap, whose centre moves 50 m along x
// each lap: each lap comes back to much of what the last one saw (a little off, as a drifting
// pose's second lap does) and sees new ground too. Local maps of 80 m (400 x 400 cells), 3,000
// returns within 40 m a revolution, from a fixed seed.
MappedDrive drive_laps(int laps, const std::filesystem::path& spill) {
  GlobalMapConfig config;
  config.spill_directory = spill;
  GlobalMap map(config);
  LocalMaps maps = square_maps(40.0, 400);
  maps.count.setTo(1);
  maps.intensity_count.setTo(1);
  maps.intensity.setTo(50);
  maps.binary(cv::Rect(150, 180, 40, 8)).setTo(1);
  std::mt19937 random(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int r = 0; r < 40 * laps; ++r) {
    const double angle = 2.0 * kPi * r / 40.0;
    const Transform2d T_map_plane{50.0 * r / 40.0 + 30.0 * std::cos(angle), 30.0 * std::sin(angle),
                                  angle};
    sensor::Revolution revolution;
    for (int k = 0; k < 3000; ++k) {
      const double range = 40.0 * std::sqrt(unit(random)), azimuth = 2.0 * kPi * unit(random);
      revolution.points.push_back({float(range * std::cos(azimuth)),
                                   float(range * std::sin(azimuth)), float(3.0 * unit(random)),
                                   float(k % 200)});
    }
    EXPECT_TRUE(map.add(maps, T_map_plane, T_map_plane.to_isometry3d(), revolution, {}));
  }
  MappedDrive result{0, map.occupancy(), map.intensity(), map.points()};
  result.peak_bytes = map.peak_resident_bytes();
  return result;
}

TEST(GlobalMap, MemoryDoesNotGrowWithTheDrive) {
  const auto spill = test::scratch_dir();
  const MappedDrive one_lap = drive_laps(1, spill);
  const MappedDrive three_laps = drive_laps(3, spill);
  EXPECT_LE(double(three_laps.peak_bytes), 1.1 * double(one_lap.peak_bytes))
      << "peak " << one_lap.peak_bytes << " bytes over one lap, " << three_laps.peak_bytes
      << " over three";
  EXPECT_TRUE(std::filesystem::is_empty(spill));  // the spill files have no name

  // The same maps as those held in memory all along, which grow with the drive.
  const MappedDrive kept = drive_laps(3, {});
  EXPECT_GT(double(kept.peak_bytes), 2.0 * double(three_laps.peak_bytes));
  ASSERT_EQ(three_laps.occupancy.size(), kept.occupancy.size());
  EXPECT_EQ(cv::norm(three_laps.occupancy, kept.occupancy, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(three_laps.intensity, kept.intensity, cv::NORM_INF), 0.0);
  ASSERT_EQ(three_laps.points.size(), kept.points.size());
  for (std::size_t k = 0; k < kept.points.size(); ++k) {
    ASSERT_LT((three_laps.points[k].p_world - kept.points[k].p_world).norm(), 1e-5f) << k;
    ASSERT_NEAR(three_laps.points[k].intensity, kept.points[k].intensity, 1e-3f) << k;
  }
}

TEST(GlobalMap, InvalidMapsAreIgnoredAndConfigIsValidated) {
  LocalMaps maps = square_maps(10.0, 100);
  maps.valid = false;
  GlobalMap map;
  EXPECT_FALSE(map.add(maps, {}, Eigen::Isometry3d::Identity(), {}, {}));
  EXPECT_TRUE(map.empty());
  GlobalMapConfig config;
  config.voxel_size_m = -1.0;
  EXPECT_THROW(GlobalMap{config}, ConfigError);
}

}  // namespace
}  // namespace zenea::mapping
