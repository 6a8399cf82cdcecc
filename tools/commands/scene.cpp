// `zenea scene generate plaza|street -o FILE.glb` and `zenea scene info FILE`: procedural scenes
// written as binary glTF, and a summary of any scene file assimp reads (docs/scenes.md).

#include <iomanip>
#include <iostream>
#include <map>
#include <memory>

#include "scenes/gltf_writer.hpp"
#include "scenes/plaza_generator.hpp"
#include "scenes/route.hpp"
#include "scenes/scene_loader.hpp"
#include "tools/command.hpp"

namespace zenea::cli {
namespace {

struct GenerateOptions {
  std::string kind;
  std::filesystem::path output;
  std::filesystem::path route;
  std::uint64_t seed = 1;
  scenes::PlazaConfig plaza;
  scenes::StreetCanyonConfig street;
};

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
  out << "objects: " << scene.objects.size() << " (" << drivable << " drivable)\n";
  for (const auto& [name, count] : objects) out << "  " << name << ": " << count << "\n";
  out << "materials: " << scene.materials.size() << "\n";
  for (std::uint32_t m = 0; m < scene.materials.size(); ++m) {
    const auto& material = scene.materials[m];
    out << "  " << std::left << std::setw(24) << material.name << std::right
        << " reflectivity_905nm " << std::setprecision(3) << material.reflectivity_905nm
        << (material.retroreflective ? " retroreflective" : "") << ", " << triangles_of_material[m]
        << " triangles\n";
  }
  for (const auto& warning : scene.warnings) std::cerr << "warning: " << warning << "\n";
}

void setup_generate(CLI::App& parent) {
  auto options = std::make_shared<GenerateOptions>();
  auto* cmd = parent.add_subcommand("generate", "Write a procedural scene as binary glTF (.glb)");
  cmd->add_option("kind", options->kind, "plaza (the Zenea-like garden square) or street")
      ->required()
      ->check(CLI::IsMember({"plaza", "street"}));
  cmd->add_option("-o,--output", options->output, "Output .glb file")->required();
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
    scenes::Scene scene;
    scenes::Route route;
    if (options->kind == "plaza") {
      options->plaza.seed = options->seed;
      scene = scenes::generate_plaza(options->plaza);
      route = scenes::default_plaza_route(options->plaza);
    } else {
      options->street.seed = options->seed;
      options->street.ground_cell_m = options->plaza.ground_cell_m;
      scene = scenes::generate_street_canyon(options->street);
      route = scenes::default_street_canyon_route(options->street);
    }
    scenes::write_gltf(scene, options->output);
    std::cout << "wrote " << options->output.string() << " ("
              << std::filesystem::file_size(options->output) << " bytes)\n";
    if (!options->route.empty()) {
      scenes::write_route(route, options->route);
      std::cout << "wrote " << options->route.string() << " (" << route.waypoints.size()
                << " waypoints, " << std::fixed << std::setprecision(1)
                << scenes::route_length_m(route) << " m)\n";
    }
    print_summary(scene, std::cout);
  });
}

void setup_info(CLI::App& parent) {
  auto path = std::make_shared<std::filesystem::path>();
  auto up = std::make_shared<std::string>("auto");
  auto scale = std::make_shared<double>(1.0);
  auto* cmd = parent.add_subcommand("info", "Summarise a scene file (any format assimp reads)");
  cmd->add_option("file", *path, "Scene file (.glb, .gltf, .obj, .ply, .stl, .dae, ...)")
      ->required();
  cmd->add_option("--up", *up, "Up axis of the file: auto, y or z")->capture_default_str();
  cmd->add_option("--scale", *scale, "File units to metres")->capture_default_str();
  cmd->callback([path, up, scale] {
    scenes::SceneLoadConfig config;
    config.up_axis = scenes::up_axis_from_string(*up);
    config.scale_to_m = *scale;
    print_summary(scenes::load_scene(*path, config), std::cout);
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
