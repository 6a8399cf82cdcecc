#include "scenes/scene_loader.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::scenes {
namespace {

using ::testing::HasSubstr;

std::filesystem::path write(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// World-frame corners of every triangle of every instance.
std::vector<Eigen::Vector3d> world_corners(const Scene& scene) {
  std::vector<Eigen::Vector3d> corners;
  for (const auto& instance : scene.instances) {
    const Mesh& mesh = scene.meshes[instance.mesh];
    for (const auto& triangle : mesh.triangles) {
      for (int c = 0; c < 3; ++c) {
        corners.push_back(instance.T_world_mesh * mesh.vertices_m[triangle[c]].cast<double>());
      }
    }
  }
  return corners;
}

std::size_t triangle_count(const Scene& scene) { return world_corners(scene).size() / 3; }

std::string load_error(const std::filesystem::path& path) {
  try {
    load_scene(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no InputError";
}

// A one-triangle glTF (y up) whose mesh is used by two nodes, 3 m apart along x, 2 m up (y).
std::filesystem::path write_gltf_fixture(const std::filesystem::path& dir, float nan_x = 0.0f,
                                         const std::string& material = "asphalt") {
  const float positions[9] = {nan_x, 0, 0, 1, 0, 0, 0, 0, -1};  // flat in glTF's xz plane
  const std::uint16_t indices[3] = {0, 1, 2};
  std::string bin(sizeof positions + 8, '\0');
  std::memcpy(bin.data(), positions, sizeof positions);
  std::memcpy(bin.data() + sizeof positions, indices, sizeof indices);
  write(dir / "tri.bin", bin);
  return write(dir / "tri.gltf", R"({
  "asset": {"version": "2.0"},
  "buffers": [{"byteLength": 44, "uri": "tri.bin"}],
  "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                  {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
  "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                 "min": [0, 0, -1], "max": [1, 0, 0]},
                {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}],
  "materials": [{"name": ")" + material +
                                     R"("}],
  "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1,
                                             "material": 0}]}],
  "nodes": [{"name": "ground.road.drivable.a", "mesh": 0, "translation": [0, 2, 0]},
            {"name": "b", "mesh": 0, "translation": [3, 2, 0],
             "extras": {"zenea_class": "street_furniture", "zenea_drivable": false}}],
  "scenes": [{"nodes": [0, 1]}], "scene": 0
})");
}

TEST(SceneLoader, GltfSharesTheMeshBetweenNodesAndTurnsYUpIntoZUp) {
  const Scene scene = load_scene(write_gltf_fixture(test::scratch_dir()));
  ASSERT_EQ(scene.meshes.size(), 1u);
  ASSERT_EQ(scene.instances.size(), 2u);
  EXPECT_EQ(scene.instances[0].mesh, scene.instances[1].mesh);
  // glTF (1, 0, 0) + (0, 2, 0) -> ours (1, 0, 2); glTF (0, 0, -1) -> ours (0, 1, 0) + up 2.
  const auto corners = world_corners(scene);
  EXPECT_TRUE(corners[1].isApprox(Eigen::Vector3d(1, 0, 2)));
  EXPECT_TRUE(corners[2].isApprox(Eigen::Vector3d(0, 1, 2)));
  EXPECT_TRUE(corners[4].isApprox(Eigen::Vector3d(4, 0, 2)));
  ASSERT_EQ(scene.objects.size(), 2u);
  EXPECT_EQ(scene.objects[0].semantic, SemanticClass::kGround);
  EXPECT_TRUE(scene.objects[0].drivable);
  EXPECT_EQ(scene.objects[1].semantic, SemanticClass::kStreetFurniture);  // from the extras
  EXPECT_FALSE(scene.objects[1].drivable);
  ASSERT_EQ(scene.materials.size(), 1u);
  EXPECT_DOUBLE_EQ(scene.materials[0].reflectivity_905nm, 0.12);  // asphalt, the name table
  EXPECT_TRUE(scene.warnings.empty());
}

TEST(SceneLoader, UpAxisOptionOverridesTheFormatConvention) {
  SceneLoadConfig config;
  config.up_axis = UpAxis::kZ;
  config.scale_to_m = 2.0;
  const Scene scene = load_scene(write_gltf_fixture(test::scratch_dir()), config);
  EXPECT_TRUE(world_corners(scene)[2].isApprox(Eigen::Vector3d(0, 4, -2)));
}

