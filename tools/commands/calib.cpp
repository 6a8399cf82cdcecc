// `zenea calib`: convert, show and compare laser calibrations (docs/calibration.md).

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <numbers>

#include "sensor_model/calibration.hpp"
#include "tools/command.hpp"

namespace zenea::cli {
namespace {

void print_warnings(const sensor::Calibration& calibration) {
  for (const std::string& warning : calibration.warnings)
    std::cerr << "warning: " << warning << "\n";
}

void convert(const std::string& input, const std::string& output) {
  const sensor::Calibration calibration = sensor::load_calibration(input);
  print_warnings(calibration);
  sensor::write_calibration(calibration, output);
  // Read the output back: whatever its format cannot hold is reported, never lost silently.
  const auto lost = sensor::compare_calibrations(calibration, sensor::load_calibration(output));
  constexpr std::size_t kShown = 5;
  for (std::size_t i = 0; i < std::min(lost.size(), kShown); ++i)
    std::cerr << "warning: " << output << " does not preserve " << lost[i] << "\n";
  if (lost.size() > kShown)
    std::cerr << "warning: ... and " << lost.size() - kShown << " more fields not preserved\n";
  std::cout << "wrote " << output << ": " << calibration.lasers.size() << " lasers from " << input
            << "\n";
}

void show(const std::string& path) {
  const sensor::Calibration calibration =
      path.empty() ? sensor::default_hdl64e_calibration() : sensor::load_calibration(path);
  constexpr double kDeg = 180.0 / std::numbers::pi;
  std::cout << calibration.source << ": " << calibration.lasers.size()
            << " lasers, distance resolution " << calibration.distance_resolution_m << " m\n";
  std::printf("%5s %4s %9s %9s %8s %8s %8s %4s %8s %8s %7s %6s %4s %4s\n", "laser", "ring",
              "rot_deg", "vert_deg", "dist_m", "dist_x_m", "dist_y_m", "2pt", "voff_m", "hoff_m",
              "focal_m", "slope", "min", "max");
  const std::vector<int> ring = calibration.ring_of_laser();
  for (const sensor::LaserCalibration& l : calibration.lasers)
    std::printf("%5d %4d %9.4f %9.4f %8.4f %8.4f %8.4f %4s %8.4f %8.4f %7.3f %6.3f %4d %4d\n",
                l.laser_id, ring[l.laser_id], l.rot_correction_rad * kDeg,
                l.vert_correction_rad * kDeg, l.dist_correction_m, l.dist_correction_x_m,
                l.dist_correction_y_m, l.two_pt_correction_available ? "yes" : "no",
                l.vert_offset_correction_m, l.horiz_offset_correction_m, l.focal_distance_m,
                l.focal_slope, l.min_intensity, l.max_intensity);
  std::fflush(stdout);
  std::cout << calibration.warnings.size() << " warnings\n";
  for (const std::string& warning : calibration.warnings)
    std::cout << "warning: " << warning << "\n";
}

// Exit status 0 when the two agree, 3 when they differ (like cmp's "differ" status).
void compare(const std::string& first, const std::string& second) {
  const sensor::Calibration a = sensor::load_calibration(first);
  const sensor::Calibration b = sensor::load_calibration(second);
  print_warnings(a);
  print_warnings(b);
  const auto differences = sensor::compare_calibrations(a, b);
  for (const std::string& difference : differences) std::cout << difference << "\n";
  std::cout << differences.size() << " differences between " << first << " and " << second << "\n";
  if (!differences.empty()) throw CLI::RuntimeError(3);
}

const CommandRegistration calib_registration("calib", [](CLI::App& app) {
  CLI::App* calib = app.add_subcommand("calib",
                                       "Convert, show and compare laser calibrations "
                                       "(ROS velodyne YAML and Velodyne db.xml)");
  calib->require_subcommand(1);

  auto input = std::make_shared<std::string>();
  auto output = std::make_shared<std::string>();
  CLI::App* convert_command =
      calib->add_subcommand("convert",
                            "Convert a calibration; the output format follows its extension "
                            "(.yaml/.yml ROS YAML in m and rad, .xml db.xml in cm and degrees)");
  convert_command->add_option("input", *input, "calibration file (.yaml, .yml or .xml)")
      ->required()
      ->check(CLI::ExistingFile);
  convert_command->add_option("output", *output, "file to write (.yaml, .yml or .xml)")->required();
  convert_command->callback([input, output] { convert(*input, *output); });

  auto shown = std::make_shared<std::string>();
  CLI::App* show_command = calib->add_subcommand(
      "show",
      "Print a per-laser table and the warnings of a calibration (without FILE: the "
      "shipped default HDL-64E calibration)");
  show_command->add_option("file", *shown, "calibration file (.yaml, .yml or .xml)")
      ->check(CLI::ExistingFile);
  show_command->callback([shown] { show(*shown); });

  auto first = std::make_shared<std::string>();
  auto second = std::make_shared<std::string>();
  CLI::App* compare_command = calib->add_subcommand(
      "compare",
      "Report field-by-field differences of two calibrations, e.g. a unit's YAML and "
      "db.xml; exit status 3 if they differ");
  compare_command->add_option("first", *first, "calibration file")
      ->required()
      ->check(CLI::ExistingFile);
  compare_command->add_option("second", *second, "calibration file")
      ->required()
      ->check(CLI::ExistingFile);
  compare_command->callback([first, second] { compare(*first, *second); });
});

}  // namespace
}  // namespace zenea::cli
