// The per-pulse path for a chunk of consecutive packets: the packet framer gives each packet's
// timing, encoder angles and status bytes; per window of 16 firings and per laser, the lane
// caster casts the pulses (a firing per lane) and the echo model measures them; the truth
// recorder writes what was really there. One sub-ray (the default): the lane path, every laser's
// 16 pulses measured at once; else the general path, each pulse's sub-ray hits merged into
// echoes and its returns chosen. docs/simulator.md.

#include <algorithm>
#include <cmath>

#include "sensor_model/packet_codec.hpp"
#include "sim/counter_rng.hpp"
#include "sim/pulse/echo_model.hpp"
#include "sim/pulse/isa.hpp"
#include "sim/pulse/lane_caster.hpp"
#include "sim/pulse/truth_recorder.hpp"
#include "sim/simulator_internals.hpp"

namespace zenea::sim::ZENEA_PULSE_NAMESPACE {
namespace {

using detail::kLasers;
using detail::kMaxSubRays;
using sensor::BeamLanes;

constexpr double kBlockingStartM = 0.3;  // HDL-64E head radius ~0.1 m (housing 203 mm wide)

// The random streams of a pulse: its echo `echo_index`'s start at 16 * echo_index.
constexpr std::uint32_t kStreamNoise = 0;
constexpr std::uint32_t kStreamDropout = 1;
std::uint32_t echo_stream(int echo_index) { return 16 * static_cast<std::uint32_t>(echo_index); }

// Lasers l and l + 32 fire together (the same offsets in the firing): taken in turn, they share
// the lane caster's poses.
constexpr std::array<int, kLasers> kLaserOrder = [] {
  std::array<int, kLasers> order{};
  for (int l = 0; l < kLasers / 2; ++l) {
    order[static_cast<std::size_t>(2 * l)] = l;
    order[static_cast<std::size_t>(2 * l + 1)] = l + kLasers / 2;
  }
  return order;
}();

class ChunkSimulator final : public detail::ChunkWorker {
 public:
  ChunkSimulator(const LidarSimulator::Impl& impl, const SimulatorConfig& config,
                 const sensor::Trajectory& trajectory, double start_s)
      : s_(impl),
        config_(config),
        trajectory_(trajectory),
        start_s_(start_s),
        // The decoder's locus is followed from here (LaneCaster::aim()).
        caster_(impl, std::min(kBlockingStartM, config.min_range_m)),
        echo_(impl, config),
        truth_(impl) {}

  std::uint64_t rays() const override { return caster_.rays(); }
  const ReasonCounts& returns_by_reason() const override { return returns_by_reason_; }
  bool lane_path() const override { return lane_path_; }

  void simulate(std::uint64_t first_packet, std::vector<SimulatedPacket>& out) override {
    firings_.clear();
    data_.assign(out.size(), sensor::DataPacket{});
    poses_.resize(out.size() * (s_.framer.firings_per_packet() + 1));
    for (std::size_t i = 0; i < out.size(); ++i) begin_packet(first_packet + i, i, out[i]);
    const std::size_t sub_rays = s_.sub_ray_offsets.size();
    for (std::size_t w = 0; w < firings_.size(); w += kLanes) {
      const std::size_t count = std::min(kLanes, firings_.size() - w);
      prepare_window(w, count);
      caster_.begin_window(window_);
      if (lane_path_) {
        for (std::size_t j = 0; j < count; ++j) {
          const Firing& firing = firings_[w + j];
          firing_truth_[j] = &truth_.return_of(out[firing.packet].truth, firing.firing, 0, 0);
        }
        if (config_.noise_enabled) draw_first_echo_noise(w, count);
      } else {
        ray_hits_.resize(count * kLasers * sub_rays);
        found_.assign(ray_hits_.size(), 0);
      }
      for (const int laser : kLaserOrder) {
        caster_.aim(laser, laser_time_offsets(laser, count));
        for (std::size_t k = 0; k < sub_rays; ++k) {
          caster_.cast(k, hits_);
          if (lane_path_ && s_.framer.returns_per_firing() == 2)
            measure_lanes<2>(laser, count);
          else if (lane_path_)
            measure_lanes<1>(laser, count);
          else
            keep_hits(laser, k, count);
        }
      }
      if (!lane_path_) simulate_pulses(w, count, out);
    }
    for (std::size_t i = 0; i < out.size(); ++i) sensor::encode_packet(data_[i], out[i].bytes);
  }

