#include "sim/lidar_simulator.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <mutex>
#include <numbers>
#include <string>
#include <thread>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/firing_timing.hpp"
#include "sensor_model/pcap_io.hpp"
#include "sim/simulator_internals.hpp"

namespace zenea::sim {

namespace {

using detail::kLasers;
using detail::kMaxSubRays;

void require(bool ok, const std::string& field, const std::string& range) {
  require_config(ok, "simulator." + field, range);
}

// The packet framer's part of `config`.
sensor::PacketFramerConfig framer_config(const SimulatorConfig& config) {
  sensor::PacketFramerConfig framer;
  framer.return_mode = config.return_mode;
  framer.rpm = config.rpm;
  framer.start_rotation_deg = config.start_rotation_deg;
  framer.hour_start_unix_s = config.hour_start_unix_s;
  return framer;
}

// Sub-ray offsets (radians, in the plane normal to the beam): a Vogel sunflower over the disc
// of the beam's half angle, equal weights (top-hat beam).
std::vector<Eigen::Vector2d> sub_ray_offsets_for(const SimulatorConfig& config) {
  const double half = 0.5 * config.beam_divergence_rad;
  const int n = config.sub_rays;
  std::vector<Eigen::Vector2d> offsets;
  for (int k = 0; k < n; ++k) {
    const double r = n == 1 ? 0.0 : half * std::sqrt((k + 0.5) / n);
    const double phi = k * std::numbers::pi * (3.0 - std::sqrt(5.0));
    offsets.emplace_back(r * std::cos(phi), r * std::sin(phi));
  }
  return offsets;
}

}  // namespace

void SimulatorConfig::validate() const {
  require(rpm >= 300.0 && rpm <= 1200.0, "rpm", "in [300, 1200]");
  require(min_range_m >= 0.0 && min_range_m < max_range_m, "min_range_m", "in [0, max_range_m)");
  require(max_range_m <= 131.0, "max_range_m", "at most 131 m (65535 x 2 mm)");
  noise.validate();
  intensity.validate();
  require(sub_rays >= 1 && sub_rays <= static_cast<int>(kMaxSubRays), "sub_rays", "in [1, 64]");
  require(beam_divergence_rad >= 0.0 && beam_divergence_rad <= 0.05, "beam_divergence_rad",
          "in [0, 0.05] rad");
  require(echo_separation_m > 0.0 && echo_separation_m <= 10.0, "echo_separation_m",
          "in (0, 10] m");
  require(threads >= 0 && threads <= 1024, "threads", "in [0, 1024] (0 = all)");
  require(std::isfinite(start_rotation_deg), "start_rotation_deg", "finite");
  require(hour_start_unix_s >= 0 && hour_start_unix_s % 3600 == 0, "hour_start_unix_s",
          "a non-negative multiple of 3600");
}

LidarSimulator::Impl::Impl(const scenes::Scene& scene, const sensor::Calibration& calibration,
                           const SimulatorConfig& config, const VehicleBody* vehicle_body)
    : world(scene),
      geometry(calibration),
      physics(config.intensity, config.noise, kLasers),
      framer(calibration, framer_config(config)),
      materials(scene.materials),
      pulse_isa(chosen_pulse_isa()) {
  for (const auto& object : scene.objects) semantic.push_back(object.semantic);
  if (vehicle_body) {
    vehicle = std::make_unique<EmbreeScene>(vehicle_body->scene);
    // 1 cm of margin: the box only spares Embree the rays that cannot come near the body.
    vehicle_bounds_m = scenes::world_bounds(vehicle_body->scene);
    vehicle_bounds_m.min().array() -= 0.01;
    vehicle_bounds_m.max().array() += 0.01;
    vehicle_materials = vehicle_body->scene.materials;
    T_vehicle_sensor = vehicle_body->T_vehicle_sensor;
  }
  const std::size_t firings = framer.firings_per_packet();
  laser_offset_s.resize(firings * kLasers);
  for (std::size_t f = 0; f < firings; ++f)
    for (int l = 0; l < kLasers; ++l)
      laser_offset_s[f * kLasers + l] =
          sensor::hdl64e_laser_time_offset_s(config.return_mode, f, l);
  for (std::size_t i = 0; i < geometry.laser_count(); ++i)
    focal.push_back(sensor::focal_correction(geometry.correction(i)));
  laser_index.assign(kLasers, -1);
  for (std::size_t i = 0; i < calibration.lasers.size(); ++i)
    laser_index[static_cast<std::size_t>(calibration.lasers[i].laser_id)] = static_cast<int>(i);
  sub_ray_offsets = sub_ray_offsets_for(config);
}

LidarSimulator::LidarSimulator(const scenes::Scene& scene, const sensor::Calibration& calibration,
                               SimulatorConfig config, const VehicleBody* vehicle)
    : config_(std::move(config)), calibration_(calibration) {
  config_.validate();
  if (calibration.lasers.size() != kLasers)
    throw ConfigError("simulator: the calibration '" + calibration.source + "' has " +
                      std::to_string(calibration.lasers.size()) + " lasers, the HDL-64E 64");
  for (const auto& laser : calibration.lasers)
    if (laser.laser_id < 0 || laser.laser_id >= kLasers)
      throw ConfigError("simulator: calibration '" + calibration.source + "' has laser id " +
                        std::to_string(laser.laser_id) + " outside 0..63");
  impl_ = std::make_unique<Impl>(scene, calibration, config_, vehicle);
}

LidarSimulator::~LidarSimulator() = default;

PulseIsa LidarSimulator::pulse_isa() const { return impl_->pulse_isa; }

std::uint64_t LidarSimulator::packet_count(double start_s, double end_s) const {
  if (!(end_s > start_s)) return 0;
  return static_cast<std::uint64_t>(
      std::floor((end_s - start_s) / impl_->framer.packet_period_s()));
}

namespace {

struct Chunk {
  std::uint64_t first = 0;
  std::vector<SimulatedPacket> packets;
  std::uint64_t rays = 0;
  detail::ChunkWorker::ReasonCounts returns_by_reason{};  // SimulationReport's, over the chunk
  int simulated_by = -1;  // the arena thread index of its last simulation
};

// Chunks given back after delivery, for reuse: their packets' truth buffers stay allocated
// (the workers rewrite every byte of a packet and of its truth). A thread gets back a chunk it
// simulated last, if one is spare: its ~300 KB of truth are then likely still in that core's
// cache, instead of moving between the cores' caches (docs/performance.md, "Simulator").
// The source and the sink stages can run at once: a mutex.
class ChunkPool {
 public:
  struct GiveBack {
    ChunkPool* pool;
    void operator()(Chunk* chunk) const {
      const std::lock_guard lock(pool->mutex_);
      pool->spare_.push_back(chunk);
    }
  };
  using Lease = std::unique_ptr<Chunk, GiveBack>;

