#pragma once
// The generators' ground: a raster of square cells, each with a layer (which ground object it
// belongs to), a material and a height. Painting it with shapes gives the ground the intensity
// texture of a real street (markings, patches, manholes, tiles); meshing it merges runs of equal
// cells along x into quads and adds the vertical faces (curbs, grass edges) where heights step.

#include <Eigen/Geometry>
#include <functional>
#include <optional>

#include "scenes/mesh_builder.hpp"

namespace zenea::scenes {

struct GroundPaint {
  std::optional<std::uint8_t> layer = std::nullopt;
  std::optional<std::uint32_t> material = std::nullopt;
  std::optional<float> height_m = std::nullopt;
};

class GroundRaster {
 public:
  /// Cells of `cell_m` from `extent_m.min()`, enough to cover the extent.
  GroundRaster(const Eigen::AlignedBox2d& extent_m, double cell_m, const GroundPaint& initial);

  /// Paints the cells whose centres lie in `box_m` and satisfy `inside` (if given).
  void paint(const Eigen::AlignedBox2d& box_m, const GroundPaint& paint,
             const std::function<bool(const Eigen::Vector2d&)>& inside = {});
  /// Paints only cells currently on `layer` (markings stay on the street).
  void paint_on(std::uint8_t layer, const Eigen::AlignedBox2d& box_m, const GroundPaint& paint,
                const std::function<bool(const Eigen::Vector2d&)>& inside = {});

  std::uint8_t layer_at(const Eigen::Vector2d& p_m) const;
  std::uint32_t material_at(const Eigen::Vector2d& p_m) const;
  float height_at(const Eigen::Vector2d& p_m) const;
  const Eigen::AlignedBox2d& extent() const { return extent_m_; }

  /// One Mesh per layer (tops and vertical step faces; a step face belongs to the higher cell),
  /// placed at identity as `layers[l]`. Layers without cells are skipped.
  void emit(SceneBuilder& builder, const std::vector<SceneObject>& layers) const;

 private:
  std::size_t index(int i, int j) const { return static_cast<std::size_t>(j) * nx_ + i; }
  std::optional<std::size_t> cell_of(const Eigen::Vector2d& p_m) const;
  double x(int i) const { return extent_m_.min().x() + i * cell_m_; }
  double y(int j) const { return extent_m_.min().y() + j * cell_m_; }
  void paint_where(const Eigen::AlignedBox2d& box_m, const GroundPaint& paint,
                   const std::function<bool(std::size_t, const Eigen::Vector2d&)>& inside);

  Eigen::AlignedBox2d extent_m_;
  double cell_m_;
  int nx_, ny_;
  std::vector<std::uint8_t> layer_;
  std::vector<std::uint32_t> material_;
  std::vector<float> height_m_;
};

}  // namespace zenea::scenes
