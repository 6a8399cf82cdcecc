// `zenea eval`: it writes only into its output folder, its maps overlay the run's truth, and
// inputs that do not fit give clear errors naming the file and a non-zero exit.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <regex>

#include "mapping/occupancy_raster.hpp"
#include "sensor_model/run_directory.hpp"
#include "tests/test_support.hpp"

namespace zenea {
namespace {

TEST(EvalCommand, MissingGroundTruthFileIsNamed) {
  const auto dir = test::scratch_dir() / "run";
  {
    sensor::OutputDirectory run(dir, false);
    std::ofstream(run.staging() / "capture.pcap") << "";
    run.commit({{"scenario_file", "test"}});
  }
  const auto result = test::run_cli("eval '" + dir.string() + "'");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.output.find("ground_truth.bin: missing"), std::string::npos) << result.output;
}

TEST(EvalCommand, NotADirectoryIsRejected) {
  const auto result = test::run_cli("eval '" + (test::scratch_dir() / "nothing").string() + "'");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.output.find("nothing"), std::string::npos) << result.output;
}

TEST(EvalCommand, TruthFromAShorterRunDoesNotMatchTheCapture) {
  const auto dir = test::scratch_dir();
  const auto scenario = test::source_dir("scenarios/plaza_loop.yaml").string();
  ASSERT_EQ(test::run_cli("simulate '" + scenario + "' -o '" + (dir / "long").string() +
                          "' --revolutions 4")
                .exit_code,
            0);
  ASSERT_EQ(test::run_cli("simulate '" + scenario + "' -o '" + (dir / "short").string() +
                          "' --revolutions 2")
                .exit_code,
            0);
  std::filesystem::copy_file(dir / "short/ground_truth.bin", dir / "long/ground_truth.bin",
                             std::filesystem::copy_options::overwrite_existing);
  const auto result = test::run_cli("eval '" + (dir / "long").string() + "'");
  EXPECT_NE(result.exit_code, 0);
  // The manifest of the longer run lists its own truth: the copy is caught before it is read.
  EXPECT_NE(result.output.find("ground_truth.bin"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("manifest.json says"), std::string::npos) << result.output;
}

TEST(EvalCommand, MethodOptionPicksTheMethodsAndNamesAnUnknownOne) {
  const auto dir = test::scratch_dir();
  const auto scenario = test::source_dir("scenarios/plaza_loop.yaml").string();
  ASSERT_EQ(test::run_cli("simulate '" + scenario + "' -o '" + (dir / "run").string() +
                          "' --revolutions 3")
                .exit_code,
            0);
  const auto unknown = test::run_cli("eval '" + (dir / "run").string() + "' --method magic");
  EXPECT_NE(unknown.exit_code, 0);
  EXPECT_NE(unknown.output.find("unknown method 'magic' (known: paper, refined, robust, "
                                "paper-rotation, paper-rotation-window)"),
            std::string::npos)
      << unknown.output;
  const auto robust = test::run_cli("eval '" + (dir / "run").string() + "' -o '" +
                                    (dir / "out").string() + "' --method robust");
  ASSERT_EQ(robust.exit_code, 0) << robust.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "out/map-robust/summary.json"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out/map-paper"));
  std::ifstream summary(dir / "out/map-robust/summary.json");
  const auto json = nlohmann::json::parse(summary);
  EXPECT_EQ(json["revolutions"].at(0)["plane"]["method"], "robust");
}

/// Every file under `dir` with its size and modification time.
std::map<std::string, std::pair<std::uintmax_t, std::filesystem::file_time_type>> listing(
    const std::filesystem::path& dir) {
  std::map<std::string, std::pair<std::uintmax_t, std::filesystem::file_time_type>> files;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    files[entry.path().lexically_relative(dir).string()] = {
        entry.is_regular_file() ? entry.file_size() : 0, entry.last_write_time()};
  }
  return files;
}

TEST(EvalCommand, WritesOnlyIntoItsOutputFolderAndReadsARunItCannotWrite) {
  const auto dir = test::scratch_dir();
  const auto scenario = test::source_dir("scenarios/plaza_loop.yaml").string();
  ASSERT_EQ(test::run_cli("simulate '" + scenario + "' -o '" + (dir / "run").string() +
                          "' --revolutions 8")
                .exit_code,
            0);
  const auto before = listing(dir / "run");
  namespace fs = std::filesystem;
  const auto write = fs::perms::owner_write | fs::perms::group_write | fs::perms::others_write;
  fs::permissions(dir / "run", write, fs::perm_options::remove);
  const auto eval =
      test::run_cli("eval '" + (dir / "run").string() + "' -o '" + (dir / "out").string() + "'");
  fs::permissions(dir / "run", fs::perms::owner_write, fs::perm_options::add);
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  EXPECT_EQ(listing(dir / "run"), before);  // not a file added, changed or touched
  for (const char* file : {"report/report.md", "report/report.json", "report/trajectories.png",
                           "map-paper/summary.json", "map-refined/map.yaml",
                           "map-refined/T_world_map.yaml", "map-refined/trajectory_tum.txt"})
    EXPECT_TRUE(fs::exists(dir / "out" / file)) << file;
  const auto report = nlohmann::json::parse(test::read_text(dir / "out/report/report.json"));
  EXPECT_GT(report.at("times").at("total_s").get<double>(), 0.0);
  EXPECT_TRUE(report.at("ceiling").contains("global_grid_occupied"));
}

