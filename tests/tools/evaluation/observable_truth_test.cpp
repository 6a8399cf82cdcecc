// The observable truth on hand-built returns with known answers: a wall seen from one side, a
// car half hidden, a building whose interior no return reaches, an overpass, eq. (2)'s evidence
// threshold, and the global truth placed exactly as the global map places M_BI.

#include "tools/evaluation/observable_truth.hpp"

#include <gtest/gtest.h>

#include "mapping/global_map.hpp"
#include "mapping/occupancy_raster.hpp"
#include "mapping/segmentation.hpp"
#include "tools/evaluation/metrics.hpp"

namespace zenea::evaluation {
namespace {

constexpr double kSensorHeight_m = 1.73;

/// A 20 m x 20 m grid of 0.2 m cells around a sensor 1.73 m over level ground at the world
/// origin, axes aligned with the world's: plane-frame coordinates are world x, y.
mapping::LocalMaps level_grid() {
  mapping::GroundPlane plane;
  plane.valid = true;
  plane.height_m = kSensorHeight_m;
  mapping::LocalMapConfig config;
  config.half_extent_m = 10.0;
  config.cells_x = config.cells_y = 100;
  return mapping::build_local_maps({}, plane, {}, config);
}

/// T_plane_world of level_grid(): the plane frame's origin is the sensor's foot, the world's.
const Eigen::Isometry3d kPlaneFromWorld = Eigen::Isometry3d::Identity();

struct Returns {
  std::vector<TrueReturn> returns;
  void add(double x, double y, double z, std::uint8_t flags = 0) {
    TrueReturn r;
    r.hit_world_m = Eigen::Vector3f(float(x), float(y), float(z));
    r.hit_sensor_m = r.hit_world_m - Eigen::Vector3f(0.0f, 0.0f, float(kSensorHeight_m));
    r.flags = flags;
    returns.push_back(r);
  }
  void ground(double x, double y, double z = 0.0) { add(x, y, z, sim::kFlagGround); }
  /// `n` returns on a vertical surface at (x, y) between z0 and z1.
  void column(double x, double y, double z0, double z1, int n) {
    for (int k = 0; k < n; ++k) add(x, y, z0 + (z1 - z0) * (k + 0.5) / n);
  }
  std::vector<ReturnClass> classes(const WorldPlane& level = {}) const {
    std::vector<ReturnClass> out;
    for (const auto& r : returns) out.push_back(classify_return(r, level, {}));
    return out;
  }
};

std::uint8_t cell_at(const cv::Mat& truth, const mapping::LocalMaps& grid, double x, double y) {
  int row = 0, col = 0;
  EXPECT_TRUE(grid.cell_of(x, y, row, col)) << x << ", " << y;
  return truth.at<std::uint8_t>(row, col);
}

cv::Mat truth_of(const Returns& r, const mapping::LocalMaps& grid, const WorldPlane& level = {}) {
  return occupancy_of(local_evidence(grid, kPlaneFromWorld, r.returns, r.classes(level), 5));
}

TEST(ClassifyReturn, GroundIsTheScenesGroundClassAndObstaclesLieOutsideMBiWindow) {
  Returns r;
  r.ground(3.0, 0.0, 0.20);  // a lawn 0.20 m up, or a kerb top: ground
  r.add(3.0, 0.0, 0.15);     // a low step of another class, within 0.20 m of the level
  r.add(3.0, 0.0, 0.50);     // a car's bumper
  r.add(3.0, 0.0, 4.00);     // a tree crown: eq. (2) counts every return off the plane
  r.add(3.0, 0.0, -0.50);    // a car in a ditch below the level
  r.add(1.0, 0.0, 1.00, sim::kFlagOwnVehicle);
  const auto classes = r.classes();
  EXPECT_EQ(classes[0], ReturnClass::kGround);
  EXPECT_EQ(classes[1], ReturnClass::kNearLevel);
  EXPECT_EQ(classes[2], ReturnClass::kObstacle);
  EXPECT_EQ(classes[3], ReturnClass::kObstacle);
  EXPECT_EQ(classes[4], ReturnClass::kObstacle);
  EXPECT_EQ(classes[5], ReturnClass::kOwnVehicle);
  EXPECT_EQ(mapper_label(classes[1]), mapping::kGroundLabel);
  EXPECT_EQ(mapper_label(classes[2]), mapping::kOtherLabel);
  EXPECT_EQ(mapper_label(classes[5]), mapping::kOwnVehicleLabel);
}

TEST(ObservableTruth, AWallSeenFromOneSide) {
  // A wall across x = 5.1 m for |y| < 1 m, hit by 10 returns per cell; ground hits in front of
  // it; nothing behind it.
  Returns r;
  for (double y = -0.9; y < 1.0; y += 0.2) r.column(5.1, y, 0.3, 2.0, 10);
  for (double x = 1.1; x < 5.0; x += 0.2)
    for (double y = -0.9; y < 1.0; y += 0.2) r.ground(x, y);
  const auto grid = level_grid();
  const cv::Mat truth = truth_of(r, grid);
  EXPECT_EQ(cell_at(truth, grid, 5.1, 0.1), mapping::kOccupied);
  EXPECT_EQ(cell_at(truth, grid, 4.9, 0.1), mapping::kFree);
  EXPECT_EQ(cell_at(truth, grid, 5.5, 0.1), mapping::kUnknown);  // behind the wall
  EXPECT_EQ(cv::countNonZero(truth == mapping::kOccupied), 10);
  EXPECT_EQ(cv::countNonZero(truth == mapping::kFree), 20 * 10);
}

TEST(ObservableTruth, ACarHalfHiddenIsKnownOnlyWhereReturnsReachedIt) {
  // A car 1.8 m wide (y from 2 to 3.8) seen from the sensor's side: its near face at y = 2.1
  // and the near half of its roof at 1.5 m are hit, the far half of its roof and the ground
  // behind it are not.
  Returns r;
  for (double x = 3.1; x < 7.0; x += 0.2) {
    r.column(x, 2.1, 0.3, 1.4, 8);
    for (double y = 2.3; y < 2.9; y += 0.2) r.column(x, y, 1.5, 1.5, 6);
    for (double y = 0.1; y < 2.0; y += 0.2) r.ground(x, y);
  }
  const auto grid = level_grid();
  const cv::Mat truth = truth_of(r, grid);
  EXPECT_EQ(cell_at(truth, grid, 5.1, 2.1), mapping::kOccupied);  // the near face
  EXPECT_EQ(cell_at(truth, grid, 5.1, 2.5), mapping::kOccupied);  // the roof seen
  EXPECT_EQ(cell_at(truth, grid, 5.1, 3.5), mapping::kUnknown);   // the far half: not free
  EXPECT_EQ(cell_at(truth, grid, 5.1, 1.1), mapping::kFree);
  // A mapper that fills the whole car is not wrong where nobody could tell; one that leaves the
  // far half free is not wrong either: both score alike.
  cv::Mat filled = cv::Mat(grid.rows(), grid.cols(), CV_8U, cv::Scalar(mapping::kFree));
  cv::Mat seen_only = filled.clone();
  for (double x = 3.1; x < 7.0; x += 0.2) {
    for (double y = 2.1; y < 3.9; y += 0.2) {
      int row = 0, col = 0;
      ASSERT_TRUE(grid.cell_of(x, y, row, col));
      filled.at<std::uint8_t>(row, col) = mapping::kOccupied;
      if (y < 2.9) seen_only.at<std::uint8_t>(row, col) = mapping::kOccupied;
    }
  }
  const auto a = score_grid(filled, truth);
  const auto b = score_grid(seen_only, truth);
  EXPECT_EQ(a.exact.true_positives, b.exact.true_positives);
  EXPECT_EQ(a.exact.false_positives, 0u);
  EXPECT_EQ(b.exact.false_positives, 0u);
  EXPECT_DOUBLE_EQ(a.exact.iou(), 1.0);
}

TEST(ObservableTruth, AnUnobservedBuildingInteriorIsUnknown) {
  // A 4 m x 4 m building (x 4..8, y -2..2): returns on its front facade only.
  Returns r;
  for (double y = -1.9; y < 2.0; y += 0.2) r.column(4.1, y, 0.3, 3.0, 12);
  for (double x = 1.1; x < 4.0; x += 0.2)
    for (double y = -1.9; y < 2.0; y += 0.2) r.ground(x, y);
  const auto grid = level_grid();
  const cv::Mat truth = truth_of(r, grid);
  for (double x = 4.3; x < 8.0; x += 0.2)
    for (double y = -1.9; y < 2.0; y += 0.2)
      EXPECT_EQ(cell_at(truth, grid, x, y), mapping::kUnknown) << x << ", " << y;
  // The full footprint says the interior is occupied: only coverage sees it, not the score.
  cv::Mat facade_only = truth.clone();
  facade_only.setTo(mapping::kFree, truth == mapping::kUnknown);
  EXPECT_DOUBLE_EQ(score_grid(facade_only, truth).exact.iou(), 1.0);
}

TEST(ObservableTruth, UnderAnOverpassTheLevelTheCarDrivesOnIsKept) {
  // The car drives on the road (z = 0) under a deck 6 m up (ground class, its underside hit);
  // another car stands on the road under the deck. Heights are measured from the level the car
  // drives on, so the car under the deck is an obstacle and the road beside it free, where a
  // truth taking the highest ground of each cell (the deck) would put both 5 m under the ground.
  Returns r;
  for (double x = 2.1; x < 6.0; x += 0.2) {
    for (double y = -1.9; y < 2.0; y += 0.2) {
      r.ground(x, y, 6.0);  // the deck's underside
      if (y < 0.0) r.ground(x, y);
    }
    r.column(x, 0.1, 0.3, 1.5, 8);  // the other car's side
  }
  const auto grid = level_grid();
  const cv::Mat truth = truth_of(r, grid);
  EXPECT_EQ(cell_at(truth, grid, 4.1, 0.1), mapping::kOccupied);
  EXPECT_EQ(cell_at(truth, grid, 4.1, -1.1), mapping::kFree);
  // On the deck (level z = 6), the same returns: the deck is ground, the car 5 m below is off
  // the level by more than M_BI's window, as M_BI itself would count it.
  const WorldPlane deck{Eigen::Vector3d::UnitZ(), 6.0};
  const cv::Mat from_deck = truth_of(r, grid, deck);
  EXPECT_EQ(cell_at(from_deck, grid, 4.1, 0.1), mapping::kOccupied);
  EXPECT_EQ(cell_at(from_deck, grid, 4.1, 1.1), mapping::kFree);
}

TEST(ObservableTruth, ACellNeedsTauObstacleReturnsToBeOccupied) {
  // Eq. (2) marks a cell with tau = 5 returns; with fewer no mapper with this grid can mark it,
  // and it is not free either: unknown.
  Returns r;
  r.column(3.1, 0.1, 0.5, 1.5, 4);
  r.ground(3.1, 0.1);
  r.column(3.1, 1.1, 0.5, 1.5, 5);
  const auto grid = level_grid();
  const cv::Mat truth = truth_of(r, grid);
  EXPECT_EQ(cell_at(truth, grid, 3.1, 0.1), mapping::kUnknown);
  EXPECT_EQ(cell_at(truth, grid, 3.1, 1.1), mapping::kOccupied);
}

TEST(GlobalTruth, IsPlacedOnTheGlobalMapsCellsAsTheMapPlacesMBi) {
  // Two revolutions' worth of returns on poles and ground, seen from two poses (turned 30 deg,
  // moved by fractions of a cell): the global truth's occupied cells are exactly those where
  // the global map, fed the same local maps at the same poses, has M_BI = 1.
  Returns r;
  for (double x = -8.0; x < 8.0; x += 1.37)
    for (double y = -8.0; y < 8.0; y += 1.13) {
      r.column(x, y, 0.3, 2.0, 7);
      for (double dx = 0.2; dx < 1.0; dx += 0.2) r.ground(x + dx, y);
    }
  const auto grid = level_grid();
  sensor::Revolution revolution;
  std::vector<std::uint8_t> labels;
  const auto classes = r.classes();
  for (std::size_t i = 0; i < r.returns.size(); ++i) {
    sensor::Point p;
    p.x_m = r.returns[i].hit_sensor_m.x();
    p.y_m = r.returns[i].hit_sensor_m.y();
    p.z_m = r.returns[i].hit_sensor_m.z();
    revolution.points.push_back(p);
    labels.push_back(mapper_label(classes[i]));
  }
  mapping::GroundPlane plane;
  plane.valid = true;
  plane.height_m = kSensorHeight_m;
  mapping::LocalMapConfig config;
  config.half_extent_m = 10.0;
  config.cells_x = config.cells_y = 100;
  const auto maps = mapping::build_local_maps(revolution, plane, labels, config);
  const cv::Mat evidence = local_evidence(grid, kPlaneFromWorld, r.returns, classes, config.tau);
  ASSERT_EQ(cv::countNonZero(occupancy_of(evidence) == mapping::kOccupied),
            cv::countNonZero(maps.binary));

  mapping::GlobalMap map;
  GlobalTruth truth(0.2, config.half_extent_m);
  for (const mapping::Transform2d& T_map_plane :
       {mapping::Transform2d{0.0, 0.0, 0.0}, mapping::Transform2d{1.07, -0.33, 0.52}}) {
    map.add(maps, T_map_plane, T_map_plane.to_isometry3d(), revolution, labels);
    truth.add(evidence, grid, projected(T_map_plane.to_isometry3d()));
  }
  const cv::Mat true_cells = truth.on(map);
  const cv::Mat mapped = map.obstacle_hits() > 0;
  EXPECT_GT(cv::countNonZero(mapped), 100);
  EXPECT_EQ(cv::countNonZero((true_cells == mapping::kOccupied) != mapped), 0);
}

}  // namespace
}  // namespace zenea::evaluation
