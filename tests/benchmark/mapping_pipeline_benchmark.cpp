// The mapper's per-revolution pipeline (plane, segmentation, local maps, registration) on real
// HDL-64E revolutions (the six KITTI scans, ~124,000 points each), one core. Target: >= 100
// revolutions per second (ten times the sensor's real time at 600 RPM); the refined method
// (6-DoF odometry, robust plane, local maps, global maps) >= 30. docs/performance.md, "Mapping
// pipeline".
//
//   build-*/tests/benchmark/zenea_mapping_pipeline_benchmark --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true   (one command line)

#include <benchmark/benchmark.h>

#include <filesystem>
#include <opencv2/core.hpp>

#include "mapping/ground_plane.hpp"
#include "mapping/kitti_scan.hpp"
#include "mapping/local_maps.hpp"
#include "mapping/mapper.hpp"
#include "mapping/odometry.hpp"
#include "mapping/registration.hpp"
#include "mapping/segmentation.hpp"

namespace zenea::mapping {
namespace {

const std::vector<sensor::Revolution>& scans() {
  static const auto loaded = [] {
    cv::setNumThreads(1);  // one core: OpenCV's own thread pool would blur the figure
    std::vector<sensor::Revolution> result;
    for (const auto& path :
         list_kitti_scans(std::filesystem::path(ZENEA_SHARED_DATA_DIR) / "kitti_hdl64e_scans")) {
      result.push_back(read_kitti_scan(path));
    }
    return result;
  }();
  return loaded;
}

GroundPlaneConfig plane_config(PlaneMethod method) {
  GroundPlaneConfig config;
  config.method = method;
  return config;
}

LocalMaps local_maps(const sensor::Revolution& scan, const GroundPlaneConfig& plane_config) {
  const GroundPlane plane = estimate_ground_plane(scan, plane_config);
  const auto labels = segment_ground(scan, plane, SegmentationConfig{});
  return build_local_maps(scan, plane, labels, LocalMapConfig{});
}

void BM_GroundPlane(benchmark::State& state) {
  const auto config = plane_config(PlaneMethod(state.range(0)));
  scans();  // loaded before the clock starts
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(estimate_ground_plane(scans()[k++ % scans().size()], config));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_GroundPlane)
    ->Arg(int(PlaneMethod::kPaper))
    ->Arg(int(PlaneMethod::kRobust))
    ->Arg(int(PlaneMethod::kRegional))
    ->Unit(benchmark::kMillisecond);

/// One revolution's seeded ground model and its segmentation (a function of its own, so that
/// callgrind can count it: --toggle-collect='*seeded_ground_model*').
[[gnu::noinline]] std::vector<std::uint8_t> seeded_ground_model(const sensor::Revolution& scan,
                                                                const GroundModelConfig& config,
                                                                const GroundPlane& prior) {
  const GroundModel model = estimate_ground_model(scan, config, {}, &prior);
  return segment_ground(scan, model, SegmentationConfig{});
}

/// The regional ground model as the mapper runs it, seeded by the previous revolution's plane
/// (scan k by scan k - 1's, scan 0 by its own), with its segmentation.
void BM_GroundModelSeeded(benchmark::State& state) {
  const GroundModelConfig config;
  std::vector<GroundPlane> priors;
  for (std::size_t k = 0; k < scans().size(); ++k)
    priors.push_back(estimate_ground_model(scans()[k == 0 ? 0 : k - 1], config).under_vehicle);
  std::size_t k = 0;
  for (auto _ : state) {
    const std::size_t i = k++ % scans().size();
    benchmark::DoNotOptimize(seeded_ground_model(scans()[i], config, priors[i]));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_GroundModelSeeded)->Unit(benchmark::kMillisecond);

void BM_SegmentationAndLocalMaps(benchmark::State& state) {
  const auto& scan = scans()[0];
  const GroundPlane plane = estimate_ground_plane(scan, plane_config(PlaneMethod::kRobust));
  for (auto _ : state) {
    const auto labels = segment_ground(scan, plane, SegmentationConfig{});
    benchmark::DoNotOptimize(build_local_maps(scan, plane, labels, LocalMapConfig{}));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SegmentationAndLocalMaps)->Unit(benchmark::kMillisecond);

/// Both maps' corners and the registration (what one call of register_intensity_maps costs).
void BM_RegistrationOfTwoMaps(benchmark::State& state) {
  const auto config = plane_config(PlaneMethod::kRobust);
  const LocalMaps previous = local_maps(scans()[0], config);
  const LocalMaps current = local_maps(scans()[1], config);
  for (auto _ : state) {
    benchmark::DoNotOptimize(register_intensity_maps(previous, current, RegistrationConfig{}));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RegistrationOfTwoMaps)->Unit(benchmark::kMillisecond);

/// Stage: the Harris corners and neighbourhoods of one M_INT (once per revolution).
void BM_HarrisCorners(benchmark::State& state) {
  const LocalMaps maps = local_maps(scans()[1], plane_config(PlaneMethod::kRobust));
  int corners = 0;
  for (auto _ : state) {
    const auto detected = detect_intensity_corners(maps, RegistrationConfig{});
    corners = detected.size();
    benchmark::DoNotOptimize(detected);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["corners"] = corners;
}
BENCHMARK(BM_HarrisCorners)->Unit(benchmark::kMillisecond);

/// Stage: correlation, RANSAC and least squares between two revolutions' corners.
void BM_MatchAndConsensus(benchmark::State& state) {
  const auto config = plane_config(PlaneMethod::kRobust);
  const auto previous = detect_intensity_corners(local_maps(scans()[0], config), {});
  const auto current = detect_intensity_corners(local_maps(scans()[1], config), {});
  int inliers = 0;
  for (auto _ : state) {
    const auto result = register_corners(previous, current, RegistrationConfig{});
    inliers = result.inliers;
    benchmark::DoNotOptimize(result);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["inliers"] = inliers;
}
BENCHMARK(BM_MatchAndConsensus)->Unit(benchmark::kMillisecond);

/// Per revolution in the mapper: its corners once, registration against the previous one's.
void BM_Registration(benchmark::State& state) {
  const auto config = plane_config(PlaneMethod::kRobust);
  std::vector<LocalMaps> maps;
  for (const auto& scan : scans()) maps.push_back(local_maps(scan, config));
  IntensityCorners previous = detect_intensity_corners(maps.back(), {});
  std::size_t k = 0;
  for (auto _ : state) {
    IntensityCorners current = detect_intensity_corners(maps[k++ % maps.size()], {});
    benchmark::DoNotOptimize(register_corners(previous, current, RegistrationConfig{}));
    previous = std::move(current);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Registration)->Unit(benchmark::kMillisecond);

/// BM_Registration with the paper-rotation variant's correlation over turns of +-30 deg.
void BM_RegistrationRotationSearch(benchmark::State& state) {
  const auto config = plane_config(PlaneMethod::kRobust);
  RegistrationConfig searching;
  searching.rotation_search_deg = 30.0;
  std::vector<LocalMaps> maps;
  for (const auto& scan : scans()) maps.push_back(local_maps(scan, config));
  IntensityCorners previous = detect_intensity_corners(maps.back(), searching);
  std::size_t k = 0;
  for (auto _ : state) {
    IntensityCorners current = detect_intensity_corners(maps[k++ % maps.size()], searching);
    benchmark::DoNotOptimize(register_corners(previous, current, searching));
    previous = std::move(current);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RegistrationRotationSearch)->Unit(benchmark::kMillisecond);

/// What each older reference adds to a revolution of the paper-rotation-window variant: the
/// registration with the neighbourhoods turned by the guess's turn only (the rotation is known
/// from the reference's registration). The revolution's corners are detected once, with the
/// reference's registration.
void BM_RegistrationOlderReference(benchmark::State& state) {
  const auto config = plane_config(PlaneMethod::kRobust);
  RegistrationConfig searching;
  searching.rotation_search_deg = 30.0;
  RegistrationConfig older = searching;
  older.rotation_search_deg = 0.5 * older.rotation_step_deg;
  std::vector<IntensityCorners> corners;
  for (const auto& scan : scans())
    corners.push_back(detect_intensity_corners(local_maps(scan, config), searching));
  std::size_t k = 0;
  std::vector<CornerMatch> inliers;
  for (auto _ : state) {
    const std::size_t i = k++ % (corners.size() - 1);  // consecutive scans
    const auto& previous = corners[i];
    const auto& current = corners[i + 1];
    benchmark::DoNotOptimize(register_corners(previous, current, older, nullptr, &inliers));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RegistrationOlderReference)->Unit(benchmark::kMillisecond);

/// The whole per-revolution pipeline as the mapper runs it: plane, segmentation, local maps,
/// the corners of M_INT, registration against the previous revolution's corners.
/// items_per_second = revolutions per second.
void BM_Pipeline(benchmark::State& state) {
  const auto config = plane_config(PlaneMethod(state.range(0)));
  IntensityCorners previous = detect_intensity_corners(local_maps(scans().back(), config), {});
  std::size_t k = 0;
  for (auto _ : state) {
    const LocalMaps maps = local_maps(scans()[k++ % scans().size()], config);
    IntensityCorners current = detect_intensity_corners(maps, RegistrationConfig{});
    benchmark::DoNotOptimize(register_corners(previous, current, RegistrationConfig{}));
    previous = std::move(current);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Pipeline)
    ->Arg(int(PlaneMethod::kPaper))
    ->Arg(int(PlaneMethod::kRobust))
    ->Unit(benchmark::kMillisecond);

/// The refined method's registration alone: the 6-DoF odometry (deskew from the azimuth,
/// scan-to-map registration, map update) of scans 1-5 of the drive, started afresh on scan 0
/// outside the clock (the scans are one drive: cycling them would jump back 3.6 m).
void BM_Odometry(benchmark::State& state) {
  scans();
  for (auto _ : state) {
    state.PauseTiming();
    LidarOdometry odometry{OdometryConfig{}};
    auto first = scans()[0];
    odometry.add(first, 0.0, 0.1);
    state.ResumeTiming();
    for (std::size_t k = 1; k < scans().size(); ++k) {
      auto revolution = scans()[k];
      benchmark::DoNotOptimize(odometry.add(revolution, 0.1 * double(k), 0.1));
    }
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(scans().size() - 1));
}
BENCHMARK(BM_Odometry)->Unit(benchmark::kMillisecond);

/// The whole refined method as `zenea map --plane regional --registration odometry` runs it per
/// revolution (Mapper::add: odometry, plane, segmentation, local maps, the global 2D and 3D
/// maps), same scans as BM_Odometry; the argument is the plane method (robust, regional).
/// items_per_second = revolutions per second.
void BM_RefinedMapper(benchmark::State& state) {
  MapperConfig config;
  config.plane.method = PlaneMethod(state.range(0));
  config.method = RegistrationMethod::kOdometry;
  scans();
  for (auto _ : state) {
    state.PauseTiming();
    Mapper mapper(config);
    mapper.add(scans()[0]);
    state.ResumeTiming();
    for (std::size_t k = 1; k < scans().size(); ++k) {
      benchmark::DoNotOptimize(mapper.add(scans()[k]));
    }
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(scans().size() - 1));
}
BENCHMARK(BM_RefinedMapper)
    ->Arg(int(PlaneMethod::kRobust))
    ->Arg(int(PlaneMethod::kRegional))
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace zenea::mapping

BENCHMARK_MAIN();
