// `zenea map INPUT -o DIR`: the paper's mapper (docs/mapping.md) on a Velodyne pcap (HDL-64E
// with a calibration or its status bytes', HDL-32E, VLP-16) or on a folder of scans (KITTI
// .bin, PLY or PCD files, in name order).

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <numbers>
#include <optional>
#include <string>

#include "mapping/exporters.hpp"
#include "mapping/kitti_scan.hpp"
#include "mapping/mapper.hpp"
#include "sensor_model/calibration.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/point_cloud_io.hpp"
#include "sensor_model/revolution.hpp"
#include "sensor_model/run_directory.hpp"
#include "tools/command.hpp"
#include "tools/progress.hpp"

namespace zenea::cli {
namespace {

namespace fs = std::filesystem;

struct MapOptions {
  std::string input;
  std::string output;
  std::string calibration;
  std::string plane = "paper";
  std::string refine = "none";
  std::string registration = "harris";
  bool motion_compensation = false;
  bool local_maps = false;
  bool strict = false;
  bool force = false;
  std::size_t max_revolutions = 0;
  mapping::MapperConfig config;
};

/// An output folder inside the scan folder would be read back as scans (its map.ply, map.pcd).
void require_not_inside(const fs::path& output, const fs::path& folder) {
  const fs::path out = fs::weakly_canonical(fs::absolute(output));
  const fs::path in = fs::weakly_canonical(fs::absolute(folder));
  if (std::mismatch(in.begin(), in.end(), out.begin(), out.end()).first == in.end())
    throw InputError(out.string() + ": the output folder lies inside the scan folder " +
                     in.string() +
                     ", whose map.ply and map.pcd would be read as scans next "
                     "time; write elsewhere");
}

/// The scan files of a folder: KITTI .bin, else .ply/.pcd, sorted by name.
std::vector<fs::path> list_scans(const fs::path& folder) {
  std::vector<fs::path> scans;
  for (const auto& entry : fs::directory_iterator(folder)) {
    const auto extension = entry.path().extension();
    if (entry.is_regular_file() &&
        (extension == ".bin" || extension == ".ply" || extension == ".pcd")) {
      scans.push_back(entry.path());
    }
  }
  if (scans.empty()) {
    throw InputError(folder.string() + ": no scans (.bin, .ply or .pcd files) in this folder");
  }
  std::sort(scans.begin(), scans.end());
  return scans;
}

sensor::Revolution read_scan(const fs::path& path, std::uint64_t index) {
  sensor::Revolution revolution;
  if (path.extension() == ".bin") {
    revolution = mapping::read_kitti_scan(path);
  } else {
    revolution.points = sensor::read_point_cloud(path);
    if (!revolution.points.empty()) {
      const auto [first, last] = std::minmax_element(
          revolution.points.begin(), revolution.points.end(),
          [](const sensor::Point& a, const sensor::Point& b) { return a.stamp_s < b.stamp_s; });
      revolution.start_stamp_s = first->stamp_s;
      revolution.end_stamp_s = last->stamp_s;
    }
  }
  revolution.index = index;
  return revolution;
}

void print_timing_table(const std::vector<mapping::RevolutionResult>& results) {
  const double n = double(results.size());
  std::printf("\n%-22s %12s %14s\n", "stage", "total [s]", "mean [ms/rev]");
  for (const auto& [name, seconds] : mapping::stage_totals(results)) {
    std::printf("%-22s %12.3f %14.2f\n", name.c_str(), seconds, 1e3 * seconds / n);
  }
}

void map(MapOptions options) {
  if (options.plane == "robust") options.config.plane.method = mapping::PlaneMethod::kRobust;
  if (options.plane == "regional") options.config.plane.method = mapping::PlaneMethod::kRegional;
  if (options.refine == "icp") options.config.refine = mapping::RefineMethod::kIcp;
  if (options.registration == "odometry")
    options.config.method = mapping::RegistrationMethod::kOdometry;
  options.config.motion_compensation = options.motion_compensation;
  options.config.keep_local_maps = options.local_maps;
  mapping::Mapper mapper(options.config);

  const fs::path input(options.input);
  const bool folder = fs::is_directory(input);
  if (!folder && !fs::is_regular_file(input)) {
    throw InputError(input.string() + ": no such capture file or scan folder");
  }
  // The output folder is one transaction (docs/run-directories.md): staged beside it, renamed
  // into place once everything is written; never inside the input, nor holding it.
  sensor::require_outside(options.output, input, "the input");
  if (folder) require_not_inside(options.output, input);
  // A capture of a zenea run directory: held against a simulate replacing it meanwhile, and
  // checked against its manifest (a folder of someone else's data is neither).
  const fs::path input_dir = folder ? input : fs::absolute(input).parent_path();
  std::optional<sensor::DirectoryReadLock> input_lock;
  if (fs::is_regular_file(input_dir / sensor::kManifestName)) input_lock.emplace(input_dir);
  if (!folder) sensor::verify_listed_file(input);
  sensor::OutputDirectory output(options.output, options.force);
  for (const auto& notice : output.notices()) std::fprintf(stderr, "zenea: %s\n", notice.c_str());
  const auto accept = [&](std::size_t done) {
    return options.max_revolutions == 0 || done < options.max_revolutions;
  };
  if (folder) {
    const auto scans = list_scans(input);
    ProgressBar progress("map", "scans");
    for (std::size_t k = 0; k < scans.size() && accept(k); ++k) {
      mapper.add(read_scan(scans[k], k));
      progress.update(double(k + 1), double(scans.size()));
    }
    progress.finish();
  } else {
    std::optional<sensor::Calibration> calibration;
    if (!options.calibration.empty()) calibration = sensor::load_calibration(options.calibration);
    sensor::CaptureConfig capture;
    capture.pcap.strict = options.strict;
    sensor::CaptureReader reader(input, calibration, capture);
    ProgressBar progress("map", "revolutions");
    reader.set_progress_callback([&](std::uint64_t done, std::uint64_t total) {
      progress.update_fraction(total > 0 ? double(done) / double(total) : 1.0,
                               double(mapper.results().size()));
    });
    sensor::Revolution revolution;
    while (accept(mapper.results().size()) && reader.next(revolution)) mapper.add(revolution);
    progress.finish();
    for (const auto& warning : reader.warnings())
      std::fprintf(stderr, "zenea: warning: %s\n", warning.c_str());
  }
  if (mapper.results().empty()) {
    throw InputError(input.string() + ": no complete revolution to map (empty capture?)");
  }
  const auto& results = mapper.results();
  if (mapper.global_map().revolutions() == 0) {
    const std::string first_failure = results.front().failure;
    throw InputError(input.string() + ": nothing mapped: none of its " +
                     std::to_string(results.size()) + " revolutions could be placed in the map" +
                     (first_failure.empty() ? "" : " (the first: " + first_failure + ")"));
  }

  mapping::export_all(mapper, output.staging());
  output.commit({{"command", "zenea map"}, {"input", fs::absolute(input).string()}});

  int flagged = 0;
  for (const auto& result : mapper.results()) {
    if (result.failure.empty()) continue;
    ++flagged;
    std::fprintf(stderr, "revolution %llu: %s\n", static_cast<unsigned long long>(result.index),
                 result.failure.c_str());
  }
  const auto& last = mapper.results().back();
  std::printf("revolutions: %zu (%d flagged), in the global map: %d\n", mapper.results().size(),
              flagged, mapper.global_map().revolutions());
  std::printf("chained motion to the first revolution: x %.3f m, y %.3f m, yaw %.3f deg\n",
              last.T_map_plane.x_m, last.T_map_plane.y_m,
              last.T_map_plane.yaw_rad * 180.0 / std::numbers::pi);
  print_timing_table(mapper.results());
  std::printf("outputs: %s\n", options.output.c_str());
  std::fflush(stdout);
}

const CommandRegistration map_registration("map", [](CLI::App& app) {
  auto options = std::make_shared<MapOptions>();
  CLI::App* command = app.add_subcommand(
      "map",
      "Build the global 2D/3D maps and the trajectory from a Velodyne capture or a folder of "
      "scans (KITTI .bin, PLY, PCD): the paper's plane, local maps, Harris registration, chaining");
  command->add_option("input", options->input, "pcap/pcapng capture, or a folder of scans")
      ->required();
  command
      ->add_option("-o,--output", options->output,
                   "output folder (created; an existing one is replaced only with --force)")
      ->required();
  command
      ->add_option("--calib", options->calibration,
                   "calibration (.yaml/.xml); default: built-in for HDL-32E/VLP-16, the status "
                   "bytes' for an HDL-64E")
      ->check(CLI::ExistingFile);
  command
      ->add_option("--plane", options->plane,
                   "ground plane: paper (eq. 1), robust, or regional (the plane the car stands "
                   "on and a plane per region around it)")
      ->check(CLI::IsMember({"paper", "robust", "regional"}))
      ->capture_default_str();
  command
      ->add_option("--registration", options->registration,
                   "harris (the paper: Harris corners of M_INT, 2D) or odometry (6-DoF "
                   "scan-to-map, deskewed, degenerate directions flagged)")
      ->check(CLI::IsMember({"harris", "odometry"}))
      ->capture_default_str();
  command->add_option("--refine", options->refine, "after Harris registration: none (paper) or icp")
      ->check(CLI::IsMember({"none", "icp"}))
      ->capture_default_str();
  command->add_flag("--motion-compensation", options->motion_compensation,
                    "de-skew each revolution from the estimated velocity (needs point stamps)");
  command->add_flag("--local-maps", options->local_maps,
                    "also write every revolution's M_BI and M_INT as PNG (local/)");
  command->add_option("--max-revolutions", options->max_revolutions, "stop after N (0 = all)");
  command->add_flag("--strict", options->strict,
                    "refuse a capture cut inside its last record (default: read up to the cut "
                    "and warn)");
  command->add_flag("--force", options->force,
                    "replace an existing output folder (one zenea wrote) as a whole");
  command->add_option("--tau", options->config.grids.tau, "eq. (2) threshold on M_IN")
      ->capture_default_str();
  command->add_option("--half-extent", options->config.grids.half_extent_m, "ROI Delta [m]")
      ->capture_default_str();
  command
      ->add_option("--own-vehicle-range", options->config.segmentation.own_vehicle_range_m,
                   "returns nearer than this [m] are the car's own body, left out of the maps "
                   "(0 = keep every return)")
      ->capture_default_str();
  command
      ->add_option("--min-inliers", options->config.registration.min_inliers,
                   "registration needs this many consistent matches")
      ->capture_default_str();
  command
      ->add_option("--voxel", options->config.global.voxel_size_m,
                   "3D map voxel size [m] (0 = every point)")
      ->capture_default_str();
  command->callback([options] { map(*options); });
});

}  // namespace
}  // namespace zenea::cli
