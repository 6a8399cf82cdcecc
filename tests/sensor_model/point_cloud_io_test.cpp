#include "sensor_model/point_cloud_io.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::sensor {
namespace {

using ::testing::HasSubstr;

std::vector<Point> sample_points() {
  std::vector<Point> points;
  for (int i = 0; i < 100; ++i) {
    Point p;
    const float f = static_cast<float>(i);
    p.x_m = 0.5f * f;
    p.y_m = -0.25f * f;
    p.z_m = 0.125f * f - 3.0f;
    p.intensity = static_cast<float>(i % 256);
    p.ring = static_cast<std::uint16_t>(i % 64);
    p.laser = static_cast<std::uint16_t>(63 - i % 64);
    p.stamp_s = 1325376000.0 + 1e-5 * i;
    points.push_back(p);
  }
  return points;
}

void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

TEST(PointCloudIo, PlyRoundTripKeepsEveryField) {
  const auto path = test::scratch_dir() / "cloud.ply";
  const auto points = sample_points();
  write_ply(points, path);
  const std::string text = test::read_text(path);
  EXPECT_THAT(text, HasSubstr("format binary_little_endian 1.0\n"));
  EXPECT_EQ(text.size(), text.find("end_header\n") + 11 + points.size() * (4 * 4 + 2 + 8));
  const auto back = read_ply(path);
  ASSERT_EQ(back.size(), points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    EXPECT_EQ(back[i].x_m, points[i].x_m);
    EXPECT_EQ(back[i].z_m, points[i].z_m);
    EXPECT_EQ(back[i].intensity, points[i].intensity);
    EXPECT_EQ(back[i].ring, points[i].ring);
    EXPECT_EQ(back[i].stamp_s, points[i].stamp_s);
  }
}

TEST(PointCloudIo, PcdRoundTripRestoresTheTimeOrigin) {
  const auto path = test::scratch_dir() / "cloud.pcd";
  const auto points = sample_points();
  write_point_cloud(points, path, CloudFormat::kPcd);
  const std::string text = test::read_text(path);
  EXPECT_THAT(text, HasSubstr("VERSION 0.7\nFIELDS x y z intensity ring time\nSIZE 4 4 4 4 2 4\n"
                              "TYPE F F F F U F\nCOUNT 1 1 1 1 1 1\nWIDTH 100\nHEIGHT 1\n"));
  EXPECT_THAT(text, HasSubstr("POINTS 100\nDATA binary\n"));
  const auto back = read_pcd(path);
  ASSERT_EQ(back.size(), points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    EXPECT_EQ(back[i].y_m, points[i].y_m);
    EXPECT_EQ(back[i].ring, points[i].ring);
    EXPECT_NEAR(back[i].stamp_s, points[i].stamp_s, 1e-7);  // float seconds from the origin
  }
}

TEST(PointCloudIo, RingIsSpeltUint16WhichOpen3dReads) {
  const auto path = test::scratch_dir() / "cloud.ply";
  write_ply(sample_points(), path);
  const std::string text = test::read_text(path);
  EXPECT_THAT(text, HasSubstr("comment zenea: ROS sensor frame, metres, stamp in seconds\n"));
  EXPECT_THAT(text, HasSubstr("property uint16 ring\nproperty double stamp\nend_header\n"));
}

TEST(PointCloudIo, ACloudWithoutRingAndStampHasOnlyItsFourFields) {
  const auto dir = test::scratch_dir();
  const auto points = sample_points();
  const CloudContent content{.frame = "world frame", .ring_and_stamp = false};
  write_ply(points, dir / "map.ply", content);
  write_pcd(points, dir / "map.pcd", 0.0, content);
  const std::string ply = test::read_text(dir / "map.ply");
  EXPECT_THAT(ply, HasSubstr("comment zenea: world frame, metres\nelement vertex 100\n"
                             "property float x\nproperty float y\nproperty float z\n"
                             "property float intensity\nend_header\n"));
  EXPECT_EQ(ply.size(), ply.find("end_header\n") + 11 + points.size() * 4 * 4);
  const std::string pcd = test::read_text(dir / "map.pcd");
  EXPECT_THAT(pcd, HasSubstr("# zenea: world frame, metres\nVERSION 0.7\nFIELDS x y z intensity\n"
                             "SIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 100\n"));
  EXPECT_EQ(pcd.size(), pcd.find("DATA binary\n") + 12 + points.size() * 4 * 4);
  for (const auto& back : {read_ply(dir / "map.ply"), read_pcd(dir / "map.pcd")}) {
    ASSERT_EQ(back.size(), points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
      EXPECT_EQ(back[i].x_m, points[i].x_m);
      EXPECT_EQ(back[i].intensity, points[i].intensity);
      EXPECT_EQ(back[i].ring, kUnknownLaser);  // none in the file
    }
  }
}

TEST(PointCloudIo, KittiAndCsv) {
  const auto dir = test::scratch_dir();
  const auto points = sample_points();
  write_point_cloud(points, dir / "cloud.bin", CloudFormat::kKitti);
  EXPECT_EQ(std::filesystem::file_size(dir / "cloud.bin"), points.size() * 16);
  const auto back = read_point_cloud(dir / "cloud.bin");
  ASSERT_EQ(back.size(), points.size());
  EXPECT_NEAR(back[99].intensity, points[99].intensity, 1e-4);
  write_csv(points, dir / "cloud.csv");
  const std::string csv = test::read_text(dir / "cloud.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "x_m,y_m,z_m,intensity,ring,laser,return_index,stamp_s");
  EXPECT_THAT(csv, HasSubstr("\n0.5,-0.25,-2.875,1,1,62,0,1325376000.00001"));
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 101);
}

TEST(PointCloudIo, ReadsCloudComparePly) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("registration_pair");
  // small_gicp's scans: binary little-endian, float x y z scalar_intensity, 69792 vertices.
  const auto points = read_ply(test::shared_data("registration_pair/small_gicp_source.ply"));
  ASSERT_EQ(points.size(), 69792u);
  double max_range = 0;
  for (const auto& p : points) max_range = std::max<double>(max_range, std::hypot(p.x_m, p.y_m));
  EXPECT_GT(max_range, 5.0);
  EXPECT_LT(max_range, 200.0);
}

