#include "sim/pulse/lane_caster.hpp"

#include <algorithm>
#include <cmath>

namespace zenea::sim::ZENEA_PULSE_NAMESPACE {
namespace {

using sensor::BeamLanes;
using sensor::BeamLanes3;

// acos(x) for x in [0, 1] in lanes: Abramowitz & Stegun 4.4.46, sqrt(1 - x) times a degree-7
// polynomial, |error| <= 2e-8 rad (below float resolution); the libm acosf call was 4 % of the
// simulator.
BeamLanes acos_of_unit_interval(const BeamLanes& x) {
  const BeamLanes p =
      1.5707963050 +
      x * (-0.2145988016 +
           x * (0.0889789874 +
                x * (-0.0501743046 +
                     x * (0.0308918810 +
                          x * (-0.0170881256 + x * (0.0066700901 + x * -0.0012624911))))));
  return (1.0 - x).sqrt() * p;
}

// T * p as Eigen computes it (translation + linear * p), inlined: GCC -O2 keeps Eigen's
// Isometry3d * vector product out of line.
inline Eigen::Vector3d transformed(const Eigen::Isometry3d& T, const Eigen::Vector3d& p) {
  return T.translation() + T.linear() * p;
}

// T * p (transformed()) in every lane: the same IEEE operations.
BeamLanes3 transformed(const Eigen::Isometry3d& T, const BeamLanes3& p) {
  BeamLanes3 out;
  for (Eigen::Index row = 0; row < 3; ++row)
    out.col(row) =
        T.translation()[row] + (T(row, 0) * p.col(0) + T(row, 1) * p.col(1) + T(row, 2) * p.col(2));
  return out;
}
// T.linear() * d in every lane: the same IEEE operations.
BeamLanes3 rotated(const Eigen::Isometry3d& T, const BeamLanes3& d) {
  BeamLanes3 out;
  for (Eigen::Index row = 0; row < 3; ++row)
    out.col(row) = T(row, 0) * d.col(0) + T(row, 1) * d.col(1) + T(row, 2) * d.col(2);
  return out;
}

// Whether the segment o + t d, t in [0, t_far], of any lane j < count meets the box: the slab
// test in lanes, with reciprocals (the box's margin is far above their rounding). A lane whose
// arithmetic meets a NaN (a direction component of 0 on a face plane) counts as meeting it.
bool any_segment_meets_box(const Eigen::AlignedBox3d& box, const BeamLanes3& o, const BeamLanes3& d,
                           const std::array<float, kLanes>& t_far, std::size_t count) {
  BeamLanes t0 = BeamLanes::Zero();
  BeamLanes t1 = Eigen::Map<const sensor::BeamLanesF>(t_far.data()).cast<double>();
  for (Eigen::Index axis = 0; axis < 3; ++axis) {
    const BeamLanes inverse = d.col(axis).inverse();
    const BeamLanes to_min = (box.min()[axis] - o.col(axis)) * inverse;
    const BeamLanes to_max = (box.max()[axis] - o.col(axis)) * inverse;
    t0 = t0.max(to_min.min(to_max));
    t1 = t1.min(to_min.max(to_max));
  }
  for (std::size_t j = 0; j < count; ++j)
    if (!(t0[static_cast<Eigen::Index>(j)] > t1[static_cast<Eigen::Index>(j)])) return true;
  return false;
}

// Lane j of `lanes` as a vector.
Eigen::Vector3d lane_vector(const BeamLanes3& lanes, std::size_t j) {
  return lanes.row(static_cast<Eigen::Index>(j)).transpose();
}

std::uint16_t lane_bit(std::size_t j) { return static_cast<std::uint16_t>(1u << j); }
std::uint16_t lanes_below(std::size_t count) {  // lane_bit(j) for every j < count
  return static_cast<std::uint16_t>((1u << count) - 1u);
}

bool on_axis(const Eigen::Vector2d& offset) { return offset.x() == 0.0 && offset.y() == 0.0; }

// Unit direction of a sub-ray `offset` (radians) off the beam's unit direction `dir`.
Eigen::Vector3d sub_ray_direction(const Eigen::Vector3d& dir, const Eigen::Vector2d& offset) {
  if (on_axis(offset)) return dir;
  const Eigen::Vector3d u = dir.unitOrthogonal();
  const Eigen::Vector3d v = dir.cross(u);
  return (dir + offset.x() * u + offset.y() * v).normalized();
}

// The rays of `rays` from lanes (a ray per lane; spare lanes repeat an active one).
void load_packet(const BeamLanes3& origin, const BeamLanes3& direction, RTCRayHit16& rays) {
  using Floats = Eigen::Map<Eigen::Array<float, kLanes, 1>>;
  Floats(rays.ray.org_x) = origin.col(0).cast<float>();
  Floats(rays.ray.org_y) = origin.col(1).cast<float>();
  Floats(rays.ray.org_z) = origin.col(2).cast<float>();
  Floats(rays.ray.dir_x) = direction.col(0).cast<float>();
  Floats(rays.ray.dir_y) = direction.col(1).cast<float>();
  Floats(rays.ray.dir_z) = direction.col(2).cast<float>();
}

}  // namespace

LaneCaster::LaneCaster(const LidarSimulator::Impl& impl, double locus_start_m)
    : s_(impl), locus_start_m_(locus_start_m), firing_period_s_(impl.framer.firing_period_s()) {
  rtcInitIntersectContext(&coherent_context_);
  coherent_context_.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  // The packets' fields that every cast sets alike, once: Embree writes only tfar and the hits.
  for (RTCRayHit16* rays : {&packet_, &later_packet_})
    for (std::size_t j = 0; j < kLanes; ++j) {
      rays->ray.tnear[j] = 0.0f;
      rays->ray.time[j] = 0.0f;
      rays->ray.mask[j] = 0xFFFFFFFFu;
      rays->ray.id[j] = static_cast<unsigned>(j);
      rays->ray.flags[j] = 0;
      // Embree writes Ng for hits only; the other lanes are computed on (finish_hits()).
      rays->hit.Ng_x[j] = rays->hit.Ng_y[j] = rays->hit.Ng_z[j] = 0.0f;
    }
}

void LaneCaster::begin_window(const FiringLanes& firings) {
  firings_ = &firings;
  pose_is_current_ = false;
}

// In lanes (Eigen's packets; the same IEEE operations as one pulse at a time).
void LaneCaster::aim(int laser, const BeamLanes& time_offset_s) {
  const FiringLanes& w = *firings_;
  // Lasers l and l + 32 fire together: taken in turn, they share the poses.
  if (!pose_is_current_ || (time_offset_s != pose_offset_s_).any()) {
    const BeamLanes blend = ((w.stamp_s + time_offset_s) - w.start_s) / firing_period_s_;
    for (Eigen::Index e = 0; e < 12; ++e)  // per column, see axis_.dir_sensor
      pose_.col(e) = w.pose0.col(e) + w.pose_step.col(e) * blend;
    pose_offset_s_ = time_offset_s;
    pose_is_current_ = true;
  }
  // The beam is followed from locus_start_m_ (outside the sensor's own housing: nearer surfaces
  // than that cannot exist) to the largest encodable distance; starting there also leaves out
  // the two-point correction's kinks near d = 0, so most pulses need one ray.
  laser_index_ = static_cast<std::size_t>(s_.laser_index[static_cast<std::size_t>(laser)]);
  max_distance_m_ = s_.geometry.max_encodable_m(laser_index_);
  CastLanes& ray = axis_;
  s_.geometry.first_pieces(laser_index_, w.rotation_raw, locus_start_m_, max_distance_m_,
                           ray.piece);
  ray.start_distance_m.setConstant(locus_start_m_);
  const BeamLanes3 dir = ray.piece.end_m - ray.piece.start_m;
  ray.length_m =
      (dir.col(0) * dir.col(0) + dir.col(1) * dir.col(1) + dir.col(2) * dir.col(2)).sqrt();
  // per column: Eigen does not vectorise colwise() broadcasts
  for (Eigen::Index a = 0; a < 3; ++a) ray.dir_sensor.col(a) = dir.col(a) / ray.length_m;
  // In the world frame: per lane what transformed(T, start) and T.linear() * dir give per
  // pulse; R(row, col) is pose_.col(3 col + row), t(row) pose_.col(9 + row).
  const BeamLanes3& start = ray.piece.start_m;
  for (Eigen::Index row = 0; row < 3; ++row) {
    const auto r0 = pose_.col(row), r1 = pose_.col(3 + row), r2 = pose_.col(6 + row);
    ray.start_world.col(row) =
        pose_.col(9 + row) + (r0 * start.col(0) + r1 * start.col(1) + r2 * start.col(2));
    ray.dir_world.col(row) =
        r0 * ray.dir_sensor.col(0) + r1 * ray.dir_sensor.col(1) + r2 * ray.dir_sensor.col(2);
  }
}

Eigen::Isometry3d LaneCaster::lane_pose(std::size_t j) const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.matrix().topRows<3>().reshaped() = pose_.row(static_cast<Eigen::Index>(j)).transpose();
  return T;
}

