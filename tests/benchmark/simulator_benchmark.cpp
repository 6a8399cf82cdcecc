// The HDL-64E simulator on the default plaza (scenes::generate_plaza()): one revolution (also
// with the car's own body in the scene, as every scenario has it) and a 10-second drive along the
// default route, everything included (ray casting, physics, packet encoding, status cycle, pcap
// and ground-truth files), against a bare Embree loop casting the same rays in the same run (every
// locus piece the simulator casts, precomputed), one by one and in the simulator's packets.
// docs/performance.md, section "Simulator".

#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <filesystem>

#include "scenes/plaza_generator.hpp"
#include "scenes/route.hpp"
#include "sensor_model/beam_geometry.hpp"
#include "sensor_model/calibration.hpp"
#include "sensor_model/firing_timing.hpp"
#include "sim/embree_scene.hpp"
#include "sim/lidar_simulator.hpp"
#include "sim/mount.hpp"

namespace {

using namespace zenea;

const scenes::Scene& plaza() {
  static const scenes::Scene scene = scenes::generate_plaza(scenes::PlazaConfig{});
  return scene;
}

// The default route at its own speeds is not needed here: a constant 5 m/s along it, sensor
// 1.9 m above the street, heading along the path.
const sensor::Trajectory& drive() {
  static const sensor::Trajectory trajectory = [] {
    const scenes::Route route = scenes::default_plaza_route(scenes::PlazaConfig{});
    sensor::Trajectory t;
    for (int k = 0; k <= 1100; ++k) {
      const double stamp = 0.01 * k, s = 5.0 * stamp;
      const Eigen::Vector2d p = scenes::route_point_at(route, s);
      const Eigen::Vector2d ahead = scenes::route_point_at(route, s + 0.5) - p;
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = Eigen::AngleAxisd(std::atan2(ahead.y(), ahead.x()), Eigen::Vector3d::UnitZ())
                       .toRotationMatrix();
      T.translation() = Eigen::Vector3d(p.x(), p.y(), 1.9);
      t.append({stamp, T});
    }
    return t;
  }();
  return trajectory;
}

sim::SimulatorConfig config_for(int threads) {
  sim::SimulatorConfig config;
  config.threads = threads;
  return config;
}

void set_counters(benchmark::State& state, const sim::SimulationReport& report) {
  state.counters["rays"] = static_cast<double>(report.rays);  // of the last run
  state.counters["pulses_per_s"] = report.pulses_per_s();
  state.counters["rays_per_s"] = report.rays_per_s();
  state.counters["real_time_factor"] = report.real_time_factor();
  state.counters["returns_share"] =
      static_cast<double>(report.returns_by_reason[0]) / static_cast<double>(report.pulses);
}

// Simulates [1.0, end_s) s of the drive on `threads` in every iteration, packets and truth
// produced in memory, the sink discarding them.
void run_in_memory(benchmark::State& state, int threads, double end_s,
                   const sim::VehicleBody* body = nullptr) {
  const sim::LidarSimulator simulator(plaza(), sensor::default_hdl64e_calibration(),
                                      config_for(threads), body);
  sim::SimulationReport report;
  for (auto _ : state) {
    report = simulator.run(drive(), 1.0, end_s, [](const sim::SimulatedPacket& p) {
      benchmark::DoNotOptimize(p.bytes[100]);
    });
  }
  set_counters(state, report);
}

// One revolution (0.1 s at 600 rpm) on arg 0 threads.
void BM_SimulatorRevolution(benchmark::State& state) {
  run_in_memory(state, static_cast<int>(state.range(0)), 1.1);
}
BENCHMARK(BM_SimulatorRevolution)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same with the default car's body in the scene, the sensor at the default mount.
void BM_SimulatorRevolutionWithBody(benchmark::State& state) {
  const sim::VehicleBody body{sim::vehicle_body_scene(sim::VehicleConfig{}),
                              sim::mount_transform(sim::MountConfig{})};
  run_in_memory(state, static_cast<int>(state.range(0)), 1.1, &body);
}
BENCHMARK(BM_SimulatorRevolutionWithBody)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// Ten revolutions per run: against ten times BM_SimulatorRevolution, what a run's start and
// last chunk cost.
void BM_SimulatorTenRevolutions(benchmark::State& state) {
  run_in_memory(state, static_cast<int>(state.range(0)), 2.0);
}
BENCHMARK(BM_SimulatorTenRevolutions)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// A 10 s drive written to files: pcap + ground truth (arg 1) or pcap only (arg 0), 2 threads.
void BM_SimulatorDrive10s(benchmark::State& state) {
  const sim::LidarSimulator simulator(plaza(), sensor::default_hdl64e_calibration(), config_for(2));
  const auto dir = std::filesystem::temp_directory_path() / "zenea_simulator_benchmark";
  sim::OutputOptions options;
  options.ground_truth = state.range(0) != 0;
  sim::SimulationReport report;
  for (auto _ : state)
    report = sim::simulate_to_directory(simulator, drive(),
                                        std::vector<sim::TimeWindow>{{0.0, 10.0}}, dir, options);
  set_counters(state, report);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_SimulatorDrive10s)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

// A ray of one straight locus piece `seg` of a pulse at sensor pose T, in the world frame.
RTCRay piece_ray(const Eigen::Isometry3d& T, const sensor::BeamSegment& seg) {
  const Eigen::Vector3d o = T * seg.start_m;
  const Eigen::Vector3d d = T.linear() * (seg.end_m - seg.start_m);
  const double length = d.norm();
  RTCRay ray{};
  ray.org_x = static_cast<float>(o.x());
  ray.org_y = static_cast<float>(o.y());
  ray.org_z = static_cast<float>(o.z());
  ray.dir_x = static_cast<float>(d.x() / length);
  ray.dir_y = static_cast<float>(d.y() / length);
  ray.dir_z = static_cast<float>(d.z() / length);
  ray.tfar = static_cast<float>(length);
  ray.mask = 0xFFFFFFFFu;
  return ray;
}

bool hits(RTCScene scene, const RTCRay& ray) {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray = ray;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(scene, &context, &rh);
  return rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
}

// The rays the simulator casts for one revolution (BM_SimulatorRevolution's window [1.0, 1.1) s
// at 600 rpm), in its packets. Per firing, the encoder angle and per laser the pose at its own
// firing time (sensor_model/firing_timing.hpp); the decoder's locus of each pulse from 0.3 m (the
// simulator's blocking start) to the largest encodable distance, in up to three straight pieces
// (sensor_model/beam_geometry.hpp). Per window of 16 firings and laser (lasers in elevation
// order): the 16 pulses' first pieces as one packet, then, while some of those pulses have hit
// nothing and have pieces left, the next piece of each of them as one packet. Which pieces hit is
// found here, once, with single rays.
struct BareRevolution {
  std::vector<RTCRay> rays;                 // packet after packet
  std::vector<std::size_t> packet_begin;    // every packet's first ray, and the end
  std::vector<std::size_t> window_packets;  // every window's first packet, and the end
  std::size_t later_rays = 0;               // rays along pieces after the first
};

const BareRevolution& bare_revolution() {
  static const BareRevolution revolution = [] {
    const sim::EmbreeScene scene(plaza());
    const sensor::Calibration& calibration = sensor::default_hdl64e_calibration();
    const sensor::BeamGeometry geometry(calibration);
    const std::vector<int> ring = calibration.ring_of_laser();
    std::vector<int> by_elevation(64);      // laser ids, lowest beam first
    std::vector<std::size_t> index_of(64);  // laser id -> index into calibration.lasers
    for (int id = 0; id < 64; ++id) by_elevation[static_cast<std::size_t>(ring[id])] = id;
    for (std::size_t i = 0; i < 64; ++i)
      index_of[static_cast<std::size_t>(calibration.lasers[i].laser_id)] = i;
    const auto mode = sensor::ReturnMode::kStrongest;
    const double period = sensor::packet_period_s(sensor::SensorModel::kHdl64e, mode);
    const double first = sensor::firing_start_offset_s(sensor::SensorModel::kHdl64e, mode, 0);
    const double start_s = 1.0, rpm = 600.0;
    const std::size_t firings = 347 * 6;  // packet_count(1.0, 1.1) packets of 6
    BareRevolution out;
    for (std::size_t w = 0; w < firings; w += 16) {
      out.window_packets.push_back(out.packet_begin.size());
      const std::size_t count = std::min<std::size_t>(16, firings - w);
      for (int id : by_elevation) {
        const std::size_t l = index_of[static_cast<std::size_t>(id)];
        std::vector<sensor::BeamLocus> loci(count);
        std::vector<Eigen::Isometry3d> poses(count);
        std::vector<std::size_t> next(count, 0);  // a pulse's next piece to cast, 0 when done
        for (std::size_t j = 0; j < count; ++j) {
          const std::size_t packet = (w + j) / 6, f = (w + j) % 6;
          const double stamp = start_s + static_cast<double>(packet) * period - first;
          const double firing_s =
              stamp + sensor::firing_start_offset_s(sensor::SensorModel::kHdl64e, mode, f);
          const auto units = std::llround(360.0 * rpm / 60.0 * (firing_s - start_s) * 100.0);
          const auto rotation = static_cast<std::uint16_t>(units % 36000);
          poses[j] = drive().interpolate(stamp + sensor::hdl64e_laser_time_offset_s(mode, f, id));
          loci[j] = geometry.locus(l, rotation, 0.3, geometry.max_encodable_m(l));
        }
        for (std::size_t piece = 0;; ++piece) {
          const std::size_t packet_start = out.rays.size();
          for (std::size_t j = 0; j < count; ++j) {
            if (next[j] != piece) continue;
            const RTCRay ray = piece_ray(poses[j], loci[j].segments[piece]);
            out.rays.push_back(ray);
            if (!hits(scene.rtc_scene(), ray) && piece + 1 < loci[j].count) next[j] = piece + 1;
          }
          if (out.rays.size() == packet_start) break;
          out.packet_begin.push_back(packet_start);
          if (piece > 0) out.later_rays += out.rays.size() - packet_start;
        }
      }
    }
    out.window_packets.push_back(out.packet_begin.size());
    out.packet_begin.push_back(out.rays.size());
    return out;
  }();
  return revolution;
}

// Casts the packets [first, last) of `revolution` as rtcIntersect16 packets or, with `packets`
// false, their rays one by one; returns the hits.
std::size_t cast_bare(RTCScene scene, const BareRevolution& revolution, std::size_t first,
                      std::size_t last, bool packets) {
  const std::vector<RTCRay>& rays = revolution.rays;
  const std::size_t begin = revolution.packet_begin[first], end = revolution.packet_begin[last];
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  std::size_t hits = 0;
  if (!packets) {
    for (std::size_t i = begin; i != end; ++i) {
      RTCRayHit rh;
      rh.ray = rays[i];
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(scene, &context, &rh);
      hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
    }
    return hits;
  }
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) int valid[16];
  alignas(64) RTCRayHit16 rh;
  for (std::size_t p = first; p != last; ++p) {
    const std::size_t offset = revolution.packet_begin[p];
    const std::size_t count = revolution.packet_begin[p + 1] - offset;
    for (std::size_t k = 0; k < 16; ++k) {
      const RTCRay& r = rays[offset + (k < count ? k : 0)];
      valid[k] = k < count ? -1 : 0;
      rh.ray.org_x[k] = r.org_x;
      rh.ray.org_y[k] = r.org_y;
      rh.ray.org_z[k] = r.org_z;
      rh.ray.dir_x[k] = r.dir_x;
      rh.ray.dir_y[k] = r.dir_y;
      rh.ray.dir_z[k] = r.dir_z;
      rh.ray.tnear[k] = 0.0f;
      rh.ray.tfar[k] = r.tfar;
      rh.ray.time[k] = 0.0f;
      rh.ray.mask[k] = 0xFFFFFFFFu;
      rh.ray.id[k] = 0;
      rh.ray.flags[k] = 0;
      rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect16(valid, scene, &context, &rh);
    for (std::size_t k = 0; k < count; ++k) hits += rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
  }
  return hits;
}

// The rays of one revolution of the simulator (bare_revolution()), cast by a bare Embree loop on
// `threads` (arg 0), in the simulator's packets with rtcIntersect16 (arg 1 = 16) or one by one
// with rtcIntersect1 (arg 1 = 1); nothing else: no physics, no encoding, no truth. rays: their
// number, to compare with BM_SimulatorRevolution's rays_per_s / real_time_factor * 0.1 s.
void BM_BareEmbreeRevolution(benchmark::State& state) {
  const sim::EmbreeScene scene(plaza());
  const bool packets = state.range(1) == 16;
  const BareRevolution& revolution = bare_revolution();
  const std::size_t windows = revolution.window_packets.size() - 1;
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  std::atomic<std::size_t> hits{0};
  for (auto _ : state) {
    arena.execute([&] {
      // A window of 16 firings per task (~1100 rays), as the simulator's chunks of 16 packets
      // are coarser.
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, windows, 1), [&](const auto& r) {
        hits += cast_bare(scene.rtc_scene(), revolution, revolution.window_packets[r.begin()],
                          revolution.window_packets[r.end()], packets);
      });
    });
  }
  const auto rays = static_cast<double>(revolution.rays.size());
  state.counters["rays"] = rays;
  state.counters["packets"] = static_cast<double>(revolution.packet_begin.size() - 1);
  state.counters["later_piece_share"] = static_cast<double>(revolution.later_rays) / rays;
  state.counters["rays_per_s"] =
      benchmark::Counter(rays, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["real_time_factor"] =
      benchmark::Counter(0.1, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["hit_share"] =
      static_cast<double>(hits.load()) / (rays * static_cast<double>(state.iterations()));
}
BENCHMARK(BM_BareEmbreeRevolution)
    ->Args({1, 1})
    ->Args({2, 1})
    ->Args({1, 16})
    ->Args({2, 16})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Building the Embree scene of the default plaza (arg 0 = 0, 69 510 triangles) or of a large one
// (arg 0 = 1: 300 m x 300 m, 400 trees, ~300 000 triangles), flattened into one BVH (arg 1 = 1,
// the default) or with shared meshes as instances (arg 1 = 0). bytes_per_triangle: what Embree
// holds for it (EmbreeScene::memory_bytes()) per placed triangle.
void BM_EmbreeSceneBuild(benchmark::State& state) {
  scenes::PlazaConfig config;
  if (state.range(0) == 1) {
    config.length_m = config.width_m = 300.0;
    config.tree_count = 400;
  }
  const scenes::Scene scene = scenes::generate_plaza(config);
  const std::size_t budget = state.range(1) == 1 ? sim::kMaxFlattenedTriangles : 0;
  std::size_t bytes = 0, triangles = 0;
  for (auto _ : state) {
    const sim::EmbreeScene embree(scene, budget);
    bytes = embree.memory_bytes();
    triangles = embree.triangle_count();
  }
  state.counters["triangles"] = static_cast<double>(triangles);
  state.counters["bytes_per_triangle"] =
      static_cast<double>(bytes) / static_cast<double>(triangles);
}
BENCHMARK(BM_EmbreeSceneBuild)
    ->Args({0, 1})
    ->Args({0, 0})
    ->Args({1, 1})
    ->Args({1, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
