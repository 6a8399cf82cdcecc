// `zenea info capture.pcap`: what a Velodyne capture holds (docs/pcap.md).

#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "sensor_model/calibration.hpp"
#include "sensor_model/packet_codec.hpp"
#include "sensor_model/revolution.hpp"
#include "tools/command.hpp"
#include "tools/progress.hpp"

namespace zenea::cli {
namespace {

struct CaptureInfoOptions {
  std::string capture;
  std::string calibration;
  std::optional<double> cut_azimuth_deg;
};

void info(const CaptureInfoOptions& options) {
  sensor::CaptureConfig config;
  config.revolution.cut_azimuth_deg = options.cut_azimuth_deg;
  config.default_hdl64e_calibration_fallback = options.calibration.empty();
  std::optional<sensor::Calibration> calibration;
  if (!options.calibration.empty()) calibration = sensor::load_calibration(options.calibration);
  sensor::CaptureReader reader(options.capture, calibration, config);

  ProgressBar progress("info", "revolutions");
  std::uint64_t revolutions = 0;
  reader.set_progress_callback([&](std::uint64_t done, std::uint64_t total) {
    progress.update_fraction(total > 0 ? double(done) / double(total) : 1.0, double(revolutions));
  });
  sensor::Revolution revolution;
  while (reader.next(revolution)) ++revolutions;
  progress.finish();
  for (const auto& warning : reader.warnings())
    std::fprintf(stderr, "zenea: warning: %s\n", warning.c_str());

  const sensor::CaptureStats s = reader.stats();
  const sensor::AssemblyStats& a = s.assembly;
  std::printf("file: %s\n", options.capture.c_str());
  std::printf("model: %s\n", std::string(sensor::to_string(reader.model())).c_str());
  std::printf("return mode: %s\n", std::string(sensor::to_string(reader.return_mode())).c_str());
  std::printf("records: %llu\n", static_cast<unsigned long long>(s.pcap.records));
  std::printf("data packets: %llu\n", static_cast<unsigned long long>(s.pcap.data_packets));
  std::printf("position packets: %llu\n", static_cast<unsigned long long>(s.pcap.position_packets));
  std::printf("foreign packets: %llu\n", static_cast<unsigned long long>(s.pcap.foreign_packets));
  std::printf("truncated frames: %llu\n", static_cast<unsigned long long>(s.pcap.truncated_frames));
  std::printf("wrong-size packets: %llu\n",
              static_cast<unsigned long long>(s.pcap.wrong_size_packets));
  std::printf("undecodable packets: %llu\n",
              static_cast<unsigned long long>(s.undecodable_packets + s.model_mismatches));
  std::printf("revolutions: %llu (+%llu partial)\n", static_cast<unsigned long long>(a.revolutions),
              static_cast<unsigned long long>(a.partial_revolutions));
  std::printf("points: %llu\n", static_cast<unsigned long long>(a.points));
  std::printf("rpm: %.1f\n", a.rpm());
  std::printf("duration: %.6f s\n", a.duration_s());
  std::printf("dropped packets: %llu (in %llu gaps)\n",
              static_cast<unsigned long long>(a.dropped_packets),
              static_cast<unsigned long long>(a.gaps));
  std::printf("azimuth jumps: %llu\n", static_cast<unsigned long long>(a.azimuth_jumps));
  std::printf("duplicate packets dropped: %llu\n",
              static_cast<unsigned long long>(s.duplicate_packets));
  std::printf("packets put back in order: %llu (%llu too late, dropped)\n",
              static_cast<unsigned long long>(s.reordered_packets),
              static_cast<unsigned long long>(s.late_packets));
  std::printf("clock jumps: %llu\n", static_cast<unsigned long long>(a.clock_jumps));
  std::printf("calibration: %s\n", reader.calibration().source.c_str());
  if (reader.model() == sensor::SensorModel::kHdl64e) {
    const auto& unit = reader.status().unit_info();
    if (unit) {
      std::printf(
          "status-byte calibration: %zu lasers (%zu sequences decoded), motor %d RPM, "
          "return mode %s\n",
          unit->calibration.lasers.size(), reader.status().sequences_decoded(), unit->motor_rpm,
          std::string(sensor::to_string(unit->return_mode)).c_str());
    } else {
      std::printf("status-byte calibration: none (no complete 4160-packet sequence)\n");
    }
  }
  std::fflush(stdout);
}

const CommandRegistration info_registration("info", [](CLI::App& app) {
  auto options = std::make_shared<CaptureInfoOptions>();
  CLI::App* command = app.add_subcommand(
      "info",
      "Summarise a Velodyne pcap/pcapng capture: model, packets, revolutions, RPM, return mode, "
      "duration, dropped and foreign packets, the calibration in the status bytes");
  command->add_option("capture", options->capture, "pcap or pcapng file")
      ->required()
      ->check(CLI::ExistingFile);
  command
      ->add_option("--calib", options->calibration,
                   "calibration (.yaml/.yml/.xml); default: built-in for HDL-32E/VLP-16, the "
                   "status bytes' (or the shipped default) for an HDL-64E")
      ->check(CLI::ExistingFile);
  command->add_option("--cut-azimuth", options->cut_azimuth_deg,
                      "encoder angle [deg] at which revolutions start (default: the wrap)");
  command->callback([options] { info(*options); });
});

}  // namespace
}  // namespace zenea::cli
