// End to end: `zenea simulate` on short versions of the shipped scenarios, asserting the files
// it writes, the paper's plane geometry measured in the simulated scene, and determinism.

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "mapping/occupancy_raster.hpp"
#include "sensor_model/pcap_io.hpp"
#include "tests/test_support.hpp"

namespace zenea {
namespace {

std::string scenario(const std::string& name) {
  return "'" + test::source_dir("scenarios/" + name).string() + "'";
}

nlohmann::json manifest_of(const std::filesystem::path& dir) {
  return nlohmann::json::parse(test::read_text(dir / "manifest.json"));
}

std::uint64_t packets_in(const std::filesystem::path& pcap) {
  sensor::PcapReader reader(pcap);
  sensor::CapturedPacket packet;
  std::uint64_t n = 0;
  while (reader.next(packet)) ++n;
  return n;
}

/// acquisitions.csv rows as columns by name.
std::vector<std::map<std::string, double>> acquisitions_of(const std::filesystem::path& dir) {
  std::ifstream in(dir / "acquisitions.csv");
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream header(line);
  for (std::string name; std::getline(header, name, ',');) names.push_back(name);
  std::vector<std::map<std::string, double>> rows;
  while (std::getline(in, line)) {
    std::stringstream fields(line);
    std::map<std::string, double> row;
    std::string value;
    for (std::size_t i = 0; i < names.size() && std::getline(fields, value, ','); ++i)
      row[names[i]] = value.empty() ? std::nan("") : std::stod(value);
    rows.push_back(row);
  }
  return rows;
}

void expect_common_outputs(const std::filesystem::path& dir) {
  for (const char* file :
       {"capture.pcap", "ground_truth.bin", "trajectory_vehicle.txt", "trajectory_sensor.txt",
        "ground_under_vehicle.txt", "vehicle_state.csv", "acquisitions.csv", "occupancy.yaml",
        "occupancy.pgm", "top_view.png", "manifest.json"})
    EXPECT_TRUE(std::filesystem::exists(dir / file)) << file;
  const auto manifest = manifest_of(dir);
  EXPECT_EQ(manifest["drive"]["steps_off_surface"].get<int>(), 0);
  EXPECT_GT(manifest["lidar"]["packets"].get<int>(), 0);
  // The occupancy raster reads back through the mapper's map_server reader.
  const auto raster = mapping::read_map_server(dir / "occupancy.yaml");
  EXPECT_GT(cv::countNonZero(raster.cells == mapping::kOccupied), 100);
  // The top view is a PNG.
  EXPECT_EQ(test::read_text(dir / "top_view.png").substr(1, 3), "PNG");
}

TEST(Simulate, PaperScenarioReproducesThePlaneInTheSimulatedGeometry) {
  const auto dir = test::scratch_dir();
  const auto r = test::run_cli("simulate " + scenario("paper_zenea.yaml") + " -o '" + dir.string() +
                               "' --acquisitions 3");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("real-time factor"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("rays/s"), std::string::npos) << r.output;
  expect_common_outputs(dir);
  const auto rows = acquisitions_of(dir);
  ASSERT_EQ(rows.size(), 3u);
  for (const auto& row : rows) {
    // Measured by a ray from the sensor down to the scene's ground, after braking and settling.
    EXPECT_NEAR(row.at("plane_height_m"), 1.745, 0.005);
    EXPECT_NEAR(row.at("plane_normal_angle_deg"), 18.82, 0.05);
    EXPECT_NEAR(row.at("plane_normal_azimuth_deg"), 130.7, 0.5);
    EXPECT_NEAR(row.at("end_s") - row.at("start_s"), 0.2, 0.01);
  }
  // Consecutive acquisitions one station apart along the route.
  const double gap =
      std::hypot(rows[1].at("x_m") - rows[0].at("x_m"), rows[1].at("y_m") - rows[0].at("y_m"));
  EXPECT_NEAR(gap, 2.68, 0.3);
  // The capture holds only the acquisitions: 3 x 0.2 s of packets (HDL-64E: 3472 packets/s).
  const auto packets = packets_in(dir / "capture.pcap");
  EXPECT_NEAR(static_cast<double>(packets), 3 * 0.2 * 3472, 30);
  EXPECT_GT(manifest_of(dir)["drive"]["max_abs_pitch_deg"].get<double>(), 0.1);
  // Beside the capture, the calibration it was simulated with (here the built-in one): a
  // capture of stops holds no complete status-byte cycle, so mapping it needs this file.
  const auto compare =
      test::run_cli("calib compare '" + (dir / "calibration.yaml").string() + "' '" +
                    test::source_dir("sensor_model/data/hdl64e_s2.1-sztaki.xml").string() + "'");
  EXPECT_EQ(compare.exit_code, 0) << compare.output;
}

TEST(Simulate, ContinuousLoopIsDeterministicAtAnyThreadCount) {
  const auto a = test::scratch_dir() / "a", b = a.parent_path() / "b";
  for (const auto& [dir, threads] : {std::pair{a, 1}, std::pair{b, 2}}) {
    const auto r =
        test::run_cli("simulate " + scenario("plaza_loop.yaml") + " -o '" + dir.string() +
                      "' --duration 1.5 --threads " + std::to_string(threads));
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  expect_common_outputs(a);
  for (const char* file : {"capture.pcap", "ground_truth.bin", "trajectory_sensor.txt",
                           "occupancy.pgm", "top_view.png"})
    EXPECT_EQ(test::read_text(a / file), test::read_text(b / file)) << file;
  EXPECT_NEAR(manifest_of(a)["drive"]["simulated_s"].get<double>(), 1.5, 0.01);
}

TEST(Simulate, StreetCanyonRuns) {
  const auto dir = test::scratch_dir();
  const auto r = test::run_cli("simulate " + scenario("street_canyon.yaml") + " -o '" +
                               dir.string() + "' --duration 1.5");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  expect_common_outputs(dir);
}

// ground_under_vehicle.txt on a 20 % slope rising along y, against the plane computed by hand:
// z = 0.2 y + 1 is n . p = d with n = (0, -0.2, 1) / sqrt(1.04), d = 1 / sqrt(1.04).
TEST(Simulate, GroundUnderTheVehicleFollowsTheSlope) {
  const auto dir = test::scratch_dir();
  std::ofstream(dir / "slope.obj") << "o ground.road.drivable\n"
                                      "v -50 -50 -9\nv 50 -50 -9\nv 50 50 11\nv -50 50 11\n"
                                      "f 1 2 3\nf 1 3 4\n";
  std::ofstream(dir / "slope.yaml")
      << "scene: {file: slope.obj}\n"
         "route: {waypoints: [[0, -30], [0, 30]], closed: false, speed_mps: 4}\n"
         "outputs: {pcap: false, occupancy: false, top_view: false}\n";
  const auto out = dir / "out";
  const auto r = test::run_cli("simulate '" + (dir / "slope.yaml").string() + "' -o '" +
                               out.string() + "' --duration 5");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream ground(out / "ground_under_vehicle.txt"), poses(out / "trajectory_sensor.txt");
  std::string header;
  std::getline(ground, header);
  EXPECT_EQ(header.rfind("# stamp_s nx ny nz d", 0), 0u) << header;
  const Eigen::Vector3d n = Eigen::Vector3d(0, -0.2, 1).normalized();
  std::size_t lines = 0;
  for (std::string line, pose; std::getline(ground, line) && std::getline(poses, pose); ++lines) {
    std::istringstream fields(line);
    std::string stamp, pose_stamp = pose.substr(0, pose.find(' '));
    Eigen::Vector3d normal;
    double d = 0;
    fields >> stamp >> normal.x() >> normal.y() >> normal.z() >> d;
    ASSERT_EQ(stamp, pose_stamp) << lines;
    EXPECT_LT((normal - n).norm(), 1e-6) << line;
    EXPECT_NEAR(d, n.z(), 1e-4) << line;
  }
  EXPECT_GT(lines, 1000u);                    // 5 s at 240 Hz
  EXPECT_FALSE(std::getline(poses, header));  // as many lines as the trajectory
}

/// A square drivable plane of side `size_m` rising at `grade` along x, as OBJ.
void write_plane_obj(const std::filesystem::path& path, double size_m, double grade = 0.0) {
  const double h = size_m / 2;
  std::ofstream(path) << "o ground.road.drivable\n"
                      << "v " << -h << ' ' << -h << ' ' << -grade * h << "\nv " << h << ' ' << -h
                      << ' ' << grade * h << "\nv " << h << ' ' << h << ' ' << grade * h << "\nv "
                      << -h << ' ' << h << ' ' << -grade * h << "\nf 1 2 3\nf 1 3 4\n";
}

// Acceptance (issue 20): a misconfigured output, calibration, scene or route is rejected before
// the drive, exit 2, the scenario file and the field first in the message, nothing written.
TEST(Simulate, MisconfiguredRunsAreRejectedBeforeTheDriveWithNothingWritten) {
  const auto dir = test::scratch_dir();
  write_plane_obj(dir / "plane.obj", 100);
  write_plane_obj(dir / "field_2km.obj", 2000);
  write_plane_obj(dir / "steep.obj", 100, 0.5);
  std::ofstream(dir / "wall.obj") << "o wall\nv 0 -5 0\nv 0 5 0\nv 0 5 3\nv 0 -5 3\nf 1 2 3\n"
                                     "f 1 3 4\n";
  std::ofstream calibration(dir / "vlp16.yaml");  // a 16-laser unit's file for the HDL-64E
  calibration << "num_lasers: 16\ndistance_resolution: 0.002\nlasers:\n";
  for (int id = 0; id < 16; ++id)
    calibration << "  - {laser_id: " << id
                << ", rot_correction: 0, vert_correction: 0, dist_correction: 0, "
                   "dist_correction_x: 0, dist_correction_y: 0, two_pt_correction_available: "
                   "false, vert_offset_correction: 0, horiz_offset_correction: 0, "
                   "focal_distance: 0, focal_slope: 0, min_intensity: 0, max_intensity: 255}\n";
  calibration.close();
  const std::string route = "route: {waypoints: [[-20, 0], [20, 0]], closed: false}\n";
  struct Case {
    const char* name;
    std::string yaml;
    std::string message;
  };
  const Case cases[] = {
      {"top_view", "scene: {file: field_2km.obj}\n" + route, "outputs.top_view_resolution_m: "},
      {"calibration", "scene: {file: plane.obj}\nsensor: {calibration: vlp16.yaml}\n" + route,
       "sensor.calibration: " + (dir / "vlp16.yaml").string() +
           " has 16 lasers; the simulated HDL-64E has 64"},
      {"off_ground", "scene: {file: plane.obj}\nroute: {waypoints: [[0, 0], [40, 0], [80, 0]]}\n",
       "route.waypoints[1]..[2]: the route leaves the drivable ground at (50.25, 0.00)"},
      {"steep", "scene: {file: steep.obj}\n" + route,
       "route.waypoints[0]..[1]: the ground rises at 50.0 %"},
      {"nothing_drivable", "scene: {file: wall.obj}\n" + route,
       "scene.file (" + (dir / "wall.obj").string() + "): no drivable ground under the route"},
  };
  for (const auto& c : cases) {
    const auto scenario_file = dir / (std::string(c.name) + ".yaml");
    std::ofstream(scenario_file) << c.yaml;
    const auto out = dir / (std::string(c.name) + "_out");
    const auto start = std::chrono::steady_clock::now();
    const auto r =
        test::run_cli("simulate '" + scenario_file.string() + "' -o '" + out.string() + "'");
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("%s: rejected in %.2f s: %s", c.name, seconds, r.output.c_str());
    EXPECT_EQ(r.exit_code, 2) << c.name << ": " << r.output;
    EXPECT_NE(r.output.find("error: " + scenario_file.string() + ": " + c.message),
              std::string::npos)
        << c.name << ": " << r.output;
    EXPECT_FALSE(std::filesystem::exists(out)) << c.name << ": something was written";
  }
}

TEST(Simulate, BadScenarioFilesFailNamingTheField) {
  const auto dir = test::scratch_dir();
  const std::pair<const char*, const char*> cases[] = {
      {"unknown_field.yaml", "mount.tilt_dge: unknown field"},
      {"wrong_type.yaml", "route.speed_mps: expected a number"},
      {"missing_scene.yaml", "scene.file: no such file"},
      {"short_route.yaml", "route.waypoints: a route needs at least 2 points"},
      {"negative_speed.yaml", "route.waypoints[1][2]: speed must be > 0"}};
  for (const auto& [file, message] : cases) {
    const auto r = test::run_cli("simulate '" + test::source_dir("tests/data/scenario/").string() +
                                 file + "' -o '" + dir.string() + "'");
    EXPECT_EQ(r.exit_code, 2) << file << ": " << r.output;
    EXPECT_NE(r.output.find(file), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << r.output;
  }
}

}  // namespace
}  // namespace zenea
