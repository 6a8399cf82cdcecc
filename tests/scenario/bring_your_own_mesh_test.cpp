// Acceptance (issue 20): meshes as other tools write them, simulated with no editing. The test
// writes one outdoor scene three ways: OBJ with a single unnamed group and CamelCase materials,
// glTF (y up) with arbitrary node names, COLLADA (Z-up) in inches read with scale_to_m; each
// drives with `zenea simulate`, and `zenea scene info` reports the drivable area found by the
// geometry and how every material resolved.

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <array>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tests/test_support.hpp"

namespace zenea {
namespace {

/// A part of the scene: triangles of one material, world frame z up, metres.
struct Part {
  std::string material;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;
};

void add_quad(Part& part, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
              const Eigen::Vector3d& c, const Eigen::Vector3d& d) {
  const int first = static_cast<int>(part.vertices.size());
  part.vertices.insert(part.vertices.end(), {a, b, c, d});
  part.triangles.push_back({first, first + 1, first + 2});
  part.triangles.push_back({first, first + 2, first + 3});
}

void add_box(Part& part, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const auto p = [&](int x, int y, int z) {
    return Eigen::Vector3d(x ? hi.x() : lo.x(), y ? hi.y() : lo.y(), z ? hi.z() : lo.z());
  };
  add_quad(part, p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1));  // top
  add_quad(part, p(0, 0, 0), p(1, 0, 0), p(1, 0, 1), p(0, 0, 1));  // -y
  add_quad(part, p(1, 1, 0), p(0, 1, 0), p(0, 1, 1), p(1, 1, 1));  // +y
  add_quad(part, p(0, 1, 0), p(0, 0, 0), p(0, 0, 1), p(0, 1, 1));  // -x
  add_quad(part, p(1, 0, 0), p(1, 1, 0), p(1, 1, 1), p(1, 0, 1));  // +x
}

// An 80 m x 80 m ground: a road 8 m wide along x between two lawns, two houses of wood planks
// and a concrete wall beside the road; the route runs down the road.
constexpr double kGroundAreaM2 = 80.0 * 80.0;
std::vector<Part> outdoor_scene() {
  Part road{"Road", {}, {}}, grass{"GrassMaterial", {}, {}};
  Part wood{"WoodPlanksWorn33_3K", {}, {}}, wall{"Concrete", {}, {}};
  add_quad(road, {-40, -4, 0}, {40, -4, 0}, {40, 4, 0}, {-40, 4, 0});
  add_quad(grass, {-40, -40, 0}, {40, -40, 0}, {40, -4, 0}, {-40, -4, 0});
  add_quad(grass, {-40, 4, 0}, {40, 4, 0}, {40, 40, 0}, {-40, 40, 0});
  add_box(wood, {-20, 8, 0}, {-10, 16, 6});
  add_box(wood, {5, -18, 0}, {15, -9, 7});
  add_box(wall, {-30, -7, 0}, {30, -6.5, 2.5});
  return {road, grass, wood, wall};
}

void write_obj(const std::filesystem::path& path, const std::vector<Part>& parts) {
  std::ofstream mtl(path.parent_path() / "scene.mtl");
  std::ofstream obj(path);
  obj << "mtllib scene.mtl\n";  // no o or g lines: one group, no names
  int first = 1;
  for (const auto& part : parts) {
    mtl << "newmtl " << part.material << "\nKd 0.5 0.5 0.5\n";
    obj << "usemtl " << part.material << "\n";
    for (const auto& v : part.vertices)
      obj << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << "\n";
    for (const auto& t : part.triangles)
      obj << "f " << first + t[0] << ' ' << first + t[1] << ' ' << first + t[2] << "\n";
    first += static_cast<int>(part.vertices.size());
  }
}

/// glTF 2.0, y up ((x, y, z) -> (x, z, -y)), one node per part with names as exporters make them.
void write_gltf(const std::filesystem::path& path, const std::vector<Part>& parts) {
  const char* names[] = {"Plane", "Plane.001", "Cube.004", "Object_12"};
  std::string bin;
  nlohmann::json views = nlohmann::json::array(), accessors = nlohmann::json::array();
  nlohmann::json meshes = nlohmann::json::array(), nodes = nlohmann::json::array();
  nlohmann::json materials = nlohmann::json::array(), roots = nlohmann::json::array();
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const Part& part = parts[i];
    std::vector<float> positions;
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
    for (const auto& v : part.vertices) {
      const Eigen::Vector3f g(static_cast<float>(v.x()), static_cast<float>(v.z()),
                              static_cast<float>(-v.y()));
      positions.insert(positions.end(), {g.x(), g.y(), g.z()});
      lo = lo.cwiseMin(g);
      hi = hi.cwiseMax(g);
    }
    std::vector<std::uint32_t> indices;
    for (const auto& t : part.triangles)
      for (int k : t) indices.push_back(static_cast<std::uint32_t>(k));
    const auto append = [&](const void* data, std::size_t bytes) {
      const std::size_t offset = bin.size();
      bin.append(static_cast<const char*>(data), bytes);
      views.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}});
      return views.size() - 1;
    };
    const auto pv = append(positions.data(), positions.size() * sizeof(float));
    const auto iv = append(indices.data(), indices.size() * sizeof(std::uint32_t));
    accessors.push_back({{"bufferView", pv},
                         {"componentType", 5126},
                         {"count", part.vertices.size()},
                         {"type", "VEC3"},
                         {"min", {lo.x(), lo.y(), lo.z()}},
                         {"max", {hi.x(), hi.y(), hi.z()}}});
    accessors.push_back({{"bufferView", iv},
                         {"componentType", 5125},
                         {"count", indices.size()},
                         {"type", "SCALAR"}});
    materials.push_back({{"name", part.material}});
    meshes.push_back({{"name", "mesh" + std::to_string(i)},
                      {"primitives",
                       {{{"attributes", {{"POSITION", accessors.size() - 2}}},
                         {"indices", accessors.size() - 1},
                         {"material", i}}}}});
    nodes.push_back({{"name", names[i % 4]}, {"mesh", i}});
    roots.push_back(i);
  }
  std::ofstream(path.parent_path() / "scene.bin", std::ios::binary) << bin;
  const nlohmann::json gltf = {{"asset", {{"version", "2.0"}}},
                               {"buffers", {{{"byteLength", bin.size()}, {"uri", "scene.bin"}}}},
                               {"bufferViews", views},
                               {"accessors", accessors},
                               {"materials", materials},
                               {"meshes", meshes},
                               {"nodes", nodes},
                               {"scenes", {{{"nodes", roots}}}},
                               {"scene", 0}};
  std::ofstream(path) << gltf.dump(1);
}

