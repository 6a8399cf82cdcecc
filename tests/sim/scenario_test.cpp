#include "sim/scenario.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::sim {
namespace {

void write(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

std::string config_error_of(const std::filesystem::path& path) {
  try {
    load_scenario(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Scenario, AnEmptyMappingGivesTheComponentDefaults) {
  const auto s = parse_scenario("{}", "/tmp/empty.yaml");
  EXPECT_EQ(s.scene.generator, "plaza");
  EXPECT_EQ(s.route.source, "default");
  EXPECT_EQ(s.vehicle.mass_kg, VehicleConfig{}.mass_kg);
  EXPECT_EQ(s.controller.lookahead_min_m, ControllerConfig{}.lookahead_min_m);
  EXPECT_EQ(s.mount.height_m, MountConfig{}.height_m);
  EXPECT_EQ(s.sensor.rpm, SimulatorConfig{}.rpm);
  EXPECT_EQ(s.sensor.noise.sigma_m, sensor::RangeNoiseConfig{}.sigma_m);
  EXPECT_EQ(s.outputs.occupancy_config.resolution_m, OccupancyConfig{}.resolution_m);
  EXPECT_EQ(s.sensor.seed, s.seed);
}

std::string error_of(const std::string& yaml) {
  try {
    parse_scenario(yaml, "x.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Scenario, DuplicateKeysAndEmptyFilesAreErrorsNamingTheFile) {
  EXPECT_EQ(error_of("run: {laps: 1}\nseed: 3\nrun: {laps: 2}\n"),
            "x.yaml: line 3: key 'run' given twice (first on line 1)");
  EXPECT_EQ(error_of("route:\n  speed_mps: 2\n  speed_mps: 3\n"),
            "x.yaml: line 3: key 'speed_mps' given twice (first on line 2)");
  EXPECT_EQ(error_of(""), "x.yaml: empty file (no YAML document)");
  EXPECT_EQ(error_of("# only a comment\n"), "x.yaml: empty file (no YAML document)");
}

TEST(Scenario, NoLapLimitNeedsAnotherLimit) {
  // laps: 0 drives a closed route until another limit ends the run; without one it would never
  // end.
  EXPECT_EQ(error_of("run: {laps: 0}").rfind("x.yaml: run.laps: 0 drives a closed route", 0), 0u)
      << error_of("run: {laps: 0}");
  EXPECT_EQ(parse_scenario("run: {laps: 0, duration_s: 2}", "x.yaml").run.laps, 0u);
  EXPECT_EQ(parse_scenario("run: {laps: 0, revolutions: 3}", "x.yaml").run.laps, 0u);
}

TEST(Scenario, ReadsEverySection) {
  const auto s = parse_scenario(R"(
seed: 42
scene: {generator: street_canyon, street_canyon: {length_m: 90}}
route: {waypoints: [[0, 0], [10, 0, 2.5], [10, 10]], closed: false, speed_mps: 1.5,
        stop_and_go: {spacing_m: 2.0, dwell_s: 0.5}}
run: {duration_s: 12, acquisitions: 4, capture: acquisitions}
vehicle: {mass_kg: 1800, chassis_size_m: [4.8, 1.9, 1.5]}
controller: {lookahead_min_m: 3.0}
mount: {height_m: 1.9, tilt_deg: 5}
sensor: {rpm: 900, return_mode: dual}
noise: {enabled: false, sigma_m: 0.01}
intensity: {visibility_km: 10, laser_gain: [1.0, 0.9]}
outputs: {pcap: false, occupancy_resolution_m: 0.5}
)",
                                "/data/s.yaml");
  EXPECT_EQ(s.seed, 42u);
  EXPECT_EQ(s.sensor.seed, 42u);
  EXPECT_EQ(s.scene.street_canyon.length_m, 90);
  EXPECT_EQ(s.route.source, "inline");
  ASSERT_EQ(s.route.waypoints_m.size(), 3u);
  EXPECT_EQ(s.route.speeds_mps, (std::vector<double>{1.5, 2.5, 1.5}));
  EXPECT_FALSE(s.route.closed);
  EXPECT_EQ(s.route.stop_and_go.dwell_s, 0.5);
  EXPECT_EQ(s.run.capture, CaptureMode::kAcquisitions);
  EXPECT_EQ(s.vehicle.chassis_size_m.z(), 1.5);
  EXPECT_EQ(s.mount.tilt_deg, 5);
  EXPECT_EQ(s.sensor.return_mode, sensor::ReturnMode::kDual);
  EXPECT_FALSE(s.sensor.noise_enabled);
  EXPECT_EQ(s.sensor.intensity.laser_gain.size(), 2u);
  EXPECT_FALSE(s.outputs.pcap);
  EXPECT_EQ(s.outputs.occupancy_config.resolution_m, 0.5);
}

TEST(Scenario, RelativePathsResolveAgainstTheScenarioFile) {
  const auto dir = test::scratch_dir();
  std::filesystem::create_directories(dir / "runs");
  write(dir / "route.yaml",
        "closed: false\nwaypoints:\n  - {x_m: 0, y_m: 0, speed_mps: 2}\n"
        "  - {x_m: 5, y_m: 0, speed_mps: 2}\n  - {x_m: 5, y_m: 5, speed_mps: 0}\n");
  write(dir / "runs" / "s.yaml", "route: {file: ../route.yaml}\n");
  const auto s = load_scenario(dir / "runs" / "s.yaml");
  EXPECT_EQ(s.route.source, "file");
  EXPECT_EQ(s.route.file, (dir / "route.yaml").lexically_normal());
  EXPECT_EQ(s.route.waypoints_m.size(), 3u);
  EXPECT_EQ(s.route.speeds_mps.front(), 2.0);
  EXPECT_FALSE(s.route.closed);
}

TEST(Scenario, TextWithAbsolutePathsLoadsTheSameFromAnotherFolder) {
  const auto dir = test::scratch_dir();
  std::filesystem::create_directories(dir / "runs");
  std::filesystem::create_directories(dir / "elsewhere");
  write(dir / "route.yaml",
        "closed: false\nwaypoints:\n  - {x_m: 0, y_m: 0, speed_mps: 2}\n"
        "  - {x_m: 5, y_m: 0, speed_mps: 2}\n");
  write(dir / "unit.yaml", "# only its presence is checked when loading\n");
  const std::string text =
      "route: {file: ../route.yaml}\nsensor: {calibration: ../unit.yaml, rpm: 600}\n";
  const auto moved = scenario_text_with_absolute_paths(text, dir / "runs" / "s.yaml");
  write(dir / "elsewhere" / "s.yaml", moved);
  const auto s = load_scenario(dir / "elsewhere" / "s.yaml");
  EXPECT_EQ(s.route.file, (dir / "route.yaml").lexically_normal());
  EXPECT_EQ(s.calibration, (dir / "unit.yaml").lexically_normal());
  EXPECT_EQ(s.sensor.rpm, 600.0);
  EXPECT_EQ(s.route.waypoints_m.size(), 2u);
  // The built-in calibration is a name, not a path.
  EXPECT_NE(scenario_text_with_absolute_paths("sensor: {calibration: built-in}\n", dir / "s.yaml")
                .find("calibration: built-in"),
            std::string::npos);
}

struct BadFile {
  const char* file;
  const char* field;
  const char* problem;
};

class BadScenario : public ::testing::TestWithParam<BadFile> {};

TEST_P(BadScenario, NamesTheFileAndTheField) {
  const auto path = test::source_dir("tests/data/scenario") / GetParam().file;
  const std::string message = config_error_of(path);
  EXPECT_NE(message.find(GetParam().file), std::string::npos) << message;
  EXPECT_NE(message.find(GetParam().field), std::string::npos) << message;
  EXPECT_NE(message.find(GetParam().problem), std::string::npos) << message;
}

INSTANTIATE_TEST_SUITE_P(
    Corpus, BadScenario,
    ::testing::Values(BadFile{"unknown_field.yaml", "mount.tilt_dge", "unknown field"},
                      BadFile{"wrong_type.yaml", "route.speed_mps", "expected a number"},
                      BadFile{"missing_scene.yaml", "scene.file", "no such file"},
                      BadFile{"short_route.yaml", "route.waypoints", "at least 2 points"},
                      BadFile{"negative_speed.yaml", "route.waypoints[1][2]", "must be > 0"},
                      BadFile{"not_a_map.yaml", "(top level)", "expected a map"}));

TEST(Scenario, OutOfRangeValuesNameTheField) {
  EXPECT_THROW(parse_scenario("mount: {height_m: -1}", "x.yaml"), ConfigError);
  try {
    parse_scenario("vehicle: {mass_kg: 5}", "x.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("x.yaml: vehicle.mass_kg"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_scenario("run: {acquisitions: -3}", "x.yaml"), ConfigError);
  EXPECT_THROW(parse_scenario("run: {capture: acquisitions}", "x.yaml"), ConfigError);
}

TEST(Scenario, FileNamesTheSystemRefusesAreNoSuchFile) {
  // Found by scenario_yaml_fuzz: a name longer than NAME_MAX escaped as a filesystem_error.
  const std::string name(300, 'a');
  for (const std::string& yaml :
       {"scene: {file: " + name + "}", "route: {source: file, file: " + name + "}",
        "sensor: {calibration: " + name + "}"}) {
    try {
      parse_scenario(yaml, "x.yaml");
      ADD_FAILURE() << yaml;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("no such file"), std::string::npos) << e.what();
    }
  }
}

// Every scenario shipped, held out (scenarios/held_out/, run by tools/accuracy.sh) or kept to
// tune on (scenarios/tuning/) is valid, and its name is its file's stem, as docs/accuracy.md's
// rows name them.
TEST(Scenario, EveryShippedAndHeldOutScenarioLoads) {
  std::size_t loaded = 0;
  for (const char* folder : {"scenarios", "scenarios/held_out", "scenarios/tuning"}) {
    for (const auto& entry : std::filesystem::directory_iterator(test::source_dir(folder))) {
      if (entry.path().extension() != ".yaml") continue;
      SCOPED_TRACE(entry.path().string());
      const Scenario scenario = load_scenario(entry.path());
      EXPECT_EQ(scenario.name, entry.path().stem().string());
      ++loaded;
    }
  }
  EXPECT_GE(loaded, 14u);
}

TEST(Scenario, PaperRouteSpreads133StopsOverOneLap) {
  const auto s = load_scenario(test::source_dir("scenarios/paper_zenea.yaml"));
  const DrivePath path = build_drive_path(s);
  EXPECT_TRUE(path.closed);
  ASSERT_EQ(path.stops_at_m.size(), 133u);
  const double spacing = path.stops_at_m[1] - path.stops_at_m[0];
  EXPECT_GT(spacing, 2.0);  // the street loop round a 100 m x 65 m square is longer than 266 m
  EXPECT_LT(spacing, 3.0);
}

TEST(Scenario, CarFollowsTheDefaultPlazaRouteWithinThirtyCentimetres) {
  // One full lap at 5 m/s on the generated plaza's drivable surface (physics only).
  const auto s = load_scenario(test::source_dir("scenarios/plaza_loop.yaml"));
  const auto scene = build_scene(s);
  DriveLimits limits;
  limits.laps = 1;
  const auto result = drive(scenes::drivable_triangles(scene), build_drive_path(s), s.vehicle,
                            s.controller, limits);
  const auto& stats = result.statistics;
  std::printf(
      "default plaza lap: %.1f m, cross-track rms %.3f m, max %.3f m, off-surface steps %zu\n",
      stats.distance_m, stats.cross_track_rms_m, stats.cross_track_max_m, stats.steps_off_surface);
  EXPECT_GT(stats.distance_m, 300.0);
  EXPECT_LT(stats.cross_track_max_m, 0.3);
  EXPECT_EQ(stats.steps_off_surface, 0u);
}

}  // namespace
}  // namespace zenea::sim
