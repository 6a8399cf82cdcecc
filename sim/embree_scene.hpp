#pragma once
// A scenes::Scene in Embree 3. A scene of at most max_flattened_triangles placed triangles is
// flattened: every instance's triangles are copied into the top-level scene, one BVH, the fastest
// traversal (a third fewer instructions per ray than the two-level BVH on the default plaza). In a
// larger scene only meshes used by one instance are flattened; meshes used by several become a
// child scene placed by RTC_GEOMETRY_TYPE_INSTANCE geometries, so that memory grows with the
// distinct meshes. Hits are mapped back to instance, object, triangle and material. Vertices are
// stored as float in the frame of the scene (world, metres).

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "scenes/scene.hpp"

struct RTCSceneTy;  // Embree's opaque scene (RTCScene); this header does not need rtcore.h

namespace zenea::sim {

inline constexpr std::uint32_t kNoIndex = std::numeric_limits<std::uint32_t>::max();

/// Up to this many placed triangles a scene is flattened: memory_bytes() is then 93 bytes per
/// placed triangle on plaza scenes (66-76 with instances; BM_EmbreeSceneBuild), ~190 MB here.
inline constexpr std::size_t kMaxFlattenedTriangles = 2'000'000;

struct SurfaceHit {
  float distance_m = std::numeric_limits<float>::infinity();  // along the normalised ray
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();           // unit geometric normal, scene frame
  std::uint32_t instance = kNoIndex;                          // index into Scene::instances
  std::uint32_t object = kNoIndex;                            // Scene::instances[instance].object
  std::uint32_t triangle = kNoIndex;                          // index into the mesh's triangles
  std::uint32_t material = kNoIndex;                          // index into Scene::materials
  bool hit() const { return instance != kNoIndex; }
};

class EmbreeScene {
 public:
  /// Validates and commits `scene`; throws InputError naming the mesh, instance, vertex or
  /// triangle on NaN/infinite vertices, out-of-range indices, a material table that does not
  /// match the triangles, or a scene without any triangle.
  explicit EmbreeScene(const scenes::Scene& scene,
                       std::size_t max_flattened_triangles = kMaxFlattenedTriangles);
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;
  ~EmbreeScene();

  /// Closest hit of the ray origin + t * direction (direction need not be normalised) for
  /// t in [t_near, t_far] in units of |direction|; distance_m is returned in metres.
  SurfaceHit intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction,
                       float t_near = 0.0f,
                       float t_far = std::numeric_limits<float>::infinity()) const;

  /// Maps Embree's (geomID, instID[0], primID), object-space Ng and the hit's distance to `hit`,
  /// every field written in place (inline: the simulator resolves every hit into its buffers).
  void resolve(std::uint32_t geom_id, std::uint32_t inst_id, std::uint32_t prim_id,
               const Eigen::Vector3f& ng, float distance_m, SurfaceHit& hit) const {
    const TopGeometry& top = resolve_surface(geom_id, inst_id, prim_id, distance_m, hit);
    // Embree returns Ng in the instance's object space; rigid transforms rotate normals like
    // vectors (lazyProduct: the product Eigen would evaluate, inline instead of a call).
    hit.normal =
        (top.instanced ? Eigen::Vector3f(top.R_scene_mesh.lazyProduct(ng)) : ng).normalized();
  }
  /// resolve() but the normal (left as it is): for the caller that normalises a flattened
  /// geometry's Ng itself (an instance's, inst_id != kNoIndex, needs resolve()).
  void resolve_without_normal(std::uint32_t geom_id, std::uint32_t inst_id, std::uint32_t prim_id,
                              float distance_m, SurfaceHit& hit) const {
    resolve_surface(geom_id, inst_id, prim_id, distance_m, hit);
  }

  RTCSceneTy* rtc_scene() const;  // the committed top-level scene, for ray streams
  std::size_t triangle_count() const { return triangle_count_; }                    // placed
  std::size_t instance_geometry_count() const { return instance_geometry_count_; }  // not flattened
  /// What Embree holds for the scene (BVH, triangles, vertex and index buffers), from the
  /// device's memory monitor.
  std::size_t memory_bytes() const;

 private:
  struct TopGeometry {
    std::uint32_t instance = kNoIndex;
    std::uint32_t object = kNoIndex;
    const std::uint32_t* material_of_triangle = nullptr;         // into material_of_triangle_
    Eigen::Matrix3f R_scene_mesh = Eigen::Matrix3f::Identity();  // object -> scene normals
    bool instanced = false;
  };
  const TopGeometry& resolve_surface(std::uint32_t geom_id, std::uint32_t inst_id,
                                     std::uint32_t prim_id, float distance_m,
                                     SurfaceHit& hit) const {
    hit.distance_m = distance_m;
    const std::uint32_t top_id = inst_id == kNoIndex ? geom_id : inst_id;  // kNoIndex: no instance
    const TopGeometry& top = top_[top_id];
    hit.instance = top.instance;
    hit.object = top.object;
    hit.triangle = prim_id;
    hit.material = top.material_of_triangle[prim_id];
    return top;
  }

  struct Embree;
  std::unique_ptr<Embree> embree_;
  std::vector<TopGeometry> top_;                                  // by top-level geomID
  std::vector<std::vector<std::uint32_t>> material_of_triangle_;  // per mesh
  std::size_t triangle_count_ = 0;
  std::size_t instance_geometry_count_ = 0;
};

}  // namespace zenea::sim