  // A spare chunk for arena thread `thread`: its own latest, else the latest given back. The pool
  // owns every chunk, so that those in flight when the pipeline is cancelled (an exception from
  // the sink or the progress callback, e.g. an interrupted run) are freed too.
  Chunk* take(int thread) {
    const std::lock_guard lock(mutex_);
    if (spare_.empty()) return owned_.emplace_back(std::make_unique<Chunk>()).get();
    auto own = std::find_if(spare_.rbegin(), spare_.rend(),
                            [&](const Chunk* chunk) { return chunk->simulated_by == thread; });
    if (own == spare_.rend()) own = spare_.rbegin();
    Chunk* chunk = *own;
    spare_.erase(std::next(own).base());
    return chunk;
  }

 private:
  std::mutex mutex_;
  std::vector<std::unique_ptr<Chunk>> owned_;
  std::vector<Chunk*> spare_;
};

}  // namespace

SimulationReport LidarSimulator::run(const sensor::Trajectory& trajectory, double start_s,
                                     double end_s, const Sink& sink, const Progress& progress,
                                     const ChunkWork& chunk_work) const {
  if (trajectory.empty()) throw ConfigError("simulator: the trajectory is empty");
  if (!std::isfinite(start_s) || !std::isfinite(end_s) || !(end_s > start_s))
    throw ConfigError("simulator: the time window [" + std::to_string(start_s) + ", " +
                      std::to_string(end_s) + ") must be finite and not empty");
  const auto wall_start = std::chrono::steady_clock::now();
  const std::uint64_t total = packet_count(start_s, end_s);
  constexpr std::uint64_t kChunkPackets = 16;
  const int threads = config_.threads > 0
                          ? config_.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  SimulationReport report;
  std::uint64_t next = 0;
  // One simulator per worker thread, reused from chunk to chunk (its buffers stay allocated).
  tbb::enumerable_thread_specific<std::unique_ptr<detail::ChunkWorker>> workers(
      [&, make = detail::chunk_worker_factory(impl_->pulse_isa)] {
        return make(*impl_, config_, trajectory, start_s);
      });
  ChunkPool pool;
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_pipeline(
        static_cast<std::size_t>(2 * threads + 2),
        tbb::make_filter<void, Chunk*>(
            tbb::filter_mode::serial_in_order,
            [&](tbb::flow_control& control) -> Chunk* {
              if (next >= total) {
                control.stop();
                return nullptr;
              }
              Chunk* chunk = pool.take(tbb::this_task_arena::current_thread_index());
              chunk->first = next;
              chunk->packets.resize(std::min(kChunkPackets, total - next));
              next += chunk->packets.size();
              return chunk;
            }) &
            tbb::make_filter<Chunk*, Chunk*>(tbb::filter_mode::parallel,
                                             [&](Chunk* chunk) {
                                               detail::ChunkWorker& simulator = *workers.local();
                                               chunk->simulated_by =
                                                   tbb::this_task_arena::current_thread_index();
                                               const std::uint64_t rays = simulator.rays();
                                               const auto reasons = simulator.returns_by_reason();
                                               simulator.simulate(chunk->first, chunk->packets);
                                               chunk->rays = simulator.rays() - rays;
                                               for (std::size_t i = 0; i < reasons.size(); ++i)
                                                 chunk->returns_by_reason[i] =
                                                     simulator.returns_by_reason()[i] - reasons[i];
                                               if (chunk_work)
                                                 chunk_work(chunk->first, chunk->packets);
                                               return chunk;
                                             }) &
            tbb::make_filter<Chunk*, void>(tbb::filter_mode::serial_in_order, [&](Chunk* chunk) {
              const ChunkPool::Lease lease(chunk, ChunkPool::GiveBack{&pool});
              for (const auto& packet : chunk->packets) sink(packet);
              for (std::size_t i = 0; i < report.returns_by_reason.size(); ++i)
                report.returns_by_reason[i] += chunk->returns_by_reason[i];
              report.packets += chunk->packets.size();
              report.rays += chunk->rays;
              if (progress)
                progress({report.packets, total,
                          static_cast<double>(report.packets) * impl_->framer.packet_period_s()});
            }));
  });
  report.pulse_isa = impl_->pulse_isa;
  for (const auto& worker : workers) report.lane_path = worker->lane_path();
  report.pulses = report.packets * impl_->framer.firings_per_packet() * kLasers;
  report.simulated_s = static_cast<double>(report.packets) * impl_->framer.packet_period_s();
  report.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return report;
}