 private:
  // One firing of the chunk: its packet, its frame, its pose at its start (pose[0]) and at the
  // next firing's (pose[1]).
  struct Firing {
    std::size_t packet = 0;  // index within the chunk
    std::size_t firing = 0;  // within the packet
    double packet_stamp_s = 0.0;
    sensor::FiringFrame frame;
    const Eigen::Isometry3d* pose = nullptr;
  };

  void begin_packet(std::uint64_t packet_index, std::size_t chunk_index, SimulatedPacket& out) {
    const sensor::PacketFrame frame = s_.framer.frame(start_s_, packet_index);
    const std::size_t F = frame.firing_count;
    Eigen::Isometry3d* poses = &poses_[chunk_index * (F + 1)];
    for (std::size_t f = 0; f < F; ++f)
      poses[f] = trajectory_.interpolate(frame.firings[f].start_s);
    poses[F] = trajectory_.interpolate(frame.next_firing_s);
    truth_.begin_packet(frame, poses, out.truth);
    s_.framer.write_frame(frame, data_[chunk_index]);
    for (std::size_t f = 0; f < F; ++f)
      firings_.push_back({chunk_index, f, frame.stamp_s, frame.firings[f], &poses[f]});
  }

  // window_: the window's firings as lanes (spare lanes repeat the last firing).
  void prepare_window(std::size_t first_firing, std::size_t count) {
    window_first_ = first_firing;
    window_.count = count;
    time_offset_s_.resize(count * kLasers);
    for (std::size_t j = 0; j < kLanes; ++j) {
      const auto lane = static_cast<Eigen::Index>(j);
      const Firing& firing = firings_[first_firing + std::min(j, count - 1)];
      window_.stamp_s[lane] = firing.packet_stamp_s;
      window_.start_s[lane] = firing.frame.start_s;
      window_.firing_in_packet[j] = firing.firing;
      window_.rotation_raw[j] = firing.frame.rotation_raw;
      const auto p0 = firing.pose[0].matrix().topRows<3>().reshaped();
      window_.pose0.row(lane) = p0.transpose().array();
      window_.pose_step.row(lane) =
          (firing.pose[1].matrix().topRows<3>().reshaped() - p0).transpose().array();
    }
  }

  // `laser`'s firing times in the window's lanes, relative to their packets' stamps (kept in
  // time_offset_s_ for the truth).
  BeamLanes laser_time_offsets(int laser, std::size_t count) {
    BeamLanes offset_s;
    for (std::size_t j = 0; j < kLanes; ++j)
      offset_s[static_cast<Eigen::Index>(j)] =
          s_.laser_offset_s[window_.firing_in_packet[j] * kLasers +
                            static_cast<std::size_t>(laser)];
    for (std::size_t j = 0; j < count; ++j)
      time_offset_s_[j * kLasers + static_cast<std::size_t>(laser)] =
          static_cast<float>(offset_s[static_cast<Eigen::Index>(j)]);
    return offset_s;
  }

  // The standard normal draw of each pulse's first echo over the window, all at once: the draws
  // are independent, so their long dependency chains overlap (one at a time in the middle of a
  // return's logic they were latency-bound: a fifth of the wall time), and the central region's
  // run 16 to a vector. The uniforms are hashed laser by laser, a firing per lane (GCC vectorises
  // the hash across firings); past a short window's end the lanes repeat its last firing (valid
  // draws whose noise is not used).
  void draw_first_echo_noise(std::size_t first_firing, std::size_t count) {
    std::array<FiringRandom, kLanes> random;
    for (std::size_t j = 0; j < kLanes; ++j)
      random[j] = firing_random(firings_[first_firing + std::min(j, count - 1)]);
    for (std::uint32_t laser = 0; laser < kLasers; ++laser)
      for (std::size_t j = 0; j < kLanes; ++j)
        first_echo_uniform_[laser * kLanes + j] =
            random_detail::open_uniform_of(random[j].bits(laser, kStreamNoise + echo_stream(0)));
    inverse_normal_cdf(first_echo_uniform_, first_echo_noise_);
  }