/// COLLADA 1.4.1, Z_UP, coordinates in inches with no <unit> (so read as metres: the scenario's
/// scale_to_m says inches).
void write_collada(const std::filesystem::path& path, const std::vector<Part>& parts) {
  constexpr double kInchesPerM = 1 / 0.0254;
  std::ostringstream geometries, materials, effects, nodes;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const Part& part = parts[i];
    const std::string id = "geom" + std::to_string(i);
    std::ostringstream positions, indices;
    for (const auto& v : part.vertices) positions << (v * kInchesPerM).transpose() << ' ';
    for (const auto& t : part.triangles) indices << t[0] << ' ' << t[1] << ' ' << t[2] << ' ';
    effects << "<effect id=\"fx" << i << "\"><profile_COMMON><technique sid=\"c\"><lambert>"
            << "<diffuse><color>0.5 0.5 0.5 1</color></diffuse></lambert></technique>"
            << "</profile_COMMON></effect>\n";
    materials << "<material id=\"mat" << i << "\" name=\"" << part.material
              << "\"><instance_effect url=\"#fx" << i << "\"/></material>\n";
    geometries << "<geometry id=\"" << id << "\"><mesh><source id=\"" << id << "-pos\">"
               << "<float_array id=\"" << id << "-arr\" count=\"" << 3 * part.vertices.size()
               << "\">" << positions.str() << "</float_array><technique_common><accessor source=\"#"
               << id << "-arr\" count=\"" << part.vertices.size()
               << "\" stride=\"3\"><param name=\"X\" type=\"float\"/><param name=\"Y\" "
                  "type=\"float\"/><param name=\"Z\" type=\"float\"/></accessor>"
               << "</technique_common></source><vertices id=\"" << id
               << "-v\"><input semantic=\"POSITION\" source=\"#" << id << "-pos\"/></vertices>"
               << "<triangles material=\"m\" count=\"" << part.triangles.size()
               << "\"><input semantic=\"VERTEX\" source=\"#" << id << "-v\" offset=\"0\"/><p>"
               << indices.str() << "</p></triangles></mesh></geometry>\n";
    nodes << "<node id=\"ID" << 10 + i << "\" name=\"ID" << 10 + i
          << "\"><instance_geometry url=\"#" << id << "\"><bind_material><technique_common>"
          << "<instance_material symbol=\"m\" target=\"#mat" << i << "\"/></technique_common>"
          << "</bind_material></instance_geometry></node>\n";
  }
  std::ofstream(path)
      << "<?xml version=\"1.0\"?>\n<COLLADA xmlns=\"http://www.collada.org/2005/11/"
         "COLLADASchema\" version=\"1.4.1\">\n<asset><up_axis>Z_UP</up_axis></asset>\n"
      << "<library_effects>" << effects.str() << "</library_effects>\n<library_materials>"
      << materials.str() << "</library_materials>\n<library_geometries>" << geometries.str()
      << "</library_geometries>\n<library_visual_scenes><visual_scene id=\"s\">" << nodes.str()
      << "</visual_scene></library_visual_scenes>\n<scene><instance_visual_scene url=\"#s\"/>"
         "</scene>\n</COLLADA>\n";
}

