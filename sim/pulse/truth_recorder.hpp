#pragma once
// The truth recorder: each packet's ground truth (sim/ground_truth.hpp's in-memory records) as
// the per-pulse path finds it: the packet's stamps and the sensor pose at every firing, and per
// return the surface struck (material, object, semantic class, flags), where it was struck
// (range, incidence, the point in the sensor and world frames), the laser's firing time and why
// the return is what it is. The file formats are GroundTruthWriter's (docs/ground-truth-format.md).

#include <Eigen/Geometry>
#include <limits>

#include "sim/pulse/isa.hpp"
#include "sim/simulator_internals.hpp"

namespace zenea::sim::ZENEA_PULSE_NAMESPACE {

class TruthRecorder {
 public:
  explicit TruthRecorder(const LidarSimulator::Impl& impl) : s_(impl) {}

  // The packet's header and firing poses, its returns sized for the packet's firings:
  // T_world_sensor[f] at firing f's start, T_world_sensor[firing_count] at the next packet's
  // first firing.
  void begin_packet(const sensor::PacketFrame& frame, const Eigen::Isometry3d* T_world_sensor,
                    PacketTruth& truth) const {
    truth.header.packet_index = frame.index;
    truth.header.stamp_s = frame.stamp_s;
    truth.header.stamp_us_since_hour = frame.stamp_us_since_hour;
    truth.firings.resize(frame.firing_count);
    truth.returns.resize(frame.firing_count * s_.framer.returns_per_firing() * detail::kLasers);
    for (std::size_t f = 0; f < frame.firing_count; ++f)
      truth.firings[f] =
          firing_pose(frame.firings[f].start_s, frame.firings[f].rotation_raw, T_world_sensor[f]);
    truth.next_firing = firing_pose(frame.next_firing_s, 0, T_world_sensor[frame.firing_count]);
  }

  // Return r of `laser` in firing `firing` of `truth`.
  ReturnTruth& return_of(PacketTruth& truth, std::size_t firing, std::size_t r, int laser) const {
    return truth.returns[(firing * s_.framer.returns_per_firing() + r) * detail::kLasers +
                         static_cast<std::size_t>(laser)];
  }

  // A return whose pulse struck nothing: no surface, NaN geometry.
  static void record_no_surface(ReturnTruth& t) { t = kNoSurfaceTruth; }

  // The surface a return comes from (`material`: Impl::material_of()'s).
  void record_surface(const SurfaceHit& surface, bool own_vehicle, const scenes::Material& material,
                      ReturnTruth& t) const {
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

  // Where the surface was struck (Point: anything indexed [0..2], a vector or a lane's row).
  template <class Point>
  static void record_geometry(double range_m, double incidence_rad, const Point& hit_sensor_m,
                              const Point& hit_world_m, ReturnTruth& t) {
    t.true_range_m = static_cast<float>(range_m);
    t.incidence_rad = static_cast<float>(incidence_rad);
    for (Eigen::Index k = 0; k < 3; ++k) {
      t.hit_sensor_m[static_cast<std::size_t>(k)] = static_cast<float>(hit_sensor_m[k]);
      t.hit_world_m[static_cast<std::size_t>(k)] = static_cast<float>(hit_world_m[k]);
    }
  }

  // The fields every return has: its place, its laser's firing time, its reason.
  static void record_outcome(int laser, std::size_t firing, std::size_t r, float time_offset_s,
                             ReturnReason reason, ReturnTruth& t) {
    t.firing = static_cast<std::uint8_t>(firing);
    t.laser = static_cast<std::uint8_t>(laser);
    t.return_index = static_cast<std::uint8_t>(r);
    t.time_offset_s = time_offset_s;
    t.reason = reason;
  }

 private:
  static constexpr ReturnTruth kNoSurfaceTruth = [] {
    constexpr float nan = std::numeric_limits<float>::quiet_NaN();
    ReturnTruth t;
    t.true_range_m = nan;
    t.incidence_rad = nan;
    t.hit_sensor_m = {nan, nan, nan};
    t.hit_world_m = {nan, nan, nan};
    return t;
  }();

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

  const LidarSimulator::Impl& s_;
};

}  // namespace zenea::sim::ZENEA_PULSE_NAMESPACE
