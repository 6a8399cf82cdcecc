#pragma once
// The generators' furniture: parked cars, trees, benches, lamp posts, signs, pedestrians and
// buildings with windows, as meshes of the 905 nm table's materials. Repeated props share one
// Mesh (built on first use) and are placed as numbered objects ("vegetation.tree.3").
// Every mesh's origin is on the ground at its footprint centre, x forward, z up.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "scenes/mesh_builder.hpp"

namespace zenea::scenes {

/// splitmix64: a small seeded generator whose output is the same on every platform (the
/// standard distributions are not), one independent stream per use.
class SplitMix {
 public:
  SplitMix(std::uint64_t seed, std::uint64_t stream);
  std::uint64_t next();
  double uniform();  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int below(int n) { return static_cast<int>(uniform() * n); }
  bool chance(double p) { return uniform() < p; }
  /// A point uniform in [x0, x1) x [y0, y1), y drawn first. The scenes were first generated with
  /// the draws as unsequenced call arguments, which GCC evaluates last to first (clang first to
  /// last, another scene); they are now sequenced in GCC's order, so the scenes, and the figures
  /// measured on them, stay as they were, whatever the compiler.
  Eigen::Vector2d point(double x0, double x1, double y0, double y1) {
    const double y = uniform(y0, y1);
    return {uniform(x0, x1), y};
  }

 private:
  std::uint64_t state_;
};

/// Which faces of a building face a street (get windows and doors).
enum FacadeSide : std::uint8_t { kFaceMinusY = 1, kFacePlusY = 2, kFaceMinusX = 4, kFacePlusX = 8 };

class Props {
 public:
  Props(SceneBuilder& builder, std::uint64_t seed);

  static constexpr int kCarShapes = 3, kCarColours = 3, kTreeShapes = 3, kPedestrianShapes = 2;
  static constexpr double kCarWidthM = 1.8;
  static double car_length_m(int shape);

  void car(int shape, int colour, const Eigen::Isometry3d& T_world_car);
  void tree(int shape, const Eigen::Isometry3d& T_world_tree);
  void bench(const Eigen::Isometry3d& T_world_bench);  // seat along x, facing +y
  void lamp(const Eigen::Isometry3d& T_world_lamp);
  void sign(const Eigen::Isometry3d& T_world_sign);  // plate facing +x
  void pedestrian(int shape, const Eigen::Isometry3d& T_world_person);
  void kiosk(const Eigen::Isometry3d& T_world_kiosk);
  void fountain(const Eigen::Isometry3d& T_world_fountain);
  void statue(const Eigen::Isometry3d& T_world_statue);
  /// A box building on `footprint` (world xy, base at z = base_z_m) of `height_m`, with windows
  /// and a door on the `faces` (FacadeSide bits), balconies on upper floors if `balconies`.
  void building(const Eigen::AlignedBox2d& footprint, double height_m, unsigned faces,
                SplitMix& rng, bool balconies = false, double base_z_m = 0.0);

 private:
  std::uint32_t shared(const std::string& key, const std::function<Mesh()>& make);
  void place(std::uint32_t mesh, const std::string& base_name, const Eigen::Isometry3d& T);
  Mesh make_car(int shape, int colour);
  Mesh make_tree(int shape);
  Mesh make_pedestrian(int shape);

  SceneBuilder& builder_;
  std::uint64_t seed_;
  std::map<std::string, std::uint32_t> meshes_;
  std::map<std::string, int> counts_;
};

}  // namespace zenea::scenes
