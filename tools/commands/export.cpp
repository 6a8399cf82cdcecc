// `zenea export capture.pcap --format ply|pcd|kitti|csv -o DIR`: one point cloud file per
// revolution (docs/pcap.md, sensor_model/point_cloud_io.hpp), or `--format bag`: one ROS bag
// (docs/rosbag.md); written as one transaction with its manifest.json (docs/run-directories.md).

#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "sensor_model/calibration.hpp"
#include "sensor_model/packet_codec.hpp"
#include "sensor_model/point_cloud_io.hpp"
#include "sensor_model/revolution.hpp"
#include "sensor_model/run_directory.hpp"
#include "tools/command.hpp"
#include "tools/progress.hpp"
#include "tools/rosbag/run_bag.hpp"

namespace zenea::cli {
namespace {

struct ExportOptions {
  std::string capture;
  std::string calibration;
  std::string format;
  std::string output_dir;
  std::optional<double> cut_azimuth_deg;
  bool keep_partial = false;
  bool strict = false;
  bool force = false;
};

std::string file_name(std::uint64_t index, sensor::CloudFormat format) {
  char name[32];
  std::snprintf(name, sizeof name, "%06llu", static_cast<unsigned long long>(index));
  return name + std::string(sensor::file_extension(format));
}

void export_capture(const ExportOptions& options) {
  const bool to_bag = options.format == "bag";
  const sensor::CloudFormat format =
      to_bag ? sensor::CloudFormat{} : sensor::parse_cloud_format(options.format);
  sensor::CaptureConfig config;
  config.revolution.cut_azimuth_deg = options.cut_azimuth_deg;
  config.revolution.keep_partial_revolutions = options.keep_partial;
  config.pcap.strict = options.strict;
  std::optional<sensor::Calibration> calibration;
  if (!options.calibration.empty()) calibration = sensor::load_calibration(options.calibration);
  sensor::CaptureReader reader(options.capture, calibration, config);

  // One transaction, as simulate's run directory (docs/run-directories.md): staged beside DIR,
  // manifest last, renamed into place; never holding the capture.
  const std::filesystem::path dir(options.output_dir);
  sensor::require_outside(dir, options.capture, "the capture");
  sensor::OutputDirectory out(dir, options.force);
  for (const auto& notice : out.notices()) std::fprintf(stderr, "zenea: %s\n", notice.c_str());
  // --format bag: DIR/<capture name>.bag, the revolutions and, from a simulated run's folder,
  // its ground truth.
  const std::filesystem::path capture(options.capture);
  const std::filesystem::path capture_dir = std::filesystem::absolute(capture).parent_path();
  std::optional<rosbag::BagWriter> bag;
  if (to_bag) bag.emplace(out.staging() / capture.filename().replace_extension(".bag"));
  const rosbag::BagNames names;
  ProgressBar progress("export", "revolutions");
  std::uint64_t files = 0, points = 0;
  reader.set_progress_callback([&](std::uint64_t done, std::uint64_t total) {
    progress.update_fraction(total > 0 ? double(done) / double(total) : 1.0, double(files));
  });
  sensor::Revolution revolution;
  while (reader.next(revolution)) {
    if (bag) {
      bag->write_cloud(names.cloud_topic, names.sensor_frame, revolution);
    } else {
      sensor::write_point_cloud(revolution.points,
                                out.staging() / file_name(revolution.index, format), format);
    }
    ++files;
    points += revolution.points.size();
  }
  progress.finish();
  const bool with_truth = bag && rosbag::has_ground_truth(capture_dir);
  if (with_truth) rosbag::write_ground_truth(capture_dir, *bag, names);
  if (bag) bag->close();
  for (const auto& warning : reader.warnings())
    std::fprintf(stderr, "zenea: warning: %s\n", warning.c_str());
  out.commit({{"command", "zenea export"},
              {"input", std::filesystem::absolute(options.capture).lexically_normal().string()},
              {"format", options.format}});
  const sensor::CaptureStats s = reader.stats();
  std::printf(
      "wrote %llu %s (%llu points)%s to %s; model %s, calibration %s; %llu partial "
      "revolutions %s, %llu dropped packets\n",
      static_cast<unsigned long long>(files),
      (to_bag ? "revolutions as PointCloud2" : options.format + " files").c_str(),
      static_cast<unsigned long long>(points), with_truth ? " and the run's ground truth" : "",
      dir.string().c_str(), std::string(sensor::to_string(reader.model())).c_str(),
      reader.calibration().source.c_str(),
      static_cast<unsigned long long>(s.assembly.partial_revolutions),
      options.keep_partial ? "included" : "skipped",
      static_cast<unsigned long long>(s.assembly.dropped_packets));
}

const CommandRegistration export_registration("export", [](CLI::App& app) {
  auto options = std::make_shared<ExportOptions>();
  CLI::App* command = app.add_subcommand(
      "export",
      "Write one point cloud file per revolution of a Velodyne capture (ROS sensor "
      "frame, metres): ply, pcd, kitti (.bin float32 x y z intensity/255) or csv; or one ROS bag "
      "of sensor_msgs/PointCloud2 (bag, docs/rosbag.md)");
  command->add_option("capture", options->capture, "pcap or pcapng file")
      ->required()
      ->check(CLI::ExistingFile);
  command
      ->add_option("--calib", options->calibration,
                   "calibration (.yaml/.yml/.xml); needed for an HDL-64E whose status bytes "
                   "hold none; HDL-32E/VLP-16 default to the built-in tables")
      ->check(CLI::ExistingFile);
  command->add_option("--format", options->format, "ply, pcd, kitti, csv or bag")
      ->required()
      ->check(CLI::IsMember({"ply", "pcd", "kitti", "csv", "bag"}));
  command
      ->add_option("-o,--output", options->output_dir,
                   "output directory (created; an existing one is replaced only with --force)")
      ->required();
  command->add_option("--cut-azimuth", options->cut_azimuth_deg,
                      "encoder angle [deg] at which revolutions start (default: the wrap)");
  command->add_flag("--keep-partial", options->keep_partial,
                    "also write the first and last (incomplete) revolutions");
  command->add_flag("--strict", options->strict,
                    "refuse a capture cut inside its last record (default: read up to the cut "
                    "and warn)");
  command->add_flag("--force", options->force,
                    "replace an existing output directory (one zenea wrote) as a whole");
  command->callback([options] { export_capture(*options); });
});

}  // namespace
}  // namespace zenea::cli