TEST(SceneLoader, ObjWithMtlTriangulatesAndWarnsAboutUnknownMaterials) {
  const auto dir = test::scratch_dir();
  write(dir / "car.mtl", "newmtl glass\nKd 0.1 0.1 0.1\nnewmtl mystery_goo\nKd 1 0 0\n");
  const auto obj = write(dir / "car.obj",
                         "mtllib car.mtl\n"
                         "o vehicle.car.1\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                         "usemtl glass\nf 1 2 3 4\n"
                         "o blob\nv 0 0 1\nv 1 0 1\nv 0 1 1\nusemtl mystery_goo\nf 5 6 7\n");
  const Scene scene = load_scene(obj);
  EXPECT_EQ(triangle_count(scene), 3u);  // the quad became two triangles
  ASSERT_EQ(scene.objects.size(), 2u);
  EXPECT_EQ(scene.objects[0].semantic, SemanticClass::kVehicle);
  EXPECT_EQ(scene.objects[1].semantic, SemanticClass::kOther);
  // One warning for the unknown material and one for the unlabelled object.
  ASSERT_EQ(scene.warnings.size(), 2u);
  EXPECT_THAT(scene.warnings[0], HasSubstr("mystery_goo"));
  EXPECT_THAT(scene.warnings[1], HasSubstr("'blob'"));
  const auto glass = std::find_if(scene.materials.begin(), scene.materials.end(),
                                  [](const Material& m) { return m.name == "glass"; });
  ASSERT_NE(glass, scene.materials.end());
  EXPECT_DOUBLE_EQ(glass->reflectivity_905nm, 0.05);
  // OBJ has no up axis: z stays z.
  EXPECT_DOUBLE_EQ(world_corners(scene)[6].z(), 1.0);
}

TEST(SceneLoader, PlyTrianglesKeepTheirCoordinates) {
  const auto ply = write(test::scratch_dir() / "quad.ply",
                         "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                         "property float y\nproperty float z\nelement face 1\n"
                         "property list uchar int vertex_indices\nend_header\n"
                         "0 0 5\n2 0 5\n2 2 5\n0 2 5\n4 0 1 2 3\n");
  const Scene scene = load_scene(ply);
  EXPECT_EQ(triangle_count(scene), 2u);
  for (const auto& corner : world_corners(scene)) EXPECT_DOUBLE_EQ(corner.z(), 5.0);
  EXPECT_EQ(scene.warnings.size(), 2u);  // default material, unlabelled object
}

// An ASCII PLY of three vertices and one face written as `face_line`.
std::string ascii_ply_triangle(const std::string& face_line) {
  return "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
         "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
         "end_header\n0 0 0\n1 0 0\n0 1 0\n" +
         face_line + "\n";
}

TEST(SceneLoader, AFileIsReadOnlyByTheImportersOfItsExtension) {
  // Assimp would hand a .gltf its glTF importers refuse to every other importer: PLY text
  // reached the PLY importer, which hangs on a header without end_header (found by scene_fuzz).
  const auto ply_text = write(test::scratch_dir() / "triangle.gltf", ascii_ply_triangle("3 0 1 2"));
  EXPECT_THAT(load_error(ply_text), HasSubstr("triangle.gltf: assimp cannot read it"));
}

TEST(SceneLoader, AFaceWithoutIndicesIsRefusedBeforeTriangulation) {
  // "@3" is no count: assimp's PLY importer made a face of no indices, and its triangulation
  // aborted the process on it (found by scene_fuzz).
  const auto ply = write(test::scratch_dir() / "no_count.ply", ascii_ply_triangle("@3 0 1 2"));
  EXPECT_THAT(load_error(ply), HasSubstr("no_count.ply: mesh 0 face 0 has no vertex indices"));
}

