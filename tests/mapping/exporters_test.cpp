#include "mapping/exporters.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mapping/kitti_scan.hpp"
#include "sensor_model/point_cloud_io.hpp"
#include "sensor_model/trajectory.hpp"
#include "tests/mapping/synthetic_revolution.hpp"
#include "tests/test_support.hpp"

namespace zenea::mapping {
namespace {

/// The mapper on the first three KITTI scans, exported once per test process into the
/// scratch directory of the first test that asks (ctest runs each test as its own process,
/// in parallel, so a shared folder would be rewritten under a running test).
const std::filesystem::path& exported() {
  static const std::filesystem::path folder = [] {
    const auto dir = test::scratch_dir();
    MapperConfig config;
    config.plane.method = PlaneMethod::kRobust;
    config.keep_local_maps = true;
    Mapper mapper(config);
    const auto scans = list_kitti_scans(test::shared_data("kitti_hdl64e_scans"));
    for (std::size_t k = 0; k < 3; ++k) {
      auto scan = read_kitti_scan(scans[k]);
      scan.index = k;
      mapper.add(scan);
    }
    export_all(mapper, dir);
    return dir;
  }();
  return folder;
}

std::string first_line(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::getline(in, line);
  return line;
}

TEST(Exporters, PngImagesOfLocalAndGlobalMaps) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto& dir = exported();
  for (const char* name : {"local/000000_bi.png", "local/000002_int.png", "global_occupancy.png",
                           "global_intensity.png"}) {
    const cv::Mat image = cv::imread((dir / name).string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(image.empty()) << name;
    EXPECT_EQ(image.type(), CV_8U) << name;
  }
  const cv::Mat bi = cv::imread((dir / "local/000000_bi.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(bi.rows, LocalMapConfig{}.cells_x);
  EXPECT_GT(cv::countNonZero(bi == 0), 100);  // obstacles are black
  const cv::Mat trajectory = cv::imread((dir / "trajectory.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(trajectory.empty());
  EXPECT_EQ(trajectory.channels(), 3);
}

TEST(Exporters, MapServerPairParsesAndPutsTheSensorInsideTheMap) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto& dir = exported();
  EXPECT_EQ(first_line(dir / "map.pgm"), "P5");
  const std::string yaml = test::read_text(dir / "map.yaml");
  for (const char* key : {"image: map.pgm", "resolution:", "origin:", "occupied_thresh:",
                          "free_thresh:", "negate: 0"}) {
    EXPECT_NE(yaml.find(key), std::string::npos) << key << " in\n" << yaml;
  }
  const OccupancyRaster raster = read_map_server(dir / "map.yaml");
  EXPECT_NEAR(raster.resolution_m, 0.2, 1e-9);
  int row = 0, col = 0;
  // The first revolution's sensor stands at the map frame's origin on free ground, with
  // obstacles somewhere around it.
  ASSERT_TRUE(raster.cell_of({0.0, 0.0}, row, col));
  EXPECT_GT(cv::countNonZero(raster.cells == kOccupied), 100);
  EXPECT_GT(cv::countNonZero(raster.cells == kFree), 1000);
}

TEST(Exporters, ThreeDMapAsPlyAndPcd) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto& dir = exported();
  EXPECT_EQ(first_line(dir / "map.ply"), "ply");
  EXPECT_NE(test::read_text(dir / "map.ply").find("format binary_little_endian 1.0"),
            std::string::npos);
  // The map's frame, as docs/mapping.md names it; voxel centroids have no ring or stamp.
  const std::string text = test::read_text(dir / "map.ply");
  const std::string header = text.substr(0, text.find("end_header"));
  EXPECT_NE(
      header.find("comment zenea: world frame (the first revolution's sensor frame), metres\n"),
      std::string::npos);
  EXPECT_EQ(header.find("ring"), std::string::npos);
  EXPECT_EQ(header.find("stamp"), std::string::npos);
  EXPECT_NE(test::read_text(dir / "map.pcd").find("FIELDS x y z intensity\n"), std::string::npos);
  const auto ply = sensor::read_ply(dir / "map.ply");
  const auto pcd = sensor::read_pcd(dir / "map.pcd");
  EXPECT_GT(ply.size(), 50000u);
  EXPECT_EQ(ply.size(), pcd.size());
}

TEST(Exporters, TrajectoryInKittiAndTum) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto& dir = exported();
  const auto kitti = sensor::read_kitti_poses(dir / "trajectory_kitti.txt");
  const auto tum = sensor::read_tum_poses(dir / "trajectory_tum.txt");
  ASSERT_EQ(kitti.size(), 3u);
  ASSERT_EQ(tum.size(), 3u);
  EXPECT_TRUE(kitti.poses()[0].T_world_sensor.isApprox(Eigen::Isometry3d::Identity(), 1e-9));
  EXPECT_GT(tum.poses()[2].T_world_sensor.translation().x(), 1.0);  // driving forward
}

TEST(Exporters, JsonSummaryHasThePerRevolutionRecord) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto summary = nlohmann::json::parse(test::read_text(exported() / "summary.json"));
  ASSERT_EQ(summary["revolutions"].size(), 3u);
  const auto& second = summary["revolutions"][1];
  for (const char* key : {"theta_deg", "phi_deg", "h_m", "residual", "method", "valid"}) {
    EXPECT_TRUE(second["plane"].contains(key)) << key;
  }
  EXPECT_EQ(second["plane"]["method"], "robust");
  for (const char* key : {"corners_previous", "corners_current", "matches", "inliers", "ok"}) {
    EXPECT_TRUE(second["registration"].contains(key)) << key;
  }
  EXPECT_TRUE(second["registration"]["ok"].get<bool>());
  EXPECT_GT(second["registration"]["inliers"].get<int>(), 10);
  EXPECT_TRUE(second["times"].contains("registration_s"));
  EXPECT_EQ(second["failure"], "");
  EXPECT_EQ(second["health"], "ok");
  EXPECT_EQ(summary["totals"]["revolutions"], 3);
  EXPECT_TRUE(summary["stage_totals_s"].contains("ground plane"));
  // Written one revolution at a time, it is the bytes nlohmann's dump(2) of the whole gives.
  const std::string text = test::read_text(exported() / "summary.json");
  EXPECT_EQ(text, summary.dump(2) + "\n");
}

TEST(Exporters, RevolutionsNotPlacedByRegistrationAreMarkedFailed) {
  Mapper mapper(MapperConfig{});
  test::SyntheticSensor sensor;
  sensor.T_world_sensor.translation() = Eigen::Vector3d(0.0, 0.0, 1.73);
  mapper.add(test::make_revolution(test::plaza_scene(), sensor));
  sensor::Revolution empty;  // no points: no plane, so no registration
  empty.index = 1;
  mapper.add(empty);
  const auto dir = test::scratch_dir();
  write_summary_json(mapper, dir / "summary.json");
  const auto summary = nlohmann::json::parse(test::read_text(dir / "summary.json"));
  EXPECT_EQ(summary["revolutions"][0]["health"], "ok");
  EXPECT_EQ(summary["revolutions"][1]["health"], "failed");
}

}  // namespace
}  // namespace zenea::mapping