TEST(BringYourOwnMesh, ObjGltfAndColladaSimulateWithNoEditing) {
  const auto parts = outdoor_scene();
  struct Case {
    const char* file;
    void (*write)(const std::filesystem::path&, const std::vector<Part>&);
    const char* scene_extra;
  };
  const Case cases[] = {{"scene.obj", write_obj, ""},
                        {"scene.gltf", write_gltf, ""},
                        {"scene.dae", write_collada, ", scale_to_m: 0.0254"}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.file);
    const auto dir = test::scratch_dir() / c.file;
    std::filesystem::create_directories(dir);
    c.write(dir / c.file, parts);
    const auto scenario = dir / "drive.yaml";
    std::ofstream(scenario) << "scene: {file: " << c.file << c.scene_extra << "}\n"
                            << "route: {waypoints: [[-30, -1.75], [30, -1.75]], closed: false, "
                               "speed_mps: 4}\n";
    // scene info: the drivable area from the geometry (the road and the lawns it touches, not
    // the roofs), and every material resolved by the name table.
    const auto info = test::run_cli("scene info '" + scenario.string() + "'");
    ASSERT_EQ(info.exit_code, 0) << info.output;
    const auto at = info.output.find("drivable ground: ");
    ASSERT_NE(at, std::string::npos) << info.output;
    EXPECT_NEAR(std::stod(info.output.substr(at + 17)), kGroundAreaM2, 1.0) << info.output;
    EXPECT_NE(info.output.find("by geometry"), std::string::npos) << info.output;
    for (const char* resolved :
         {"Road ", "the table's asphalt (alias road)", "GrassMaterial", "the table's grass",
          "WoodPlanksWorn33_3K", "the table's wood", "Concrete", "the table's concrete"})
      EXPECT_NE(info.output.find(resolved), std::string::npos) << resolved << "\n" << info.output;
    EXPECT_EQ(info.output.find("not in the 905 nm name table"), std::string::npos) << info.output;
    // A short drive down the road (the car settles, then speeds up to 4 m/s).
    const auto out = dir / "out";
    const auto r = test::run_cli("simulate '" + scenario.string() + "' -o '" + out.string() +
                                 "' --duration 4");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto manifest = nlohmann::json::parse(test::read_text(out / "manifest.json"));
    EXPECT_EQ(manifest["drive"]["steps_off_surface"].get<int>(), 0);
    EXPECT_GT(manifest["drive"]["distance_m"].get<double>(), 5.0);
    EXPECT_GT(manifest["lidar"]["packets"].get<int>(), 13000);  // 4 s at 3472 packets/s
  }
}

}  // namespace
}  // namespace zenea
