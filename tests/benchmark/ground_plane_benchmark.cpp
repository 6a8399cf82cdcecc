// Per-revolution cost of the plane, segmentation and local-map stages on a real KITTI HDL-64E
// scan (~124,000 points). The whole-pipeline benchmark (with registration) is
// mapping_pipeline_benchmark.cpp.

#include <benchmark/benchmark.h>

#include "mapping/ground_plane.hpp"
#include "mapping/kitti_scan.hpp"
#include "mapping/local_maps.hpp"
#include "mapping/segmentation.hpp"

namespace zenea::mapping {
namespace {

const sensor::Revolution& scan() {
  static const sensor::Revolution revolution =
      read_kitti_scan(ZENEA_SHARED_DATA_DIR "/kitti_hdl64e_scans/000000.bin");
  return revolution;
}

void BM_PlanePaper(benchmark::State& state) {
  const PaperPlaneConfig config;
  for (auto _ : state) benchmark::DoNotOptimize(estimate_ground_plane_paper(scan(), config));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(scan().points.size()));
}
BENCHMARK(BM_PlanePaper)->Unit(benchmark::kMillisecond);

void BM_PlaneRobustUnseeded(benchmark::State& state) {
  const RobustPlaneConfig config;
  for (auto _ : state)
    benchmark::DoNotOptimize(estimate_ground_plane_robust(scan(), config, {}, nullptr));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(scan().points.size()));
}
BENCHMARK(BM_PlaneRobustUnseeded)->Unit(benchmark::kMillisecond);

void BM_PlaneRobustSeeded(benchmark::State& state) {
  const RobustPlaneConfig config;
  const GroundPlane seed = estimate_ground_plane_paper(scan(), {});
  for (auto _ : state)
    benchmark::DoNotOptimize(estimate_ground_plane_robust(scan(), config, {}, &seed));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(scan().points.size()));
}
BENCHMARK(BM_PlaneRobustSeeded)->Unit(benchmark::kMillisecond);

void BM_Segmentation(benchmark::State& state) {
  const GroundPlane plane = estimate_ground_plane_robust(scan(), {}, {}, nullptr);
  for (auto _ : state) benchmark::DoNotOptimize(segment_ground(scan(), plane, {}));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(scan().points.size()));
}
BENCHMARK(BM_Segmentation)->Unit(benchmark::kMillisecond);

void BM_LocalMaps(benchmark::State& state) {
  const GroundPlane plane = estimate_ground_plane_robust(scan(), {}, {}, nullptr);
  const std::vector<std::uint8_t> labels = segment_ground(scan(), plane, {});
  const LocalMapConfig config;
  for (auto _ : state) benchmark::DoNotOptimize(build_local_maps(scan(), plane, labels, config));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(scan().points.size()));
}
BENCHMARK(BM_LocalMaps)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace zenea::mapping

BENCHMARK_MAIN();
