#pragma once
// Shared by the two calibration parsers (calibration_yaml.cpp, calibration_xml.cpp): what a
// parser found per laser, and the checks and defect detection common to both formats.

#include <string>
#include <vector>

#include "sensor_model/calibration.hpp"

namespace zenea::sensor::detail {

/// One laser entry as read from a file, with where it was and which optional fields it had.
struct ParsedLaser {
  LaserCalibration laser;
  int line = 0;                    // 1-based line of the entry in its file
  bool has_min_intensity = false;  // field present in the file (not defaulted)
  bool has_max_intensity = false;
};

/// Checks the laser set (count, ids), sorts it by laser_id, detects the documented defects
/// (docs/calibration.md) and appends their warnings. Throws InputError naming `source`.
Calibration finish_calibration(std::vector<ParsedLaser> parsed, double distance_resolution_m,
                               const std::string& source, std::vector<std::string> warnings);

/// "file: line 12: laser 5: " - the prefix of every message about one laser entry.
std::string laser_context(const std::string& source, int line, int laser_id);

/// Parses a whole decimal number (leading/trailing blanks allowed); false on anything else,
/// including nan and inf.
bool parse_finite_number(std::string_view text, double& value);

/// The shortest text that reads back as the same double (what both writers store).
std::string exact(double value);

}  // namespace zenea::sensor::detail