  // The lane path: one sub-ray, so each pulse's hit, if any, is its one echo, which every return
  // reports (dual: both, as the sensor reports a single echo). The noise: the pulses' draws from
  // draw_first_echo_noise(). kReturns: per firing (a constant, so that the packet layout's
  // arithmetic folds).
  template <std::size_t kReturns>
  void measure_lanes(int laser, std::size_t count) {
    const auto index = static_cast<std::size_t>(s_.laser_index[static_cast<std::size_t>(laser)]);
    BeamLanes reflectivity = BeamLanes::Zero();
    sensor::BeamLaneMask retroreflective = sensor::BeamLaneMask::Constant(false);
    for (std::size_t j = 0; j < count; ++j) {
      ReturnTruth& t = firing_truth_[j][laser];
      if (!hits_.surface[j].hit()) {
        TruthRecorder::record_no_surface(t);
        continue;
      }
      const auto lane = static_cast<Eigen::Index>(j);
      const scenes::Material& material = s_.material_of(hits_.surface[j], hits_.own_vehicle[j]);
      reflectivity[lane] = material.reflectivity_905nm;
      retroreflective[lane] = material.retroreflective;
      truth_.record_surface(hits_.surface[j], hits_.own_vehicle[j], material, t);
    }
    const BeamLanes apparent = echo_.apparent_reflectivity(
        reflectivity, retroreflective, hits_.incidence_rad, hits_.cos_incidence, laser);
    const sensor::BeamLaneMask detected = echo_.detected(apparent, hits_.range_m);
    const BeamLanes noise = Eigen::Map<const BeamLanes>(&first_echo_noise_[laser * kLanes]);
    const Measurement<BeamLanes> measured =
        echo_.measure(index, hits_.distance_m, echo_.calibrated_intensity(apparent), noise);

    // What the loop reads, in locals: the truth's byte stores may alias members, so GCC would
    // load them again after every store.
    const EchoModel echo = echo_;
    const Firing* const firings = &firings_[window_first_];
    sensor::DataPacket* const data = data_.data();
    const float* const time_offset_s = &time_offset_s_[static_cast<std::size_t>(laser)];
    ReasonCounts counts{};
    for (std::size_t j = 0; j < count; ++j) {
      const auto lane = static_cast<Eigen::Index>(j);
      const Firing& firing = firings[j];
      ReturnTruth& t = firing_truth_[j][laser];
      sensor::LaserReturnRaw raw;
      ReturnReason reason = ReturnReason::kNoHit;
      if (hits_.surface[j].hit()) {
        TruthRecorder::record_geometry(hits_.range_m[lane], hits_.incidence_rad[lane],
                                       hits_.hit_sensor_m.row(lane), hits_.hit_world_m.row(lane),
                                       t);
        reason = echo.reason(detected[lane], hits_.distance_m[lane], measured.distance_raw[lane],
                             [&] { return dropped(firing_random(firing), laser, 0); });
        if (reason == ReturnReason::kReturned) {
          raw.distance_raw = static_cast<std::uint16_t>(measured.distance_raw[lane]);
          raw.intensity_raw = static_cast<std::uint8_t>(measured.intensity_raw[lane]);
        }
      }
      TruthRecorder::record_outcome(laser, firing.firing, 0, time_offset_s[j * kLasers], reason, t);
      sensor::PacketFramer::return_of(data[firing.packet], kReturns, firing.firing, 0, laser) = raw;
      counts[static_cast<std::size_t>(reason)] += kReturns;
      if constexpr (kReturns == 2) {  // the second return: the same echo
        ReturnTruth& second = firing_truth_[j][kLasers + laser];
        second = t;
        second.return_index = 1;
        sensor::PacketFramer::return_of(data[firing.packet], kReturns, firing.firing, 1, laser) =
            raw;
      }
    }
    for (std::size_t i = 0; i < counts.size(); ++i) returns_by_reason_[i] += counts[i];
  }

