#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "sensor_model/packet_codec.hpp"
#include "sim/counter_rng.hpp"
#include "sim/simulator_internals.hpp"

namespace zenea::sim {

namespace {

using detail::kLasers;
using detail::kMaxSubRays;
constexpr std::uint32_t kStreamNoise = 0;
constexpr std::uint32_t kStreamDropout = 1;
constexpr double kBlockingStartM = 0.3;  // HDL-64E head radius ~0.1 m (housing 203 mm wide)

// acos(x) for x in [0, 1] in lanes: Abramowitz & Stegun 4.4.46, sqrt(1 - x) times a degree-7
// polynomial, |error| <= 2e-8 rad (below float resolution); the libm acosf call was 4 % of the
// simulator.
sensor::BeamLanes acos_of_unit_interval(const sensor::BeamLanes& x) {
  const sensor::BeamLanes p =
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

// Whether the segment o + t d, t in [0, t_far], of any lane j < count meets the box: the slab
// test in lanes, with reciprocals (the box's margin is far above their rounding). A lane whose
// arithmetic meets a NaN (a direction component of 0 on a face plane) counts as meeting it.
bool any_segment_meets_box(const Eigen::AlignedBox3d& box, const sensor::BeamLanes3& o,
                           const sensor::BeamLanes3& d,
                           const std::array<float, sensor::kBeamLanes>& t_far, std::size_t count) {
  using Lanes = sensor::BeamLanes;
  Lanes t0 = Lanes::Zero();
  Lanes t1 = Eigen::Map<const sensor::BeamLanesF>(t_far.data()).cast<double>();
  for (Eigen::Index axis = 0; axis < 3; ++axis) {
    const Lanes inverse = d.col(axis).inverse();
    const Lanes to_min = (box.min()[axis] - o.col(axis)) * inverse;
    const Lanes to_max = (box.max()[axis] - o.col(axis)) * inverse;
    t0 = t0.max(to_min.min(to_max));
    t1 = t1.min(to_min.max(to_max));
  }
  for (std::size_t j = 0; j < count; ++j)
    if (!(t0[static_cast<Eigen::Index>(j)] > t1[static_cast<Eigen::Index>(j)])) return true;
  return false;
}

// T * p (transformed()) in every lane: the same IEEE operations.
sensor::BeamLanes3 transformed(const Eigen::Isometry3d& T, const sensor::BeamLanes3& p) {
  sensor::BeamLanes3 out;
  for (Eigen::Index row = 0; row < 3; ++row)
    out.col(row) =
        T.translation()[row] + (T(row, 0) * p.col(0) + T(row, 1) * p.col(1) + T(row, 2) * p.col(2));
  return out;
}
// T.linear() * d in every lane: the same IEEE operations.
sensor::BeamLanes3 rotated(const Eigen::Isometry3d& T, const sensor::BeamLanes3& d) {
  sensor::BeamLanes3 out;
  for (Eigen::Index row = 0; row < 3; ++row)
    out.col(row) = T(row, 0) * d.col(0) + T(row, 1) * d.col(1) + T(row, 2) * d.col(2);
  return out;
}

// A return's truth before anything is known: no surface, NaN geometry.
constexpr ReturnTruth kNoSurfaceTruth = [] {
  constexpr float nan = std::numeric_limits<float>::quiet_NaN();
  ReturnTruth t;
  t.true_range_m = nan;
  t.incidence_rad = nan;
  t.hit_sensor_m = {nan, nan, nan};
  t.hit_world_m = {nan, nan, nan};
  return t;
}();

// One surface struck by one (sub-)ray.
struct RayHit {
  double distance_m = 0.0;  // decoded distance on the locus (the sensor's measured quantity)
  double range_m = 0.0;     // beam origin -> hit
  double incidence_rad = 0.0;
  double cos_incidence = 1.0;
  Eigen::Vector3d hit_sensor = Eigen::Vector3d::Zero();
  Eigen::Vector3d hit_world = Eigen::Vector3d::Zero();
  SurfaceHit surface;
  bool own_vehicle = false;
};

// An echo: the merged sub-ray hits closer than echo_separation_m.
struct Echo {
  double distance_m = 0.0;
  double power = 0.0;  // relative to the detection threshold
  double intensity = 0.0;
  int representative = -1;  // sub-ray hit giving the truth fields
};

// Everything one worker needs to simulate a chunk of consecutive packets. The chunk's firings are
// taken in windows of kWindowFirings; within a window every laser's rays are cast as Embree
// packets of 16 consecutive firings: one beam sweeping 0.17 deg per firing (600 rpm) gives far
// more coherent packets than the 64 beams of one firing, which fan over 27 deg (3.4x fewer
// cycles per ray than single rays, docs/performance.md).
class ChunkSimulator final : public detail::ChunkWorker {
 public:
  ChunkSimulator(const LidarSimulator::Impl& impl, const SimulatorConfig& config,
                 const sensor::Trajectory& trajectory, double start_s)
      : s_(impl), config_(config), trajectory_(trajectory), start_s_(start_s) {
    rtcInitIntersectContext(&coherent_context_);
    coherent_context_.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    // The packets' fields that every cast sets alike, once: Embree writes only tfar and the hits.
    for (RTCRayHit16* rays : {&packet_, &later_packet_})
      for (std::size_t j = 0; j < kPacketRays; ++j) {
        rays->ray.tnear[j] = 0.0f;
        rays->ray.time[j] = 0.0f;
        rays->ray.mask[j] = 0xFFFFFFFFu;
        rays->ray.id[j] = static_cast<unsigned>(j);
        rays->ray.flags[j] = 0;
        // Embree writes Ng for hits only; the other lanes are computed on (finish_hits()).
        rays->hit.Ng_x[j] = rays->hit.Ng_y[j] = rays->hit.Ng_z[j] = 0.0f;
      }
  }

  std::uint64_t rays() const override { return rays_; }
  const ReasonCounts& returns_by_reason() const override { return returns_by_reason_; }

  void simulate(std::uint64_t first_packet, std::vector<SimulatedPacket>& out) override {
    firings_.clear();
    data_.assign(out.size(), sensor::DataPacket{});
    poses_.resize(out.size() * (s_.firings + 1));
    for (std::size_t i = 0; i < out.size(); ++i) begin_packet(first_packet + i, i, out[i]);
    const std::size_t n = s_.sub_ray_offsets.size();
    for (std::size_t w = 0; w < firings_.size(); w += kWindowFirings) {
      const std::size_t count = std::min(kWindowFirings, firings_.size() - w);
      prepare_window(w, count);
      if (single_) {
        for (std::size_t j = 0; j < count; ++j) {
          const Firing& firing = firings_[w + j];
          firing_truth_[j] = &out[firing.packet].truth.returns[firing.firing * kLasers];
        }
        if (config_.noise_enabled) draw_first_echo_noise(w, count);
      } else {
        ray_hits_.resize(count * kLasers * n);
        found_.assign(ray_hits_.size(), 0);
      }
      for (const int laser : kLaserOrder) {
        prepare_laser(laser, count);
        cast_laser(laser, count);
      }
      if (!single_) simulate_window(w, count, out);
    }
    for (std::size_t i = 0; i < out.size(); ++i) sensor::encode_packet(data_[i], out[i].bytes);
  }

 private:
  static constexpr std::size_t kWindowFirings = 16;  // one Embree packet per laser: fits L2
  static_assert(kWindowFirings == sensor::kBeamLanes, "prepare_window: a firing per lane");
  static constexpr std::size_t kPacketRays = 16;
  static_assert(kWindowFirings == kPacketRays, "cast_laser: a laser's window is one packet");
  // Lasers l and l + 32 fire together (single return: the same offsets in the firing), so
  // taken in turn they share prepare_laser()'s poses.
  static constexpr std::array<int, kLasers> kLaserOrder = [] {
    std::array<int, kLasers> order{};
    for (int l = 0; l < kLasers / 2; ++l) {
      order[static_cast<std::size_t>(2 * l)] = l;
      order[static_cast<std::size_t>(2 * l + 1)] = l + kLasers / 2;
    }
    return order;
  }();

  // One firing of the chunk: encoder angle, random-key counters, poses at its start and at the
  // next firing's start.
  struct Firing {
    std::size_t packet = 0;  // index within the chunk
    std::size_t firing = 0;  // within the packet
    std::uint16_t rotation_raw = 0;
    std::uint64_t revolution = 0, firing_index = 0;
    double stamp_s = 0.0, firing_s = 0.0;
    const Eigen::Isometry3d* pose = nullptr;  // pose[0] at the start, pose[1] at the next
  };

  // A straight piece of the decoder's locus as cast: where it starts and where it goes in the
  // sensor and world frames, and its length.
  struct PieceRay {
    Eigen::Vector3d start_sensor, dir_sensor, start_world, dir_world;
    double length_m = 0.0;
  };

  // PieceRay in lanes: one laser's pulses over the window, a pulse per lane, each cast along
  // one (sub-)ray direction, with the decoded distances its piece spans (start_distance_m,
  // piece.end_distance_m) and the beam origin that ranges are measured from (piece.origin_m).
  // piece.end_m is the first piece's end, for prepare_laser() only.
  struct CastLanes {
    sensor::BeamFirstPieces piece;
    sensor::BeamLanes3 dir_sensor, start_world, dir_world;
    sensor::BeamLanes length_m, start_distance_m;
  };

  // What the sensor measures of each lane's hit (finish_hits()): RayHit's geometry in lanes.
  struct HitLanes {
    sensor::BeamLanes distance_m, range_m, cos_incidence, incidence_rad;
    sensor::BeamLanes3 hit_sensor, hit_world;
  };

  void begin_packet(std::uint64_t packet_index, std::size_t chunk_index, SimulatedPacket& out) {
    const std::size_t F = s_.firings;
    const double stamp_s = start_s_ + static_cast<double>(packet_index) * s_.packet_period_s -
                           s_.first_firing_offset_s;
    PacketTruth& truth = out.truth;
    truth.header.packet_index = packet_index;
    truth.header.stamp_s = stamp_s;
    truth.header.stamp_us_since_hour = stamp_us_since_hour(stamp_s);
    truth.firings.resize(F);
    truth.returns.resize(F * s_.returns * kLasers);

    // Poses at the start of every firing and of the next packet's first firing.
    Eigen::Isometry3d* poses = &poses_[chunk_index * (F + 1)];
    for (std::size_t f = 0; f <= F; ++f)
      poses[f] = trajectory_.interpolate(firing_start_s(stamp_s, f));
    truth.next_firing = firing_pose(firing_start_s(stamp_s, F), 0, poses[F]);

    sensor::DataPacket& packet = data_[chunk_index];
    packet.stamp_us_since_hour = truth.header.stamp_us_since_hour;
    const sensor::StatusBytes status = s_.status.bytes_for_packet(
        packet_index, sensor::status_time_from_unix(static_cast<double>(config_.hour_start_unix_s) +
                                                    std::fmod(std::max(stamp_s, 0.0), 3600.0)));
    packet.status_type = status.type;
    packet.status_value = status.value;

    for (std::size_t f = 0; f < F; ++f) {
      Firing firing;
      firing.packet = chunk_index;
      firing.firing = f;
      firing.stamp_s = stamp_s;
      firing.firing_s = firing_start_s(stamp_s, f);
      const double units =
          (config_.start_rotation_deg + 360.0 * config_.rpm / 60.0 * (firing.firing_s - start_s_)) *
          100.0;
      const auto total_units = static_cast<std::int64_t>(std::llround(units));
      firing.rotation_raw = static_cast<std::uint16_t>(
          ((total_units % sensor::kRotationUnitsPerTurn) + sensor::kRotationUnitsPerTurn) %
          sensor::kRotationUnitsPerTurn);
      firing.revolution = static_cast<std::uint64_t>(
          std::floor(static_cast<double>(total_units) / sensor::kRotationUnitsPerTurn) + (1 << 30));
      firing.firing_index = packet_index * F + f;
      firing.pose = &poses[f];
      firings_.push_back(firing);

      truth.firings[f] = firing_pose(firing.firing_s, firing.rotation_raw, poses[f]);

      const std::size_t block0 = f * 2 * s_.returns;
      for (std::size_t r = 0; r < s_.returns; ++r)
        for (std::size_t half = 0; half < 2; ++half) {
          auto& block = packet.blocks[block0 + 2 * r + half];
          block.block_id = half == 0 ? sensor::kUpperBlockId : sensor::kLowerBlockId;
          block.rotation_raw = firing.rotation_raw;
        }
    }
  }

  static FiringPose firing_pose(double stamp_s, std::uint16_t rotation_raw,
                                const Eigen::Isometry3d& T_world_sensor) {
    FiringPose pose;
    pose.stamp_s = stamp_s;
    pose.rotation_raw = rotation_raw;
    const Eigen::Quaterniond q(T_world_sensor.rotation());
    pose.translation_m = {T_world_sensor.translation().x(), T_world_sensor.translation().y(),
                          T_world_sensor.translation().z()};
    pose.quaternion_xyzw = {q.x(), q.y(), q.z(), q.w()};
    return pose;
  }

  // The window's firings as lanes (one firing per lane; spare lanes repeat the last firing):
  // encoder angles, and the poses at the firings' starts and their steps to the next firing.
  void prepare_window(std::size_t first_firing, std::size_t count) {
    window_first_ = first_firing;
    pose_is_current_ = false;
    time_offset_s_.resize(count * kLasers);
    for (std::size_t j = 0; j < kWindowFirings; ++j) {
      const auto lane = static_cast<Eigen::Index>(j);
      const Firing& firing = firings_[first_firing + std::min(j, count - 1)];
      stamp_s_[lane] = firing.stamp_s;
      firing_s_[lane] = firing.firing_s;
      firing_in_packet_[j] = firing.firing;
      rotation_raw_[j] = firing.rotation_raw;
      const auto p0 = firing.pose[0].matrix().topRows<3>().reshaped();
      pose0_.row(lane) = p0.transpose().array();
      pose_step_.row(lane) =
          (firing.pose[1].matrix().topRows<3>().reshaped() - p0).transpose().array();
    }
  }

  // One laser over the window, in lanes (Eigen's packets; the same IEEE operations as one pulse
  // at a time): the pose at the laser's own firing time (linear between the firing's poses,
  // 48 us apart) and the first piece of its locus, in the sensor and the world frame (axis_).
  void prepare_laser(int laser, std::size_t count) {
    using Lanes = sensor::BeamLanes;
    Lanes offset_s;
    for (std::size_t j = 0; j < kWindowFirings; ++j)
      offset_s[static_cast<Eigen::Index>(j)] =
          s_.laser_offset_s[firing_in_packet_[j] * kLasers + laser];
    for (std::size_t j = 0; j < count; ++j)
      time_offset_s_[j * kLasers + static_cast<std::size_t>(laser)] =
          static_cast<float>(offset_s[static_cast<Eigen::Index>(j)]);
    if (!pose_is_current_ || (offset_s != pose_offset_s_).any()) {
      const Lanes blend = ((stamp_s_ + offset_s) - firing_s_) / s_.firing_period_s;
      for (Eigen::Index e = 0; e < 12; ++e)  // per column, see axis_.dir_sensor
        pose_.col(e) = pose0_.col(e) + pose_step_.col(e) * blend;
      pose_offset_s_ = offset_s;
      pose_is_current_ = true;
    }
    // The beam is followed from kBlockingStartM (outside the sensor's own housing: nearer
    // surfaces than that cannot exist) to the largest encodable distance; starting there also
    // leaves out the two-point correction's kinks near d = 0, so most pulses need one ray.
    const auto index = static_cast<std::size_t>(s_.laser_index[laser]);
    CastLanes& ray = axis_;
    s_.geometry.first_pieces(index, rotation_raw_, locus_start_m(),
                             s_.geometry.max_encodable_m(index), ray.piece);
    ray.start_distance_m.setConstant(locus_start_m());
    const sensor::BeamLanes3 dir = ray.piece.end_m - ray.piece.start_m;
    ray.length_m =
        (dir.col(0) * dir.col(0) + dir.col(1) * dir.col(1) + dir.col(2) * dir.col(2)).sqrt();
    // per column: Eigen does not vectorise colwise() broadcasts
    for (Eigen::Index a = 0; a < 3; ++a) ray.dir_sensor.col(a) = dir.col(a) / ray.length_m;
    // In the world frame: per lane what transformed(T, start) and T.linear() * dir give per
    // pulse; R(row, col) is pose_.col(3 col + row), t(row) pose_.col(9 + row).
    const sensor::BeamLanes3& start = ray.piece.start_m;
    for (Eigen::Index row = 0; row < 3; ++row) {
      const auto r0 = pose_.col(row), r1 = pose_.col(3 + row), r2 = pose_.col(6 + row);
      ray.start_world.col(row) =
          pose_.col(9 + row) + (r0 * start.col(0) + r1 * start.col(1) + r2 * start.col(2));
      ray.dir_world.col(row) =
          r0 * ray.dir_sensor.col(0) + r1 * ray.dir_sensor.col(1) + r2 * ray.dir_sensor.col(2);
    }
  }

  // Lane j of `lanes` as a vector.
  static Eigen::Vector3d lane_vector(const sensor::BeamLanes3& lanes, std::size_t j) {
    return lanes.row(static_cast<Eigen::Index>(j)).transpose();
  }

  // Lane j's sensor pose (prepare_laser()).
  Eigen::Isometry3d lane_pose(std::size_t j) const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.matrix().topRows<3>().reshaped() = pose_.row(static_cast<Eigen::Index>(j)).transpose();
    return T;
  }

  // Every sub-ray of one laser's pulses over the window (prepare_laser()), each as one Embree
  // packet of the window's firings along the first locus piece (the later pieces, rare, in
  // packets of the rays that missed the first), their hits finished in lanes. The default
  // pulse (one sub-ray, one return) is measured and recorded here; the others are kept in
  // ray_hits_ for simulate_window().
  void cast_laser(int laser, std::size_t count) {
    const std::size_t n = s_.sub_ray_offsets.size();
    for (std::size_t k = 0; k < n; ++k) {
      const Eigen::Vector2d& offset = s_.sub_ray_offsets[k];
      CastLanes& ray = n == 1 ? axis_ : sub_ray_;
      if (n > 1) aim_sub_ray(offset, count, ray);
      cast_first_pieces(ray, count);
      cast_later_pieces(laser, count, offset, ray);
      finish_hits(ray, count);
      if (single_) {
        record_returns(laser, count);
        continue;
      }
      for (std::size_t j = 0; j < count; ++j) {
        if (!struck_[j].hit()) continue;
        const std::size_t slot = (j * kLasers + static_cast<std::size_t>(laser)) * n + k;
        ray_hits_[slot] = ray_hit(j);
        found_[slot] = 1;
      }
    }
  }

  // `ray`: axis_ turned by the sub-ray `offset` (radians) in every lane.
  void aim_sub_ray(const Eigen::Vector2d& offset, std::size_t count, CastLanes& ray) const {
    ray = axis_;
    if (on_axis(offset)) return;
    for (std::size_t j = 0; j < count; ++j) {
      const auto lane = static_cast<Eigen::Index>(j);
      const Eigen::Vector3d dir = sub_ray_direction(lane_vector(axis_.dir_sensor, j), offset);
      const Eigen::Isometry3d T = lane_pose(j);
      ray.dir_sensor.row(lane) = dir.transpose();
      ray.start_world.row(lane) = transformed(T, lane_vector(ray.piece.start_m, j)).transpose();
      ray.dir_world.row(lane) = (T.linear() * dir).transpose();
    }
  }

  // vehicle_hit_: the car's body along the first `count` lanes' rays (sensor frame), up to
  // t_far, cast in `rays`; a lane that hits it gets own_vehicle true and t_far shortened to it.
  // Most beams point away from the car: no cast unless one ray comes near its bounding box.
  void cast_vehicle(const sensor::BeamLanes3& start_sensor, const sensor::BeamLanes3& dir_sensor,
                    std::size_t count, std::array<float, kPacketRays>& t_far,
                    std::array<bool, kPacketRays>& own_vehicle, RTCRayHit16& rays) {
    const sensor::BeamLanes3 origin = transformed(s_.T_vehicle_sensor, start_sensor);
    const sensor::BeamLanes3 direction = rotated(s_.T_vehicle_sensor, dir_sensor);
    if (!any_segment_meets_box(s_.vehicle_bounds_m, origin, direction, t_far, count)) return;
    load_packet(origin, direction, rays);
    intersect_packet(*s_.vehicle, count, t_far, vehicle_hit_, true, rays);
    for (std::size_t j = 0; j < count; ++j)
      if (vehicle_hit_[j].hit()) {
        own_vehicle[j] = true;
        t_far[j] = vehicle_hit_[j].distance_m;
      }
  }

  // struck_ / own_vehicle_: the nearest surface of the world and the car's body along each
  // lane's ray, up to its piece's end.
  void cast_first_pieces(const CastLanes& ray, std::size_t count) {
    std::array<float, kPacketRays> t_far;
    for (std::size_t j = 0; j < count; ++j)
      t_far[j] = static_cast<float>(ray.length_m[static_cast<Eigen::Index>(j)]);
    own_vehicle_.fill(false);
    if (s_.vehicle)
      cast_vehicle(ray.piece.start_m, ray.dir_sensor, count, t_far, own_vehicle_, packet_);
    load_packet(ray.start_world, ray.dir_world, packet_);
    intersect_packet(s_.world, count, t_far, struck_, false, packet_);
    // An instance's hit has its normal in struck_ (finish_hits() takes it from there).
    unsigned instanced = 0;
    for (std::size_t j = 0; j < kPacketRays; ++j)  // all lanes: GCC vectorises it
      instanced |= (packet_.hit.instID[0][j] != RTC_INVALID_GEOMETRY_ID ? 1u : 0u) << j;
    off_packet_ = static_cast<std::uint16_t>(instanced & lanes_below(count));
    if (s_.vehicle)
      for (std::size_t j = 0; j < count; ++j)
        if (own_vehicle_[j] && take_vehicle_hit(j, j, struck_[j], own_vehicle_[j]))
          off_packet_ |= lane_bit(j);
  }

  // After cast_vehicle() and the world's cast of the same rays: `hit` (the world's) stands where
  // the world was hit; else the body's hit vehicle_hit_[k], if any, for the pulse of lane
  // `lane`, its normal in the world frame (the return value: whether it was taken). own_vehicle:
  // whether `hit` is the body's.
  bool take_vehicle_hit(std::size_t k, std::size_t lane, SurfaceHit& hit, bool& own_vehicle) const {
    if (hit.hit() || !own_vehicle) {
      own_vehicle = false;
      return false;
    }
    hit = vehicle_hit_[k];
    hit.normal = vehicle_normal_in_world(lane_pose(lane), hit.normal);
    return true;
  }

  double firing_start_s(double stamp_s, std::size_t firing) const {
    return firing < s_.firings ? stamp_s + sensor::firing_start_offset_s(
                                               sensor::SensorModel::kHdl64e, s_.mode, firing)
                               : stamp_s + s_.packet_period_s + s_.first_firing_offset_s;
  }

  static std::uint32_t stamp_us_since_hour(double stamp_s) {
    const auto us = static_cast<std::int64_t>(std::llround(stamp_s * 1.0e6));
    constexpr std::int64_t kHourUs = 3600LL * 1000000LL;
    return static_cast<std::uint32_t>(((us % kHourUs) + kHourUs) % kHourUs);
  }

  static std::uint16_t lane_bit(std::size_t j) { return static_cast<std::uint16_t>(1u << j); }
  static std::uint16_t lanes_below(std::size_t count) {  // lane_bit(j) for every j < count
    return static_cast<std::uint16_t>((1u << count) - 1u);
  }

  static bool on_axis(const Eigen::Vector2d& offset) {
    return offset.x() == 0.0 && offset.y() == 0.0;
  }

  // Unit direction of a sub-ray `offset` (radians) off the beam's unit direction `dir`.
  static Eigen::Vector3d sub_ray_direction(const Eigen::Vector3d& dir,
                                           const Eigen::Vector2d& offset) {
    if (on_axis(offset)) return dir;
    const Eigen::Vector3d u = dir.unitOrthogonal();
    const Eigen::Vector3d v = dir.cross(u);
    return (dir + offset.x() * u + offset.y() * v).normalized();
  }

  // The vehicle's normal is in the vehicle frame: bring it to the world frame.
  Eigen::Vector3f vehicle_normal_in_world(const Eigen::Isometry3d& T_world_sensor,
                                          const Eigen::Vector3f& normal_vehicle) const {
    return (T_world_sensor.linear() *
            (s_.T_vehicle_sensor.linear().transpose() * normal_vehicle.cast<double>()))
        .cast<float>();
  }

  // later_hit_ / later_own_vehicle_: the nearest surface of the world and the car's body along
  // each of later_piece_[0, count), up to its end, cast as one packet in later_packet_.
  void cast_later_packet(std::size_t count) {
    std::array<float, kPacketRays> t_far;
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

  // The rays of `rays` from lanes (a ray per lane; spare lanes repeat an active one).
  static void load_packet(const sensor::BeamLanes3& origin, const sensor::BeamLanes3& direction,
                          RTCRayHit16& rays) {
    static_assert(sensor::kBeamLanes == kPacketRays);
    using Floats = Eigen::Map<Eigen::Array<float, kPacketRays, 1>>;
    Floats(rays.ray.org_x) = origin.col(0).cast<float>();
    Floats(rays.ray.org_y) = origin.col(1).cast<float>();
    Floats(rays.ray.org_z) = origin.col(2).cast<float>();
    Floats(rays.ray.dir_x) = direction.col(0).cast<float>();
    Floats(rays.ray.dir_y) = direction.col(1).cast<float>();
    Floats(rays.ray.dir_z) = direction.col(2).cast<float>();
  }

  // Lane k of the result: vector_of(later_piece_[k]) for k < count, the spare lanes lane 0's.
  template <class VectorOf>
  sensor::BeamLanes3 later_lanes(std::size_t count, VectorOf vector_of) const {
    sensor::BeamLanes3 lanes;
    for (std::size_t k = 0; k < kPacketRays; ++k)
      lanes.row(static_cast<Eigen::Index>(k)) =
          vector_of(later_piece_[k < count ? k : 0]).transpose();
    return lanes;
  }

  // The first `count` rays of `rays` (up to 16, loaded by load_packet) as one Embree packet.
  // With `normals` false, flattened geometries' hits are left without their normal (Ng stays in
  // `rays` for finish_hits()); an instance's hit has it.
  void intersect_packet(const EmbreeScene& scene, std::size_t count,
                        const std::array<float, kPacketRays>& t_far,
                        std::array<SurfaceHit, kPacketRays>& out, bool normals, RTCRayHit16& rays) {
    alignas(64) int valid[kPacketRays];
    if (count == kPacketRays) {  // most packets: plain copies, which GCC vectorises
      std::fill_n(valid, kPacketRays, -1);
      std::copy_n(t_far.begin(), kPacketRays, rays.ray.tfar);
    } else {
      for (std::size_t j = 0; j < kPacketRays; ++j) {
        const bool active = j < count;
        valid[j] = active ? -1 : 0;
        rays.ray.tfar[j] = t_far[active ? j : 0];  // the other ray fields: see the constructor
      }
    }
    // Plain fills, apart from the loop above: GCC vectorises them (-0.26 M per revolution).
    std::fill_n(rays.hit.geomID, kPacketRays, RTC_INVALID_GEOMETRY_ID);
    std::fill_n(rays.hit.instID[0], kPacketRays, RTC_INVALID_GEOMETRY_ID);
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

  // hits_: what the sensor measures of each lane's hit in struck_ along `ray` (lanes without one
  // compute on whatever packet_ holds). The world cast's distances and normals are read
  // straight from Embree's arrays in packet_, without a per-lane copy; only the lanes off the
  // packet (own vehicle, later pieces, instances) are patched from struck_.
  void finish_hits(const CastLanes& ray, std::size_t count) {
    using Floats = Eigen::Map<const sensor::BeamLanesF>;
    sensor::BeamLanes t_m = Floats(packet_.ray.tfar).cast<double>();
    const sensor::BeamLanesF ng_x = Floats(packet_.hit.Ng_x), ng_y = Floats(packet_.hit.Ng_y),
                             ng_z = Floats(packet_.hit.Ng_z);
    // Eigen's Vector3f::normalized() in lanes: n / sqrt(|n|^2), the squares summed as its
    // unrolled reduction does, x^2 + (y^2 + z^2); the sqrt in double, then rounded: float's
    // correctly rounded sqrt (Eigen's float .sqrt() is an approximation under EIGEN_FAST_MATH).
    const sensor::BeamLanesF squared_norm = ng_x * ng_x + (ng_y * ng_y + ng_z * ng_z);
    // (each step evaluated on its own: Eigen does not vectorise a cast inside an expression)
    const sensor::BeamLanes squared_norm_d = squared_norm.cast<double>();
    const sensor::BeamLanes norm_d = squared_norm_d.sqrt();
    const sensor::BeamLanesF norm = norm_d.cast<float>();
    sensor::BeamLanes3 normal;
    normal.col(0) = (ng_x / norm).cast<double>();
    normal.col(1) = (ng_y / norm).cast<double>();
    normal.col(2) = (ng_z / norm).cast<double>();
    // Most windows have no lane off the packet and no normal of length 0: no lane to patch.
    const bool patch = off_packet_ != 0 || !(squared_norm.minCoeff() > 0.0f);
    for (std::size_t j = 0; patch && j < count; ++j) {
      if (!struck_[j].hit()) continue;
      const auto lane = static_cast<Eigen::Index>(j);
      if (off_packet_ & lane_bit(j)) {
        t_m[lane] = struck_[j].distance_m;
        normal.row(lane) = struck_[j].normal.cast<double>().transpose();
      } else if (!(squared_norm[lane] > 0.0f)) {  // as normalized(): n itself
        normal.row(lane) << ng_x[lane], ng_y[lane], ng_z[lane];
      }
    }
    HitLanes& out = hits_;
    out.distance_m = ray.start_distance_m +
                     t_m / ray.length_m * (ray.piece.end_distance_m - ray.start_distance_m);
    for (Eigen::Index a = 0; a < 3; ++a) {
      out.hit_sensor.col(a) = ray.piece.start_m.col(a) + t_m * ray.dir_sensor.col(a);
      out.hit_world.col(a) = ray.start_world.col(a) + t_m * ray.dir_world.col(a);
    }
    const sensor::BeamLanes3 from_origin = out.hit_sensor - ray.piece.origin_m;
    out.range_m =
        (from_origin.col(0) * from_origin.col(0) + from_origin.col(1) * from_origin.col(1) +
         from_origin.col(2) * from_origin.col(2))
            .sqrt();
    out.cos_incidence =
        (ray.dir_world.col(0) * normal.col(0) + ray.dir_world.col(1) * normal.col(1) +
         ray.dir_world.col(2) * normal.col(2))
            .abs()
            .min(1.0);
    // float: the truth records it as float, and the physics needs it only for retroreflectors
    out.incidence_rad = acos_of_unit_interval(out.cos_incidence).cast<float>().cast<double>();
  }

  // Lane j of hits_ and struck_ as one RayHit (the general path's).
  RayHit ray_hit(std::size_t j) const {
    const auto lane = static_cast<Eigen::Index>(j);
    RayHit hit;
    hit.distance_m = hits_.distance_m[lane];
    hit.range_m = hits_.range_m[lane];
    hit.incidence_rad = hits_.incidence_rad[lane];
    hit.cos_incidence = hits_.cos_incidence[lane];
    hit.hit_sensor = lane_vector(hits_.hit_sensor, j);
    hit.hit_world = lane_vector(hits_.hit_world, j);
    hit.surface = struck_[j];
    hit.own_vehicle = own_vehicle_[j];
    return hit;
  }

  // The decoder's locus is followed from here (see prepare_laser).
  double locus_start_m() const { return std::min(kBlockingStartM, config_.min_range_m); }

  // Casts the (sub-)rays of the window's lanes that missed their first locus piece (`ray`:
  // the first pieces) along the pieces after it, one piece of every such lane per packet
  // (later_packet_), nearest piece first; on a hit, lane j of `ray`, struck_ and own_vehicle_
  // hold it.
  void cast_later_pieces(int laser, std::size_t count, const Eigen::Vector2d& offset,
                         CastLanes& ray) {
    const auto index = static_cast<std::size_t>(s_.laser_index[laser]);
    const double max_d = s_.geometry.max_encodable_m(index);
    // Most lasers' first pieces reach the largest distance in every lane: nothing after them.
    if (!(ray.piece.end_distance_m.head(static_cast<Eigen::Index>(count)).minCoeff() < max_d))
      return;
    std::array<std::size_t, kPacketRays> next{};  // lane j's next piece; 0 when done
    std::size_t pending = 0;                      // lanes with a piece to cast
    for (std::size_t j = 0; j < count; ++j) {
      const auto lane = static_cast<Eigen::Index>(j);
      if (struck_[j].hit() || ray.piece.end_distance_m[lane] == max_d) continue;  // one piece
      later_locus_[j] = s_.geometry.locus(index, rotation_raw_[j], locus_start_m(), max_d);
      next[j] = 1;
      ++pending;
    }
    while (pending > 0) {
      std::size_t pieces = 0;
      for (std::size_t j = 0; j < count; ++j) {
        if (next[j] == 0) continue;
        later_lane_[pieces] = j;
        later_piece_[pieces++] = piece_ray(later_locus_[j].segments[next[j]], lane_pose(j), offset);
      }
      cast_later_packet(pieces);
      for (std::size_t k = 0; k < pieces; ++k) {
        const std::size_t j = later_lane_[k];
        if (later_hit_[k].hit()) {
          take_later_hit(j, k, later_locus_[j].segments[next[j]], ray);
          next[j] = 0;
          --pending;
        } else if (++next[j] == later_locus_[j].count) {
          next[j] = 0;
          --pending;
        }
      }
    }
  }

  // The cast of `seg` for a pulse at pose T, turned by the sub-ray `offset`.
  static PieceRay piece_ray(const sensor::BeamSegment& seg, const Eigen::Isometry3d& T,
                            const Eigen::Vector2d& offset) {
    PieceRay piece;
    piece.start_sensor = seg.start_m;
    piece.length_m = (seg.end_m - seg.start_m).norm();
    piece.dir_sensor = sub_ray_direction((seg.end_m - seg.start_m) / piece.length_m, offset);
    piece.start_world = transformed(T, seg.start_m);
    piece.dir_world = T.linear() * piece.dir_sensor;
    return piece;
  }

  // Lane j of `ray`, struck_ and own_vehicle_ from later_packet_'s hit k, on lane j's piece `seg`.
  void take_later_hit(std::size_t j, std::size_t k, const sensor::BeamSegment& seg,
                      CastLanes& ray) {
    const auto lane = static_cast<Eigen::Index>(j);
    const PieceRay& piece = later_piece_[k];
    struck_[j] = later_hit_[k];
    own_vehicle_[j] = later_own_vehicle_[k];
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

  const scenes::Material& material_of(const SurfaceHit& surface, bool own_vehicle) const {
    return own_vehicle ? s_.vehicle_materials[surface.material] : s_.materials[surface.material];
  }
  const scenes::Material& material_of(const RayHit& hit) const {
    return material_of(hit.surface, hit.own_vehicle);
  }

  // The surface fields of `t`: material, flags, object, semantic class (`material`: the
  // surface's, material_of()).
  void fill_surface_truth(const SurfaceHit& surface, bool own_vehicle,
                          const scenes::Material& material, ReturnTruth& t) const {
    t.material = static_cast<std::uint16_t>(surface.material);
    t.flags = material.retroreflective ? kFlagRetroreflective : 0;
    if (own_vehicle) {
      t.object = kOwnVehicleObject;
      t.semantic = static_cast<std::uint8_t>(scenes::SemanticClass::kVehicle);
      t.flags |= kFlagOwnVehicle;
    } else {
      t.object = surface.object;
      const scenes::SemanticClass semantic = s_.semantic[surface.object];
      t.semantic = static_cast<std::uint8_t>(semantic);
      if (semantic == scenes::SemanticClass::kGround) t.flags |= kFlagGround;
    }
  }

  // Every field of `t` but its position (firing, laser, return index, time offset) and reason.
  void fill_truth(const RayHit& hit, ReturnTruth& t) const {
    fill_surface_truth(hit.surface, hit.own_vehicle, material_of(hit), t);
    t.true_range_m = static_cast<float>(hit.range_m);
    t.incidence_rad = static_cast<float>(hit.incidence_rad);
    for (int k = 0; k < 3; ++k) {
      t.hit_sensor_m[k] = static_cast<float>(hit.hit_sensor[k]);
      t.hit_world_m[k] = static_cast<float>(hit.hit_world[k]);
    }
  }

  // The echoes of one pulse from the hits[0, hit_count) of its sub-rays, the returns the mode
  // reports, their raw distance and intensity, and the truth records (record_returns() for one
  // sub-ray and one return).
  void simulate_laser(int laser, RayHit* hits, std::size_t hit_count, const FiringRandom& random,
                      float time_offset_s, std::size_t firing, sensor::DataPacket& packet,
                      PacketTruth& truth) {
    std::size_t echo_count = 0;
    if (hit_count > 0) {
      if (hit_count > 1)  // one sub-ray: nothing to sort
        std::sort(hits, hits + hit_count,
                  [](const RayHit& a, const RayHit& b) { return a.distance_m < b.distance_m; });
      for (std::size_t k = 0; k < hit_count; ++k) {
        const RayHit& hit = hits[k];
        const scenes::Material& material = material_of(hit);
        const sensor::EchoPhysics physics =
            s_.physics.echo(material.reflectivity_905nm, material.retroreflective,
                            hit.incidence_rad, hit.cos_incidence, hit.range_m, laser);
        const double power = sub_ray_weight_ * physics.relative_power;
        const double intensity = sub_ray_weight_ * s_.physics.calibrated_intensity(physics);
        if (echo_count == 0 ||
            hit.distance_m - echoes_[echo_count - 1].distance_m > config_.echo_separation_m) {
          // A new echo: this hit's values as they are (no weighted average of one value).
          echoes_[echo_count++] = {hit.distance_m, power, intensity, static_cast<int>(k)};
          continue;
        }
        Echo& echo = echoes_[echo_count - 1];
        const double total = echo.power + power;
        if (total > 0)
          echo.distance_m = (echo.distance_m * echo.power + hit.distance_m * power) / total;
        echo.intensity += intensity;
        if (power > echo.power) echo.representative = static_cast<int>(k);
        echo.power = total;
      }
    }

    // The echoes this mode reports: strongest, last, or both.
    std::array<int, 2> chosen{-1, -1};
    int strongest = -1, last = -1;
    for (std::size_t e = 0; e < echo_count; ++e) {
      if (!detected(echoes_[e])) continue;
      if (strongest < 0 || echoes_[e].power > echoes_[strongest].power)
        strongest = static_cast<int>(e);
      last = static_cast<int>(e);
    }
    if (config_.return_mode == sensor::ReturnMode::kLast)
      chosen[0] = last;
    else
      chosen[0] = strongest;
    if (s_.returns == 2) {
      chosen[1] = last;
      if (last == strongest) {  // the second strongest stands in (HDL-32E/VLP manuals)
        int second = -1;
        for (std::size_t e = 0; e < echo_count; ++e)
          if (static_cast<int>(e) != strongest && echoes_[e].power >= 1.0 &&
              (second < 0 || echoes_[e].power > echoes_[second].power))
            second = static_cast<int>(e);
        if (second >= 0) chosen[1] = second;
      }
    }

    for (std::size_t r = 0; r < s_.returns; ++r) {
      ReturnTruth& t = truth.returns[(firing * s_.returns + r) * kLasers + laser];
      // The surface fields written once: the echo's representative, else the nearest surface.
      const RayHit* surface = chosen[r] >= 0  ? &hits[echoes_[chosen[r]].representative]
                              : hit_count > 0 ? &hits[0]
                                              : nullptr;
      if (surface)
        fill_truth(*surface, t);
      else
        t = kNoSurfaceTruth;
      sensor::LaserReturnRaw raw;
      ReturnReason reason = ReturnReason::kNoHit;
      if (chosen[r] >= 0) {
        const double noise = config_.noise_enabled
                                 ? random.gaussian(static_cast<std::uint32_t>(laser),
                                                   kStreamNoise + echo_stream(chosen[r]))
                                 : 0.0;
        const Echo& echo = echoes_[chosen[r]];
        reason = measure(laser, echo.distance_m, echo.intensity, chosen[r], noise, random, raw);
      } else if (hit_count > 0)
        reason = undetected(hits[0].distance_m, config_.min_range_m);
      finish_return(laser, firing, r, time_offset_s, reason, raw, t, packet);
    }
  }

  // The standard normal draw of each pulse's first echo over the window, all at once: the draws
  // are independent, so their long dependency chains overlap (one at a time in the middle of a
  // return's logic they were latency-bound: a fifth of the wall time), and the central region's
  // run 16 to a vector. The uniforms are hashed laser by laser, a firing per lane (GCC vectorises
  // the hash across firings); past a short window's end the lanes repeat its last firing (valid
  // draws whose noise is not used).
  void draw_first_echo_noise(std::size_t first_firing, std::size_t count) {
    std::array<FiringRandom, kWindowFirings> random;
    for (std::size_t j = 0; j < kWindowFirings; ++j) {
      const Firing& firing = firings_[first_firing + std::min(j, count - 1)];
      random[j] = FiringRandom({config_.seed, firing.revolution, firing.firing_index, 0, 0});
    }
    for (std::uint32_t laser = 0; laser < kLasers; ++laser)
      for (std::size_t j = 0; j < kWindowFirings; ++j)
        first_echo_uniform_[laser * kWindowFirings + j] =
            random_detail::open_uniform_of(random[j].bits(laser, kStreamNoise + echo_stream(0)));
    inverse_normal_cdf(first_echo_uniform_, first_echo_noise_);
  }

  // The window's pulses with sub-rays or two returns, from ray_hits_ (cast_laser()).
  void simulate_window(std::size_t first_firing, std::size_t count,
                       std::vector<SimulatedPacket>& out) {
    const std::size_t n = s_.sub_ray_offsets.size();
    for (std::size_t j = 0; j < count; ++j) {
      const Firing& firing = firings_[first_firing + j];
      PacketTruth& truth = out[firing.packet].truth;
      const FiringRandom random({config_.seed, firing.revolution, firing.firing_index, 0, 0});
      for (int laser = 0; laser < kLasers; ++laser) {
        const std::size_t pulse = j * kLasers + static_cast<std::size_t>(laser);
        RayHit* hits = &ray_hits_[pulse * n];
        const std::uint8_t* found = &found_[pulse * n];
        // The sub-rays that hit, moved to the front (sub-ray 0 is in place: found_ holds 0 or 1).
        std::size_t hit_count = found[0];
        for (std::size_t k = 1; k < n; ++k)
          if (found[k]) {
            if (hit_count != k) hits[hit_count] = hits[k];
            ++hit_count;
          }
        simulate_laser(laser, hits, hit_count, random, time_offset_s_[pulse], firing.firing,
                       data_[firing.packet], truth);
      }
    }
  }

  // simulate_laser() for one sub-ray and one return (the defaults), for one laser's window in
  // lanes (cast_laser()): the hit, if any, is the one echo, whichever the mode. The same bytes,
  // without the echo bookkeeping; the noise is the pulses' draws from draw_first_echo_noise().
  void record_returns(int laser, std::size_t count) {
    using Lanes = sensor::BeamLanes;
    const auto index = static_cast<std::size_t>(s_.laser_index[laser]);
    Lanes reflectivity = Lanes::Zero();
    sensor::BeamLaneMask retroreflective = sensor::BeamLaneMask::Constant(false);
    for (std::size_t j = 0; j < count; ++j) {
      ReturnTruth& t = firing_truth_[j][laser];
      if (!struck_[j].hit()) {
        t = kNoSurfaceTruth;
        continue;
      }
      const auto lane = static_cast<Eigen::Index>(j);
      const scenes::Material& material = material_of(struck_[j], own_vehicle_[j]);
      reflectivity[lane] = material.reflectivity_905nm;
      retroreflective[lane] = material.retroreflective;
      fill_surface_truth(struck_[j], own_vehicle_[j], material, t);
    }
    const Lanes apparent = s_.physics.apparent_reflectivity(
        reflectivity, retroreflective, hits_.incidence_rad, hits_.cos_incidence, laser);
    // The power itself is not needed, only whether it reaches the threshold.
    const sensor::BeamLaneMask detectable = s_.physics.detectable(apparent, hits_.range_m);
    // measure(), in lanes.
    const Lanes& true_distance_m = hits_.distance_m;
    const Lanes distance_m =
        config_.noise_enabled
            ? s_.physics.noisy_distance(
                  true_distance_m,
                  Lanes(Eigen::Map<const Lanes>(&first_echo_noise_[laser * kWindowFirings])))
            : true_distance_m;
    const sensor::BeamLaneInts distance_raw = s_.geometry.raw_distance(index, distance_m);
    const sensor::BeamLaneInts intensity_raw = sensor::SensorPhysics::raw_intensity_for(
        s_.focal[index], distance_raw, s_.physics.calibrated_intensity(apparent));

    // The members the loop reads, in locals: the truth's byte stores may alias them, so GCC
    // would load them again after every store.
    const Firing* const firings = &firings_[window_first_];
    sensor::DataPacket* const data = data_.data();
    const float* const time_offset_s = &time_offset_s_[static_cast<std::size_t>(laser)];
    const double min_range_m = config_.min_range_m, max_range_m = config_.max_range_m;
    const bool dropouts = dropouts_;
    ReasonCounts counts{};
    for (std::size_t j = 0; j < count; ++j) {
      const auto lane = static_cast<Eigen::Index>(j);
      const Firing& firing = firings[j];
      ReturnTruth& t = firing_truth_[j][laser];
      sensor::LaserReturnRaw raw;
      ReturnReason reason = ReturnReason::kNoHit;
      if (struck_[j].hit()) {
        record_hit_geometry(j, t);
        if (!detectable[lane])
          reason = undetected(true_distance_m[lane], min_range_m);
        else if (true_distance_m[lane] < min_range_m || true_distance_m[lane] > max_range_m ||
                 distance_raw[lane] == 0)
          reason = ReturnReason::kOutOfRange;
        else if (dropouts && dropped(firing, laser, 0))
          reason = ReturnReason::kDropped;
        else {
          reason = ReturnReason::kReturned;
          raw.distance_raw = static_cast<std::uint16_t>(distance_raw[lane]);
          raw.intensity_raw = static_cast<std::uint8_t>(intensity_raw[lane]);
        }
      }
      ++counts[static_cast<std::size_t>(reason)];
      set_return_fields(laser, firing.firing, 0, time_offset_s[j * kLasers], reason, t);
      place_raw(laser, firing.firing, 0, 1, raw, data[firing.packet]);
    }
    for (std::size_t i = 0; i < counts.size(); ++i) returns_by_reason_[i] += counts[i];
  }

  // fill_truth()'s geometry fields from lane j of hits_ (record_returns()).
  void record_hit_geometry(std::size_t j, ReturnTruth& t) const {
    const auto lane = static_cast<Eigen::Index>(j);
    t.true_range_m = static_cast<float>(hits_.range_m[lane]);
    t.incidence_rad = static_cast<float>(hits_.incidence_rad[lane]);
    for (Eigen::Index k = 0; k < 3; ++k) {
      t.hit_sensor_m[k] = static_cast<float>(hits_.hit_sensor(lane, k));
      t.hit_world_m[k] = static_cast<float>(hits_.hit_world(lane, k));
    }
  }

  // Whether the dropout model drops echo `echo_index` of `laser`'s pulse in `firing`.
  bool dropped(const Firing& firing, int laser, int echo_index) const {
    const FiringRandom random({config_.seed, firing.revolution, firing.firing_index, 0, 0});
    return dropped(random, laser, echo_index);
  }
  bool dropped(const FiringRandom& random, int laser, int echo_index) const {
    return s_.physics.dropped(random.uniform(static_cast<std::uint32_t>(laser),
                                             kStreamDropout + echo_stream(echo_index)));
  }

  static bool detected(const Echo& echo) { return !(echo.power < 1.0); }  // threshold power

  // The random streams of a pulse's echo `echo_index` start here (kStreamNoise, kStreamDropout
  // added).
  static std::uint32_t echo_stream(int echo_index) {
    return 16 * static_cast<std::uint32_t>(echo_index);
  }

  // Why the nearest surface gave no detectable echo: too weak, or inside the blocking zone that
  // the sensor cannot range (out of range).
  static ReturnReason undetected(double nearest_distance_m, double min_range_m) {
    return nearest_distance_m < min_range_m ? ReturnReason::kOutOfRange : ReturnReason::kTooWeak;
  }

  // A detectable echo (the `echo_index`-th of its pulse, at decoded distance `true_distance_m`
  // with calibrated `intensity`) measured: range noise (`noise`: its standard normal draw), the
  // range window and encodable distances, dropout, then the raw distance and intensity in `raw`.
  ReturnReason measure(int laser, double true_distance_m, double intensity, int echo_index,
                       double noise, const FiringRandom& random,
                       sensor::LaserReturnRaw& raw) const {
    const auto index = static_cast<std::size_t>(s_.laser_index[laser]);
    double distance_m = true_distance_m;
    if (config_.noise_enabled) distance_m = s_.physics.noisy_distance(distance_m, noise);
    const std::optional<std::uint16_t> distance_raw = s_.geometry.raw_distance(index, distance_m);
    if (true_distance_m < config_.min_range_m || true_distance_m > config_.max_range_m ||
        !distance_raw)
      return ReturnReason::kOutOfRange;
    if (dropouts_ && dropped(random, laser, echo_index)) return ReturnReason::kDropped;
    raw.distance_raw = *distance_raw;
    raw.intensity_raw =
        sensor::SensorPhysics::raw_intensity_for(s_.focal[index], raw.distance_raw, intensity);
    return ReturnReason::kReturned;
  }

  // The fields of return `r` that every return has, and its raw values in the packet.
  void finish_return(int laser, std::size_t firing, std::size_t r, float time_offset_s,
                     ReturnReason reason, const sensor::LaserReturnRaw& raw, ReturnTruth& t,
                     sensor::DataPacket& packet) {
    ++returns_by_reason_[static_cast<std::size_t>(reason)];
    set_return_fields(laser, firing, r, time_offset_s, reason, t);
    place_raw(laser, firing, r, s_.returns, raw, packet);
  }
  static void set_return_fields(int laser, std::size_t firing, std::size_t r, float time_offset_s,
                                ReturnReason reason, ReturnTruth& t) {
    t.firing = static_cast<std::uint8_t>(firing);
    t.laser = static_cast<std::uint8_t>(laser);
    t.return_index = static_cast<std::uint8_t>(r);
    t.time_offset_s = time_offset_s;
    t.reason = reason;
  }
  // Return r of `laser` in `firing` of a packet with `returns` returns per firing.
  static void place_raw(int laser, std::size_t firing, std::size_t r, std::size_t returns,
                        const sensor::LaserReturnRaw& raw, sensor::DataPacket& packet) {
    const std::size_t block = firing * 2 * returns + 2 * r + (laser < 32 ? 0 : 1);
    packet.blocks[block].returns[laser % 32] = raw;
  }

  const LidarSimulator::Impl& s_;
  const SimulatorConfig& config_;
  const sensor::Trajectory& trajectory_;
  double start_s_;
  const bool dropouts_ = s_.physics.intensity_config().dropout_probability > 0.0;
  const double sub_ray_weight_ = 1.0 / static_cast<double>(s_.sub_ray_offsets.size());
  // One sub-ray and one return: every pulse is measured in lanes (record_returns()).
  const bool single_ = s_.sub_ray_offsets.size() == 1 && s_.returns == 1;
  RTCIntersectContext coherent_context_;
  std::vector<Firing> firings_;
  std::vector<Eigen::Isometry3d> poses_;  // per packet of the chunk: firings + 1
  std::vector<sensor::DataPacket> data_;
  // prepare_window()'s firings as lanes; poses as Isometry3d::matrix()'s top 3 rows column by
  // column.
  std::size_t window_first_ = 0;  // the window's first firing in firings_
  sensor::BeamLanes stamp_s_, firing_s_;
  std::array<std::size_t, kWindowFirings> firing_in_packet_{};
  std::array<std::uint16_t, kWindowFirings> rotation_raw_{};
  Eigen::Array<double, kWindowFirings, 12> pose0_, pose_step_;
  // prepare_laser()'s laser over the window: poses at its firing times, first locus pieces
  std::vector<float> time_offset_s_;  // the window's [firing][laser], from the packet stamp
  Eigen::Array<double, kWindowFirings, 12> pose_;
  sensor::BeamLanes pose_offset_s_;  // the laser time offsets pose_ is for, if pose_is_current_
  bool pose_is_current_ = false;
  CastLanes axis_;
  // cast_laser()'s current (sub-)ray: its rays (sub_ray_ when not the axis), what they struck
  // (world or own vehicle; a miss where !hit()), the measured geometry
  CastLanes sub_ray_;
  std::array<SurfaceHit, kPacketRays> struck_, vehicle_hit_;
  std::array<bool, kPacketRays> own_vehicle_{};
  std::uint16_t off_packet_ = 0;  // lane_bit(j): struck_[j] is not the world packet's hit
  HitLanes hits_;
  std::vector<RayHit> ray_hits_;     // [firing][laser][sub-ray], the general path's
  std::vector<std::uint8_t> found_;  // ray_hits_ holds a hit
  alignas(64) RTCRayHit16 packet_;   // the first pieces' rays and hits
  // cast_later_pieces()'s lanes, a locus per lane (in later_locus_[lane]), and its packet of
  // pieces: the lane, piece and hits of each ray
  std::array<sensor::BeamLocus, kPacketRays> later_locus_;
  std::array<std::size_t, kPacketRays> later_lane_{};
  std::array<PieceRay, kPacketRays> later_piece_;
  std::array<SurfaceHit, kPacketRays> later_hit_;
  std::array<bool, kPacketRays> later_own_vehicle_{};
  alignas(64) RTCRayHit16 later_packet_;
  std::array<Echo, kMaxSubRays> echoes_;  // simulate_laser's, at most one per sub-ray
  // draw_first_echo_noise()'s, [laser][firing]
  std::array<double, kLasers * kWindowFirings> first_echo_uniform_{};
  std::array<double, kLasers * kWindowFirings> first_echo_noise_{};
  // record_returns()'s window: its firings' truth records (kLasers each) in the chunk's packets
  std::array<ReturnTruth*, kWindowFirings> firing_truth_{};
  std::uint64_t rays_ = 0;
  ReasonCounts returns_by_reason_{};
};

}  // namespace

std::unique_ptr<detail::ChunkWorker> detail::make_chunk_worker(const LidarSimulator::Impl& impl,
                                                               const SimulatorConfig& config,
                                                               const sensor::Trajectory& trajectory,
                                                               double start_s) {
  return std::make_unique<ChunkSimulator>(impl, config, trajectory, start_s);
}

}  // namespace zenea::sim
