#include <gtest/gtest.h>

#include <Eigen/Core>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sensor_model/run_directory.hpp"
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

TEST(MapCommand, TheOptionsOfThePapersVariantsReachTheMapperAndItsSummary) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto scans = test::shared_data("kitti_hdl64e_scans").string();
  const auto paper = test::scratch_dir() / "paper";
  ASSERT_EQ(test::run_cli("map '" + scans + "' -o '" + paper.string() + "'").exit_code, 0);
  const auto paper_summary = nlohmann::json::parse(test::read_text(paper / "summary.json"));
  EXPECT_FALSE(paper_summary.at("config").contains("variant"));  // the paper's summary as it was

  const auto variant = test::scratch_dir() / "variant";
  const auto result = test::run_cli("map '" + scans + "' -o '" + variant.string() +
                                    "' --rotation-search 30 --rotation-step 10 --cell-size 0.25 "
                                    "--inlier-tolerance 0.5 --intensity-points obstacles "
                                    "--reference-revolutions 3");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const auto config = nlohmann::json::parse(test::read_text(variant / "summary.json")).at("config");
  EXPECT_DOUBLE_EQ(config.at("cell_size_m").get<double>(), 0.25);
  EXPECT_DOUBLE_EQ(config.at("variant").at("rotation_search_deg").get<double>(), 30.0);
  EXPECT_DOUBLE_EQ(config.at("variant").at("rotation_step_deg").get<double>(), 10.0);
  EXPECT_DOUBLE_EQ(config.at("variant").at("inlier_tolerance_m").get<double>(), 0.5);
  EXPECT_EQ(config.at("variant").at("intensity_points"), "obstacles");
  EXPECT_EQ(config.at("variant").at("reference_revolutions").get<int>(), 3);

  const auto refused =
      test::run_cli("map '" + scans + "' -o '" + (test::scratch_dir() / "refused").string() +
                    "' --rotation-search 120");
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(refused.output.find("--rotation-search"), std::string::npos) << refused.output;
  const auto no_reference =
      test::run_cli("map '" + scans + "' -o '" + (test::scratch_dir() / "refused").string() +
                    "' --reference-revolutions 0");
  EXPECT_NE(no_reference.exit_code, 0);
  EXPECT_NE(no_reference.output.find("--reference-revolutions"), std::string::npos)
      << no_reference.output;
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

// The VeloView VLP-16 test capture ("90deg", the head on its side) shows no ground plane: no
// revolution can be placed in the map, and a run that maps nothing is an error, not a success
// with 50 identity poses.
TEST(MapCommand, ACaptureOfWhichNothingMapsIsAnError) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  const auto dir = test::scratch_dir() / "out";
  const auto result = test::run_cli(
      "map '" +
      test::shared_data("pcap_hdl32e_vlp16/veloview_vlp-16-test-90deg-1-50-frames_VLP-16.pcap")
          .string() +
      "' -o '" + dir.string() + "' --plane robust");
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find("nothing mapped: none of its 50 revolutions"), std::string::npos)
      << result.output;
  EXPECT_NE(result.output.find("no ground plane"), std::string::npos) << result.output;
  EXPECT_FALSE(fs::exists(dir)) << "no output passed off as a map";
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

const std::string kHdl32e =
    test::shared_data("pcap_hdl32e_vlp16/veloview_monterey-first-100-packets_HDL-32E.pcap")
        .string();

std::vector<std::string> staging_left_beside(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir.parent_path()))
    if (entry.path().filename().string().find(".staging-") != std::string::npos)
      names.push_back(entry.path().filename().string());
  return names;
}

// Finding 4 for `zenea map`: its output folder is one transaction. An older map folder is
// refused unless --force, which replaces it as a whole (no PNG, no summary of the older run
// survives); the new folder's manifest lists every file.
TEST(MapCommand, AnOlderMapFolderIsReplacedOnlyAsAWholeWithForce) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  const auto dir = test::scratch_dir() / "map";
  const std::string map = "map '" + kHdl32e + "' -o '" + dir.string() + "' --max-revolutions 3";
  ASSERT_EQ(test::run_cli(map).exit_code, 0);
  std::ofstream(dir / "stale_from_an_older_method.png") << "old";
  const auto refused = test::run_cli(map);
  EXPECT_EQ(refused.exit_code, 1) << refused.output;
  EXPECT_NE(refused.output.find("holds the files of an earlier run; pass --force"),
            std::string::npos)
      << refused.output;
  EXPECT_TRUE(fs::exists(dir / "stale_from_an_older_method.png"));
  const auto replaced = test::run_cli(map + " --force");
  ASSERT_EQ(replaced.exit_code, 0) << replaced.output;
  EXPECT_FALSE(fs::exists(dir / "stale_from_an_older_method.png"));
  const auto manifest = sensor::verify_manifest(dir);
  EXPECT_NE(manifest["files"].dump().find("summary.json"), std::string::npos);
  EXPECT_TRUE(staging_left_beside(dir).empty());
}

