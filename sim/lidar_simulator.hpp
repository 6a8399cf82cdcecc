#pragma once
// The ray-cast HDL-64E: for every firing of every packet the encoder angle (from the RPM and the
// firing's time), the sensor pose at each laser's own firing time (rolling distortion), rays cast
// with Embree along the decoder's locus (sensor_model/beam_geometry.hpp) so that decoding puts
// each point on the surface it hit, the sensor physics (sensor_model/sensor_physics.hpp), the
// raw distance through the decoder's exact inverse, the intensity byte, the status cycle; packets
// are produced in parallel and delivered in order, byte-identical at any thread count.
// Model and options: docs/simulator.md.

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>

#include "scenes/scene.hpp"
#include "sensor_model/calibration.hpp"
#include "sensor_model/packet.hpp"
#include "sensor_model/sensor_physics.hpp"
#include "sensor_model/trajectory.hpp"
#include "sim/ground_truth.hpp"
#include "sim/pulse_isa.hpp"

namespace zenea::sim {

struct SimulatorConfig {
  double rpm = 600.0;  // 300..1200; the data rate stays the same (S2 manual p.13)
  sensor::ReturnMode return_mode = sensor::ReturnMode::kStrongest;
  double min_range_m = 0.9;    // decoded distance; nearer surfaces block but give no return
  double max_range_m = 120.0;  // datasheet range; farther surfaces give no return
  sensor::RangeNoiseConfig noise;
  bool noise_enabled = true;
  sensor::IntensityModelConfig intensity;
  // Beam divergence: sub_rays > 1 casts a centre ray plus rings of sub-rays inside the beam's
  // half angle; echoes closer than echo_separation_m merge (power weighted), the strongest /
  // last echo is reported as the return mode says.
  int sub_rays = 1;
  double beam_divergence_rad = 2.0e-3;  // full angle (HDL-64E S2 ~2 mrad; see docs)
  double echo_separation_m = 0.5;
  // With one sub-ray, each laser's pulses over 16 firings are measured at once in vector lanes;
  // false takes every pulse through the general path (sub-ray echoes merged, returns chosen),
  // which sub_rays > 1 takes. The same bytes either way (tests compare them), the lanes faster.
  bool lane_path = true;
  std::uint64_t seed = 1;
  int threads = 0;                              // 0 = all hardware threads
  double start_rotation_deg = 0.0;              // encoder angle of the first firing
  std::int64_t hour_start_unix_s = 1325376000;  // UTC of the status cycle's time entries
  void validate() const;                        // ConfigError naming the field and its range
  /// The capture's clock (docs/evaluation.md, "One clock"): a reader of the capture stamps a
  /// packet of simulation time t (seconds from the drive's start) with Unix seconds
  /// hour_start_unix_s + t. Every trajectory file of a run is written on that clock.
  double capture_clock_offset_s() const { return static_cast<double>(hour_start_unix_s); }
};

/// The car carrying the sensor: its body is cast against in the vehicle frame, rigidly attached
/// to the sensor, so it moves with the trajectory and shadows the beams it blocks.
struct VehicleBody {
  scenes::Scene scene;                                                 // vehicle frame
  Eigen::Isometry3d T_vehicle_sensor = Eigen::Isometry3d::Identity();  // sensor -> vehicle
};

/// One simulated packet and its truth, handed to the sink in packet order.
struct SimulatedPacket {
  sensor::PacketBytes bytes{};
  PacketTruth truth;
};

struct SimulationProgress {
  std::uint64_t packets_done = 0;
  std::uint64_t packets_total = 0;
  double simulated_s = 0.0;
};

struct SimulationReport {
  std::uint64_t packets = 0;
  std::uint64_t pulses = 0;                          // laser firings (returns_per_packet * packets)
  std::uint64_t rays = 0;                            // Embree rays cast (locus pieces, sub-rays)
  std::array<std::uint64_t, 5> returns_by_reason{};  // indexed by ReturnReason
  double simulated_s = 0.0;
  double wall_s = 0.0;
  PulseIsa pulse_isa = PulseIsa::kPortable;  // the per-pulse path's copy that ran
  bool lane_path = false;                    // the pulses were measured in lanes
  double real_time_factor() const { return wall_s > 0 ? simulated_s / wall_s : 0.0; }
  double pulses_per_s() const { return wall_s > 0 ? static_cast<double>(pulses) / wall_s : 0.0; }
  double rays_per_s() const { return wall_s > 0 ? static_cast<double>(rays) / wall_s : 0.0; }
  SimulationReport& operator+=(const SimulationReport& part);  // the counts and times summed
};

class LidarSimulator {
 public:
  /// Builds the Embree scenes; throws InputError on a bad scene, ConfigError on bad options or a
  /// calibration without 64 lasers. `scene` and `calibration` are copied into Embree / tables.
  LidarSimulator(const scenes::Scene& scene, const sensor::Calibration& calibration,
                 SimulatorConfig config = {}, const VehicleBody* vehicle = nullptr);
  ~LidarSimulator();
  LidarSimulator(const LidarSimulator&) = delete;
  LidarSimulator& operator=(const LidarSimulator&) = delete;