TEST(PointCloudIo, ReadsAsciiVariantsAndSkipsOtherElements) {
  const auto dir = test::scratch_dir();
  write_text(dir / "a.ply",
             "ply\nformat ascii 1.0\nelement camera 1\nproperty float fov\nelement vertex 2\n"
             "property double x\nproperty double y\nproperty double z\nproperty uchar red\n"
             "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
             "60\n1 2 3 255\n4 5 6 0\n3 0 1 1\n");
  const auto ply = read_ply(dir / "a.ply");
  ASSERT_EQ(ply.size(), 2u);
  EXPECT_EQ(ply[1].x_m, 4.0f);
  EXPECT_EQ(ply[1].laser, kUnknownLaser);
  write_text(
      dir / "a.pcd",
      "VERSION .7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
      "WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2 3 4\n5 6 7 8\n");
  const auto pcd = read_pcd(dir / "a.pcd");
  ASSERT_EQ(pcd.size(), 2u);
  EXPECT_EQ(pcd[1].intensity, 8.0f);
}

TEST(PointCloudIo, BadFilesNameTheProblem) {
  const auto dir = test::scratch_dir();
  auto error_of = [](auto read, const std::filesystem::path& path) -> std::string {
    try {
      read(path);
    } catch (const InputError& e) {
      return e.what();
    }
    return "no error";
  };
  write_text(dir / "trunc.ply",
             "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\n"
             "property float y\nproperty float z\nend_header\n" +
                 std::string(20, '\0'));
  EXPECT_THAT(error_of(read_ply, dir / "trunc.ply"),
              HasSubstr("trunc.ply: truncated: 10 points of 12 bytes"));
  write_text(dir / "noz.ply",
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float "
             "y\nend_header\n1 2\n");
  EXPECT_THAT(error_of(read_ply, dir / "noz.ply"), HasSubstr("noz.ply: no x, y and z fields"));
  write_text(dir / "bad.ply",
             "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float "
             "y\nproperty float z\nend_header\n1 2 3\n4 five 6\n");
  EXPECT_THAT(error_of(read_ply, dir / "bad.ply"),
              HasSubstr("bad.ply: point 1 of 2: missing or non-numeric"));
  write_text(dir / "c.pcd",
             "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary_compressed\n");
  EXPECT_THAT(error_of(read_pcd, dir / "c.pcd"), HasSubstr("binary_compressed is not supported"));
  // Found by pcd_fuzz: a ring number no uint16 holds was converted anyway (undefined).
  write_text(dir / "ring.pcd",
             "FIELDS x y z ring\nSIZE 4 4 4 4\nTYPE F F F F\nPOINTS 2\nDATA ascii\n"
             "1 2 3 4\n1 2 3 925353000\n");
  EXPECT_THAT(
      error_of(read_pcd, dir / "ring.pcd"),
      HasSubstr(
          "ring.pcd: point 1: ring or laser 925353000.000000 is not a number from 0 to 65535"));
  write_text(dir / "s.pcd", "FIELDS x y z\nSIZE 4 four 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n");
  EXPECT_THAT(error_of(read_pcd, dir / "s.pcd"),
              HasSubstr("s.pcd: header line 2: 'four' is not a count"));
  // Header counts are checked against the file before anything is allocated for them: a
  // 1 KB file claiming 10^12 points is refused at once, naming the file (not std::bad_alloc).
  write_text(dir / "huge.pcd",
             "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1000000000000\n"
             "DATA binary\n" +
                 std::string(1000, '\0'));
  EXPECT_THAT(error_of(read_pcd, dir / "huge.pcd"),
              HasSubstr("huge.pcd: truncated: 1000000000000 points of 12 bytes"));
  write_text(dir / "huge_ascii.pcd",
             "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 200000000\nDATA ascii\n1 2 3\n");
  EXPECT_THAT(error_of(read_pcd, dir / "huge_ascii.pcd"),
              HasSubstr("huge_ascii.pcd: truncated: 200000000 points of at least 5 characters"));
  write_text(dir / "huge.ply",
             "ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\n"
             "property float y\nproperty float z\nend_header\n1 2 3\n");
  EXPECT_THAT(error_of(read_ply, dir / "huge.ply"), HasSubstr("huge.ply: truncated"));
  write_text(dir / "skip.ply",
             "ply\nformat ascii 1.0\nelement face 1000000000\nproperty float a\nelement vertex 1\n"
             "property float x\nproperty float y\nproperty float z\nend_header\n1\n");
  EXPECT_THAT(error_of(read_ply, dir / "skip.ply"),
              HasSubstr("skip.ply: truncated: the elements before the vertices"));
  write_text(dir / "count.pcd",
             "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 100000000000\n"
             "POINTS 1\nDATA binary\n");
  EXPECT_THAT(error_of(read_pcd, dir / "count.pcd"), HasSubstr("count.pcd: field 'z' has COUNT"));
  write_text(dir / "k.bin", std::string(17, '\0'));
  EXPECT_THAT(error_of(read_kitti_bin, dir / "k.bin"), HasSubstr("not a multiple of 16 bytes"));
  EXPECT_THROW(parse_cloud_format("las"), ConfigError);
}

}  // namespace
}  // namespace zenea::sensor