// Finding 4: `zenea map` interrupted into an old map folder leaves it as it was, and no
// temporary beside it.
TEST(MapCommand, SigintLeavesTheOlderMapFolderAsItWas) {
  const auto scans = test::shared_data("kitti_hdl64e_scans");
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto dir = test::scratch_dir() / "map";
  ASSERT_EQ(
      test::run_cli("map '" + scans.string() + "' -o '" + dir.string() + "' --max-revolutions 2")
          .exit_code,
      0);
  const std::string before = test::read_text(dir / "summary.json");
  test::CliProcess run({"map", scans.string(), "-o", dir.string(), "--force", "--plane", "robust",
                        "--refine", "icp"});
  ASSERT_TRUE(test::eventually([&] { return !staging_left_beside(dir).empty(); })) << run.output();
  run.send(SIGINT);
  EXPECT_EQ(run.wait(), 130) << run.output();
  EXPECT_EQ(test::read_text(dir / "summary.json"), before);
  sensor::verify_manifest(dir);
  EXPECT_TRUE(staging_left_beside(dir).empty());
}

// Finding 12: an output folder inside the scan folder would be read back as two more scans.
TEST(MapCommand, RefusesAnOutputFolderInsideItsScanFolder) {
  const auto scans = test::shared_data("kitti_hdl64e_scans");
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto folder = test::scratch_dir() / "scans";
  fs::create_directories(folder);
  for (const auto& entry : fs::directory_iterator(scans))
    if (entry.path().extension() == ".bin") {
      fs::copy_file(entry.path(), folder / entry.path().filename());
      break;
    }
  const auto result =
      test::run_cli("map '" + folder.string() + "' -o '" + (folder / "map").string() + "'");
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find("lies inside the scan folder"), std::string::npos) << result.output;
  EXPECT_FALSE(fs::exists(folder / "map"));
}

// Finding 4: a capture of a run directory whose bytes no longer match its manifest is refused,
// naming the file.
TEST(MapCommand, RefusesACaptureThatDiffersFromItsManifest) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  const auto run = test::scratch_dir() / "run";
  {
    sensor::OutputDirectory out(run, false);
    fs::copy_file(kHdl32e, out.staging() / "capture.pcap");
    out.commit({{"scenario_file", "test"}});
  }
  std::ofstream(run / "capture.pcap", std::ios::app) << "appended by another run";
  const auto result = test::run_cli("map '" + (run / "capture.pcap").string() + "' -o '" +
                                    (run.parent_path() / "map").string() + "'");
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find((run / "capture.pcap").string()), std::string::npos)
      << result.output;
  EXPECT_NE(result.output.find("manifest.json says"), std::string::npos) << result.output;
}

// Finding 8: a capture cut inside its last record (a recorder killed) is read up to the cut,
// with a warning naming the offset; --strict refuses it.
TEST(MapCommand, ACutCaptureIsMappedUpToTheCutAndStrictRefusesIt) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  const auto dir = test::scratch_dir();
  fs::copy_file(kHdl32e, dir / "cut.pcap");
  fs::resize_file(dir / "cut.pcap", fs::file_size(dir / "cut.pcap") - 700);
  const auto read = test::run_cli("map '" + (dir / "cut.pcap").string() + "' -o '" +
                                  (dir / "map").string() + "'");
  EXPECT_EQ(read.exit_code, 0) << read.output;
  EXPECT_NE(read.output.find("cut.pcap: cut inside the record at byte offset"), std::string::npos)
      << read.output;
  const auto strict = test::run_cli("map '" + (dir / "cut.pcap").string() + "' -o '" +
                                    (dir / "strict").string() + "' --strict");
  EXPECT_EQ(strict.exit_code, 1) << strict.output;
  EXPECT_NE(strict.output.find("cut.pcap: corrupt or truncated record"), std::string::npos)
      << strict.output;
  EXPECT_FALSE(fs::exists(dir / "strict"));
}

