// End to end: `zenea simulate` on short versions of the shipped scenarios of the terrain scenes
// (hills, tunnel, open field, interchange), the true ground plane on the hills against the
// terrain's formula, and the drive over the interchange's overpass.

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "tests/test_support.hpp"

namespace zenea {
namespace {

std::string shipped_scenario(const std::string& name) {
  return "'" + test::source_dir("scenarios/" + name).string() + "'";
}

nlohmann::json manifest_in(const std::filesystem::path& dir) {
  return nlohmann::json::parse(test::read_text(dir / "manifest.json"));
}

struct DriveSample {
  std::string stamp;
  Eigen::Vector3d position_m;
  Eigen::Quaterniond q_world_vehicle;
  Eigen::Vector3d ground_normal;
  double ground_d = 0;
};

/// trajectory_vehicle.txt (TUM) and ground_under_vehicle.txt, line by line.
std::vector<DriveSample> samples_of(const std::filesystem::path& dir) {
  std::ifstream poses(dir / "trajectory_vehicle.txt"), ground(dir / "ground_under_vehicle.txt");
  std::string pose_line, ground_line;
  std::getline(ground, ground_line);  // header
  std::vector<DriveSample> out;
  while (std::getline(poses, pose_line) && std::getline(ground, ground_line)) {
    DriveSample s;
    std::istringstream p(pose_line), g(ground_line);
    std::string ground_stamp;
    double qx = 0, qy = 0, qz = 0, qw = 1;
    p >> s.stamp >> s.position_m.x() >> s.position_m.y() >> s.position_m.z() >> qx >> qy >> qz >>
        qw;
    s.q_world_vehicle = Eigen::Quaterniond(qw, qx, qy, qz);
    g >> ground_stamp >> s.ground_normal.x() >> s.ground_normal.y() >> s.ground_normal.z() >>
        s.ground_d;
    EXPECT_EQ(ground_stamp, s.stamp);
    out.push_back(s);
  }
  return out;
}

std::filesystem::path write_drive_only(const std::filesystem::path& dir, const std::string& name) {
  // The shipped scenario without the lidar's outputs: the drive and its truth only.
  std::string text = test::read_text(test::source_dir("scenarios/" + name + ".yaml"));
  text = text.substr(0, text.find("outputs:"));
  text += "outputs: {pcap: false, ground_truth: false, occupancy: false, top_view: false}\n";
  const auto path = dir / (name + "_drive.yaml");
  std::ofstream(path) << text;
  return path;
}

TEST(GeneratedScenes, ShippedScenariosRunShort) {
  for (const char* name : {"hills", "tunnel", "open_field", "interchange"}) {
    const auto dir = test::scratch_dir() / name;
    const auto r = test::run_cli("simulate " + shipped_scenario(std::string(name) + ".yaml") +
                                 " -o '" + dir.string() + "' --duration 1.5");
    ASSERT_EQ(r.exit_code, 0) << name << ": " << r.output;
    for (const char* file : {"capture.pcap", "ground_truth.bin", "trajectory_sensor.txt",
                             "ground_under_vehicle.txt", "occupancy.yaml", "top_view.png"})
      EXPECT_TRUE(std::filesystem::exists(dir / file)) << name << ": " << file;
    const auto manifest = manifest_in(dir);
    EXPECT_EQ(manifest["drive"]["steps_off_surface"].get<int>(), 0) << name;
    EXPECT_GT(manifest["lidar"]["packets"].get<int>(), 0) << name;
  }
}

// The hills are z = A_x cos(2 pi x / 80) + A_y cos(2 pi y / 60), A = grade * wavelength / 2 pi
// with the steepest grades 20 % along x and 15 % along y (docs/scenes.md), the road 3 cm above.
// The car starts from standstill on the steepest climb: it must climb it, and the plane it
// stands on must be the terrain's tangent plane under it, not the horizontal.
TEST(GeneratedScenes, HillsCarClimbsAndTheGroundUnderItFollowsTheSlope) {
  const auto dir = test::scratch_dir();
  const auto out = dir / "out";
  const auto r = test::run_cli("simulate '" + write_drive_only(dir, "hills").string() + "' -o '" +
                               out.string() + "' --duration 12");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  constexpr double kPi = std::numbers::pi;
  const double ax = 0.20 * 80 / (2 * kPi), ay = 0.15 * 60 / (2 * kPi);
  const auto z = [&](double x, double y) {
    return ax * std::cos(2 * kPi * x / 80) + ay * std::cos(2 * kPi * y / 60) + 0.03;
  };
  const auto normal = [&](double x, double y) {
    const double dzdx = -ax * 2 * kPi / 80 * std::sin(2 * kPi * x / 80);
    const double dzdy = -ay * 2 * kPi / 60 * std::sin(2 * kPi * y / 60);
    return Eigen::Vector3d(-dzdx, -dzdy, 1).normalized();
  };
  const auto samples = samples_of(out);
  ASSERT_GT(samples.size(), 2000u);
  double worst_deg = 0, worst_dz = 0, steepest = 0;
  constexpr double kHalfWheelbaseM = 2.7 / 2;  // the wheels' centre, ahead of the rear axle
  for (const auto& s : samples) {
    const Eigen::Vector3d forward = s.q_world_vehicle * Eigen::Vector3d::UnitX();
    const Eigen::Vector2d c =
        s.position_m.head<2>() + kHalfWheelbaseM * forward.head<2>().normalized();
    const Eigen::Vector3d n = normal(c.x(), c.y());
    steepest = std::max(steepest, std::acos(n.z()) * 180 / kPi);
    worst_deg =
        std::max(worst_deg, std::acos(std::clamp(n.dot(s.ground_normal), -1.0, 1.0)) * 180 / kPi);
    // The plane's height under the wheels' centre (d itself is ill-conditioned 60 m out).
    const Eigen::Vector3d& m = s.ground_normal;
    const double plane_z = (s.ground_d - m.x() * c.x() - m.y() * c.y()) / m.z();
    worst_dz = std::max(worst_dz, std::abs(plane_z - z(c.x(), c.y())));
  }
  EXPECT_GT(steepest, 10.5);  // the climb was met: atan(0.2) = 11.3 deg
  EXPECT_LT(worst_deg, 0.5);
  EXPECT_LT(worst_dz, 0.03);
  // Up the 20 % climb from standstill: past 4.5 m/s and 30 m on within 12 s.
  EXPECT_GT(manifest_in(out)["drive"]["max_speed_mps"].get<double>(), 4.5);
  EXPECT_GT(manifest_in(out)["drive"]["distance_m"].get<double>(), 30.0);
}

// Round the interchange: up the ramp onto the deck 6 m above the through road, over it and down.
TEST(GeneratedScenes, InterchangeLapCrossesAboveTheThroughRoad) {
  const auto dir = test::scratch_dir();
  const auto out = dir / "out";
  const auto r = test::run_cli("simulate '" + write_drive_only(dir, "interchange").string() +
                               "' -o '" + out.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto samples = samples_of(out);
  std::size_t over_the_road = 0;
  for (const auto& s : samples) {
    if (std::abs(s.position_m.x() + 90) > 1 || std::abs(s.position_m.y()) > 3.75) continue;
    ++over_the_road;
    EXPECT_NEAR(s.position_m.z(), 6.0, 0.05) << s.stamp;
    EXPECT_NEAR(s.ground_d, 6.0, 0.01) << s.stamp;
    EXPECT_GT(s.ground_normal.z(), 0.9999) << s.stamp;
  }
  EXPECT_GT(over_the_road, 300u);  // 7.5 m at 5 m/s, 240 Hz
  const auto manifest = manifest_in(out);
  EXPECT_GT(manifest["drive"]["distance_m"].get<double>(), 690.0);  // the whole lap
  EXPECT_EQ(manifest["drive"]["steps_off_surface"].get<int>(), 0);
}

}  // namespace
}  // namespace zenea
