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

/// Loads a ROS YAML (.yaml/.yml) or db.xml (.xml) calibration; throws InputError naming the
/// file, the laser and the field on anything malformed.
Calibration load_calibration(const std::filesystem::path& path);
Calibration parse_ros_yaml(std::string_view text, const std::string& source_name);
Calibration parse_db_xml(std::string_view text, const std::string& source_name);

/// Writers; each writes to a temporary file and renames it into place.
void write_ros_yaml(const Calibration& calibration, const std::filesystem::path& path);
void write_db_xml(const Calibration& calibration, const std::filesystem::path& path);

/// The HDL-64E calibration shipped inside the project (see sensor_model/data/README.md).
const Calibration& default_hdl64e_calibration();

}  // namespace zenea::sensor
