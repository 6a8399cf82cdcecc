#pragma once
// The simulator's internals, shared by lidar_simulator.cpp (set-up and the run's pipeline),
// pulse_isa.cpp (which copy of the per-pulse path runs) and sim/pulse/ (the per-pulse path,
// compiled once per instruction set). Not part of the API.

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "scenes/scene.hpp"
#include "sensor_model/beam_geometry.hpp"
#include "sensor_model/calibration.hpp"
#include "sensor_model/packet_framer.hpp"
#include "sensor_model/sensor_physics.hpp"
#include "sensor_model/trajectory.hpp"
#include "sim/embree_scene.hpp"
#include "sim/lidar_simulator.hpp"
#include "sim/pulse_isa.hpp"

namespace zenea::sim {

namespace detail {
constexpr int kLasers = 64;
constexpr std::size_t kMaxSubRays = 64;  // SimulatorConfig::sub_rays' upper bound

// One worker's simulator of chunks of consecutive packets (sim/pulse/chunk_simulator.cpp),
// reused from chunk to chunk.
class ChunkWorker {
 public:
  virtual ~ChunkWorker() = default;
  // Fills out[i] with packet first_packet + i of the run, its bytes and its truth.
  virtual void simulate(std::uint64_t first_packet, std::vector<SimulatedPacket>& out) = 0;
  // Rays cast so far (every sub-ray and locus piece, the car's body included).
  virtual std::uint64_t rays() const = 0;
  // Returns simulated so far, by ReturnReason.
  using ReasonCounts = decltype(SimulationReport::returns_by_reason);
  virtual const ReasonCounts& returns_by_reason() const = 0;
  // Whether it measures the pulses in lanes (SimulatorConfig::lane_path).
  virtual bool lane_path() const = 0;
};

// A worker for the run of `trajectory` from start_s (packet 0's window starts there): each copy
// of the per-pulse path defines one (zenea_pulse_worker_<isa>, below).
using MakeChunkWorker = std::unique_ptr<ChunkWorker> (*)(const LidarSimulator::Impl& impl,
                                                         const SimulatorConfig& config,
                                                         const sensor::Trajectory& trajectory,
                                                         double start_s);
// The copy for `isa` (one this build has).
MakeChunkWorker chunk_worker_factory(PulseIsa isa);
}  // namespace detail

// The prepared scene, tables and physics that every worker reads.
struct LidarSimulator::Impl {
  Impl(const scenes::Scene& scene, const sensor::Calibration& calibration,
       const SimulatorConfig& config, const VehicleBody* vehicle_body);

  EmbreeScene world;
  std::unique_ptr<EmbreeScene> vehicle;
  Eigen::AlignedBox3d vehicle_bounds_m;  // vehicle frame
  std::vector<scenes::Material> vehicle_materials;
  Eigen::Isometry3d T_vehicle_sensor = Eigen::Isometry3d::Identity();
  sensor::BeamGeometry geometry;
  std::vector<sensor::FocalCorrection> focal;  // by calibration index
  sensor::SensorPhysics physics;
  sensor::PacketFramer framer;
  std::vector<scenes::Material> materials;
  std::vector<scenes::SemanticClass> semantic;
  std::vector<double> laser_offset_s;  // [firing][laser], relative to the packet stamp
  std::vector<int> laser_index;        // laser id -> index in the calibration
  std::vector<Eigen::Vector2d> sub_ray_offsets;
  PulseIsa pulse_isa = PulseIsa::kPortable;  // the per-pulse path's copy that runs

  // The material of a surface struck (the car's body has a table of its own).
  const scenes::Material& material_of(const SurfaceHit& surface, bool own_vehicle) const {
    return own_vehicle ? vehicle_materials[surface.material] : materials[surface.material];
  }
};

}  // namespace zenea::sim

// The copies' entries (C names: the one symbol each copy exports, sim/CMakeLists.txt).
extern "C" {
extern const zenea::sim::detail::MakeChunkWorker zenea_pulse_worker_portable;
extern const zenea::sim::detail::MakeChunkWorker zenea_pulse_worker_avx2;
extern const zenea::sim::detail::MakeChunkWorker zenea_pulse_worker_avx512;
}
