#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/test_support.hpp"

namespace zenea {
namespace {

namespace fs = std::filesystem;

void expect_outputs(const fs::path& dir) {
  for (const char* name :
       {"map.pgm", "map.yaml", "map.ply", "map.pcd", "trajectory_kitti.txt", "trajectory_tum.txt",
        "summary.json", "global_occupancy.png", "global_intensity.png", "trajectory.png"}) {
    EXPECT_TRUE(fs::is_regular_file(dir / name)) << name;
    EXPECT_GT(fs::file_size(dir / name), 0u) << name;
  }
}

TEST(MapCommand, MapsTheKittiFolder) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto dir = test::scratch_dir();
  const auto result = test::run_cli("map '" + test::shared_data("kitti_hdl64e_scans").string() +
                                    "' -o '" + dir.string() + "' --plane robust --local-maps");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find("revolutions: 6 (0 flagged)"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("chained motion"), std::string::npos);
  EXPECT_NE(result.output.find("registration"), std::string::npos);  // the timing table
  expect_outputs(dir);
  EXPECT_TRUE(fs::is_regular_file(dir / "local" / "000005_int.png"));
}

TEST(MapCommand, MapsTheRealHdl32eCapture) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  const auto dir = test::scratch_dir();
  const auto result = test::run_cli(
      "map '" +
      test::shared_data("pcap_hdl32e_vlp16/veloview_monterey-first-100-packets_HDL-32E.pcap")
          .string() +
      "' -o '" + dir.string() + "' --plane robust --refine icp");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find("revolutions: 17"), std::string::npos) << result.output;
  expect_outputs(dir);
}

// The VeloView VLP-16 test capture ("90deg") shows no dominant ground plane: the mapper runs
// to the end, flags every revolution with the reason and writes the trajectory and summary.
TEST(MapCommand, RunsThroughTheRealVlp16CaptureAndFlagsItsRevolutions) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  const auto dir = test::scratch_dir();
  const auto result = test::run_cli(
      "map '" +
      test::shared_data("pcap_hdl32e_vlp16/veloview_vlp-16-test-90deg-1-50-frames_VLP-16.pcap")
          .string() +
      "' -o '" + dir.string() + "' --plane robust");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find("revolutions: 50"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("no ground plane"), std::string::npos) << result.output;
  for (const char* name : {"summary.json", "trajectory_kitti.txt", "trajectory_tum.txt"}) {
    EXPECT_TRUE(fs::is_regular_file(dir / name)) << name;
  }
}

TEST(MapCommand, ClearErrorsForMissingOrEmptyInput) {
  const auto dir = test::scratch_dir();
  auto result = test::run_cli("map '" + (dir / "missing.pcap").string() + "' -o '" +
                              (dir / "out").string() + "'");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.output.find("missing.pcap"), std::string::npos) << result.output;

  fs::create_directories(dir / "empty_folder");
  result = test::run_cli("map '" + (dir / "empty_folder").string() + "' -o '" +
                         (dir / "out").string() + "'");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.output.find("no scans"), std::string::npos) << result.output;

  // A pcap with a valid global header and no packets.
  const unsigned char header[24] = {0xd4, 0xc3, 0xb2, 0xa1, 2,    0,    4, 0, 0, 0, 0, 0,
                                    0,    0,    0,    0,    0xff, 0xff, 0, 0, 1, 0, 0, 0};
  {
    std::ofstream out(dir / "empty.pcap", std::ios::binary);
    out.write(reinterpret_cast<const char*>(header), sizeof header);
  }
  result = test::run_cli("map '" + (dir / "empty.pcap").string() + "' -o '" +
                         (dir / "out").string() + "'");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.output.find("empty.pcap"), std::string::npos) << result.output;
  EXPECT_FALSE(fs::exists(dir / "out" / "summary.json"));

  result = test::run_cli("map --help");
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_NE(result.output.find("--refine"), std::string::npos);
}

}  // namespace
}  // namespace zenea
