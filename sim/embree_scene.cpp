#include "sim/embree_scene.hpp"

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>

#include "sensor_model/errors.hpp"

namespace zenea::sim {

struct EmbreeScene::Embree {
  RTCDevice device = nullptr;
  RTCScene top = nullptr;
  std::vector<RTCScene> children;      // per mesh, only for instanced meshes (see the header)
  std::atomic<std::int64_t> bytes{0};  // what the device holds, from its memory monitor
  ~Embree() {
    for (RTCScene child : children)
      if (child) rtcReleaseScene(child);
    if (top) rtcReleaseScene(top);
    if (device) rtcReleaseDevice(device);
  }
};

namespace {

std::string mesh_label(const scenes::Mesh& mesh, std::size_t index) {
  return "scene mesh " + std::to_string(index) + " '" + mesh.name + "'";
}

void validate_mesh(const scenes::Mesh& mesh, std::size_t index, std::size_t material_count) {
  for (std::size_t v = 0; v < mesh.vertices_m.size(); ++v)
    if (!mesh.vertices_m[v].allFinite())
      throw InputError(mesh_label(mesh, index) + ": vertex " + std::to_string(v) +
                       " is not finite (NaN or infinity)");
  const auto vertex_count = static_cast<int>(mesh.vertices_m.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int corner = 0; corner < 3; ++corner) {
      const int v = mesh.triangles[t][corner];
      if (v < 0 || v >= vertex_count)
        throw InputError(mesh_label(mesh, index) + ": triangle " + std::to_string(t) +
                         " refers to vertex " + std::to_string(v) + ", mesh has " +
                         std::to_string(vertex_count));
    }
  if (mesh.material_of_triangle.size() != mesh.triangles.size())
    throw InputError(mesh_label(mesh, index) + ": " +
                     std::to_string(mesh.material_of_triangle.size()) + " material ids for " +
                     std::to_string(mesh.triangles.size()) + " triangles");
  for (std::size_t t = 0; t < mesh.material_of_triangle.size(); ++t)
    if (mesh.material_of_triangle[t] >= material_count)
      throw InputError(mesh_label(mesh, index) + ": triangle " + std::to_string(t) +
                       " has material " + std::to_string(mesh.material_of_triangle[t]) +
                       ", scene has " + std::to_string(material_count));
}

void check_device(RTCDevice device, const char* what) {
  const RTCError error = rtcGetDeviceError(device);
  if (error != RTC_ERROR_NONE)
    throw InputError(std::string("Embree: ") + what + " failed (error " +
                     std::to_string(static_cast<int>(error)) + ")");
}

// One triangle geometry with vertices transformed by T (identity for child scenes).
RTCGeometry make_triangles(RTCDevice device, const scenes::Mesh& mesh,
                           const Eigen::Isometry3d& T_scene_mesh) {
  RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
      mesh.vertices_m.size() + 1));  // +1: Embree may read 16 bytes at the last vertex
  const Eigen::Isometry3f T = T_scene_mesh.cast<float>();
  for (std::size_t v = 0; v < mesh.vertices_m.size(); ++v) {
    const Eigen::Vector3f p = T * mesh.vertices_m[v];
    vertices[3 * v] = p.x();
    vertices[3 * v + 1] = p.y();
    vertices[3 * v + 2] = p.z();
  }
  auto* indices = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                              3 * sizeof(unsigned), mesh.triangles.size()));
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int corner = 0; corner < 3; ++corner)
      indices[3 * t + corner] = static_cast<unsigned>(mesh.triangles[t][corner]);
  rtcCommitGeometry(geometry);
  return geometry;
}

}  // namespace