void LaneCaster::cast(std::size_t sub_ray, LaneHits& out) {
  const Eigen::Vector2d& offset = s_.sub_ray_offsets[sub_ray];
  // One sub-ray: the axis itself (the later pieces may rewrite its lanes: aim() renews it).
  CastLanes& ray = s_.sub_ray_offsets.size() == 1 ? axis_ : sub_ray_;
  if (&ray == &sub_ray_) aim_sub_ray(offset, ray);
  cast_first_pieces(ray, out);
  cast_later_pieces(offset, ray, out);
  finish_hits(ray, out);
}

// `ray`: axis_ turned by the sub-ray `offset` (radians) in every lane.
void LaneCaster::aim_sub_ray(const Eigen::Vector2d& offset, CastLanes& ray) const {
  ray = axis_;
  if (on_axis(offset)) return;
  for (std::size_t j = 0; j < firings_->count; ++j) {
    const auto lane = static_cast<Eigen::Index>(j);
    const Eigen::Vector3d dir = sub_ray_direction(lane_vector(axis_.dir_sensor, j), offset);
    const Eigen::Isometry3d T = lane_pose(j);
    ray.dir_sensor.row(lane) = dir.transpose();
    ray.start_world.row(lane) = transformed(T, lane_vector(ray.piece.start_m, j)).transpose();
    ray.dir_world.row(lane) = (T.linear() * dir).transpose();
  }
}

