// The HDL-64E simulator on the default plaza (scenes::generate_plaza()): one revolution and a
// 10-second drive along the default route, everything included (ray casting, physics, packet
// encoding, status cycle, pcap and ground-truth files), against a bare Embree loop casting the
// same rays (the first locus piece of every pulse, precomputed) in the same run.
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

// One revolution (0.1 s at 600 rpm), packets and truth produced in memory, sink discards.
void BM_SimulatorRevolution(benchmark::State& state) {
  const sim::LidarSimulator simulator(plaza(), sensor::default_hdl64e_calibration(),
                                      config_for(static_cast<int>(state.range(0))));
  sim::SimulationReport report;
  for (auto _ : state) {
    report = simulator.run(drive(), 1.0, 1.1, [](const sim::SimulatedPacket& p) {
      benchmark::DoNotOptimize(p.bytes[100]);
    });
  }
  set_counters(state, report);
}
BENCHMARK(BM_SimulatorRevolution)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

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

// The same rays as one revolution of the simulator (first locus piece of each of the 64 lasers
// of every firing, pose at the firing), cast by a bare rtcIntersect1 loop on `threads`.
void BM_BareEmbreeRevolution(benchmark::State& state) {
  const sim::EmbreeScene scene(plaza());
  const sensor::BeamGeometry geometry(sensor::default_hdl64e_calibration());
  const std::size_t firings = 347 * 6;  // 0.1 s = 347 packets x 6 firings
  std::vector<RTCRay> rays;
  for (std::size_t f = 0; f < firings; ++f) {
    const double stamp = 1.0 + static_cast<double>(f) * 48e-6;
    const Eigen::Isometry3d T = drive().interpolate(stamp);
    const auto rotation = static_cast<std::uint16_t>(std::lround(static_cast<double>(f) * 17.28) % 36000);
    for (std::size_t l = 0; l < 64; ++l) {
      const sensor::BeamLocus locus = geometry.locus(l, rotation, 0.0, geometry.max_encodable_m(l));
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
      rays.push_back(ray);
    }
  }
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  std::atomic<std::size_t> hits{0};
  for (auto _ : state) {
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rays.size(), 1024), [&](const auto& r) {
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        std::size_t local = 0;
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          RTCRayHit rh;
          rh.ray = rays[i];
          rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
          rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
          rtcIntersect1(scene.rtc_scene(), &context, &rh);
          local += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
        }
        hits += local;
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
BENCHMARK(BM_BareEmbreeRevolution)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
