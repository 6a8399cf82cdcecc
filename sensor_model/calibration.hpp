#pragma once
// HDL-64E laser calibration in SI units (metres, radians). Both file formats are converted at
// load: ROS velodyne YAML (m, rad) and Velodyne db.xml (cm, degrees).

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace zenea::sensor {

/// One laser's corrections, field for field those of the ROS velodyne driver's YAML.
struct LaserCalibration {
  int laser_id = 0;
  double rot_correction_rad = 0.0;   // azimuth offset, subtracted from the encoder angle
  double vert_correction_rad = 0.0;  // elevation of the beam, positive up
  double dist_correction_m = 0.0;
  double dist_correction_x_m = 0.0;
  double dist_correction_y_m = 0.0;
  bool two_pt_correction_available = false;
  double vert_offset_correction_m = 0.0;
  double horiz_offset_correction_m = 0.0;
  double focal_distance_m = 0.0;
  double focal_slope = 0.0;
  int min_intensity = 0;
  int max_intensity = 255;
};

/// A whole unit: lasers indexed by laser_id (0..31 upper block 0xEEFF, 32..63 lower 0xDDFF).
struct Calibration {
  std::vector<LaserCalibration> lasers;
  double distance_resolution_m = 0.002;
  std::string source;                 // file it came from, or "built-in"
  std::vector<std::string> warnings;  // defects found at load that did not make it unusable

  /// ring_of_laser()[laser] is the laser's rank by elevation: 0 = lowest beam.
  std::vector<int> ring_of_laser() const;
};

/// Loads a ROS YAML (.yaml/.yml) or db.xml (.xml) calibration (other extensions: by content);
/// throws InputError naming the file, the laser and the field on anything malformed. Accepts
/// 64 lasers (HDL-64E), 32 (HDL-32E) and 16 (VLP-16); rules in docs/calibration.md.
Calibration load_calibration(const std::filesystem::path& path);
Calibration parse_ros_yaml(std::string_view text, const std::string& source_name);
Calibration parse_db_xml(std::string_view text, const std::string& source_name);

/// Throws InputError naming the calibration's source unless it has exactly `expected` lasers:
/// the parsers accept 16, 32 and 64, a codec for one model (e.g. "HDL-64E", 64) calls this.
void require_laser_count(const Calibration& calibration, std::size_t expected,
                         const std::string& model);

/// Writers; each writes to a temporary file and renames it into place.
void write_ros_yaml(const Calibration& calibration, const std::filesystem::path& path);
void write_db_xml(const Calibration& calibration, const std::filesystem::path& path);
/// Writes by the extension of `path`: .yaml/.yml ROS YAML, .xml db.xml; ConfigError otherwise.
void write_calibration(const Calibration& calibration, const std::filesystem::path& path);

/// Field-by-field differences of two calibrations (e.g. one unit's YAML and db.xml), one line
/// each, e.g. "laser 3 min_intensity: 0 vs 30"; empty if they agree. Real-valued fields agree
/// within a relative 1e-9 (the rounding of the cm/degree conversion); integers and flags exactly.
std::vector<std::string> compare_calibrations(const Calibration& a, const Calibration& b);

/// The HDL-64E calibration shipped inside the project (see sensor_model/data/README.md).
const Calibration& default_hdl64e_calibration();

}  // namespace zenea::sensor
