#pragma once
// The simulator's internals, shared by lidar_simulator.cpp (set-up and the run's pipeline) and
// chunk_simulator.cpp (the per-pulse path, one of zenea_hot_path_sources: built with AVX2 where
// the build machine has it, docs/performance.md). Not part of the API.

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "scenes/scene.hpp"
#include "sensor_model/beam_geometry.hpp"
#include "sensor_model/calibration.hpp"
#include "sensor_model/firing_timing.hpp"
#include "sensor_model/sensor_physics.hpp"
#include "sensor_model/status_cycle.hpp"
#include "sensor_model/trajectory.hpp"
#include "sim/embree_scene.hpp"
#include "sim/lidar_simulator.hpp"

namespace zenea::sim {

namespace detail {
constexpr int kLasers = 64;
constexpr std::size_t kMaxSubRays = 64;  // SimulatorConfig::sub_rays' upper bound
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
  sensor::StatusCycleWriter status;
  std::vector<scenes::Material> materials;
  std::vector<scenes::SemanticClass> semantic;
  sensor::ReturnMode mode;
  std::size_t firings = 6, returns = 1;
  double packet_period_s = 0, firing_period_s = 0, first_firing_offset_s = 0;
  std::vector<double> laser_offset_s;  // [firing][laser], relative to the packet stamp
  std::vector<int> laser_index;        // laser id -> index in the calibration
  std::vector<Eigen::Vector2d> sub_ray_offsets;
};

namespace detail {

// One worker's simulator of chunks of consecutive packets (chunk_simulator.cpp), reused from
// chunk to chunk.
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
};

// A worker for the run of `trajectory` from start_s (packet 0's window starts there).
std::unique_ptr<ChunkWorker> make_chunk_worker(const LidarSimulator::Impl& impl,
                                               const SimulatorConfig& config,
                                               const sensor::Trajectory& trajectory,
                                               double start_s);

}  // namespace detail
}  // namespace zenea::sim