// Adds `delta_us` to the sensor stamp (payload bytes 1200-1203) of every 1206-byte data packet
// from the middle of `pcap` on, leaving the pcap record times alone: the sensor clock jumps, the
// recorder's does not.
void jump_sensor_clock_half_way(const fs::path& pcap, std::int64_t delta_us) {
  std::string bytes = test::read_text(pcap);
  constexpr std::size_t kGlobalHeader = 24, kRecordHeader = 16, kFrame = 42 + 1206;
  std::vector<std::size_t> data_packets;  // offsets of the payloads
  for (std::size_t at = kGlobalHeader; at + kRecordHeader <= bytes.size();) {
    std::uint32_t captured = 0;
    std::memcpy(&captured, bytes.data() + at + 8, 4);
    if (captured == kFrame) data_packets.push_back(at + kRecordHeader + 42);
    at += kRecordHeader + captured;
  }
  constexpr std::int64_t kHourUs = 3'600'000'000LL;
  for (std::size_t k = data_packets.size() / 2; k < data_packets.size(); ++k) {
    std::uint32_t stamp = 0;
    std::memcpy(&stamp, bytes.data() + data_packets[k] + 1200, 4);
    stamp = static_cast<std::uint32_t>(((stamp + delta_us) % kHourUs + kHourUs) % kHourUs);
    std::memcpy(bytes.data() + data_packets[k] + 1200, &stamp, 4);
  }
  std::ofstream(pcap, std::ios::binary | std::ios::trunc) << bytes;
}

/// The x y z of the last pose of a TUM trajectory file.
Eigen::Vector3d last_position(const fs::path& tum) {
  std::istringstream lines(test::read_text(tum));
  std::string line, last;
  while (std::getline(lines, line))
    if (!line.empty() && line[0] != '#') last = line;
  std::istringstream fields(last);
  double stamp_s = 0;
  Eigen::Vector3d p;
  fields >> stamp_s >> p.x() >> p.y() >> p.z();
  return p;
}

// Finding 3: the sensor clock jumps 600 s half-way through a simulated drive. The revolution
// after the jump starts a new segment and is placed by registration, so the trajectory ends
// where the same capture without the jump ends (before: a pose extrapolated over 600 s at the
// car's speed, and the rest chained from it).
TEST(MapCommand, ASensorClockJumpDoesNotThrowTheTrajectoryOff) {
  const auto dir = test::scratch_dir();
  const auto scenario = test::source_dir("scenarios/plaza_loop.yaml").string();
  ASSERT_EQ(test::run_cli("simulate '" + scenario + "' -o '" + (dir / "run").string() +
                          "' --revolutions 14")
                .exit_code,
            0);
  fs::copy_file(dir / "run/capture.pcap", dir / "jump.pcap");
  jump_sensor_clock_half_way(dir / "jump.pcap", 600'000'000LL);
  const std::string calibration = " --calib '" + (dir / "run/calibration.yaml").string() + "'";
  const auto clean = test::run_cli("map '" + (dir / "run/capture.pcap").string() + "' -o '" +
                                   (dir / "clean").string() + "'" + calibration);
  ASSERT_EQ(clean.exit_code, 0) << clean.output;
  const auto jumped = test::run_cli("map '" + (dir / "jump.pcap").string() + "' -o '" +
                                    (dir / "jumped").string() + "'" + calibration);
  ASSERT_EQ(jumped.exit_code, 0) << jumped.output;
  EXPECT_NE(jumped.output.find("jump.pcap: 1 sensor-clock jumps or resets"), std::string::npos)
      << jumped.output;
  const Eigen::Vector3d end_clean = last_position(dir / "clean/trajectory_tum.txt");
  const Eigen::Vector3d end_jumped = last_position(dir / "jumped/trajectory_tum.txt");
  // The car pulls away from rest (0.17 m in these 1.25 s, 0.2 m/s at the jump: 120 m
  // extrapolated over it); the two trajectories end within 2 cm of each other.
  EXPECT_GT(end_clean.head<2>().norm(), 0.1);
  EXPECT_LT((end_jumped - end_clean).norm(), 0.05)
      << "clean ends at " << end_clean.transpose() << ", jumped at " << end_jumped.transpose();
}

}  // namespace
}  // namespace zenea