void write_truth_chunk(GroundTruthWriter& file, std::uint64_t first_file_packet,
                       std::span<const SimulatedPacket> packets) {
  thread_local std::vector<char> records;
  const std::size_t bytes = file.packet_bytes();
  records.resize(packets.size() * bytes);
  for (std::size_t i = 0; i < packets.size(); ++i)
    file.encode(packets[i].truth, records.data() + i * bytes);
  file.write_encoded(first_file_packet, records);
}

SimulationReport& SimulationReport::operator+=(const SimulationReport& part) {
  packets += part.packets;
  pulses += part.pulses;
  rays += part.rays;
  for (std::size_t i = 0; i < returns_by_reason.size(); ++i)
    returns_by_reason[i] += part.returns_by_reason[i];
  simulated_s += part.simulated_s;
  wall_s += part.wall_s;
  pulse_isa = part.pulse_isa;
  lane_path = part.lane_path;
  return *this;
}

SimulationReport simulate_to_directory(const LidarSimulator& simulator,
                                       const sensor::Trajectory& trajectory,
                                       std::span<const TimeWindow> windows,
                                       const std::filesystem::path& directory,
                                       const OutputOptions& options,
                                       const LidarSimulator::Progress& progress,
                                       SimulationOutputs* outputs) {
  if (windows.empty()) throw ConfigError("simulator: no time window to simulate");
  for (std::size_t i = 1; i < windows.size(); ++i)
    if (windows[i].start_s < windows[i - 1].end_s)
      throw ConfigError("simulator: time window " + std::to_string(i) +
                        " starts before the previous one ends");
  std::filesystem::create_directories(directory);
  SimulationOutputs paths;
  paths.pcap = directory / "capture.pcap";
  paths.ground_truth = directory / "ground_truth.bin";
  paths.ground_truth_csv = directory / "ground_truth.csv";
  paths.poses_tum = directory / "poses_tum.txt";
  paths.poses_kitti = directory / "poses_kitti.txt";
  paths.poses_kitti_times = directory / "poses_kitti_times.txt";

  const SimulatorConfig& config = simulator.config();
  sensor::PcapWriterConfig pcap_config;
  pcap_config.hour_start_unix_s =
      config.hour_start_unix_s +
      3600 * static_cast<std::int64_t>(std::floor(std::max(windows.front().start_s, 0.0) / 3600.0));
  sensor::PcapWriter pcap(paths.pcap, pcap_config);
  GroundTruthFileHeader header;
  header.firings_per_packet = static_cast<std::uint32_t>(
      sensor::firings_per_packet(sensor::SensorModel::kHdl64e, config.return_mode));
  header.returns_per_packet = 384;
  header.return_mode = static_cast<std::uint32_t>(config.return_mode);
  header.rpm = config.rpm;
  header.seed = config.seed;
  std::optional<GroundTruthWriter> truth;
  if (options.ground_truth)
    truth.emplace(paths.ground_truth, header, options.ground_truth_format,
                  &simulator.calibration());

  std::uint64_t total = 0;
  for (const TimeWindow& window : windows)
    total += simulator.packet_count(window.start_s, window.end_s);
  sensor::Trajectory per_packet, per_revolution;
  per_packet.reserve(total);
  std::vector<double> revolution_stamps;
  std::optional<std::uint16_t> last_rotation;
  const auto pose_of = [](const FiringPose& f) {
    sensor::StampedPose pose;
    pose.stamp_s = f.stamp_s;
    pose.T_world_sensor.linear() = Eigen::Quaterniond(f.quaternion_xyzw[3], f.quaternion_xyzw[0],
                                                      f.quaternion_xyzw[1], f.quaternion_xyzw[2])
                                       .toRotationMatrix();
    pose.T_world_sensor.translation() =
        Eigen::Vector3d(f.translation_m[0], f.translation_m[1], f.translation_m[2]);
    return pose;
  };
  const auto record_poses = [&](const SimulatedPacket& packet) {
    sensor::StampedPose at_stamp = pose_of(packet.truth.firings.back());
    at_stamp.stamp_s = packet.truth.header.stamp_s;
    at_stamp.T_world_sensor = trajectory.interpolate(at_stamp.stamp_s);
    per_packet.append(at_stamp);
    for (const FiringPose& firing : packet.truth.firings) {
      // A revolution starts where the encoder wraps (and at a window's first firing).
      if (!last_rotation || firing.rotation_raw < *last_rotation) {
        per_revolution.append(pose_of(firing));
        revolution_stamps.push_back(firing.stamp_s);
      }
      last_rotation = firing.rotation_raw;
    }
  };

  SimulationReport report;
  std::uint64_t done = 0;  // packets of the windows before
  for (const TimeWindow& window : windows) {
    if (!(window.end_s > window.start_s)) continue;
    last_rotation.reset();
    report += simulator.run(
        trajectory, window.start_s, window.end_s,
        [&](const SimulatedPacket& packet) {
          pcap.write(packet.bytes);
          record_poses(packet);
        },
        [&](const SimulationProgress& p) {
          if (progress)
            progress({done + p.packets_done, total, report.simulated_s + p.simulated_s});
        },
        [&](std::uint64_t first_packet, std::span<const SimulatedPacket> packets) {
          if (truth) write_truth_chunk(*truth, done + first_packet, packets);
        });
    done = report.packets;
  }
  pcap.close();
  if (truth) truth->close();
  const double capture_clock_s = config.capture_clock_offset_s();
  sensor::write_tum_poses(sensor::shift_stamps(per_packet, capture_clock_s), paths.poses_tum);
  sensor::write_kitti_poses(per_revolution, paths.poses_kitti);
  sensor::write_file_atomically(paths.poses_kitti_times, [&](std::ostream& out) {
    out << std::fixed << std::setprecision(9);
    for (double stamp : revolution_stamps) out << stamp + capture_clock_s << '\n';
  });
  if (options.ground_truth && options.ground_truth_csv)
    write_ground_truth_csv(GroundTruthReader(paths.ground_truth), paths.ground_truth_csv);
  if (outputs) *outputs = paths;
  return report;
}

}  // namespace zenea::sim