// vehicle_hit_: the car's body along the first `count` lanes' rays (sensor frame), up to t_far,
// cast in `rays`; a lane that hits it gets own_vehicle true and t_far shortened to it. Most beams
// point away from the car: no cast unless one ray comes near its bounding box.
void LaneCaster::cast_vehicle(const BeamLanes3& start_sensor, const BeamLanes3& dir_sensor,
                              std::size_t count, std::array<float, kLanes>& t_far,
                              std::array<bool, kLanes>& own_vehicle, RTCRayHit16& rays) {
  const BeamLanes3 origin = transformed(s_.T_vehicle_sensor, start_sensor);
  const BeamLanes3 direction = rotated(s_.T_vehicle_sensor, dir_sensor);
  if (!any_segment_meets_box(s_.vehicle_bounds_m, origin, direction, t_far, count)) return;
  load_packet(origin, direction, rays);
  intersect_packet(*s_.vehicle, count, t_far, vehicle_hit_, true, rays);
  for (std::size_t j = 0; j < count; ++j)
    if (vehicle_hit_[j].hit()) {
      own_vehicle[j] = true;
      t_far[j] = vehicle_hit_[j].distance_m;
    }
}

// out.surface / out.own_vehicle: the nearest surface of the world and the car's body along each
// lane's ray, up to its piece's end.
void LaneCaster::cast_first_pieces(const CastLanes& ray, LaneHits& out) {
  const std::size_t count = firings_->count;
  std::array<float, kLanes> t_far;
  for (std::size_t j = 0; j < count; ++j)
    t_far[j] = static_cast<float>(ray.length_m[static_cast<Eigen::Index>(j)]);
  out.own_vehicle.fill(false);
  if (s_.vehicle)
    cast_vehicle(ray.piece.start_m, ray.dir_sensor, count, t_far, out.own_vehicle, packet_);
  load_packet(ray.start_world, ray.dir_world, packet_);
  intersect_packet(s_.world, count, t_far, out.surface, false, packet_);
  // An instance's hit has its normal in out.surface (finish_hits() takes it from there).
  unsigned instanced = 0;
  for (std::size_t j = 0; j < kLanes; ++j)  // all lanes: GCC vectorises it
    instanced |= (packet_.hit.instID[0][j] != RTC_INVALID_GEOMETRY_ID ? 1u : 0u) << j;
  off_packet_ = static_cast<std::uint16_t>(instanced & lanes_below(count));
  if (s_.vehicle)
    for (std::size_t j = 0; j < count; ++j)
      if (out.own_vehicle[j] && take_vehicle_hit(j, j, out.surface[j], out.own_vehicle[j]))
        off_packet_ |= lane_bit(j);
}

