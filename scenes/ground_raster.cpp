#include "scenes/ground_raster.hpp"

#include <cmath>

namespace zenea::scenes {

GroundRaster::GroundRaster(const Eigen::AlignedBox2d& extent_m, double cell_m,
                           const GroundPaint& initial)
    : extent_m_(extent_m),
      cell_m_(cell_m),
      nx_(static_cast<int>(std::ceil(extent_m.sizes().x() / cell_m - 1e-9))),
      ny_(static_cast<int>(std::ceil(extent_m.sizes().y() / cell_m - 1e-9))),
      layer_(static_cast<std::size_t>(nx_) * ny_, initial.layer.value_or(0)),
      material_(layer_.size(), initial.material.value_or(0)),
      height_m_(layer_.size(), initial.height_m.value_or(0.0f)) {
  extent_m_.max() = extent_m_.min() + Eigen::Vector2d(nx_ * cell_m_, ny_ * cell_m_);
}

std::optional<std::size_t> GroundRaster::cell_of(const Eigen::Vector2d& p_m) const {
  const Eigen::Vector2d local = (p_m - extent_m_.min()) / cell_m_;
  const int i = static_cast<int>(std::floor(local.x()));
  const int j = static_cast<int>(std::floor(local.y()));
  if (i < 0 || j < 0 || i >= nx_ || j >= ny_) return std::nullopt;
  return index(i, j);
}

void GroundRaster::paint_where(
    const Eigen::AlignedBox2d& box_m, const GroundPaint& paint,
    const std::function<bool(std::size_t, const Eigen::Vector2d&)>& inside) {
  const Eigen::Vector2d lo = (box_m.min() - extent_m_.min()) / cell_m_;
  const Eigen::Vector2d hi = (box_m.max() - extent_m_.min()) / cell_m_;
  // Cells whose centre (i + 0.5) lies in [lo, hi].
  const int i0 = std::max(0, static_cast<int>(std::ceil(lo.x() - 0.5)));
  const int j0 = std::max(0, static_cast<int>(std::ceil(lo.y() - 0.5)));
  const int i1 = std::min(nx_ - 1, static_cast<int>(std::floor(hi.x() - 0.5)));
  const int j1 = std::min(ny_ - 1, static_cast<int>(std::floor(hi.y() - 0.5)));
  for (int j = j0; j <= j1; ++j) {
    for (int i = i0; i <= i1; ++i) {
      const std::size_t c = index(i, j);
      const Eigen::Vector2d centre(x(i) + 0.5 * cell_m_, y(j) + 0.5 * cell_m_);
      if (!inside(c, centre)) continue;
      if (paint.layer) layer_[c] = *paint.layer;
      if (paint.material) material_[c] = *paint.material;
      if (paint.height_m) height_m_[c] = *paint.height_m;
    }
  }
}

void GroundRaster::paint(const Eigen::AlignedBox2d& box_m, const GroundPaint& paint,
                         const std::function<bool(const Eigen::Vector2d&)>& inside) {
  paint_where(box_m, paint,
              [&](std::size_t, const Eigen::Vector2d& p) { return !inside || inside(p); });
}

void GroundRaster::paint_on(std::uint8_t layer, const Eigen::AlignedBox2d& box_m,
                            const GroundPaint& paint,
                            const std::function<bool(const Eigen::Vector2d&)>& inside) {
  paint_where(box_m, paint, [&](std::size_t c, const Eigen::Vector2d& p) {
    return layer_[c] == layer && (!inside || inside(p));
  });
}

std::uint8_t GroundRaster::layer_at(const Eigen::Vector2d& p_m) const {
  const auto c = cell_of(p_m);
  return c ? layer_[*c] : std::uint8_t{255};
}

std::uint32_t GroundRaster::material_at(const Eigen::Vector2d& p_m) const {
  const auto c = cell_of(p_m);
  return c ? material_[*c] : 0;
}

float GroundRaster::height_at(const Eigen::Vector2d& p_m) const {
  const auto c = cell_of(p_m);
  return c ? height_m_[*c] : 0.0f;
}

void GroundRaster::emit(SceneBuilder& builder, const std::vector<SceneObject>& layers) const {
  std::vector<MeshBuilder> meshes;
  meshes.reserve(layers.size());
  for (const auto& layer : layers) meshes.emplace_back(layer.name);
  const auto same = [&](std::size_t a, std::size_t b) {
    return layer_[a] == layer_[b] && material_[a] == material_[b] && height_m_[a] == height_m_[b];
  };
  // Tops: runs of equal cells along x.
  for (int j = 0; j < ny_; ++j) {
    for (int i = 0; i < nx_;) {
      const std::size_t c = index(i, j);
      int end = i + 1;
      while (end < nx_ && same(c, index(end, j))) ++end;
      const double h = height_m_[c];
      meshes.at(layer_[c]).quad({x(i), y(j), h}, {x(end), y(j), h}, {x(end), y(j + 1), h},
                                {x(i), y(j + 1), h}, material_[c]);
      i = end;
    }
  }
  // Step faces between neighbours a (lower coordinate) and b, facing the lower cell; runs of equal
  // steps along the boundary are merged. `along` walks the boundary, `across` picks the pair.
  const auto steps = [&](bool x_boundary) {
    const int boundaries = x_boundary ? nx_ - 1 : ny_ - 1;
    const int length = x_boundary ? ny_ : nx_;
    for (int k = 0; k < boundaries; ++k) {
      const auto pair = [&](int s) {
        return x_boundary ? std::pair{index(k, s), index(k + 1, s)}
                          : std::pair{index(s, k), index(s, k + 1)};
      };
      for (int s = 0; s < length;) {
        const auto [a, b] = pair(s);
        if (height_m_[a] == height_m_[b]) {
          ++s;
          continue;
        }
        const std::size_t high = height_m_[a] > height_m_[b] ? a : b;
        const std::size_t low = high == a ? b : a;
        int end = s + 1;
        while (end < length) {
          const auto [a2, b2] = pair(end);
          const std::size_t high2 = height_m_[a2] > height_m_[b2] ? a2 : b2;
          const std::size_t low2 = high2 == a2 ? b2 : a2;
          if ((high2 == a2) != (high == a) || !same(high, high2) ||
              height_m_[low] != height_m_[low2]) {
            break;
          }
          ++end;
        }
        const double lo = height_m_[low], hi = height_m_[high];
        const double edge = x_boundary ? x(k + 1) : y(k + 1);
        const double s0 = x_boundary ? y(s) : x(s);
        const double s1 = x_boundary ? y(end) : x(end);
        const auto point = [&](double along, double z) {
          return x_boundary ? Eigen::Vector3d(edge, along, z) : Eigen::Vector3d(along, edge, z);
        };
        // Facing +x (or +y) when a is higher; the order keeps the face counter-clockwise.
        const bool faces_positive = high == a;
        const bool forward = faces_positive == x_boundary;
        const double first = forward ? s0 : s1, second = forward ? s1 : s0;
        meshes.at(layer_[high])
            .quad(point(first, lo), point(second, lo), point(second, hi), point(first, hi),
                  material_[high]);
        s = end;
      }
    }
  };
  steps(true);
  steps(false);
  for (std::size_t l = 0; l < layers.size(); ++l) {
    if (meshes[l].triangle_count() == 0) continue;
    builder.place(builder.add_mesh(meshes[l].take()), layers[l], Eigen::Isometry3d::Identity());
  }
}

}  // namespace zenea::scenes