EmbreeScene::EmbreeScene(const scenes::Scene& scene, std::size_t max_flattened_triangles)
    : embree_(std::make_unique<Embree>()) {
  for (std::size_t m = 0; m < scene.meshes.size(); ++m)
    validate_mesh(scene.meshes[m], m, scene.materials.size());
  std::vector<int> uses(scene.meshes.size(), 0);
  for (std::size_t i = 0; i < scene.instances.size(); ++i) {
    const auto& instance = scene.instances[i];
    if (instance.mesh >= scene.meshes.size())
      throw InputError("scene instance " + std::to_string(i) + ": mesh " +
                       std::to_string(instance.mesh) + " out of range (scene has " +
                       std::to_string(scene.meshes.size()) + ")");
    if (instance.object >= scene.objects.size())
      throw InputError("scene instance " + std::to_string(i) + ": object " +
                       std::to_string(instance.object) + " out of range (scene has " +
                       std::to_string(scene.objects.size()) + ")");
    if (!instance.T_world_mesh.matrix().allFinite())
      throw InputError("scene instance " + std::to_string(i) + ": transform is not finite");
    ++uses[instance.mesh];
    triangle_count_ += scene.meshes[instance.mesh].triangles.size();
  }
  if (triangle_count_ == 0)
    throw InputError("scene has no triangles (" + std::to_string(scene.meshes.size()) +
                     " meshes, " + std::to_string(scene.instances.size()) + " instances)");

  for (const auto& mesh : scene.meshes) material_of_triangle_.push_back(mesh.material_of_triangle);

  Embree& e = *embree_;
  e.device = rtcNewDevice(nullptr);
  if (!e.device) throw InputError("Embree: rtcNewDevice failed");
  // Called from the build's threads: allocations positive, frees negative.
  rtcSetDeviceMemoryMonitorFunction(
      e.device,
      [](void* bytes, ssize_t change, bool) {
        static_cast<std::atomic<std::int64_t>*>(bytes)->fetch_add(change);
        return true;
      },
      &e.bytes);
  e.top = rtcNewScene(e.device);
  rtcSetSceneBuildQuality(e.top, RTC_BUILD_QUALITY_HIGH);
  e.children.assign(scene.meshes.size(), nullptr);
  const bool flatten = triangle_count_ <= max_flattened_triangles;
  for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
    if (flatten || uses[m] < 2 || scene.meshes[m].triangles.empty()) continue;
    e.children[m] = rtcNewScene(e.device);
    rtcSetSceneBuildQuality(e.children[m], RTC_BUILD_QUALITY_HIGH);
    RTCGeometry geometry = make_triangles(e.device, scene.meshes[m], Eigen::Isometry3d::Identity());
    rtcAttachGeometryByID(e.children[m], geometry, 0);
    rtcReleaseGeometry(geometry);
    rtcCommitScene(e.children[m]);
  }
  for (std::size_t i = 0; i < scene.instances.size(); ++i) {
    const auto& instance = scene.instances[i];
    const auto& mesh = scene.meshes[instance.mesh];
    if (mesh.triangles.empty()) continue;
    TopGeometry top;
    top.instance = static_cast<std::uint32_t>(i);
    top.object = instance.object;
    top.material_of_triangle = material_of_triangle_[instance.mesh].data();
    top.R_scene_mesh = instance.T_world_mesh.linear().cast<float>();
    RTCGeometry geometry = nullptr;
    if (e.children[instance.mesh]) {
      geometry = rtcNewGeometry(e.device, RTC_GEOMETRY_TYPE_INSTANCE);
      rtcSetGeometryInstancedScene(geometry, e.children[instance.mesh]);
      const Eigen::Matrix4f M = instance.T_world_mesh.matrix().cast<float>();  // column major
      rtcSetGeometryTransform(geometry, 0, RTC_FORMAT_FLOAT4X4_COLUMN_MAJOR, M.data());
      rtcCommitGeometry(geometry);
      top.instanced = true;
      ++instance_geometry_count_;
    } else {
      geometry = make_triangles(e.device, mesh, instance.T_world_mesh);
      top.R_scene_mesh.setIdentity();  // vertices already in the scene frame
    }
    const unsigned id = rtcAttachGeometry(e.top, geometry);
    rtcReleaseGeometry(geometry);
    if (id >= top_.size()) top_.resize(id + 1);
    top_[id] = top;
  }
  rtcCommitScene(e.top);
  check_device(e.device, "building the scene");
}

EmbreeScene::~EmbreeScene() = default;

RTCSceneTy* EmbreeScene::rtc_scene() const { return embree_->top; }

std::size_t EmbreeScene::memory_bytes() const {
  return static_cast<std::size_t>(std::max<std::int64_t>(0, embree_->bytes.load()));
}

static_assert(kNoIndex == RTC_INVALID_GEOMETRY_ID, "EmbreeScene::resolve tests inst_id with it");

SurfaceHit EmbreeScene::intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction,
                                  float t_near, float t_far) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit ray{};
  ray.ray.org_x = origin.x();
  ray.ray.org_y = origin.y();
  ray.ray.org_z = origin.z();
  ray.ray.dir_x = direction.x();
  ray.ray.dir_y = direction.y();
  ray.ray.dir_z = direction.z();
  ray.ray.tnear = t_near;
  ray.ray.tfar = t_far;
  ray.ray.mask = 0xFFFFFFFFu;
  ray.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  ray.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(embree_->top, &context, &ray);
  if (ray.hit.geomID == RTC_INVALID_GEOMETRY_ID) return {};
  SurfaceHit hit;
  resolve(ray.hit.geomID, ray.hit.instID[0], ray.hit.primID,
          {ray.hit.Ng_x, ray.hit.Ng_y, ray.hit.Ng_z}, ray.ray.tfar * direction.norm(), hit);
  return hit;
}

}  // namespace zenea::sim
