#include "scenes/props.hpp"

#include <cmath>
#include <functional>
#include <numbers>

#include "scenes/scene_loader.hpp"

namespace zenea::scenes {

namespace {
using V = Eigen::Vector3d;
}  // namespace

SplitMix::SplitMix(std::uint64_t seed, std::uint64_t stream)
    : state_(seed * 0x9E3779B97F4A7C15ull ^
             (stream * 0xD1B54A32D192ED03ull + 0x632BE59BD9B4E019ull)) {
  next();
}

std::uint64_t SplitMix::next() {
  std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double SplitMix::uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

Props::Props(SceneBuilder& builder, std::uint64_t seed) : builder_(builder), seed_(seed) {}

std::uint32_t Props::shared(const std::string& key, const std::function<Mesh()>& make) {
  if (auto found = meshes_.find(key); found != meshes_.end()) return found->second;
  const auto index = builder_.add_mesh(make());
  meshes_.emplace(key, index);
  return index;
}

void Props::place(std::uint32_t mesh, const std::string& base_name, const Eigen::Isometry3d& T) {
  const ObjectLabel label = parse_object_name(base_name);
  const int number = counts_[base_name]++;
  builder_.place(mesh, {base_name + "." + std::to_string(number), label.semantic, false}, T);
}

double Props::car_length_m(int shape) {
  constexpr double kLengths[kCarShapes] = {4.4, 3.9, 4.8};
  return kLengths[shape];
}

Mesh Props::make_car(int shape, int colour) {
  struct Shape {
    double body_top, cabin_length, cabin_top, cabin_x;
  };
  constexpr Shape kShapes[kCarShapes] = {
      {1.0, 2.3, 1.45, -0.2}, {1.0, 2.2, 1.5, -0.4}, {1.3, 3.4, 1.95, -0.6}};  // sedan, hatch, van
  constexpr const char* kPaints[kCarColours] = {"car_paint", "car_paint_white", "dark_paint"};
  const Shape& s = kShapes[shape];
  const double half_length = car_length_m(shape) / 2, half_width = kCarWidthM / 2;
  MeshBuilder mesh("car_" + std::to_string(shape) + "_" + std::to_string(colour));
  const auto paint = builder_.material(kPaints[colour]);
  const auto glass = builder_.material("glass");
  mesh.box({-half_length, -half_width, 0.3}, {half_length, half_width, s.body_top}, paint);
  const double c0 = s.cabin_x - s.cabin_length / 2, c1 = s.cabin_x + s.cabin_length / 2;
  mesh.box({c0, -half_width + 0.1, s.body_top}, {c1, half_width - 0.1, s.cabin_top - 0.05}, glass);
  mesh.box({c0 + 0.05, -half_width + 0.12, s.cabin_top - 0.05},
           {c1 - 0.05, half_width - 0.12, s.cabin_top}, paint);
  const auto rubber = builder_.material("rubber");
  for (double wx : {-half_length + 0.8, half_length - 0.8}) {
    for (double side : {-1.0, 1.0}) {
      mesh.frustum({wx, side * (half_width - 0.22), 0.32}, {wx, side * (half_width + 0.02), 0.32},
                   0.32, 0.32, 10, rubber);
    }
  }
  const auto plate = builder_.material("licence_plate");
  for (double end : {-1.0, 1.0}) {
    const double x0 = end * half_length, x1 = end * (half_length + 0.01);
    mesh.box({std::min(x0, x1), -0.26, 0.45}, {std::max(x0, x1), 0.26, 0.56}, plate);
  }
  return mesh.take();
}

void Props::car(int shape, int colour, const Eigen::Isometry3d& T_world_car) {
  const std::string key = "car" + std::to_string(shape) + std::to_string(colour);
  place(shared(key, [&] { return make_car(shape, colour); }), "vehicle.parked_car", T_world_car);
}

Mesh Props::make_tree(int shape) {
  SplitMix rng(seed_, 1000 + static_cast<std::uint64_t>(shape));
  const double trunk_height = rng.uniform(2.2, 3.2), trunk_radius = rng.uniform(0.12, 0.22);
  const double radius_z = rng.uniform(1.8, 2.8), radius_y = rng.uniform(2.2, 3.2);  // see point()
  const V radii(rng.uniform(2.2, 3.2), radius_y, radius_z);
  const double f1 = rng.uniform(2, 4), f2 = rng.uniform(2, 4), p1 = rng.uniform(0, 6),
               p2 = rng.uniform(0, 6);
  MeshBuilder mesh("tree_" + std::to_string(shape));
  const double canopy_z = trunk_height + 0.7 * radii.z();
  mesh.frustum({0, 0, 0}, {0, 0, canopy_z}, trunk_radius, 0.6 * trunk_radius, 8,
               builder_.material("bark"));
  // A lumpy canopy: the lidar sees leaves as a rough shell.
  mesh.ellipsoid({0, 0, canopy_z}, radii, 2, builder_.material("foliage"), [=](const V& u) {
    return 1.0 + 0.12 * std::sin(f1 * u.x() + p1) * std::cos(f2 * u.y() + p2) + 0.06 * u.z();
  });
  return mesh.take();
}

void Props::tree(int shape, const Eigen::Isometry3d& T_world_tree) {
  place(shared("tree" + std::to_string(shape), [&] { return make_tree(shape); }), "vegetation.tree",
        T_world_tree);
}

void Props::bench(const Eigen::Isometry3d& T_world_bench) {
  const auto mesh = shared("bench", [&] {
    MeshBuilder m("bench");
    const auto wood = builder_.material("wood"), metal = builder_.material("metal");
    for (double x : {-0.75, 0.75}) {
      m.box({x - 0.03, -0.25, 0}, {x + 0.03, 0.2, 0.42}, metal);
      m.box({x - 0.03, -0.25, 0.42}, {x + 0.03, -0.2, 0.85}, metal);
    }
    m.box({-0.9, -0.25, 0.42}, {0.9, 0.2, 0.47}, wood);
    m.box({-0.9, -0.25, 0.52}, {0.9, -0.21, 0.85}, wood);
    return m.take();
  });
  place(mesh, "street_furniture.bench", T_world_bench);
}

void Props::lamp(const Eigen::Isometry3d& T_world_lamp) {
  const auto mesh = shared("lamp", [&] {
    MeshBuilder m("lamp_post");
    const auto metal = builder_.material("metal");
    m.box({-0.15, -0.15, 0}, {0.15, 0.15, 0.4}, builder_.material("dark_paint"));
    m.frustum({0, 0, 0.4}, {0, 0, 4.5}, 0.09, 0.06, 8, metal);
    m.box({-0.2, -0.2, 4.5}, {0.2, 0.2, 4.9}, builder_.material("glass"));
    m.frustum({0, 0, 4.9}, {0, 0, 5.15}, 0.32, 0.0, 8, metal);
    return m.take();
  });
  place(mesh, "street_furniture.lamp", T_world_lamp);
}

void Props::sign(const Eigen::Isometry3d& T_world_sign) {
  const auto mesh = shared("sign", [&] {
    MeshBuilder m("road_sign");
    m.frustum({0, 0, 0}, {0, 0, 2.6}, 0.04, 0.04, 6, builder_.material("metal"));
    m.box({0.05, -0.3, 2.0}, {0.08, 0.3, 2.6}, builder_.material("retroreflective_sign"));
    return m.take();
  });
  place(mesh, "street_furniture.sign", T_world_sign);
}

Mesh Props::make_pedestrian(int shape) {
  const double s = shape == 0 ? 1.0 : 0.9;  // an adult and a shorter person
  constexpr const char* kClothes[kPedestrianShapes] = {"cloth", "dark_paint"};
  MeshBuilder m("pedestrian_" + std::to_string(shape));
  const auto cloth = builder_.material("cloth");
  const auto trousers = builder_.material(kClothes[shape]);
  m.box({-0.08, -0.17, 0}, {0.08, -0.03, 0.85 * s}, trousers);
  m.box({-0.08, 0.03, 0}, {0.08, 0.17, 0.85 * s}, trousers);
  m.box({-0.12, -0.21, 0.85 * s}, {0.12, 0.21, 1.45 * s}, cloth);
  m.box({-0.06, -0.29, 0.8 * s}, {0.06, -0.21, 1.42 * s}, cloth);
  m.box({-0.06, 0.21, 0.8 * s}, {0.06, 0.29, 1.42 * s}, cloth);
  m.ellipsoid({0, 0, 1.6 * s}, {0.1, 0.09, 0.13}, 1, builder_.material("skin"));
  return m.take();
}

void Props::pedestrian(int shape, const Eigen::Isometry3d& T_world_person) {
  place(shared("pedestrian" + std::to_string(shape), [&] { return make_pedestrian(shape); }),
        "pedestrian", T_world_person);
}

void Props::kiosk(const Eigen::Isometry3d& T_world_kiosk) {
  MeshBuilder m("kiosk");
  const auto stone = builder_.material("stone_paving"), metal = builder_.material("metal");
  m.frustum({0, 0, 0}, {0, 0, 0.8}, 5.0, 5.0, 8, stone);
  m.box({4.4, -1.2, 0}, {5.6, 1.2, 0.4}, stone);  // a step up to the platform
  for (int k = 0; k < 8; ++k) {
    const double a = std::numbers::pi / 4 * k + std::numbers::pi / 8;
    const V base(4.4 * std::cos(a), 4.4 * std::sin(a), 0.8);
    m.frustum(base, base + V(0, 0, 3.0), 0.12, 0.12, 8, metal);
    if (k == 7) continue;  // the entrance (towards +x) has no balustrade
    const double b = a + std::numbers::pi / 8;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(b + std::numbers::pi / 2, V::UnitZ()).toRotationMatrix();
    T.translation() = V(4.2 * std::cos(b), 4.2 * std::sin(b), 1.3);
    m.oriented_box(T, {1.5, 0.04, 0.5}, builder_.material("white_paint"));
  }
  m.frustum({0, 0, 3.8}, {0, 0, 4.0}, 5.6, 5.6, 8, metal);
  m.frustum({0, 0, 4.0}, {0, 0, 6.2}, 5.6, 0.0, 8, builder_.material("roof_tile"));
  builder_.place(builder_.add_mesh(m.take()), {"building.kiosk", SemanticClass::kBuilding, false},
                 T_world_kiosk);
}

void Props::fountain(const Eigen::Isometry3d& T_world_fountain) {
  MeshBuilder m("fountain");
  const auto concrete = builder_.material("concrete");
  m.frustum({0, 0, 0}, {0, 0, 0.5}, 3.0, 3.0, 24, concrete);
  m.frustum({0, 0, 0.5}, {0, 0, 0.52}, 2.75, 2.75, 24, builder_.material("water"));
  m.frustum({0, 0, 0.52}, {0, 0, 1.8}, 0.3, 0.2, 12, builder_.material("stone_paving"));
  m.frustum({0, 0, 1.8}, {0, 0, 2.0}, 0.4, 0.9, 12, concrete);
  builder_.place(builder_.add_mesh(m.take()),
                 {"street_furniture.fountain", SemanticClass::kStreetFurniture, false},
                 T_world_fountain);
}

void Props::statue(const Eigen::Isometry3d& T_world_statue) {
  MeshBuilder m("statue");
  m.box({-0.8, -0.8, 0}, {0.8, 0.8, 1.6}, builder_.material("stone_paving"));
  m.frustum({0, 0, 1.6}, {0, 0, 3.4}, 0.35, 0.2, 10, builder_.material("metal"));
  m.ellipsoid({0, 0, 3.6}, {0.25, 0.25, 0.3}, 1, builder_.material("metal"));
  builder_.place(builder_.add_mesh(m.take()),
                 {"street_furniture.statue", SemanticClass::kStreetFurniture, false},
                 T_world_statue);
}

void Props::building(const Eigen::AlignedBox2d& footprint, double height_m, unsigned faces,
                     SplitMix& rng, bool balconies, double base_z_m) {
  constexpr const char* kFacades[] = {"plaster", "plaster", "brick", "concrete_light"};
  const auto facade = builder_.material(kFacades[rng.below(4)]);
  const auto glass = builder_.material("glass"), door = builder_.material("dark_paint");
  const auto balcony = builder_.material(rng.chance(0.5) ? "metal" : "concrete");
  const V lo(footprint.min().x(), footprint.min().y(), 0);
  const V hi(footprint.max().x(), footprint.max().y(), height_m);
  MeshBuilder m("building");
  m.box(lo, hi, facade);
  // Each face: start corner, direction along it (the viewer's right), outward normal.
  struct Face {
    unsigned bit;
    V start, along, out;
    double length;
  };
  const double wx = hi.x() - lo.x(), wy = hi.y() - lo.y();
  const Face all[] = {{kFaceMinusY, {lo.x(), lo.y(), 0}, V::UnitX(), -V::UnitY(), wx},
                      {kFacePlusY, {hi.x(), hi.y(), 0}, -V::UnitX(), V::UnitY(), wx},
                      {kFaceMinusX, {lo.x(), hi.y(), 0}, -V::UnitY(), -V::UnitX(), wy},
                      {kFacePlusX, {hi.x(), lo.y(), 0}, V::UnitY(), V::UnitX(), wy}};
  const int floors = std::max(1, static_cast<int>(height_m / 3.0));
  for (const Face& f : all) {
    if (!(faces & f.bit)) continue;
    const int columns = std::max(1, static_cast<int>((f.length - 1.0) / 2.6));
    const double pitch = f.length / columns;
    const auto panel = [&](double u0, double u1, double z0, double z1, std::uint32_t material) {
      const V o = f.start + 0.03 * f.out;
      m.quad(o + u0 * f.along + V(0, 0, z0), o + u1 * f.along + V(0, 0, z0),
             o + u1 * f.along + V(0, 0, z1), o + u0 * f.along + V(0, 0, z1), material);
    };
    const int door_column = rng.below(columns);
    for (int c = 0; c < columns; ++c) {
      const double u = (c + 0.5) * pitch;
      if (c == door_column) {
        panel(u - 0.6, u + 0.6, 0.0, 2.3, door);
      } else {
        panel(u - 0.9, u + 0.9, 0.5, 2.5, glass);  // shop window
      }
      for (int floor = 1; floor < floors; ++floor) {
        if (floor * 3.0 + 2.4 > height_m) break;
        panel(u - 0.6, u + 0.6, floor * 3.0 + 0.9, floor * 3.0 + 2.4, glass);
        if (balconies && (c + floor) % 2 == 0) {
          Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
          T.linear().col(0) = f.along;
          T.linear().col(1) = f.out;
          T.linear().col(2) = f.along.cross(f.out);  // right-handed (z may point down)
          T.translation() = f.start + u * f.along + 0.6 * f.out + V(0, 0, floor * 3.0 + 0.5);
          m.oriented_box(T, {0.9, 0.6, 0.5}, balcony);
        }
      }
    }
  }
  Eigen::Isometry3d T_world_building = Eigen::Isometry3d::Identity();
  T_world_building.translation().z() = base_z_m;
  place(builder_.add_mesh(m.take()), "building.facade", T_world_building);
}

}  // namespace zenea::scenes