  using Sink = std::function<void(const SimulatedPacket&)>;
  using Progress = std::function<void(const SimulationProgress&)>;
  /// Work on a chunk of consecutive packets (the first: packet first_packet of the run), done by
  /// the worker that simulated them while they are in its core's cache: concurrently with the
  /// other workers and in no particular order (write_truth_chunk, for one).
  using ChunkWork =
      std::function<void(std::uint64_t first_packet, std::span<const SimulatedPacket> packets)>;

  /// Simulates the packets whose firings lie in [start_s, end_s) of the trajectory's clock
  /// (the trajectory is clamped at its ends), hands every chunk of them to `chunk_work` and
  /// then each packet to `sink`, in order.
  SimulationReport run(const sensor::Trajectory& trajectory, double start_s, double end_s,
                       const Sink& sink, const Progress& progress = {},
                       const ChunkWork& chunk_work = {}) const;

  /// Number of packets run() will produce for [start_s, end_s).
  std::uint64_t packet_count(double start_s, double end_s) const;
  const SimulatorConfig& config() const { return config_; }
  const sensor::Calibration& calibration() const { return calibration_; }
  /// The per-pulse path's copy this simulator runs (sim/pulse_isa.hpp).
  PulseIsa pulse_isa() const;

  struct Impl;  // the prepared scene, tables and physics (simulator_internals.hpp)

 private:
  SimulatorConfig config_;
  sensor::Calibration calibration_;  // stored in the compact truth
  std::unique_ptr<Impl> impl_;
};

/// The truth of `packets` into `file`, from packet `first_file_packet` of the file on: a
/// ChunkWork (thread-safe; encodes into a buffer of the calling thread).
void write_truth_chunk(GroundTruthWriter& file, std::uint64_t first_file_packet,
                       std::span<const SimulatedPacket> packets);

/// Files written by simulate_to_directory().
struct SimulationOutputs {
  std::filesystem::path pcap, ground_truth, ground_truth_csv, poses_tum, poses_kitti,
      poses_kitti_times;
};

struct OutputOptions {
  bool ground_truth = true;
  bool ground_truth_csv = false;  // large: one line per return
  GroundTruthFormat ground_truth_format = GroundTruthFormat::kFull;
};

/// A span [start_s, end_s) of the trajectory's clock during which the sensor records.
struct TimeWindow {
  double start_s = 0.0;
  double end_s = 0.0;
};

/// Runs the simulator over `windows` (in time order, not overlapping: one for a continuous
/// drive, one per stop for acquisitions) and writes one capture of them all into `directory`:
/// capture.pcap, ground_truth.bin (+ ground_truth.csv on request), poses_tum.txt (sensor pose
/// at every packet stamp), poses_kitti.txt with poses_kitti_times.txt (sensor pose at the start
/// of every revolution, and at the start of every window). The capture's hour starts at the
/// top of the hour of the first window's start. The text files' stamps are on the capture's
/// clock (SimulatorConfig::capture_clock_offset_s), ground_truth.bin's on the simulation clock.
SimulationReport simulate_to_directory(const LidarSimulator& simulator,
                                       const sensor::Trajectory& trajectory,
                                       std::span<const TimeWindow> windows,
                                       const std::filesystem::path& directory,
                                       const OutputOptions& options = {},
                                       const LidarSimulator::Progress& progress = {},
                                       SimulationOutputs* outputs = nullptr);

}  // namespace zenea::sim