// After cast_vehicle() and the world's cast of the same rays: `hit` (the world's) stands where
// the world was hit; else the body's hit vehicle_hit_[k], if any, for the pulse of lane `lane`,
// its normal in the world frame (the return value: whether it was taken). own_vehicle: whether
// `hit` is the body's.
bool LaneCaster::take_vehicle_hit(std::size_t k, std::size_t lane, SurfaceHit& hit,
                                  bool& own_vehicle) const {
  if (hit.hit() || !own_vehicle) {
    own_vehicle = false;
    return false;
  }
  hit = vehicle_hit_[k];
  hit.normal = vehicle_normal_in_world(lane_pose(lane), hit.normal);
  return true;
}

// The vehicle's normal is in the vehicle frame: bring it to the world frame.
Eigen::Vector3f LaneCaster::vehicle_normal_in_world(const Eigen::Isometry3d& T_world_sensor,
                                                    const Eigen::Vector3f& normal_vehicle) const {
  return (T_world_sensor.linear() *
          (s_.T_vehicle_sensor.linear().transpose() * normal_vehicle.cast<double>()))
      .cast<float>();
}

// later_hit_ / later_own_vehicle_: the nearest surface of the world and the car's body along
// each of later_piece_[0, count), up to its end, cast as one packet in later_packet_.
void LaneCaster::cast_later_packet(std::size_t count) {
  std::array<float, kLanes> t_far;
  for (std::size_t k = 0; k < count; ++k) t_far[k] = static_cast<float>(later_piece_[k].length_m);
  later_own_vehicle_.fill(false);
  if (s_.vehicle)
    cast_vehicle(later_lanes(count, [](const PieceRay& p) { return p.start_sensor; }),
                 later_lanes(count, [](const PieceRay& p) { return p.dir_sensor; }), count, t_far,
                 later_own_vehicle_, later_packet_);
  load_packet(later_lanes(count, [](const PieceRay& p) { return p.start_world; }),
              later_lanes(count, [](const PieceRay& p) { return p.dir_world; }), later_packet_);
  intersect_packet(s_.world, count, t_far, later_hit_, true, later_packet_);
  for (std::size_t k = 0; k < count; ++k)
    take_vehicle_hit(k, later_lane_[k], later_hit_[k], later_own_vehicle_[k]);
}

// Lane k of the result: vector_of(later_piece_[k]) for k < count, the spare lanes lane 0's.
template <class VectorOf>
BeamLanes3 LaneCaster::later_lanes(std::size_t count, VectorOf vector_of) const {
  BeamLanes3 lanes;
  for (std::size_t k = 0; k < kLanes; ++k)
    lanes.row(static_cast<Eigen::Index>(k)) =
        vector_of(later_piece_[k < count ? k : 0]).transpose();
  return lanes;
}

