#include "sim/occupancy.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::sim {
namespace {

struct WorldTriangle {
  Eigen::Vector3d a, b, c;
  bool ground = false;
};

std::vector<WorldTriangle> flatten_triangles(const scenes::Scene& scene) {
  std::vector<WorldTriangle> out;
  for (const auto& instance : scene.instances) {
    const auto& mesh = scene.meshes.at(instance.mesh);
    const bool ground = instance.object < scene.objects.size() &&
                        scene.objects[instance.object].semantic == scenes::SemanticClass::kGround;
    for (const auto& t : mesh.triangles) {
      auto world = [&](int k) {
        return Eigen::Vector3d(instance.T_world_mesh * mesh.vertices_m.at(t[k]).cast<double>());
      };
      out.push_back({world(0), world(1), world(2), ground});
    }
  }
  return out;
}

}  // namespace

void OccupancyConfig::validate() const {
  if (!(resolution_m >= 0.01 && resolution_m <= 10))
    throw ConfigError("occupancy.resolution_m: must be in [0.01, 10] m");
  if (!(min_height_m >= 0 && min_height_m < 10))
    throw ConfigError("occupancy.min_height_m: must be in [0, 10) m");
  if (!(max_height_m > min_height_m && max_height_m <= 100))
    throw ConfigError("occupancy.max_height_m: must be in (min_height_m, 100] m");
}

bool OccupancyGrid::cell_of(const Eigen::Vector2d& position_m, int& row, int& col) const {
  const double fx = (position_m.x() - origin_m.x()) / resolution_m;
  const double fy = (position_m.y() - origin_m.y()) / resolution_m;
  if (!(fx >= 0 && fy >= 0 && fx < width && fy < height)) return false;
  col = static_cast<int>(fx);
  row = height - 1 - static_cast<int>(fy);
  return true;
}

OccupancyGrid compute_occupancy(const scenes::Scene& scene, const OccupancyConfig& config) {
  config.validate();
  const auto triangles = flatten_triangles(scene);
  if (triangles.empty()) throw InputError("occupancy: the scene has no triangles");
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const auto& t : triangles)
    for (const auto* v : {&t.a, &t.b, &t.c}) {
      lo = lo.cwiseMin(v->head<2>());
      hi = hi.cwiseMax(v->head<2>());
    }
  OccupancyGrid grid;
  const double res = config.resolution_m;
  // Cell edges on multiples of the resolution, so rasters of one scene line up.
  grid.resolution_m = res;
  grid.origin_m = (lo / res).array().floor() * res;
  grid.width = std::max(1, static_cast<int>(std::ceil((hi.x() - grid.origin_m.x()) / res)));
  grid.height = std::max(1, static_cast<int>(std::ceil((hi.y() - grid.origin_m.y()) / res)));
  const auto n_cells = static_cast<std::size_t>(grid.width) * static_cast<std::size_t>(grid.height);

  // Ground height at each cell centre: the highest ground triangle over it.
  const double none = -std::numeric_limits<double>::infinity();
  std::vector<double> ground_z(n_cells, none);
  double lowest_ground = std::numeric_limits<double>::infinity();
  for (const auto& t : triangles) {
    if (!t.ground) continue;
    const Eigen::Vector2d a = t.a.head<2>(), b = t.b.head<2>(), c = t.c.head<2>();
    const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    if (std::abs(area) < 1e-12) continue;  // vertical faces (curb sides) hold no height
    lowest_ground = std::min({lowest_ground, t.a.z(), t.b.z(), t.c.z()});
    const Eigen::Vector2d tlo = a.cwiseMin(b).cwiseMin(c), thi = a.cwiseMax(b).cwiseMax(c);
    const int c0 =
        std::max(0, static_cast<int>(std::floor((tlo.x() - grid.origin_m.x()) / res - 0.5)));
    const int c1 = std::min(grid.width - 1,
                            static_cast<int>(std::ceil((thi.x() - grid.origin_m.x()) / res - 0.5)));
    const int y0 =
        std::max(0, static_cast<int>(std::floor((tlo.y() - grid.origin_m.y()) / res - 0.5)));
    const int y1 = std::min(grid.height - 1,
                            static_cast<int>(std::ceil((thi.y() - grid.origin_m.y()) / res - 0.5)));
    for (int iy = y0; iy <= y1; ++iy) {
      for (int ix = c0; ix <= c1; ++ix) {
        const Eigen::Vector2d p = grid.origin_m + res * Eigen::Vector2d(ix + 0.5, iy + 0.5);
        const double w1 = ((p - a).x() * (c - a).y() - (p - a).y() * (c - a).x()) / area;
        const double w2 = ((b - a).x() * (p - a).y() - (b - a).y() * (p - a).x()) / area;
        const double w0 = 1.0 - w1 - w2;
        if (w0 < -1e-9 || w1 < -1e-9 || w2 < -1e-9) continue;
        const double z = w0 * t.a.z() + w1 * t.b.z() + w2 * t.c.z();
        auto& cell = ground_z[static_cast<std::size_t>((grid.height - 1 - iy) * grid.width + ix)];
        cell = std::max(cell, z);
      }
    }
  }
  if (!std::isfinite(lowest_ground)) lowest_ground = 0.0;

  grid.cells.assign(n_cells, Cell::kFree);
  for (std::size_t i = 0; i < n_cells; ++i)
    if (ground_z[i] == none) grid.cells[i] = Cell::kUnknown;
  // Every other triangle, sampled on a barycentric lattice at most half a cell apart.
  for (const auto& t : triangles) {
    if (t.ground) continue;
    const double longest = std::max({(t.b - t.a).norm(), (t.c - t.a).norm(), (t.c - t.b).norm()});
    const int n = std::max(1, static_cast<int>(std::ceil(longest / (res / 2))));
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; i + j <= n; ++j) {
        const Eigen::Vector3d p =
            t.a + (t.b - t.a) * (double(i) / n) + (t.c - t.a) * (double(j) / n);
        int row = 0, col = 0;
        if (!grid.cell_of(p.head<2>(), row, col)) continue;
        const auto index = static_cast<std::size_t>(row * grid.width + col);
        const double base = ground_z[index] == none ? lowest_ground : ground_z[index];
        const double above = p.z() - base;
        if (above >= config.min_height_m && above <= config.max_height_m)
          grid.cells[index] = Cell::kOccupied;
      }
    }
  }
  return grid;
}

void write_occupancy(const OccupancyGrid& grid, const std::filesystem::path& yaml_path) {
  auto image_path = yaml_path;
  image_path.replace_extension(".pgm");
  sensor::write_file_atomically(image_path, [&](std::ostream& out) {
    out << "P5\n" << grid.width << " " << grid.height << "\n255\n";
    std::vector<char> row(static_cast<std::size_t>(grid.width));
    for (int r = 0; r < grid.height; ++r) {
      for (int c = 0; c < grid.width; ++c) {
        const Cell cell = grid.at(r, c);
        row[static_cast<std::size_t>(c)] = static_cast<char>(cell == Cell::kOccupied ? 0
                                                             : cell == Cell::kFree   ? 254
                                                                                     : 205);
      }
      out.write(row.data(), static_cast<std::streamsize>(row.size()));
    }
  });
  sensor::write_file_atomically(yaml_path, [&](std::ostream& out) {
    out.precision(10);
    out << "image: " << image_path.filename().string() << "\nresolution: " << grid.resolution_m
        << "\norigin: [" << grid.origin_m.x() << ", " << grid.origin_m.y()
        << ", 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  });
}

}  // namespace zenea::sim
