#include "scenes/texture_reflectivity.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <map>

#include "scenes/scene_loader.hpp"
#include "sensor_model/errors.hpp"
#include "tests/test_support.hpp"

namespace zenea::scenes {
namespace {

using ::testing::HasSubstr;

std::filesystem::path write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

/// A binary PPM (OpenCV reads it) of `width` x `height`: grey `left` on the left half of the
/// image, `right` on the right half.
void write_ppm(const std::filesystem::path& path, int width, int height, int left, int right) {
  std::ofstream out(path, std::ios::binary);
  out << "P6\n" << width << ' ' << height << "\n255\n";
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < 3; ++c) out.put(static_cast<char>(x < width / 2 ? left : right));
}

/// Per triangle of the (single-instance) scene: its centroid's x and its reflectivity.
std::vector<std::pair<double, double>> reflectivity_by_x(const Scene& scene) {
  std::vector<std::pair<double, double>> out;
  for (const auto& instance : scene.instances) {
    const Mesh& mesh = scene.meshes[instance.mesh];
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      double x = 0;
      for (int c = 0; c < 3; ++c)
        x += (instance.T_world_mesh * mesh.vertices_m[mesh.triangles[t][c]].cast<double>()).x();
      out.emplace_back(x / 3, scene.materials[mesh.material_of_triangle[t]].reflectivity_905nm);
    }
  }
  return out;
}

TEST(TextureReflectivity, RefinementSplitsSharedEdgesWithoutCracks) {
  TexturedMesh mesh;
  mesh.vertices_m = {{0, 0, 0}, {10, 0, 0}, {10, 10, 0}, {0, 10, 0}};
  mesh.uv = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  ASSERT_TRUE(refine_longest_edges(mesh, 1.0, 100000));
  double area = 0;
  std::map<std::pair<std::array<float, 3>, std::array<float, 3>>, int> uses;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f a = mesh.vertices_m[t[0]], b = mesh.vertices_m[t[1]],
                          c = mesh.vertices_m[t[2]];
    area += 0.5 * (b - a).cross(c - a).z();  // counter-clockwise kept: positive
    for (int e = 0; e < 3; ++e) {
      const Eigen::Vector3f p = mesh.vertices_m[t[e]], q = mesh.vertices_m[t[(e + 1) % 3]];
      EXPECT_LE((p - q).norm(), 1.0f + 1e-5f);
      std::array<float, 3> u{p.x(), p.y(), p.z()}, v{q.x(), q.y(), q.z()};
      uses[std::minmax(u, v)]++;
    }
  }
  EXPECT_NEAR(area, 100.0, 1e-3);
  // Every inner edge is shared by two triangles; the boundary edges add up to the square's 40 m.
  double boundary_m = 0;
  for (const auto& [edge, count] : uses) {
    EXPECT_LE(count, 2);
    if (count == 1)
      boundary_m +=
          (Eigen::Vector3f(edge.first.data()) - Eigen::Vector3f(edge.second.data())).norm();
  }
  EXPECT_NEAR(boundary_m, 40.0, 1e-3);
  // The texture coordinates follow the positions.
  for (std::size_t v = 0; v < mesh.vertices_m.size(); ++v)
    EXPECT_TRUE(mesh.uv[v].isApprox(mesh.vertices_m[v].head<2>().cast<double>() / 10, 1e-6));
  // A budget stops it.
  TexturedMesh square;
  square.vertices_m = {{0, 0, 0}, {10, 0, 0}, {10, 10, 0}, {0, 10, 0}};
  square.uv = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  square.triangles = {{0, 1, 2}, {0, 2, 3}};
  EXPECT_FALSE(refine_longest_edges(square, 0.1, 50));
  EXPECT_LE(square.triangles.size(), 52u);
}

TEST(TextureReflectivity, MeanOverATriangleReadsItsPartOfTheImage) {
  std::vector<std::uint8_t> texels;  // BGRA, 16 x 1: black on the left half, white on the right
  for (int x = 0; x < 16; ++x)
    for (int c = 0; c < 4; ++c) texels.push_back(x < 8 && c < 3 ? 0 : 255);
  const auto texture = LuminanceTexture::from_bgra(16, 1, texels.data());
  EXPECT_NEAR(texture.mean(), 0.5, 1e-6);
  EXPECT_NEAR(texture.mean_over({{{0.05, 0.2}, {0.2, 0.2}, {0.1, 0.8}}}), 0.0, 0.05);
  EXPECT_NEAR(texture.mean_over({{{0.8, 0.2}, {0.95, 0.2}, {0.9, 0.8}}}), 1.0, 0.05);
  EXPECT_NEAR(srgb_luminance(1, 1, 1), 1.0, 1e-9);
  EXPECT_NEAR(srgb_luminance(0.5, 0.5, 0.5), 0.216, 0.001);  // sRGB 128 is 21.6 % linear
}

