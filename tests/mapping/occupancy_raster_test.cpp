#include "mapping/occupancy_raster.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::mapping {
namespace {

OccupancyRaster free_raster(int rows, int cols, double resolution_m, Eigen::Vector2d origin_m) {
  OccupancyRaster raster;
  raster.cells = cv::Mat(rows, cols, CV_8U, cv::Scalar(kFree));
  raster.resolution_m = resolution_m;
  raster.origin_m = origin_m;
  return raster;
}

TEST(OccupancyRaster, FollowsTheMapServerConvention) {
  const auto raster = free_raster(10, 20, 0.5, {-2.0, 3.0});
  // Row 9 (the bottom row of the image) holds the lowest y; origin is its lower-left corner.
  EXPECT_TRUE(raster.cell_center_m(9, 0).isApprox(Eigen::Vector2d(-1.75, 3.25)));
  EXPECT_TRUE(raster.cell_center_m(0, 19).isApprox(Eigen::Vector2d(7.75, 7.75)));
  int row = 0;
  int col = 0;
  ASSERT_TRUE(raster.cell_of({7.9, 7.9}, row, col));
  EXPECT_EQ(row, 0);
  EXPECT_EQ(col, 19);
  EXPECT_FALSE(raster.cell_of({-2.1, 3.1}, row, col));
}

TEST(OccupancyRaster, MapServerFilesRoundTrip) {
  auto raster = free_raster(4, 5, 0.25, {1.0, -1.0});
  raster.cells.at<std::uint8_t>(0, 1) = kOccupied;
  raster.cells.at<std::uint8_t>(3, 4) = kUnknown;
  const auto yaml = test::scratch_dir() / "map.yaml";
  write_map_server(raster, yaml);
  const auto back = read_map_server(yaml);
  EXPECT_EQ(cv::countNonZero(back.cells != raster.cells), 0);
  EXPECT_DOUBLE_EQ(back.resolution_m, 0.25);
  EXPECT_TRUE(back.origin_m.isApprox(raster.origin_m));
}

TEST(OccupancyRaster, MissingKeyIsNamed) {
  const auto yaml = test::scratch_dir() / "broken.yaml";
  std::ofstream(yaml) << "image: map.pgm\nresolution: 0.1\n";
  try {
    read_map_server(yaml);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing key 'origin'"), std::string::npos) << e.what();
  }
}

// A map image whose header claims far more pixels than its file holds is refused before the
// image is allocated.
TEST(OccupancyRaster, ImageHeaderIsCheckedAgainstTheFileSize) {
  const auto dir = test::scratch_dir();
  std::ofstream(dir / "map.yaml") << "image: map.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n"
                                     "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  std::ofstream(dir / "map.pgm", std::ios::binary) << "P5\n# comment\n30000 30000\n255\n"
                                                   << std::string(100, '\xfe');
  try {
    read_map_server(dir / "map.yaml");
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("map.pgm: its header says 30000 x 30000 pixels"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace zenea::mapping
