#pragma once
// Reflectivity that varies over a surface, from the file's texture images or vertex colours
// (docs/materials.md, "Textures and vertex colours"): the luminance of a texture (OpenCV reads
// the image) averaged over each triangle, relative to the texture's mean, scales the material's
// 905 nm value; large triangles are first split by longest-edge bisection so that the variation
// is resolved at a chosen cell size. Used by the scene loader.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <vector>

namespace zenea::scenes {

/// A texture's linear luminance (sRGB decoded; Rec. 709 weights) with an image pyramid, so that
/// the mean over a triangle's footprint is read at the level of the footprint's size.
class LuminanceTexture {
 public:
  /// An image file OpenCV reads (PNG, JPEG, BMP, PPM, ...); nullopt if it cannot.
  static std::optional<LuminanceTexture> from_file(const std::filesystem::path& path);
  /// An encoded image in memory (a glTF's embedded PNG or JPEG).
  static std::optional<LuminanceTexture> from_encoded(std::span<const std::uint8_t> bytes);
  /// Raw 8-bit BGRA texels, row 0 at the top.
  static LuminanceTexture from_bgra(int width, int height, const std::uint8_t* texels);

  LuminanceTexture(LuminanceTexture&&) noexcept;
  LuminanceTexture& operator=(LuminanceTexture&&) noexcept;
  ~LuminanceTexture();

  double mean() const { return mean_; }
  /// Mean luminance over the triangle with texture coordinates `uv` (OpenGL convention: v up,
  /// the image repeating outside [0, 1]).
  double mean_over(const std::array<Eigen::Vector2d, 3>& uv) const;

  struct Pyramid;  // the levels, in the .cpp

 private:
  explicit LuminanceTexture(std::unique_ptr<Pyramid> pyramid);
  std::unique_ptr<Pyramid> pyramid_;
  double mean_ = 0.0;
};

/// Linear luminance of an 8-bit sRGB colour, 0..1.
double srgb_luminance(double red, double green, double blue);

/// A triangle mesh with per-vertex texture coordinates, for refinement.
struct TexturedMesh {
  std::vector<Eigen::Vector3f> vertices_m;
  std::vector<Eigen::Vector2d> uv;  // one per vertex
  std::vector<Eigen::Vector3i> triangles;
};

/// Splits the longest edge of the mesh, everywhere it occurs (triangles sharing it by position
/// are split at the same midpoint, so no crack opens), until no edge is longer than
/// `max_edge_m` or the mesh has `max_triangles`. Returns false if the budget stopped it.
bool refine_longest_edges(TexturedMesh& mesh, double max_edge_m, std::size_t max_triangles);

}  // namespace zenea::scenes
