#include "sim/surface_distance.hpp"

#include <embree3/rtcore.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "sensor_model/errors.hpp"

namespace zenea::sim {

namespace {

using Vec3 = Eigen::Vector3f;

/// Closest point on triangle abc to p: the region test of Ericson, "Real-Time Collision
/// Detection" (2005), section 5.1.5.
Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a;
  const Vec3 ac = c - a;
  const Vec3 ap = p - a;
  const float d1 = ab.dot(ap);
  const float d2 = ac.dot(ap);
  if (d1 <= 0.0f && d2 <= 0.0f) return a;
  const Vec3 bp = p - b;
  const float d3 = ab.dot(bp);
  const float d4 = ac.dot(bp);
  if (d3 >= 0.0f && d4 <= d3) return b;
  const float vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0f && d1 >= 0.0f && d3 <= 0.0f) return a + ab * (d1 / (d1 - d3));
  const Vec3 cp = p - c;
  const float d5 = ab.dot(cp);
  const float d6 = ac.dot(cp);
  if (d6 >= 0.0f && d5 <= d6) return c;
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0f && d2 >= 0.0f && d6 <= 0.0f) return a + ac * (d2 / (d2 - d6));
  const float va = d3 * d6 - d5 * d4;
  if (va <= 0.0f && (d4 - d3) >= 0.0f && (d5 - d6) >= 0.0f) {
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  }
  const float denominator = 1.0f / (va + vb + vc);
  return a + ab * (vb * denominator) + ac * (vc * denominator);
}

}  // namespace

struct SurfaceDistance::Embree {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<Vec3> vertices;  // world frame
  std::vector<Eigen::Vector3i> triangles;
  ~Embree() {
    if (scene != nullptr) rtcReleaseScene(scene);
    if (device != nullptr) rtcReleaseDevice(device);
  }
};

namespace {

struct QueryState {
  const std::vector<Vec3>* vertices;
  const std::vector<Eigen::Vector3i>* triangles;
  Vec3 point;
  float best_squared;
};

bool closest_point_callback(RTCPointQueryFunctionArguments* args) {
  auto* state = static_cast<QueryState*>(args->userPtr);
  const Eigen::Vector3i& t = (*state->triangles)[args->primID];
  const auto& v = *state->vertices;
  const Vec3 q = closest_point_on_triangle(state->point, v[static_cast<std::size_t>(t[0])],
                                           v[static_cast<std::size_t>(t[1])],
                                           v[static_cast<std::size_t>(t[2])]);
  const float squared = (q - state->point).squaredNorm();
  if (squared >= state->best_squared) return false;
  state->best_squared = squared;
  args->query->radius = std::sqrt(squared);  // shrink the search: Embree prunes farther nodes
  return true;
}

}  // namespace

SurfaceDistance::SurfaceDistance(const scenes::Scene& scene) : embree_(std::make_unique<Embree>()) {
  for (const auto& instance : scene.instances) {
    const auto& mesh = scene.meshes.at(instance.mesh);
    const auto base = static_cast<int>(embree_->vertices.size());
    const Eigen::Affine3f T = instance.T_world_mesh.cast<float>();
    for (const auto& vertex : mesh.vertices_m) embree_->vertices.push_back(T * vertex);
    for (const auto& triangle : mesh.triangles) {
      embree_->triangles.push_back(triangle + Eigen::Vector3i::Constant(base));
    }
  }
  if (embree_->triangles.empty()) throw InputError("scene: no triangles to measure distances to");

  embree_->device = rtcNewDevice("threads=1");
  embree_->scene = rtcNewScene(embree_->device);
  rtcSetSceneBuildQuality(embree_->scene, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry geometry = rtcNewGeometry(embree_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                             embree_->vertices.data(), 0, sizeof(Vec3), embree_->vertices.size());
  rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                             embree_->triangles.data(), 0, sizeof(Eigen::Vector3i),
                             embree_->triangles.size());
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(embree_->scene, geometry);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(embree_->scene);
}

SurfaceDistance::~SurfaceDistance() = default;

double SurfaceDistance::distance_m(const Eigen::Vector3d& point_world_m,
                                   double max_distance_m) const {
  const float radius = std::isfinite(max_distance_m) ? static_cast<float>(max_distance_m)
                                                     : std::numeric_limits<float>::infinity();
  QueryState state{&embree_->vertices, &embree_->triangles, point_world_m.cast<float>(),
                   radius * radius};
  RTCPointQuery query{};
  query.x = state.point.x();
  query.y = state.point.y();
  query.z = state.point.z();
  query.radius = radius;
  query.time = 0.0f;
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(embree_->scene, &query, &context, closest_point_callback, &state);
  return std::min(max_distance_m, static_cast<double>(std::sqrt(state.best_squared)));
}

std::vector<double> SurfaceDistance::distances_m(const std::vector<Eigen::Vector3d>& points_world_m,
                                                 double max_distance_m) const {
  std::vector<double> distances(points_world_m.size());
  tbb::parallel_for(std::size_t{0}, points_world_m.size(), [&](std::size_t i) {
    distances[i] = distance_m(points_world_m[i], max_distance_m);
  });
  return distances;
}

}  // namespace zenea::sim