/// T_world_map_2d = [x, y, yaw_deg] of a T_world_map.yaml.
Eigen::Vector3d planar_frame(const std::filesystem::path& yaml) {
  const std::string text = test::read_text(yaml);
  std::smatch match;
  const std::regex line(R"(T_world_map_2d: \[([^,]+), ([^,]+), ([^\]]+)\])");
  EXPECT_TRUE(std::regex_search(text, match, line)) << text;
  return {std::stod(match[1]), std::stod(match[2]), std::stod(match[3])};
}

/// The share of the map's occupied cells that, placed in the world by (x, y, yaw), fall within
/// one cell of an occupied cell of the run's occupancy raster.
double overlay_share(const mapping::OccupancyRaster& map, const mapping::OccupancyRaster& world,
                     const Eigen::Vector3d& frame) {
  const double yaw = frame.z() * std::numbers::pi / 180.0;
  const Eigen::Rotation2Dd R(yaw);
  int occupied = 0, overlaid = 0;
  for (int r = 0; r < map.cells.rows; ++r) {
    for (int c = 0; c < map.cells.cols; ++c) {
      if (map.cells.at<std::uint8_t>(r, c) != mapping::kOccupied) continue;
      ++occupied;
      const Eigen::Vector2d p = R * map.cell_center_m(r, c) + frame.head<2>();
      int wr = 0, wc = 0;
      if (!world.cell_of(p, wr, wc)) continue;
      bool near = false;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          const int rr = wr + dr, cc = wc + dc;
          near = near || (rr >= 0 && cc >= 0 && rr < world.cells.rows && cc < world.cells.cols &&
                          world.cells.at<std::uint8_t>(rr, cc) == mapping::kOccupied);
        }
      overlaid += near;
    }
  }
  EXPECT_GT(occupied, 100);
  return occupied == 0 ? 0.0 : double(overlaid) / occupied;
}

TEST(EvalCommand, TheMapsFrameInTheWorldOverlaysTheRunsOccupancyRaster) {
  const auto dir = test::scratch_dir();
  const auto scenario = test::source_dir("scenarios/plaza_loop.yaml").string();
  ASSERT_EQ(test::run_cli("simulate '" + scenario + "' -o '" + (dir / "run").string() +
                          "' --revolutions 8")
                .exit_code,
            0);
  const auto eval = test::run_cli("eval '" + (dir / "run").string() + "'");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  const auto map = mapping::read_map_server(dir / "run/map-refined/map.yaml");
  const auto world = mapping::read_map_server(dir / "run/occupancy.yaml");
  const Eigen::Vector3d frame = planar_frame(dir / "run/map-refined/T_world_map.yaml");
  const double overlaid = overlay_share(map, world, frame);
  EXPECT_GT(overlaid, 0.6);
  // Without the transform the same map lands elsewhere (a negative control).
  EXPECT_LT(overlay_share(map, world, Eigen::Vector3d::Zero()), overlaid / 3);
}

// Finding 4: a run directory mixed with another run's files (one changed since its manifest was
// written) is refused, naming the file, before anything is mapped or written.
// The 3D map at the true poses lies on the scene the run was simulated in, not on the one its
// scenario file describes: `simulate --scene` put the plaza scenario's car in a street canyon
// (written as OBJ), and `--seed` would move the props of a generated scene.
TEST(EvalCommand, MeasuresTheSceneTheRunWasSimulatedIn) {
  const auto dir = test::scratch_dir();
  ASSERT_EQ(test::run_cli("scene generate street -o '" + (dir / "street.obj").string() +
                          "' --route '" + (dir / "street_route.yaml").string() + "'")
                .exit_code,
            0);
  const auto scenario = test::source_dir("scenarios/plaza_loop.yaml").string();
  ASSERT_EQ(test::run_cli("simulate '" + scenario + "' -o '" + (dir / "run").string() +
                          "' --revolutions 3 --seed 5 --scene '" + (dir / "street.obj").string() +
                          "' --route '" + (dir / "street_route.yaml").string() + "'")
                .exit_code,
            0);
  const auto result = test::run_cli("eval '" + (dir / "run").string() + "' -o '" +
                                    (dir / "out").string() + "' --method paper");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const auto report = nlohmann::json::parse(test::read_text(dir / "out/report/report.json"));
  // 1.6 cm here (the voxel map at the true poses); 2.6 m measured against the plaza.
  EXPECT_LT(report.at("ceiling").at("map_to_surface_m").at("p95").get<double>(), 0.05);
}

TEST(EvalCommand, RefusesARunWhoseFilesDifferFromItsManifest) {
  const auto dir = test::scratch_dir() / "run";
  {
    sensor::OutputDirectory run(dir, false);
    std::ofstream(run.staging() / "trajectory_sensor.txt") << "# stamp_s x y z\n0 0 0 0\n";
    std::ofstream(run.staging() / "capture.pcap") << "";
    run.commit({{"scenario_file", "test"}});
  }
  std::ofstream(dir / "trajectory_sensor.txt") << "# stamp_s x y z\n0 5 5 5\n";
  const auto result = test::run_cli("eval '" + dir.string() + "'");
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find((dir / "trajectory_sensor.txt").string()), std::string::npos)
      << result.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "report"));
  std::filesystem::remove(dir / "manifest.json");
  EXPECT_NE(test::run_cli("eval '" + dir.string() + "'").output.find("manifest.json: missing"),
            std::string::npos);
}
}  // namespace
}  // namespace zenea