// An 8 m ground quad textured dark on its left half and bright on its right: the asphalt's
// 0.12 scaled by each triangle's luminance relative to the texture's mean.
TEST(TextureReflectivity, LoaderScalesTheMaterialByItsTexture) {
  const auto dir = test::scratch_dir();
  write_ppm(dir / "road.ppm", 16, 16, 60, 200);
  write_text(dir / "road.mtl", "newmtl Asphalt\nKd 1 1 1\nmap_Kd road.ppm\n");
  const auto obj =
      write_text(dir / "road.obj",
                 "mtllib road.mtl\no ground.road\nv -4 -4 0\nv 4 -4 0\nv 4 4 0\nv -4 4 0\n"
                 "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl Asphalt\nf 1/1 2/2 3/3 4/4\n");
  SceneLoadConfig config;
  config.texture_cell_m = 0.5;
  const Scene scene = load_scene(obj, config);
  EXPECT_TRUE(scene.warnings.empty());
  double dark = 0, bright = 0, n_dark = 0, n_bright = 0;
  for (const auto& [x, reflectivity] : reflectivity_by_x(scene)) {
    if (x < -0.5) dark += reflectivity, ++n_dark;
    if (x > 0.5) bright += reflectivity, ++n_bright;
  }
  ASSERT_GT(n_dark, 10);
  ASSERT_GT(n_bright, 10);
  // Linear luminances 0.045 and 0.578 about their mean 0.31: factors 0.14 and 1.86.
  EXPECT_NEAR(dark / n_dark, 0.12 * 0.045 / 0.311, 0.011);
  EXPECT_NEAR(bright / n_bright, 0.12 * 0.578 / 0.311, 0.011);
  ASSERT_FALSE(scene.material_origins.empty());
  EXPECT_THAT(scene.material_origins.back(), HasSubstr("scaled by its texture road.ppm"));
}

TEST(TextureReflectivity, AMissingTextureWarnsAndKeepsTheNamesValue) {
  const auto dir = test::scratch_dir();
  write_text(dir / "road.mtl", "newmtl Asphalt\nKd 1 1 1\nmap_Kd gone.png\n");
  const auto obj =
      write_text(dir / "road.obj",
                 "mtllib road.mtl\no ground.road\nv -4 -4 0\nv 4 -4 0\nv 4 4 0\nv -4 4 0\n"
                 "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl Asphalt\nf 1/1 2/2 3/3 4/4\n");
  const Scene scene = load_scene(obj);
  ASSERT_EQ(scene.warnings.size(), 1u);
  EXPECT_THAT(scene.warnings[0], HasSubstr("'gone.png' cannot be read"));
  for (const auto& [x, reflectivity] : reflectivity_by_x(scene))
    EXPECT_DOUBLE_EQ(reflectivity, 0.12);
}

// Vertex colours (a PLY's red, green, blue): each triangle's mean luminance relative to the
// area-weighted mean scales the material's value.
TEST(TextureReflectivity, VertexColoursScaleTheMaterial) {
  const auto dir = test::scratch_dir();
  const auto ply = write_text(dir / "ground.ply",
                              "ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\n"
                              "property float y\nproperty float z\nproperty uchar red\n"
                              "property uchar green\nproperty uchar blue\nelement face 2\n"
                              "property list uchar int vertex_indices\nend_header\n"
                              "-3 0 0 60 60 60\n-1 0 0 60 60 60\n-2 1 0 60 60 60\n"
                              "1 0 0 200 200 200\n3 0 0 200 200 200\n2 1 0 200 200 200\n"
                              "3 0 1 2\n3 3 4 5\n");
  const Scene scene = load_scene(ply);
  const auto by_x = reflectivity_by_x(scene);
  ASSERT_EQ(by_x.size(), 2u);
  const double left = by_x[0].first < 0 ? by_x[0].second : by_x[1].second;
  const double right = by_x[0].first < 0 ? by_x[1].second : by_x[0].second;
  EXPECT_GT(right, 5 * left);
  EXPECT_NEAR((left + right) / 2, 0.3, 0.01);  // equal areas: the default's 0.3 on average
}

// A scenario's material rules come before the name: first match wins, a table name or a value.
TEST(TextureReflectivity, MaterialRulesOverrideTheName) {
  const auto dir = test::scratch_dir();
  write_text(dir / "m.mtl", "newmtl RoadArrow\nKd 1 1 1\nnewmtl Panel_07\nKd 1 1 1\n");
  const auto obj = write_text(dir / "m.obj",
                              "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nusemtl RoadArrow\n"
                              "f 1 2 3\nusemtl Panel_07\nf 1 2 4\n");
  SceneLoadConfig config;
  config.materials = {{"*Arrow", "white_paint"}, {"Panel*", "0.6+retro"}, {"Road*", "asphalt"}};
  const Scene scene = load_scene(obj, config);
  std::map<std::string, Material> by_name;
  for (const auto& m : scene.materials) by_name[m.name] = m;
  EXPECT_DOUBLE_EQ(by_name.at("RoadArrow").reflectivity_905nm, 0.70);
  EXPECT_DOUBLE_EQ(by_name.at("Panel_07").reflectivity_905nm, 0.6);
  EXPECT_TRUE(by_name.at("Panel_07").retroreflective);
  EXPECT_THAT(scene.material_origins[0], HasSubstr("the scenario's rule \"*Arrow\""));
  SceneLoadConfig bad;
  bad.materials = {{"Road*", "unobtainium"}};
  EXPECT_THROW(bad.validate(), ConfigError);
}

}  // namespace
}  // namespace zenea::scenes