  // The general path's: lane j's hit of sub-ray k in ray_hits_.
  void keep_hits(int laser, std::size_t k, std::size_t count) {
    const std::size_t sub_rays = s_.sub_ray_offsets.size();
    for (std::size_t j = 0; j < count; ++j) {
      if (!hits_.surface[j].hit()) continue;
      const auto lane = static_cast<Eigen::Index>(j);
      RayHit& hit = ray_hits_[(j * kLasers + static_cast<std::size_t>(laser)) * sub_rays + k];
      hit.distance_m = hits_.distance_m[lane];
      hit.range_m = hits_.range_m[lane];
      hit.incidence_rad = hits_.incidence_rad[lane];
      hit.cos_incidence = hits_.cos_incidence[lane];
      hit.hit_sensor_m = hits_.hit_sensor_m.row(lane).transpose();
      hit.hit_world_m = hits_.hit_world_m.row(lane).transpose();
      hit.surface = hits_.surface[j];
      hit.own_vehicle = hits_.own_vehicle[j];
      found_[(j * kLasers + static_cast<std::size_t>(laser)) * sub_rays + k] = 1;
    }
  }

  // The general path: the window's pulses from ray_hits_ (keep_hits()).
  void simulate_pulses(std::size_t first_firing, std::size_t count,
                       std::vector<SimulatedPacket>& out) {
    const std::size_t sub_rays = s_.sub_ray_offsets.size();
    for (std::size_t j = 0; j < count; ++j) {
      const Firing& firing = firings_[first_firing + j];
      const FiringRandom random = firing_random(firing);
      for (int laser = 0; laser < kLasers; ++laser) {
        const std::size_t pulse = j * kLasers + static_cast<std::size_t>(laser);
        RayHit* hits = &ray_hits_[pulse * sub_rays];
        const std::uint8_t* found = &found_[pulse * sub_rays];
        // The sub-rays that hit, moved to the front (sub-ray 0 is in place: found_ holds 0 or 1).
        std::size_t hit_count = found[0];
        for (std::size_t k = 1; k < sub_rays; ++k)
          if (found[k]) {
            if (hit_count != k) hits[hit_count] = hits[k];
            ++hit_count;
          }
        simulate_pulse(laser, hits, hit_count, random, time_offset_s_[pulse], firing,
                       out[firing.packet].truth);
      }
    }
  }

  // One pulse of the general path: the echoes of its sub-rays' hits[0, hit_count), the returns
  // the mode reports, measured, and their truth.
  void simulate_pulse(int laser, RayHit* hits, std::size_t hit_count, const FiringRandom& random,
                      float time_offset_s, const Firing& firing, PacketTruth& truth) {
    const std::size_t echo_count = echo_.merge_echoes(laser, hits, hit_count, echoes_.data());
    const ChosenEchoes chosen = echo_.choose(echoes_.data(), echo_count);
    const auto index = static_cast<std::size_t>(s_.laser_index[static_cast<std::size_t>(laser)]);
    for (std::size_t r = 0; r < s_.framer.returns_per_firing(); ++r) {
      ReturnTruth& t = truth_.return_of(truth, firing.firing, r, laser);
      // The surface fields written once: the echo's representative, else the nearest surface.
      const RayHit* surface = chosen[r] >= 0  ? &hits[echoes_[chosen[r]].representative]
                              : hit_count > 0 ? &hits[0]
                                              : nullptr;
      if (surface) {
        truth_.record_surface(surface->surface, surface->own_vehicle,
                              s_.material_of(surface->surface, surface->own_vehicle), t);
        TruthRecorder::record_geometry(surface->range_m, surface->incidence_rad,
                                       surface->hit_sensor_m, surface->hit_world_m, t);
      } else {
        TruthRecorder::record_no_surface(t);
      }
      sensor::LaserReturnRaw raw;
      ReturnReason reason = ReturnReason::kNoHit;
      if (chosen[r] >= 0) {
        const Echo& echo = echoes_[chosen[r]];
        const double noise = echo_.noise_enabled()
                                 ? random.gaussian(static_cast<std::uint32_t>(laser),
                                                   kStreamNoise + echo_stream(chosen[r]))
                                 : 0.0;
        const Measurement<double> measured =
            echo_.measure(index, echo.distance_m, echo.intensity, noise);
        reason = echo_.reason(true, echo.distance_m, measured.distance_raw,
                              [&] { return dropped(random, laser, chosen[r]); });
        if (reason == ReturnReason::kReturned) {
          raw.distance_raw = static_cast<std::uint16_t>(measured.distance_raw);
          raw.intensity_raw = static_cast<std::uint8_t>(measured.intensity_raw);
        }
      } else if (hit_count > 0) {
        reason = echo_.reason(false, hits[0].distance_m, 0, [] { return false; });
      }
      ++returns_by_reason_[static_cast<std::size_t>(reason)];
      TruthRecorder::record_outcome(laser, firing.firing, r, time_offset_s, reason, t);
      sensor::PacketFramer::return_of(data_[firing.packet], s_.framer.returns_per_firing(),
                                      firing.firing, r, laser) = raw;
    }
  }

