#include "sensor_model/calibration.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <numeric>
#include <sstream>

#include "sensor_model/calibration_parse.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::sensor {

namespace detail {
extern const std::string_view kDefaultCalibrationXml;  // generated at build time, see CMake
extern const std::string_view kDefaultCalibrationName;
}  // namespace detail

std::vector<int> Calibration::ring_of_laser() const {
  // ROS calibration.cc: rings by vert_correction ascending, ring 0 = lowest beam. Ties (which
  // ROS leaves at ring 0) go by laser_id so that every laser gets a distinct ring.
  std::vector<int> order(lasers.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [this](int a, int b) {
    return lasers[a].vert_correction_rad < lasers[b].vert_correction_rad;
  });
  std::vector<int> ring(lasers.size());
  for (std::size_t rank = 0; rank < order.size(); ++rank) ring[order[rank]] = int(rank);
  return ring;
}

namespace detail {

std::string laser_context(const std::string& source, int line, int laser_id) {
  std::string context = source + ": ";
  if (line > 0) context += "line " + std::to_string(line) + ": ";
  if (laser_id >= 0) context += "laser " + std::to_string(laser_id) + ": ";
  return context;
}

bool parse_finite_number(std::string_view text, double& value) {
  const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  while (!text.empty() && blank(text.front())) text.remove_prefix(1);
  while (!text.empty() && blank(text.back())) text.remove_suffix(1);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return false;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  return error == std::errc() && end == text.data() + text.size() && std::isfinite(value);
}

std::string exact(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

namespace {

// "0..5,9,12..63": ids in ascending order, runs written as ranges.
std::string join_ids(const std::vector<int>& ids) {
  std::string text;
  for (std::size_t i = 0; i < ids.size();) {
    std::size_t end = i;
    while (end + 1 < ids.size() && ids[end + 1] == ids[end] + 1) ++end;
    // Appended piece by piece: GCC 12 warns on `"literal" + std::string` (its bug 105329).
    if (!text.empty()) text += ',';
    text += std::to_string(ids[i]);
    if (end > i) text.append("..").append(std::to_string(ids[end]));
    i = end + 1;
  }
  return text;
}

// Physical plausibility: catches degrees in a radian file and centimetres in a metre file.
void check_ranges(const ParsedLaser& entry, const std::string& source) {
  const LaserCalibration& l = entry.laser;
  const auto fail = [&](const std::string& field, double value, const std::string& allowed) {
    std::ostringstream message;
    message.precision(10);
    message << laser_context(source, entry.line, l.laser_id) << field << ": " << value
            << " is outside " << allowed;
    throw InputError(message.str());
  };
  constexpr double kPi = std::numbers::pi;
  if (std::abs(l.vert_correction_rad) >= kPi / 2)
    fail("vert_correction", l.vert_correction_rad, "(-pi/2, pi/2) rad (degrees given as radians?)");
  if (std::abs(l.rot_correction_rad) > kPi)
    fail("rot_correction", l.rot_correction_rad, "[-pi, pi] rad (degrees given as radians?)");
  const std::pair<const char*, double> distances[] = {{"dist_correction", l.dist_correction_m},
                                                      {"dist_correction_x", l.dist_correction_x_m},
                                                      {"dist_correction_y", l.dist_correction_y_m}};
  for (const auto& [field, value] : distances)
    if (std::abs(value) > 10.0) fail(field, value, "[-10, 10] m (centimetres given as metres?)");
  const std::pair<const char*, double> offsets[] = {
      {"vert_offset_correction", l.vert_offset_correction_m},
      {"horiz_offset_correction", l.horiz_offset_correction_m}};
  for (const auto& [field, value] : offsets)
    if (std::abs(value) > 1.0) fail(field, value, "[-1, 1] m (centimetres given as metres?)");
}

// ROS gen_calibration.py (before the per-laser entries exist) appends each non-zero
// minIntensity_ to the next free laser, so a converted file carries min_intensity on lasers
// 0..k-1 only, all non-zero, and the values belong to other lasers (docs/calibration.md).
bool has_shifted_intensity_signature(const std::vector<ParsedLaser>& lasers) {
  std::size_t prefix = 0;
  while (prefix < lasers.size() && lasers[prefix].has_min_intensity &&
         lasers[prefix].laser.min_intensity != 0)
    ++prefix;
  if (prefix < 2 || prefix == lasers.size()) return false;
  return std::none_of(lasers.begin() + std::ptrdiff_t(prefix), lasers.end(),
                      [](const ParsedLaser& entry) { return entry.has_min_intensity; });
}

}  // namespace

Calibration finish_calibration(std::vector<ParsedLaser> parsed, double distance_resolution_m,
                               const std::string& source, std::vector<std::string> warnings) {
  if (parsed.empty()) throw InputError(source + ": no laser entries");
  const int count = int(parsed.size());
  if (count != 64 && count != 32 && count != 16)
    throw InputError(source + ": " + std::to_string(count) +
                     " laser entries; expected 64 (HDL-64E), 32 (HDL-32E) or 16 (VLP-16)");
  if (!(distance_resolution_m > 0.0 && distance_resolution_m <= 0.1))
    throw InputError(source + ": distance_resolution: " + std::to_string(distance_resolution_m) +
                     " m is outside (0, 0.1] m");

  std::vector<int> line_of_id(count, 0);
  for (const ParsedLaser& entry : parsed) {
    const int id = entry.laser.laser_id;
    if (id < 0 || id >= count)
      throw InputError(laser_context(source, entry.line, id) + "laser_id: " + std::to_string(id) +
                       " is outside 0.." + std::to_string(count - 1) + " for " +
                       std::to_string(count) + " lasers");
    if (line_of_id[id] != 0)
      throw InputError(laser_context(source, entry.line, id) + "laser_id: duplicate id " +
                       std::to_string(id) + " (first at line " + std::to_string(line_of_id[id]) +
                       ")");
    line_of_id[id] = std::max(entry.line, 1);
    check_ranges(entry, source);
  }
  std::sort(parsed.begin(), parsed.end(), [](const ParsedLaser& a, const ParsedLaser& b) {
    return a.laser.laser_id < b.laser.laser_id;
  });

  Calibration calibration;
  calibration.source = source;
  calibration.distance_resolution_m = distance_resolution_m;
  for (const ParsedLaser& entry : parsed) calibration.lasers.push_back(entry.laser);

  if (has_shifted_intensity_signature(parsed)) {
    std::size_t prefix = 0;
    while (prefix < parsed.size() && parsed[prefix].has_min_intensity) ++prefix;
    warnings.push_back(
        source + ": min_intensity is given, non-zero, for lasers 0.." + std::to_string(prefix - 1) +
        " only: the signature of ROS gen_calibration.py's intensity shift (values moved to "
        "consecutive lasers); min_intensity/max_intensity of all lasers reset to 0/255");
    for (LaserCalibration& laser : calibration.lasers) {
      laser.min_intensity = 0;
      laser.max_intensity = 255;
    }
  }
  std::vector<int> inverted, zero_two_point;
  for (LaserCalibration& laser : calibration.lasers) {
    if (laser.min_intensity >= laser.max_intensity) {
      inverted.push_back(laser.laser_id);
      laser.min_intensity = 0;
      laser.max_intensity = 255;
    }
    if (laser.two_pt_correction_available && laser.dist_correction_x_m == 0.0 &&
        laser.dist_correction_y_m == 0.0)
      zero_two_point.push_back(laser.laser_id);
  }
  if (!inverted.empty())
    warnings.push_back(source + ": min_intensity >= max_intensity for lasers " +
                       join_ids(inverted) + "; their limits reset to 0/255");
  if (!zero_two_point.empty())
    warnings.push_back(source +
                       ": two_pt_correction_available is true but dist_correction_x and "
                       "dist_correction_y are both 0 for lasers " +
                       join_ids(zero_two_point) +
                       "; kept as written (the ROS driver applies the correction)");
  calibration.warnings = std::move(warnings);
  return calibration;
}

}  // namespace detail

Calibration load_calibration(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open calibration file");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    throw InputError(path.string() + ": empty calibration file");
  const std::string extension = path.extension().string();
  const bool xml = extension == ".xml" || (extension != ".yaml" && extension != ".yml" &&
                                           text[text.find_first_not_of(" \t\r\n")] == '<');
  return xml ? parse_db_xml(text, path.string()) : parse_ros_yaml(text, path.string());
}

void require_laser_count(const Calibration& calibration, std::size_t expected,
                         const std::string& model) {
  if (calibration.lasers.size() != expected)
    throw InputError(calibration.source + ": " + std::to_string(calibration.lasers.size()) +
                     " lasers; " + model + " needs " + std::to_string(expected));
}

void write_calibration(const Calibration& calibration, const std::filesystem::path& path) {
  const std::string extension = path.extension().string();
  if (extension == ".yaml" || extension == ".yml") return write_ros_yaml(calibration, path);
  if (extension == ".xml") return write_db_xml(calibration, path);
  throw ConfigError(path.string() + ": output format: unknown extension '" + extension +
                    "' (allowed: .yaml, .yml for ROS YAML; .xml for db.xml)");
}

std::vector<std::string> compare_calibrations(const Calibration& a, const Calibration& b) {
  std::vector<std::string> differences;
  const auto same = [](double x, double y) {
    return std::abs(x - y) <= 1e-9 * std::max(std::abs(x), std::abs(y)) + 1e-15;
  };
  const auto report = [&](const std::string& what, auto x, auto y) {
    std::ostringstream line;
    line.precision(17);
    line << std::boolalpha << what << ": " << x << " vs " << y;
    differences.push_back(line.str());
  };
  if (!same(a.distance_resolution_m, b.distance_resolution_m))
    report("distance_resolution", a.distance_resolution_m, b.distance_resolution_m);
  if (a.lasers.size() != b.lasers.size()) {
    report("laser count", a.lasers.size(), b.lasers.size());
    return differences;
  }
  for (std::size_t i = 0; i < a.lasers.size(); ++i) {
    const LaserCalibration& x = a.lasers[i];
    const LaserCalibration& y = b.lasers[i];
    const std::string laser = "laser " + std::to_string(x.laser_id) + " ";
    const std::pair<const char*, double LaserCalibration::*> reals[] = {
        {"rot_correction", &LaserCalibration::rot_correction_rad},
        {"vert_correction", &LaserCalibration::vert_correction_rad},
        {"dist_correction", &LaserCalibration::dist_correction_m},
        {"dist_correction_x", &LaserCalibration::dist_correction_x_m},
        {"dist_correction_y", &LaserCalibration::dist_correction_y_m},
        {"vert_offset_correction", &LaserCalibration::vert_offset_correction_m},
        {"horiz_offset_correction", &LaserCalibration::horiz_offset_correction_m},
        {"focal_distance", &LaserCalibration::focal_distance_m},
        {"focal_slope", &LaserCalibration::focal_slope}};
    for (const auto& [field, member] : reals)
      if (!same(x.*member, y.*member)) report(laser + field, x.*member, y.*member);
    if (x.laser_id != y.laser_id) report(laser + "laser_id", x.laser_id, y.laser_id);
    if (x.two_pt_correction_available != y.two_pt_correction_available)
      report(laser + "two_pt_correction_available", x.two_pt_correction_available,
             y.two_pt_correction_available);
    if (x.min_intensity != y.min_intensity)
      report(laser + "min_intensity", x.min_intensity, y.min_intensity);
    if (x.max_intensity != y.max_intensity)
      report(laser + "max_intensity", x.max_intensity, y.max_intensity);
  }
  return differences;
}

const Calibration& default_hdl64e_calibration() {
  static const Calibration calibration = parse_db_xml(
      detail::kDefaultCalibrationXml, "built-in " + std::string(detail::kDefaultCalibrationName));
  return calibration;
}

}  // namespace zenea::sensor
