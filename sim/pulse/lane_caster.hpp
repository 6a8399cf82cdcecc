#pragma once
// The lane caster: one laser's pulses over a window of 16 consecutive firings, a firing per lane,
// cast with Embree along the decoder's locus (sensor_model/beam_geometry.hpp) and against the
// car's own body, into what each lane's (sub-)ray struck and what the sensor measures of it.
// docs/simulator.md, steps 3-6.

#include <embree3/rtcore.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "sim/pulse/isa.hpp"
#include "sim/simulator_internals.hpp"

namespace zenea::sim::ZENEA_PULSE_NAMESPACE {

// The window's firings, a firing per lane (spare lanes repeat the last one).
struct FiringLanes {
  std::size_t count = 0;      // firings in the window, up to kLanes
  sensor::BeamLanes stamp_s;  // their packets' stamps
  sensor::BeamLanes start_s;  // their starts
  std::array<std::size_t, kLanes> firing_in_packet{};
  std::array<std::uint16_t, kLanes> rotation_raw{};
  // T_world_sensor at each firing's start and its step to the next firing's, as
  // Isometry3d::matrix()'s top 3 rows column by column.
  Eigen::Array<double, kLanes, 12> pose0, pose_step;
};

// What one laser's pulses over the window struck along one (sub-)ray each, a pulse per lane, and
// what the sensor measures of it; lanes without a hit (!surface[j].hit()) hold arbitrary values.
struct LaneHits {
  sensor::BeamLanes distance_m;  // decoded distance on the locus (the sensor's measured quantity)
  sensor::BeamLanes range_m;     // beam origin -> hit
  sensor::BeamLanes cos_incidence, incidence_rad;
  sensor::BeamLanes3 hit_sensor_m, hit_world_m;
  std::array<SurfaceHit, kLanes> surface;
  std::array<bool, kLanes> own_vehicle{};  // the surface is the car's body's
};

class LaneCaster {
 public:
  // `locus_start_m`: the decoded distance the beams are followed from.
  LaneCaster(const LidarSimulator::Impl& impl, double locus_start_m);
  LaneCaster(const LaneCaster&) = delete;
  LaneCaster& operator=(const LaneCaster&) = delete;

  // The firings the next aim() and cast() calls are about (kept by reference until the next
  // begin_window()).
  void begin_window(const FiringLanes& firings);
  // Laser `laser`'s pulses over the window, fired `time_offset_s` after their packets' stamps:
  // their poses (linear between the firing's poses) and the first pieces of their loci.
  void aim(int laser, const sensor::BeamLanes& time_offset_s);
  // The aimed pulses' sub-ray `sub_ray` (Impl::sub_ray_offsets): the first locus pieces as one
  // Embree packet, the later pieces of the rays that missed them, and the car's body.
  void cast(std::size_t sub_ray, LaneHits& out);

  std::uint64_t rays() const { return rays_; }

  // T_world_sensor of lane j's pulse (aim()).
  Eigen::Isometry3d lane_pose(std::size_t j) const;

 private:
  // A straight piece of the decoder's locus as cast: where it starts and where it goes in the
  // sensor and world frames, and its length.
  struct PieceRay {
    Eigen::Vector3d start_sensor, dir_sensor, start_world, dir_world;
    double length_m = 0.0;
  };

  // PieceRay in lanes: one laser's pulses over the window, a pulse per lane, each cast along
  // one (sub-)ray direction, with the decoded distances its piece spans (start_distance_m,
  // piece.end_distance_m) and the beam origin that ranges are measured from (piece.origin_m).
  // piece.end_m is the first piece's end, for aim() only.
  struct CastLanes {
    sensor::BeamFirstPieces piece;
    sensor::BeamLanes3 dir_sensor, start_world, dir_world;
    sensor::BeamLanes length_m, start_distance_m;
  };

  void aim_sub_ray(const Eigen::Vector2d& offset, CastLanes& ray) const;
  void cast_first_pieces(const CastLanes& ray, LaneHits& out);
  void cast_vehicle(const sensor::BeamLanes3& start_sensor, const sensor::BeamLanes3& dir_sensor,
                    std::size_t count, std::array<float, kLanes>& t_far,
                    std::array<bool, kLanes>& own_vehicle, RTCRayHit16& rays);
  bool take_vehicle_hit(std::size_t k, std::size_t lane, SurfaceHit& hit, bool& own_vehicle) const;
  void cast_later_pieces(const Eigen::Vector2d& offset, CastLanes& ray, LaneHits& out);
  void cast_later_packet(std::size_t count);
  void take_later_hit(std::size_t j, std::size_t k, const sensor::BeamSegment& seg, CastLanes& ray,
                      LaneHits& out);
  void intersect_packet(const EmbreeScene& scene, std::size_t count,
                        const std::array<float, kLanes>& t_far, std::array<SurfaceHit, kLanes>& out,
                        bool normals, RTCRayHit16& rays);
  void finish_hits(const CastLanes& ray, LaneHits& out) const;
  template <class VectorOf>
  sensor::BeamLanes3 later_lanes(std::size_t count, VectorOf vector_of) const;
  Eigen::Vector3f vehicle_normal_in_world(const Eigen::Isometry3d& T_world_sensor,
                                          const Eigen::Vector3f& normal_vehicle) const;

  const LidarSimulator::Impl& s_;
  const double locus_start_m_;
  const double firing_period_s_;
  RTCIntersectContext coherent_context_;
  const FiringLanes* firings_ = nullptr;
  // aim()'s laser over the window: its calibration index, its poses, its first locus pieces
  std::size_t laser_index_ = 0;
  double max_distance_m_ = 0.0;  // the largest encodable distance
  Eigen::Array<double, kLanes, 12> pose_;
  sensor::BeamLanes pose_offset_s_;  // the laser time offsets pose_ is for, if pose_is_current_
  bool pose_is_current_ = false;
  CastLanes axis_;
  // cast()'s rays (sub_ray_ when not the axis) and the car body's hits
  CastLanes sub_ray_;
  std::array<SurfaceHit, kLanes> vehicle_hit_;
  std::uint16_t off_packet_ = 0;    // bit j: lane j's hit is not the world packet's
  alignas(64) RTCRayHit16 packet_;  // the first pieces' rays and hits
  // cast_later_pieces()'s lanes, a locus per lane (in later_locus_[lane]), and its packet of
  // pieces: the lane, piece and hits of each ray
  std::array<sensor::BeamLocus, kLanes> later_locus_;
  std::array<std::size_t, kLanes> later_lane_{};
  std::array<PieceRay, kLanes> later_piece_;
  std::array<SurfaceHit, kLanes> later_hit_;
  std::array<bool, kLanes> later_own_vehicle_{};
  alignas(64) RTCRayHit16 later_packet_;
  std::uint64_t rays_ = 0;
};

}  // namespace zenea::sim::ZENEA_PULSE_NAMESPACE