  // The key of `firing`'s random draws, its lasers' and streams' words left out.
  FiringRandom firing_random(const Firing& firing) const {
    return FiringRandom({config_.seed, firing.frame.revolution, firing.frame.index, 0, 0});
  }
  // Whether the dropout model drops echo `echo_index` of `laser`'s pulse.
  bool dropped(const FiringRandom& random, int laser, int echo_index) const {
    return s_.physics.dropped(random.uniform(static_cast<std::uint32_t>(laser),
                                             kStreamDropout + echo_stream(echo_index)));
  }

  const LidarSimulator::Impl& s_;
  const SimulatorConfig& config_;
  const sensor::Trajectory& trajectory_;
  const double start_s_;
  const bool lane_path_ = config_.lane_path && s_.sub_ray_offsets.size() == 1;
  LaneCaster caster_;
  const EchoModel echo_;
  const TruthRecorder truth_;
  std::vector<Firing> firings_;
  std::vector<Eigen::Isometry3d> poses_;  // per packet of the chunk: firings + 1
  std::vector<sensor::DataPacket> data_;
  // The window: its firings as lanes, its first firing in firings_, [firing][laser] firing times
  std::size_t window_first_ = 0;
  FiringLanes window_;
  std::vector<float> time_offset_s_;
  // One laser's (sub-)ray's hits over the window (the caster's)
  LaneHits hits_;
  // The lane path's: the window's firings' truth records (kLasers each, return 0) in the chunk's
  // packets, and draw_first_echo_noise()'s draws, [laser][firing]
  std::array<ReturnTruth*, kLanes> firing_truth_{};
  std::array<double, kLasers * kLanes> first_echo_uniform_{};
  std::array<double, kLasers * kLanes> first_echo_noise_{};
  // The general path's: [firing][laser][sub-ray] hits, which of them hit, a pulse's echoes
  std::vector<RayHit> ray_hits_;
  std::vector<std::uint8_t> found_;
  std::array<Echo, kMaxSubRays> echoes_;
  ReasonCounts returns_by_reason_{};
};

std::unique_ptr<detail::ChunkWorker> make_chunk_worker(const LidarSimulator::Impl& impl,
                                                       const SimulatorConfig& config,
                                                       const sensor::Trajectory& trajectory,
                                                       double start_s) {
  return std::make_unique<ChunkSimulator>(impl, config, trajectory, start_s);
}

}  // namespace
}  // namespace zenea::sim::ZENEA_PULSE_NAMESPACE

#define ZENEA_PULSE_ENTRY_NAME(isa) zenea_pulse_worker_##isa
#define ZENEA_PULSE_ENTRY(isa) ZENEA_PULSE_ENTRY_NAME(isa)
// This copy's entry (simulator_internals.hpp).
const zenea::sim::detail::MakeChunkWorker ZENEA_PULSE_ENTRY(ZENEA_PULSE_NAMESPACE) =
    &zenea::sim::ZENEA_PULSE_NAMESPACE::make_chunk_worker;
