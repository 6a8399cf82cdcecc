// `zenea map INPUT -o DIR`: the paper's mapper (docs/mapping.md) on a Velodyne pcap (HDL-64E
// with a calibration or its status bytes', HDL-32E, VLP-16), a ROS bag's PointCloud2 topic or a
// folder of scans (KITTI .bin, PLY or PCD files, in name order); tools/map_job.hpp.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>
#include <string>

#include "mapping/mapper.hpp"
#include "tools/command.hpp"
#include "tools/map_job.hpp"
#include "tools/progress.hpp"

namespace zenea::cli {
namespace {

struct MapOptions {
  MapJob job;
  std::string plane = "paper";
  std::string refine = "none";
  std::string registration = "harris";
  bool motion_compensation = false;
  bool local_maps = false;
  std::string intensity_points = "all";
  double cell_size_m = 0.0;  // 0: the local maps' default grid
  mapping::MapperConfig config;
};

void print_timing_table(const MapJobReport& report) {
  const double n = double(report.revolutions);
  std::printf("\n%-22s %12s %14s\n", "stage", "total [s]", "mean [ms/rev]");
  for (const auto& [name, seconds] : report.stage_totals) {
    std::printf("%-22s %12.3f %14.2f\n", name.c_str(), seconds, 1e3 * seconds / n);
  }
}

void map(MapOptions options) {
  options.config =
      named_mapper_config(options.plane, options.registration, options.refine, options.config);
  options.config.motion_compensation = options.motion_compensation;
  options.config.grids.intensity_uses_ground_points = options.intensity_points == "all";
  if (options.cell_size_m > 0.0) {
    const int cells =
        int(std::lround(2.0 * options.config.grids.half_extent_m / options.cell_size_m));
    options.config.grids.cells_x = options.config.grids.cells_y = cells;
  }
  // Each revolution's outputs are written as it is mapped (memory that does not grow with the
  // drive): the mapper keeps neither the results nor the local maps.
  options.config.keep_results = false;
  options.job.local_maps = options.local_maps;
  mapping::Mapper mapper(options.config);

  std::unique_ptr<ProgressBar> progress;
  MapJobCallbacks callbacks;
  callbacks.progress = [&](double fraction, std::uint64_t revolutions, const char* unit) {
    if (!progress) progress = std::make_unique<ProgressBar>("map", unit);
    progress->update_fraction(fraction, double(revolutions));
  };
  callbacks.notice = [&](const std::string& line) {
    std::fprintf(stderr, "zenea: %s\n", line.c_str());
  };
  const MapJobReport report = run_map_job(options.job, mapper, callbacks);
  if (progress) progress->finish();

  for (const auto& line : report.flagged_lines) std::fprintf(stderr, "%s\n", line.c_str());
  if (report.flagged > report.flagged_lines.size())
    std::fprintf(stderr, "... and %zu more flagged revolutions (summary.json)\n",
                 report.flagged - report.flagged_lines.size());
  std::printf("revolutions: %zu (%zu flagged), in the global map: %d\n", report.revolutions,
              report.flagged, mapper.global_map().revolutions());
  std::printf("chained motion to the first revolution: x %.3f m, y %.3f m, yaw %.3f deg\n",
              report.last_T_map_plane.x_m, report.last_T_map_plane.y_m,
              report.last_T_map_plane.yaw_rad * 180.0 / std::numbers::pi);
  print_timing_table(report);
  std::printf("outputs: %s\n", options.job.output.string().c_str());
  std::fflush(stdout);
}

const CommandRegistration map_registration("map", [](CLI::App& app) {
  auto options = std::make_shared<MapOptions>();
  CLI::App* command = app.add_subcommand(
      "map",
      "Build the global 2D/3D maps and the trajectory from a Velodyne capture, a ROS bag or a "
      "folder of scans (KITTI .bin, PLY, PCD): the paper's plane, local maps, Harris "
      "registration, chaining");
  command
      ->add_option("input", options->job.input,
                   "pcap/pcapng capture, ROS bag (.bag), or a folder of scans (.bin, .ply, .pcd)")
      ->required();
  command
      ->add_option("-o,--output", options->job.output,
                   "output folder (created; an existing one is replaced only with --force)")
      ->required();
  command
      ->add_option("--calib", options->job.source.calibration,
                   "calibration (.yaml/.xml); default: built-in for HDL-32E/VLP-16, the status "
                   "bytes' for an HDL-64E")
      ->check(CLI::ExistingFile);
  command
      ->add_option("--topic", options->job.source.topic,
                   "bags: the sensor_msgs/PointCloud2 topic (ring and time are optional)")
      ->capture_default_str();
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
  command->add_option("--max-revolutions", options->job.max_revolutions, "stop after N (0 = all)");
  command->add_flag("--strict", options->job.source.strict,
                    "refuse a capture cut inside its last record (default: read up to the cut "
                    "and warn)");
  command->add_flag("--force", options->job.force,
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
      ->add_option("--rotation-search", options->config.registration.rotation_search_deg,
                   "beyond the paper: correlate the corners' neighbourhoods turned by up to this "
                   "many degrees (steps of 5) and keep the turn with the most consistent "
                   "matches (0 = the paper's unrotated correlation; the paper-rotation variant "
                   "is 30)")
      ->check(CLI::Range(0.0, 90.0))
      ->capture_default_str();
  command
      ->add_option("--reference-revolutions", options->config.reference_revolutions,
                   "beyond the paper: register each revolution against this many previous "
                   "mapped revolutions and fit its pose to all their inliers at once (1 = the "
                   "paper: the previous one)")
      ->check(CLI::Range(1, 16))
      ->capture_default_str();
  command
      ->add_option("--inlier-tolerance", options->config.registration.inlier_tolerance_m,
                   "registration: a match is consistent within this many metres of the "
                   "consensus transform")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  command
      ->add_option("--rotation-step", options->config.registration.rotation_step_deg,
                   "with --rotation-search: degrees between the turns tried")
      ->check(CLI::Range(0.1, 45.0))
      ->capture_default_str();
  command
      ->add_option("--intensity-points", options->intensity_points,
                   "the points M_INT averages: all (ground included: the road's texture) or "
                   "obstacles (eqs. 3-4 read literally: M_IN's points)")
      ->check(CLI::IsMember({"all", "obstacles"}))
      ->capture_default_str();
  command
      ->add_option("--cell-size", options->cell_size_m,
                   "local and global 2D map cell [m] (the ROI keeps its half extent; default "
                   "0.2)")
      ->check(CLI::Range(0.02, 2.0));
  command
      ->add_option("--voxel", options->config.global.voxel_size_m,
                   "3D map voxel size [m] (0 = every point)")
      ->capture_default_str();
  command->callback([options] { map(*options); });
});

}  // namespace
}  // namespace zenea::cli