// The first `count` rays of `rays` (up to 16, loaded by load_packet) as one Embree packet. With
// `normals` false, flattened geometries' hits are left without their normal (Ng stays in `rays`
// for finish_hits()); an instance's hit has it.
void LaneCaster::intersect_packet(const EmbreeScene& scene, std::size_t count,
                                  const std::array<float, kLanes>& t_far,
                                  std::array<SurfaceHit, kLanes>& out, bool normals,
                                  RTCRayHit16& rays) {
  alignas(64) int valid[kLanes];
  if (count == kLanes) {  // most packets: plain copies, which GCC vectorises
    std::fill_n(valid, kLanes, -1);
    std::copy_n(t_far.begin(), kLanes, rays.ray.tfar);
  } else {
    for (std::size_t j = 0; j < kLanes; ++j) {
      const bool active = j < count;
      valid[j] = active ? -1 : 0;
      rays.ray.tfar[j] = t_far[active ? j : 0];  // the other ray fields: see the constructor
    }
  }
  // Plain fills, apart from the loop above: GCC vectorises them.
  std::fill_n(rays.hit.geomID, kLanes, RTC_INVALID_GEOMETRY_ID);
  std::fill_n(rays.hit.instID[0], kLanes, RTC_INVALID_GEOMETRY_ID);
  rtcIntersect16(valid, scene.rtc_scene(), &coherent_context_, &rays);
  rays_ += count;
  for (std::size_t j = 0; j < count; ++j) {
    if (rays.hit.geomID[j] == RTC_INVALID_GEOMETRY_ID) {
      out[j] = SurfaceHit{};
      continue;
    }
    if (normals || rays.hit.instID[0][j] != RTC_INVALID_GEOMETRY_ID)
      scene.resolve(rays.hit.geomID[j], rays.hit.instID[0][j], rays.hit.primID[j],
                    {rays.hit.Ng_x[j], rays.hit.Ng_y[j], rays.hit.Ng_z[j]}, rays.ray.tfar[j],
                    out[j]);
    else
      scene.resolve_without_normal(rays.hit.geomID[j], rays.hit.instID[0][j], rays.hit.primID[j],
                                   rays.ray.tfar[j], out[j]);
  }
}

// What the sensor measures of each lane's hit in out.surface along `ray` (lanes without one
// compute on whatever packet_ holds). The world cast's distances and normals are read straight
// from Embree's arrays in packet_, without a per-lane copy; only the lanes off the packet (own
// vehicle, later pieces, instances) are patched from out.surface.
void LaneCaster::finish_hits(const CastLanes& ray, LaneHits& out) const {
  using Floats = Eigen::Map<const sensor::BeamLanesF>;
  BeamLanes t_m = Floats(packet_.ray.tfar).cast<double>();
  const sensor::BeamLanesF ng_x = Floats(packet_.hit.Ng_x), ng_y = Floats(packet_.hit.Ng_y),
                           ng_z = Floats(packet_.hit.Ng_z);
  // Eigen's Vector3f::normalized() in lanes: n / sqrt(|n|^2), the squares summed as its unrolled
  // reduction does, x^2 + (y^2 + z^2); the sqrt in double, then rounded: float's correctly
  // rounded sqrt (Eigen's float .sqrt() is an approximation under EIGEN_FAST_MATH).
  const sensor::BeamLanesF squared_norm = ng_x * ng_x + (ng_y * ng_y + ng_z * ng_z);
  // (each step evaluated on its own: Eigen does not vectorise a cast inside an expression)
  const BeamLanes squared_norm_d = squared_norm.cast<double>();
  const BeamLanes norm_d = squared_norm_d.sqrt();
  const sensor::BeamLanesF norm = norm_d.cast<float>();
  BeamLanes3 normal;
  normal.col(0) = (ng_x / norm).cast<double>();
  normal.col(1) = (ng_y / norm).cast<double>();
  normal.col(2) = (ng_z / norm).cast<double>();
  // Most windows have no lane off the packet and no normal of length 0: no lane to patch.
  const bool patch = off_packet_ != 0 || !(squared_norm.minCoeff() > 0.0f);
  for (std::size_t j = 0; patch && j < firings_->count; ++j) {
    if (!out.surface[j].hit()) continue;
    const auto lane = static_cast<Eigen::Index>(j);
    if (off_packet_ & lane_bit(j)) {
      t_m[lane] = out.surface[j].distance_m;
      normal.row(lane) = out.surface[j].normal.cast<double>().transpose();
    } else if (!(squared_norm[lane] > 0.0f)) {  // as normalized(): n itself
      normal.row(lane) << ng_x[lane], ng_y[lane], ng_z[lane];
    }
  }
  out.distance_m =
      ray.start_distance_m + t_m / ray.length_m * (ray.piece.end_distance_m - ray.start_distance_m);
  for (Eigen::Index a = 0; a < 3; ++a) {
    out.hit_sensor_m.col(a) = ray.piece.start_m.col(a) + t_m * ray.dir_sensor.col(a);
    out.hit_world_m.col(a) = ray.start_world.col(a) + t_m * ray.dir_world.col(a);
  }
  const BeamLanes3 from_origin = out.hit_sensor_m - ray.piece.origin_m;
  out.range_m = (from_origin.col(0) * from_origin.col(0) + from_origin.col(1) * from_origin.col(1) +
                 from_origin.col(2) * from_origin.col(2))
                    .sqrt();
  out.cos_incidence = (ray.dir_world.col(0) * normal.col(0) + ray.dir_world.col(1) * normal.col(1) +
                       ray.dir_world.col(2) * normal.col(2))
                          .abs()
                          .min(1.0);
  // float: the truth records it as float, and the physics needs it only for retroreflectors
  out.incidence_rad = acos_of_unit_interval(out.cos_incidence).cast<float>().cast<double>();
}

