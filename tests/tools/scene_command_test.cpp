// `zenea scene generate|info` end to end, through the built executable.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include "tests/test_support.hpp"

namespace zenea {
namespace {

using ::testing::HasSubstr;

TEST(SceneCommand, GeneratesAStreetWithItsRouteAndDescribesIt) {
  const auto dir = test::scratch_dir();
  const auto glb = dir / "street.glb", route = dir / "route.yaml";
  auto result = test::run_cli("scene generate street --seed 3 --street-length 60 -o '" +
                              glb.string() + "' --route '" + route.string() + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_TRUE(std::filesystem::exists(glb));
  EXPECT_THAT(test::read_text(route), HasSubstr("waypoints:"));
  result = test::run_cli("scene info '" + glb.string() + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.output, HasSubstr("(1 marked drivable)"));
  EXPECT_THAT(result.output, HasSubstr(" triangles) by marked objects (the naming convention)"));
  EXPECT_THAT(result.output, HasSubstr("vehicle: "));
  EXPECT_THAT(result.output, HasSubstr("licence_plate"));
  EXPECT_THAT(result.output, ::testing::Not(HasSubstr("warning")));
}

TEST(SceneCommand, GenerateAndInfoSummariseTheFileAlike) {
  const auto glb = test::scratch_dir() / "plaza.glb";
  const auto generated = test::run_cli("scene generate plaza --trees 5 -o '" + glb.string() + "'");
  ASSERT_EQ(generated.exit_code, 0) << generated.output;
  const auto info = test::run_cli("scene info '" + glb.string() + "'");
  ASSERT_EQ(info.exit_code, 0) << info.output;
  // generate's output is "wrote FILE (N bytes)", then the summary that info prints.
  const std::size_t summary = generated.output.find("triangles: ");
  ASSERT_NE(summary, std::string::npos) << generated.output;
  EXPECT_EQ(generated.output.substr(summary), info.output);
  EXPECT_THAT(info.output, HasSubstr(" vertices), instances: "));
}

// A scenario's tunnel of 450 m (the generator's default 300): its route runs 15 m beyond each
// portal, 480 m, and the COLLADA file simulates as the scenario's scene.
TEST(SceneCommand, GeneratesTheSceneOfAScenarioAsAFileToSimulate) {
  const auto dir = test::scratch_dir();
  const auto dae = dir / "tunnel.dae", route = dir / "route.yaml";
  const auto scenario = (dir / "tunnel.yaml").string();
  std::ofstream(scenario) << "scene: {generator: tunnel, tunnel: {length_m: 450}}\n";
  auto result = test::run_cli("scene generate --scenario '" + scenario + "' -o '" + dae.string() +
                              "' --route '" + route.string() + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.output, HasSubstr(" waypoints, 480.0 m)"));
  result = test::run_cli("simulate '" + scenario + "' -o '" + (dir / "run").string() +
                         "' --revolutions 2 --scene '" + dae.string() + "' --route '" +
                         route.string() + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(test::read_text(dir / "run/manifest.json"), HasSubstr(dae.string()));

  std::ofstream(dir / "from_file.yaml") << "scene: {file: tunnel.dae}\nroute: {file: route.yaml}\n";
  result = test::run_cli("scene generate --scenario '" + (dir / "from_file.yaml").string() +
                         "' -o '" + (dir / "x.glb").string() + "'");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("from_file.yaml: scene: the scenario reads a scene file"));
  result = test::run_cli("scene generate -o '" + (dir / "x.glb").string() + "'");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("give a KIND or --scenario FILE"));
  EXPECT_FALSE(std::filesystem::exists(dir / "x.glb"));
}

TEST(SceneCommand, InfoPrintsFallbackWarningsAndFailsOnBadFiles) {
  const auto dir = test::scratch_dir();
  const auto obj = dir / "odd.obj";
  std::ofstream(obj) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  auto result = test::run_cli("scene info '" + obj.string() + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.output, HasSubstr("warning: "));
  EXPECT_THAT(result.output, HasSubstr("using the default reflectivity 0.3"));
  result = test::run_cli("scene info '" + (dir / "missing.glb").string() + "'");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("missing.glb: does not exist"));
  result = test::run_cli("scene generate plaza --trees -3 -o '" + (dir / "p.glb").string() + "'");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("plaza.tree_count"));
}

TEST(SceneCommand, InfoShowsTheDrivableGroundAndSaysWhatToDoWhenThereIsNone) {
  const auto dir = test::scratch_dir();
  const auto obj = dir / "street.obj";
  // One group, no names: a 100 m x 10 m road and a sidewalk 0.15 m above it.
  std::ofstream(obj) << "v -50 -5 0\nv 50 -5 0\nv 50 5 0\nv -50 5 0\n"
                        "v -50 5 0.15\nv 50 5 0.15\nv 50 8 0.15\nv -50 8 0.15\n"
                        "usemtl Road\nf 1 2 3\nf 1 3 4\nusemtl Walk\nf 5 6 7\nf 5 7 8\n";
  auto result = test::run_cli("scene info '" + obj.string() + "' --start 0,0");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.output, HasSubstr("drivable ground: 1000.0 m^2 (2 triangles) by geometry"));
  EXPECT_THAT(result.output, HasSubstr("2 connected regions: 1000.0 m^2, 300.0 m^2"));
  result = test::run_cli("scene info '" + obj.string() + "' --drivable 'walk'");
  EXPECT_THAT(result.output, HasSubstr("drivable ground: 300.0 m^2 (2 triangles) by selectors"));
  result = test::run_cli("scene info '" + obj.string() + "' --class '*=building'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.output, HasSubstr("building: 1"));
  EXPECT_THAT(result.output, HasSubstr("warning: nothing is drivable: the scene has no "
                                       "upward-facing surface"));
  // The same, up the wrong axis: the hint names the up axis.
  result = test::run_cli("scene info '" + obj.string() + "' --up y");
  EXPECT_THAT(result.output, HasSubstr("check the up axis"));
}

}  // namespace
}  // namespace zenea
