// The HDL-64E simulator on the default plaza (scenes::generate_plaza()): one revolution (also
// with the car's own body in the scene, as every scenario has it) and a 10-second drive along the
// default route, everything included (ray casting, physics, packet encoding, status cycle, pcap
// and ground-truth files), against a bare Embree loop casting the same rays (the first locus
// piece of every pulse, precomputed) in the same run, one by one and in packets of 16.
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
    report = sim::simulate_to_directory(simulator, drive(), 0.0, 10.0, dir, options);
  set_counters(state, report);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_SimulatorDrive10s)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

// The rays the simulator casts for one revolution (BM_SimulatorRevolution's window [1.0, 1.1) s
// at 600 rpm): per firing, the encoder angle and per laser the pose at its own firing time
// (sensor_model/firing_timing.hpp), the first straight piece of the decoder's locus from 0.3 m
// (the simulator's blocking start) to the largest encodable distance. The simulator casts further
// pieces for the few pulses that miss the first (its rays_per_s counter counts them). Lasers are
// in elevation order, 64 per firing, so that packets of 16 hold neighbouring beams.
const std::vector<RTCRay>& simulator_rays() {
  static const std::vector<RTCRay> rays = [] {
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
    std::vector<RTCRay> out;
    for (std::size_t p = 0; p < 347; ++p) {  // packet_count(1.0, 1.1)
      const double stamp = start_s + static_cast<double>(p) * period - first;
      for (std::size_t f = 0; f < 6; ++f) {
        const double firing_s =
            stamp + sensor::firing_start_offset_s(sensor::SensorModel::kHdl64e, mode, f);
        const auto units = std::llround(360.0 * rpm / 60.0 * (firing_s - start_s) * 100.0);
        const auto rotation = static_cast<std::uint16_t>(units % 36000);
        for (int id : by_elevation) {
          const std::size_t l = index_of[static_cast<std::size_t>(id)];
          const Eigen::Isometry3d T =
              drive().interpolate(stamp + sensor::hdl64e_laser_time_offset_s(mode, f, id));
          const sensor::BeamLocus locus =
              geometry.locus(l, rotation, 0.3, geometry.max_encodable_m(l));
          const auto& seg = locus.segments[0];
          const Eigen::Vector3d o = T * seg.start_m;
          const Eigen::Vector3d d = T.linear() * (seg.end_m - seg.start_m);
          RTCRay ray{};
          ray.org_x = static_cast<float>(o.x());
          ray.org_y = static_cast<float>(o.y());
          ray.org_z = static_cast<float>(o.z());
          const double length = d.norm();
          ray.dir_x = static_cast<float>(d.x() / length);
          ray.dir_y = static_cast<float>(d.y() / length);
          ray.dir_z = static_cast<float>(d.z() / length);
          ray.tfar = static_cast<float>(length);
          ray.mask = 0xFFFFFFFFu;
          out.push_back(ray);
        }
      }
    }
    return out;
  }();
  return rays;
}

// The simulator's packet order: within every 16 firings, one laser's 16 rays after another
// (a beam sweeping 0.17 deg per firing: coherent packets; a firing's 64 beams fan over 27 deg).
std::vector<RTCRay> laser_major(const std::vector<RTCRay>& rays) {
  std::vector<RTCRay> out = rays;
  for (std::size_t c = 0; c + 1024 <= rays.size(); c += 1024)
    for (std::size_t f = 0; f < 16; ++f)
      for (std::size_t l = 0; l < 64; ++l) out[c + l * 16 + f] = rays[c + f * 64 + l];
  return out;
}

// Casts rays [begin, end) (whole firings) one by one or in packets of 16; returns the hits.
std::size_t cast_bare(RTCScene scene, const std::vector<RTCRay>& rays, std::size_t begin,
                      std::size_t end, bool packets) {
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
  for (std::size_t i = begin; i < end; i += 16) {
    for (int k = 0; k < 16; ++k) {
      const RTCRay& r = rays[i + static_cast<std::size_t>(k)];
      valid[k] = -1;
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
    for (int k = 0; k < 16; ++k) hits += rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
  }
  return hits;
}

// The same rays as one revolution of the simulator, cast by a bare Embree loop on `threads`
// (arg 0), one by one with rtcIntersect1 in firing order (arg 1 = 1) or, as the simulator does,
// in rtcIntersect16 packets of one laser over 16 consecutive firings (arg 1 = 16); nothing else:
// no physics, no encoding, no truth.
void BM_BareEmbreeRevolution(benchmark::State& state) {
  const sim::EmbreeScene scene(plaza());
  const bool packets = state.range(1) == 16;
  const std::vector<RTCRay> rays = packets ? laser_major(simulator_rays()) : simulator_rays();
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  std::atomic<std::size_t> hits{0};
  for (auto _ : state) {
    arena.execute([&] {
      // 16 firings (1024 rays) per task, as the simulator's chunks of 16 packets are coarser.
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rays.size() / 1024 + 1, 1),
                        [&](const auto& r) {
                          for (std::size_t c = r.begin(); c != r.end(); ++c) {
                            const std::size_t begin = c * 1024;
                            const std::size_t end = std::min(rays.size(), begin + 1024);
                            if (begin < end)
                              hits += cast_bare(scene.rtc_scene(), rays, begin, end, packets);
                          }
                        });
    });
  }
  state.counters["rays_per_s"] = benchmark::Counter(static_cast<double>(rays.size()),
                                                    benchmark::Counter::kIsIterationInvariantRate);
  state.counters["real_time_factor"] =
      benchmark::Counter(0.1, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["hit_share"] =
      static_cast<double>(hits.load()) / static_cast<double>(rays.size() * state.iterations());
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