TEST(SceneLoader, StlAsciiLoads) {
  const auto stl = write(test::scratch_dir() / "tri.stl",
                         "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                         "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n");
  const Scene scene = load_scene(stl);
  EXPECT_EQ(triangle_count(scene), 1u);
  EXPECT_TRUE(world_corners(scene)[2].isApprox(Eigen::Vector3d(0, 1, 0)));
}

TEST(SceneLoader, ColladaUsesNodeNamesUnitsAndInstances) {
  // Z_UP in centimetres: assimp turns it into y up metres, the loader back into z up.
  const auto dae = write(test::scratch_dir() / "signs.dae", R"(<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
 <asset><unit name="centimeter" meter="0.01"/><up_axis>Z_UP</up_axis></asset>
 <library_effects><effect id="fx"><profile_COMMON><technique sid="c"><lambert><diffuse>
  <color>0.5 0.5 0.5 1</color></diffuse></lambert></technique></profile_COMMON></effect>
 </library_effects>
 <library_materials><material id="paint" name="white_paint"><instance_effect url="#fx"/>
 </material></library_materials>
 <library_geometries><geometry id="tri" name="tri"><mesh>
  <source id="pos"><float_array id="pos-array" count="9">0 0 100 100 0 100 0 100 100</float_array>
   <technique_common><accessor source="#pos-array" count="3" stride="3"><param name="X"
    type="float"/><param name="Y" type="float"/><param name="Z" type="float"/></accessor>
   </technique_common></source>
  <vertices id="verts"><input semantic="POSITION" source="#pos"/></vertices>
  <triangles material="m" count="1"><input semantic="VERTEX" source="#verts" offset="0"/>
   <p>0 1 2</p></triangles></mesh></geometry></library_geometries>
 <library_visual_scenes><visual_scene id="scene">
  <node id="a" name="street_furniture.sign.1"><instance_geometry url="#tri"><bind_material>
   <technique_common><instance_material symbol="m" target="#paint"/></technique_common>
   </bind_material></instance_geometry></node>
  <node id="b" name="street_furniture.sign.2"><translate>500 0 0</translate>
   <instance_geometry url="#tri"><bind_material><technique_common><instance_material
   symbol="m" target="#paint"/></technique_common></bind_material></instance_geometry></node>
 </visual_scene></library_visual_scenes>
 <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
)");
  const Scene scene = load_scene(dae);
  ASSERT_EQ(scene.instances.size(), 2u);
  EXPECT_EQ(scene.meshes.size(), 1u);
  EXPECT_EQ(scene.objects[1].name, "street_furniture.sign.2");
  EXPECT_EQ(scene.objects[1].semantic, SemanticClass::kStreetFurniture);
  const auto corners = world_corners(scene);
  EXPECT_TRUE(corners[1].isApprox(Eigen::Vector3d(1, 0, 1), 1e-6));
  EXPECT_TRUE(corners[4].isApprox(Eigen::Vector3d(6, 0, 1), 1e-6));
  EXPECT_DOUBLE_EQ(scene.materials.at(0).reflectivity_905nm, 0.70);
}

TEST(SceneLoader, ScaledNodesAreBakedIntoTheirOwnMesh) {
  const auto obj = write(test::scratch_dir() / "t.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  SceneLoadConfig config;
  config.scale_to_m = 0.5;
  const Scene scene = load_scene(obj, config);
  EXPECT_TRUE(scene.instances[0].T_world_mesh.linear().isIdentity());
  EXPECT_TRUE(world_corners(scene)[1].isApprox(Eigen::Vector3d(0.5, 0, 0)));
}

TEST(SceneLoader, BadFilesNameTheFileAndTheProblem) {
  const auto dir = test::scratch_dir();
  EXPECT_THAT(load_error(dir / "missing.glb"), HasSubstr("missing.glb: does not exist"));
  EXPECT_THAT(load_error(dir), HasSubstr("is not a regular file"));
  EXPECT_THAT(load_error(write(dir / "scene.xyz", "hello")),
              HasSubstr("unsupported format '.xyz'"));
  EXPECT_THAT(load_error(write(dir / "broken.glb", "glTF this is not a binary glTF")),
              HasSubstr("broken.glb: assimp cannot read it"));
  EXPECT_THAT(load_error(write(dir / "line.obj", "v 0 0 0\nv 1 0 0\nl 1 2\n")),
              HasSubstr("line.obj: the file holds no triangles"));
  EXPECT_THAT(load_error(write_gltf_fixture(dir, std::numeric_limits<float>::quiet_NaN())),
              HasSubstr("tri.gltf: mesh 'tri' vertex 0 is not finite"));
  EXPECT_THAT(load_error(write_gltf_fixture(dir, 0.0f, "asphalt@1.5")),
              HasSubstr("'asphalt@1.5': the suffix after '@' must be a reflectivity in [0, 1]"));
}

TEST(SceneLoader, AFileOnWhichAssimpCrashesIsAnErrorNamingIt) {
  // Debian's assimp parses glTF's JSON recursively: nesting this deep overflows its stack (the
  // process died of SIGSEGV before the import ran in a child process of its own). Under the
  // sanitizers the child reports the overflow and exits instead.
  const auto deep =
      write(test::scratch_dir() / "deep.gltf",
            "{\"asset\":" + std::string(300'000, '[') + std::string(300'000, ']') + "}");
  const std::string error = load_error(deep);
  EXPECT_THAT(error, HasSubstr("deep.gltf: assimp cannot read it: its importer"));
  EXPECT_THAT(error, HasSubstr("the file is malformed"));
  // The process that asked is whole: the next file loads.
  EXPECT_EQ(load_scene(write(test::scratch_dir() / "t.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"))
                .instances.size(),
            1u);
}

TEST(SceneLoader, PlyHeadersAndCountsTheFileCannotHoldAreRefusedBeforeAssimpTrustsThem) {
  // Assimp 5.2 loops over every instance a PLY header announces, past the end of the file, and
  // sizes a list by its count before reading it: each of these would keep it busy for minutes
  // or ask for gigabytes.
  const auto dir = test::scratch_dir();
  // Found by scene_fuzz (its seed corpus keeps it, after the byte that picks the extension): a
  // header whose end_header is misspelt kept assimp re-reading the end of the file for ever.
  const std::string found = test::read_text(
      test::source_dir("tests/fuzz/corpus/scene_fuzz/header_without_end_header.ply"));
  EXPECT_THAT(load_error(write(dir / "fuzz.ply", found.substr(1))),
              HasSubstr("fuzz.ply: PLY header has no end_header line"));
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\n";
  EXPECT_THAT(load_error(write(dir / "count.ply",
                               "ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty "
                               "float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n")),
              HasSubstr("count.ply: PLY element 'vertex': the header announces 4000000000 "
                        "instances, the file ends after 1"));
  EXPECT_THAT(load_error(write(dir / "list.ply",
                               header + "element face 1\nproperty list uint int vertex_indices\n"
                                        "end_header\n0 0 0\n1 0 0\n0 1 0\n4000000000 0 1 2\n")),
              HasSubstr("list.ply: PLY element 'face' 0: a list of 4000000000 items"));
  EXPECT_THAT(load_error(write(dir / "negative.ply",
                               header + "element face 1\nproperty list int int vertex_indices\n"
                                        "end_header\n0 0 0\n1 0 0\n0 1 0\n-3 0 1 2\n")),
              HasSubstr("negative.ply: PLY element 'face' 0: a list of 4294967293 items"));
  EXPECT_THAT(load_error(write(dir / "empty_element.ply",
                               "ply\nformat binary_little_endian 1.0\nelement nothing "
                               "4000000000\nend_header\n")),
              HasSubstr("element 'nothing' has 4000000000 instances but no properties"));
  std::string binary =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty "
      "float y\nproperty float z\nelement face 1\nproperty list uint int vertex_indices\n"
      "end_header\n";
  binary.append(12, '\0');
  binary.append("\xf0\xff\xff\xff", 4);  // 4294967280 indices
  EXPECT_THAT(load_error(write(dir / "binary_list.ply", binary)),
              HasSubstr("binary_list.ply: PLY element 'face' 0: a list of 4294967280 items"));
  binary.resize(binary.size() - 8);  // cut inside the vertex
  EXPECT_THAT(load_error(write(dir / "binary_cut.ply", binary)),
              HasSubstr("binary_cut.ply: PLY element 'vertex': the header announces 1 "
                        "instances of 12 bytes, 8 bytes follow"));
  // A good binary mesh passes the check and loads.
  std::string good =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty "
      "float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
      "end_header\n";
  const float corners[9] = {0, 0, 2, 1, 0, 2, 0, 1, 2};
  good.append(reinterpret_cast<const char*>(corners), sizeof(corners));
  const std::int32_t indices[3] = {0, 1, 2};
  good.push_back('\3');
  good.append(reinterpret_cast<const char*>(indices), sizeof(indices));
  const Scene scene = load_scene(write(dir / "good.ply", good));
  EXPECT_EQ(triangle_count(scene), 1u);
}

TEST(SceneLoader, ConfigIsValidated) {
  SceneLoadConfig config;
  config.scale_to_m = 0;
  EXPECT_THROW(config.validate(), ConfigError);
  EXPECT_EQ(up_axis_from_string("y"), UpAxis::kY);
  EXPECT_THROW(up_axis_from_string("x"), ConfigError);
}

TEST(ObjectNames, ClassComesFromTheFirstWordAndDrivableFromAnyWord) {
  EXPECT_EQ(parse_object_name("Vegetation.Tree.003").semantic, SemanticClass::kVegetation);
  EXPECT_TRUE(parse_object_name("ground.road.drivable.north").drivable);
  EXPECT_FALSE(parse_object_name("ground.sidewalk").drivable);
  EXPECT_FALSE(parse_object_name("Cube.001").has_class);
  const SceneObject car{"my car", SemanticClass::kVehicle, false};
  EXPECT_EQ(encode_object_name(car), "vehicle.my car");
  const SceneObject road{"road.north", SemanticClass::kGround, true};
  EXPECT_EQ(encode_object_name(road), "ground.road.north.drivable");
  const SceneObject named{"building.facade.2", SemanticClass::kBuilding, false};
  EXPECT_EQ(encode_object_name(named), named.name);
}

}  // namespace
}  // namespace zenea::scenes
