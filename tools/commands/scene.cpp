// `zenea scene generate plaza|street|hills|tunnel|open_field|interchange -o
// FILE.glb|.gltf|.obj|.dae` and `zenea scene info FILE`: procedural scenes written as mesh files
// other tools open, and a summary of any scene file assimp reads (docs/scenes.md).

#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

#include "scenes/drivable_ground.hpp"
#include "scenes/plaza_generator.hpp"
#include "scenes/route.hpp"
#include "scenes/scene_loader.hpp"
#include "scenes/scene_rules.hpp"
#include "scenes/scene_writer.hpp"
#include "sensor_model/errors.hpp"
#include "sim/scenario.hpp"
#include "tools/command.hpp"

namespace zenea::cli {
namespace {

struct GenerateOptions {
  std::string kind;
  std::filesystem::path scenario;
  std::filesystem::path output;
  std::filesystem::path route;
  std::uint64_t seed = 1;
  scenes::PlazaConfig plaza;
  scenes::StreetCanyonConfig street;
};

void print_drivable(const scenes::DrivableGround& ground,
                    const scenes::DrivableGroundConfig& config,
                    const std::optional<Eigen::Vector2d>& start, std::ostream& out) {
  out << std::fixed << std::setprecision(1) << "drivable ground: " << ground.area_m2 << " m^2 ("
      << ground.triangles.size() << " triangles) by " << scenes::to_string(ground.rule);
  if (ground.rule == scenes::DrivableGround::Rule::kGeometry) {
    out << " (facing up within " << config.max_slope_deg << " deg, steps up to "
        << std::setprecision(2) << config.max_step_m << " m)";
    if (start) out << ", the region under the start (" << start->x() << ", " << start->y() << ")";
    out << "\n  " << ground.candidate_triangles << " candidate triangles in "
        << ground.region_areas_m2.size() << " connected regions" << std::setprecision(1);
    for (std::size_t i = 0; i < std::min<std::size_t>(ground.region_areas_m2.size(), 5); ++i)
      out << (i == 0 ? ": " : ", ") << ground.region_areas_m2[i] << " m^2";
    if (ground.region_areas_m2.size() > 5) out << ", ...";
    if (!start) out << " (the car drives on the region under its route's start)";
  }
  out << "\n";
  if (ground.triangles.empty())
    std::cerr << "warning: nothing is drivable" << (start ? " under the start" : "") << ": "
              << scenes::nothing_drivable_hint(ground, config) << "\n";
}

void print_summary(const scenes::Scene& scene, std::ostream& out) {
  std::size_t triangles = 0, vertices = 0;
  std::map<std::uint32_t, std::size_t> triangles_of_material;
  for (const auto& instance : scene.instances) {
    const auto& mesh = scene.meshes[instance.mesh];
    triangles += mesh.triangles.size();
    for (auto m : mesh.material_of_triangle) ++triangles_of_material[m];
  }
  for (const auto& mesh : scene.meshes) vertices += mesh.vertices_m.size();
  const auto box = scenes::world_bounds(scene);
  out << "triangles: " << triangles << " (placed), meshes: " << scene.meshes.size() << " ("
      << vertices << " vertices), instances: " << scene.instances.size() << "\n";
  out << std::fixed << std::setprecision(2) << "bounds (m): x " << box.min().x() << " .. "
      << box.max().x() << ", y " << box.min().y() << " .. " << box.max().y() << ", z "
      << box.min().z() << " .. " << box.max().z() << "\n";
  std::map<std::string, std::size_t> objects;
  std::size_t drivable = 0;
  for (const auto& object : scene.objects) {
    ++objects[std::string(scenes::to_string(object.semantic))];
    drivable += object.drivable ? 1 : 0;
  }
  out << "objects: " << scene.objects.size() << " (" << drivable << " marked drivable)\n";
  for (const auto& [name, count] : objects) out << "  " << name << ": " << count << "\n";
  out << "materials: " << scene.materials.size() << "\n";
  // One line per material, or per material scaled by a texture or vertex colours (its values
  // "<name>@0.42" in a range), with what its value comes from.
  struct Line {
    std::string name, origin;
    double lo = 2, hi = -1;
    std::size_t values = 0, triangles = 0;
    bool retro = false;
  };
  std::vector<Line> lines;
  std::map<std::pair<std::string, std::string>, std::size_t> line_of;
  for (std::uint32_t m = 0; m < scene.materials.size(); ++m) {
    const auto& material = scene.materials[m];
    const std::string origin = m < scene.material_origins.size() ? scene.material_origins[m] : "";
    const bool scaled = origin.find(", scaled by") != std::string::npos;
    const std::string name =
        scaled ? material.name.substr(0, material.name.rfind('@')) : material.name;
    auto [it, added] =
        line_of.emplace(std::pair{scaled ? name : std::to_string(m), origin}, lines.size());
    if (added) lines.push_back({name, origin});
    Line& line = lines[it->second];
    line.lo = std::min(line.lo, material.reflectivity_905nm);
    line.hi = std::max(line.hi, material.reflectivity_905nm);
    line.values++;
    line.triangles += triangles_of_material[m];
    line.retro = material.retroreflective;
  }
  for (const auto& line : lines) {
    out << "  " << std::left << std::setw(24) << line.name << std::right << " reflectivity_905nm "
        << std::setprecision(3) << line.lo;
    if (line.values > 1) out << " .. " << line.hi << " (" << line.values << " values)";
    out << (line.retro ? " retroreflective" : "") << ", " << line.triangles << " triangles";
    if (!line.origin.empty()) out << ": " << line.origin;
    out << "\n";
  }
  for (const auto& warning : scene.warnings) std::cerr << "warning: " << warning << "\n";
}

/// "x,y" as a point.
Eigen::Vector2d parse_point(const std::string& text) {
  std::istringstream in(text);
  Eigen::Vector2d p;
  char comma = 0;
  if (!(in >> p.x() >> comma >> p.y()) || comma != ',' || !(in >> std::ws).eof())
    throw ConfigError("--start: expected X,Y in metres, got '" + text + "'");
  return p;
}

void setup_generate(CLI::App& parent) {
  auto options = std::make_shared<GenerateOptions>();
  auto* cmd = parent.add_subcommand(
      "generate", "Write a procedural scene as a mesh file (.glb, .gltf, .obj or .dae)");
  cmd->add_option("kind", options->kind,
                  "plaza (the Zenea-like garden square), street (the street canyon), hills, "
                  "tunnel, open_field or interchange (docs/scenes.md)")
      ->check(CLI::IsMember(
          {"plaza", "street", "street_canyon", "hills", "tunnel", "open_field", "interchange"}));
  cmd->add_option("--scenario", options->scenario,
                  "Instead of KIND and the options below: the scene a scenario generates (its "
                  "generator, its settings and its seed), to edit or simulate as a file")
      ->check(CLI::ExistingFile)
      ->excludes(cmd->get_option("kind"));
  cmd->add_option("-o,--output", options->output,
                  "Output file: .glb, .gltf (with its .bin), .obj (with its .mtl) or .dae")
      ->required();
  cmd->add_option("--route", options->route, "Also write the scene's default route (YAML)");
  cmd->add_option("--seed", options->seed, "Random seed")->capture_default_str();
  cmd->add_option("--trees", options->plaza.tree_count, "plaza: number of trees")
      ->capture_default_str();
  cmd->add_option("--pedestrians", options->plaza.pedestrian_count, "plaza: pedestrians")
      ->capture_default_str();
  cmd->add_option("--parked-share", options->plaza.parked_car_share,
                  "plaza: share of parking bays taken")
      ->capture_default_str();
  cmd->add_option("--length", options->plaza.length_m, "plaza: the square along x (m)")
      ->capture_default_str();
  cmd->add_option("--width", options->plaza.width_m, "plaza: the square along y (m)")
      ->capture_default_str();
  cmd->add_option("--street-length", options->street.length_m, "street: length (m)")
      ->capture_default_str();
  cmd->add_option("--ground-cell", options->plaza.ground_cell_m, "ground texture resolution (m)")
      ->capture_default_str();
  cmd->callback([options] {
    sim::SceneSpec spec;
    std::uint64_t seed = options->seed;
    if (!options->scenario.empty()) {
      const sim::Scenario scenario = sim::load_scenario(options->scenario);
      if (scenario.scene.generator.empty())
        throw ConfigError(options->scenario.string() +
                          ": scene: the scenario reads a scene file (" +
                          scenario.scene.file.string() + "), it generates none");
      spec = scenario.scene;
      spec.file.clear();
      seed = scenario.seed;
    } else if (options->kind.empty()) {
      throw ConfigError("scene generate: give a KIND or --scenario FILE");
    } else {
      spec.generator = options->kind == "street" ? "street_canyon" : options->kind;
      spec.plaza = options->plaza;
      spec.street_canyon = options->street;
      spec.street_canyon.ground_cell_m = options->plaza.ground_cell_m;
    }
    auto [scene, route] = sim::generated_scene(spec, seed);
    scenes::write_scene(scene, options->output);
    std::cout << "wrote " << options->output.string() << " ("
              << std::filesystem::file_size(options->output) << " bytes)\n";
    if (!options->route.empty()) {
      scenes::write_route(route, options->route);
      std::cout << "wrote " << options->route.string() << " (" << route.waypoints.size()
                << " waypoints, " << std::fixed << std::setprecision(1)
                << scenes::route_length_m(route) << " m)\n";
    }
    // The file as `scene info` reads it: the writer gives each material of a mesh its own
    // vertices, so the file holds more vertices than the generator's meshes share.
    const scenes::Scene written = scenes::load_scene(options->output);
    print_summary(written, std::cout);
    const Eigen::Vector2d start(route.waypoints.front().x_m, route.waypoints.front().y_m);
    print_drivable(scenes::find_drivable_ground(written, {}, start), {}, start, std::cout);
  });
}

struct SceneInfoOptions {
  std::filesystem::path path;
  std::string up = "auto";
  double scale = 1.0;
  std::vector<std::string> drivable;
  std::vector<std::string> classes;  // PATTERN=CLASS
  std::string start;
  scenes::DrivableGroundConfig ground;
};

void setup_info(CLI::App& parent) {
  auto options = std::make_shared<SceneInfoOptions>();
  auto* cmd = parent.add_subcommand(
      "info",
      "Summarise a scene file (any format assimp reads) or a scenario's scene: objects "
      "per class, materials, the drivable ground");
  cmd->add_option("file", options->path,
                  "Scene file (.glb, .gltf, .obj, .ply, .stl, .dae, ...) or scenario (.yaml)")
      ->required();
  cmd->add_option("--up", options->up, "Up axis of the file: auto, y or z")->capture_default_str();
  cmd->add_option("--scale", options->scale, "File units to metres")->capture_default_str();
  cmd->add_option("--drivable", options->drivable,
                  "Glob on object or material names marking drivable ground (repeatable)");
  cmd->add_option("--class", options->classes,
                  "PATTERN=CLASS: objects or materials matching the glob get the class "
                  "(repeatable)");
  cmd->add_option("--start", options->start,
                  "X,Y: the drivable region under this point (a route's start)");
  cmd->add_option("--max-slope", options->ground.max_slope_deg, "Steepest drivable triangle (deg)")
      ->capture_default_str();
  cmd->add_option("--max-step", options->ground.max_step_m, "Highest step the car mounts (m)")
      ->capture_default_str();
  cmd->callback([options] {
    const std::string ext = options->path.extension().string();
    scenes::Scene scene;
    scenes::DrivableGroundConfig ground = options->ground;
    std::optional<Eigen::Vector2d> start;
    if (ext == ".yaml" || ext == ".yml") {  // a scenario: its scene, rules and route start
      const sim::Scenario scenario = sim::load_scenario(options->path);
      const sim::PreparedScenario prepared = sim::prepare_scenario(scenario);
      print_summary(prepared.scene, std::cout);
      print_drivable(prepared.ground, scenario.scene.drivable, prepared.path.points_m.front(),
                     std::cout);
      return;
    }
    scenes::SceneLoadConfig config;
    config.up_axis = scenes::up_axis_from_string(options->up);
    config.scale_to_m = options->scale;
    scene = scenes::load_scene(options->path, config);
    std::vector<scenes::ClassRule> rules;
    for (const auto& rule : options->classes) {
      const auto equals = rule.find('=');
      if (equals == std::string::npos || equals == 0)
        throw ConfigError("--class: expected PATTERN=CLASS, got '" + rule + "'");
      rules.push_back(
          {rule.substr(0, equals), scenes::semantic_class_from_string(rule.substr(equals + 1))});
    }
    scenes::apply_class_rules(scene, rules);
    ground.selectors = options->drivable;
    if (!options->start.empty()) start = parse_point(options->start);
    print_summary(scene, std::cout);
    print_drivable(scenes::find_drivable_ground(scene, ground, start), ground, start, std::cout);
  });
}

const CommandRegistration scene_registration("scene", [](CLI::App& app) {
  auto* scene = app.add_subcommand("scene", "Generate and inspect scenes");
  scene->require_subcommand(1);
  setup_generate(*scene);
  setup_info(*scene);
});

}  // namespace
}  // namespace zenea::cli