// Casts the (sub-)rays of the window's lanes that missed their first locus piece (`ray`: the
// first pieces) along the pieces after it, one piece of every such lane per packet
// (later_packet_), nearest piece first; on a hit, lane j of `ray` and of `out` hold it.
void LaneCaster::cast_later_pieces(const Eigen::Vector2d& offset, CastLanes& ray, LaneHits& out) {
  const std::size_t count = firings_->count;
  const double max_d = max_distance_m_;
  // Most lasers' first pieces reach the largest distance in every lane: nothing after them.
  if (!(ray.piece.end_distance_m.head(static_cast<Eigen::Index>(count)).minCoeff() < max_d)) return;
  std::array<std::size_t, kLanes> next{};  // lane j's next piece; 0 when done
  std::size_t pending = 0;                 // lanes with a piece to cast
  for (std::size_t j = 0; j < count; ++j) {
    const auto lane = static_cast<Eigen::Index>(j);
    if (out.surface[j].hit() || ray.piece.end_distance_m[lane] == max_d) continue;  // one piece
    later_locus_[j] =
        s_.geometry.locus(laser_index_, firings_->rotation_raw[j], locus_start_m_, max_d);
    next[j] = 1;
    ++pending;
  }
  while (pending > 0) {
    std::size_t pieces = 0;
    for (std::size_t j = 0; j < count; ++j) {
      if (next[j] == 0) continue;
      later_lane_[pieces] = j;
      // The cast of lane j's next piece at its pose, turned by the sub-ray `offset`.
      const sensor::BeamSegment& seg = later_locus_[j].segments[next[j]];
      const Eigen::Isometry3d T = lane_pose(j);
      PieceRay& piece = later_piece_[pieces++];
      piece.start_sensor = seg.start_m;
      piece.length_m = (seg.end_m - seg.start_m).norm();
      piece.dir_sensor = sub_ray_direction((seg.end_m - seg.start_m) / piece.length_m, offset);
      piece.start_world = transformed(T, seg.start_m);
      piece.dir_world = T.linear() * piece.dir_sensor;
    }
    cast_later_packet(pieces);
    for (std::size_t k = 0; k < pieces; ++k) {
      const std::size_t j = later_lane_[k];
      if (later_hit_[k].hit()) {
        take_later_hit(j, k, later_locus_[j].segments[next[j]], ray, out);
        next[j] = 0;
        --pending;
      } else if (++next[j] == later_locus_[j].count) {
        next[j] = 0;
        --pending;
      }
    }
  }
}

// Lane j of `ray` and `out` from later_packet_'s hit k, on lane j's piece `seg`.
void LaneCaster::take_later_hit(std::size_t j, std::size_t k, const sensor::BeamSegment& seg,
                                CastLanes& ray, LaneHits& out) {
  const auto lane = static_cast<Eigen::Index>(j);
  const PieceRay& piece = later_piece_[k];
  out.surface[j] = later_hit_[k];
  out.own_vehicle[j] = later_own_vehicle_[k];
  off_packet_ |= lane_bit(j);
  ray.piece.origin_m.row(lane) = later_locus_[j].origin_m.transpose();
  ray.piece.start_m.row(lane) = seg.start_m.transpose();
  ray.dir_sensor.row(lane) = piece.dir_sensor.transpose();
  ray.start_world.row(lane) = piece.start_world.transpose();
  ray.dir_world.row(lane) = piece.dir_world.transpose();
  ray.length_m[lane] = piece.length_m;
  ray.start_distance_m[lane] = seg.start_distance_m;
  ray.piece.end_distance_m[lane] = seg.end_distance_m;
}

}  // namespace zenea::sim::ZENEA_PULSE_NAMESPACE
