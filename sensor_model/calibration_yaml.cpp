// ROS velodyne YAML calibrations (velodyne_pointcloud/params/*.yaml): metres and radians.
// Required and defaulted fields follow velodyne_pointcloud/src/lib/calibration.cc.

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/calibration.hpp"
#include "sensor_model/calibration_parse.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::sensor {
namespace {

using detail::exact;
using detail::laser_context;
using detail::ParsedLaser;

int line_of(const YAML::Node& node) { return node.Mark().line + 1; }

// Reads one YAML map; every lookup names the map's file, line and laser in its errors.
class Fields {
 public:
  Fields(const YAML::Node& map, const std::string& source, int laser_id,
         const std::set<std::string>& known, std::set<std::string>& unknown)
      : map_(map), source_(source), laser_id_(laser_id), known_(known), unknown_(unknown) {}

  void name_laser(int laser_id) { laser_id_ = laser_id; }

  // yaml-cpp keeps duplicate keys and returns the first; a calibration must not have any.
  void check_keys() const {
    std::set<std::string> seen;
    for (const auto& pair : map_) {
      if (!pair.first.IsScalar()) fail(pair.first, "", "a key is not a plain name");
      const std::string& key = pair.first.Scalar();
      if (!seen.insert(key).second) fail(pair.first, key, "duplicate field");
      if (!known_.count(key)) unknown_.insert(key);
    }
  }

  bool has(const std::string& key) const { return bool(map_[key]); }

  double number(const std::string& key) const {
    const YAML::Node node = required(key);
    double value = 0.0;
    if (!node.IsScalar() || !detail::parse_finite_number(node.Scalar(), value))
      fail(node, key, "expected a finite number, got " + describe(node));
    return value;
  }

  double number_or(const std::string& key, double fallback) const {
    return has(key) ? number(key) : fallback;
  }

  int integer(const std::string& key, int low, int high) const {
    const double value = number(key);
    if (value != std::floor(value) || value < low || value > high)
      fail(map_[key], key,
           "expected an integer in " + std::to_string(low) + ".." + std::to_string(high) +
               ", got " + describe(map_[key]));
    return int(value);
  }

  // calibration.cc reads intensities as float and floors them.
  int intensity_or(const std::string& key, int fallback) const {
    if (!has(key)) return fallback;
    const double value = std::floor(number(key));
    if (value < 0 || value > 255)
      fail(map_[key], key, "expected 0..255, got " + describe(map_[key]));
    return int(value);
  }

  bool flag_or(const std::string& key, bool fallback) const {
    if (!has(key)) return fallback;
    const YAML::Node node = map_[key];
    try {
      if (node.IsScalar()) return node.as<bool>();
    } catch (const YAML::Exception&) {
    }
    fail(node, key, "expected true or false, got " + describe(node));
  }

  YAML::Node required(const std::string& key) const {
    const YAML::Node node = map_[key];
    if (!node) fail(map_, key, "required field missing");
    return node;
  }

  [[noreturn]] void fail(const YAML::Node& node, const std::string& key,
                         const std::string& what) const {
    throw InputError(laser_context(source_, line_of(node), laser_id_) +
                     (key.empty() ? "" : key + ": ") + what);
  }

 private:
  static std::string describe(const YAML::Node& node) {
    if (node.IsScalar()) return "'" + node.Scalar().substr(0, 40) + "'";
    if (node.IsSequence()) return "a list";
    if (node.IsMap()) return "a map";
    return "nothing";
  }

  const YAML::Node& map_;
  const std::string& source_;
  int laser_id_;
  const std::set<std::string>& known_;
  std::set<std::string>& unknown_;
};

const std::set<std::string> kTopFields = {"num_lasers", "distance_resolution", "lasers"};
const std::set<std::string> kLaserFields = {"laser_id",
                                            "rot_correction",
                                            "vert_correction",
                                            "dist_correction",
                                            "dist_correction_x",
                                            "dist_correction_y",
                                            "two_pt_correction_available",
                                            "vert_offset_correction",
                                            "horiz_offset_correction",
                                            "focal_distance",
                                            "focal_slope",
                                            "min_intensity",
                                            "max_intensity"};

ParsedLaser parse_laser(const YAML::Node& node, std::size_t index, const std::string& source,
                        std::set<std::string>& unknown) {
  if (!node.IsMap())
    throw InputError(source + ": line " + std::to_string(line_of(node)) + ": lasers[" +
                     std::to_string(index) + "]: expected a map of fields");
  ParsedLaser entry;
  entry.line = line_of(node);
  Fields f(node, source, -1, kLaserFields, unknown);
  LaserCalibration& l = entry.laser;
  l.laser_id = f.integer("laser_id", -1000000, 1000000);
  f.name_laser(l.laser_id);
  f.check_keys();
  l.rot_correction_rad = f.number("rot_correction");
  l.vert_correction_rad = f.number("vert_correction");
  l.dist_correction_m = f.number("dist_correction");
  l.dist_correction_x_m = f.number("dist_correction_x");
  l.dist_correction_y_m = f.number("dist_correction_y");
  l.two_pt_correction_available = f.flag_or("two_pt_correction_available", false);
  l.vert_offset_correction_m = f.number("vert_offset_correction");
  l.horiz_offset_correction_m = f.number_or("horiz_offset_correction", 0.0);
  l.focal_distance_m = f.number("focal_distance");
  l.focal_slope = f.number("focal_slope");
  entry.has_min_intensity = f.has("min_intensity");
  entry.has_max_intensity = f.has("max_intensity");
  l.min_intensity = f.intensity_or("min_intensity", 0);
  l.max_intensity = f.intensity_or("max_intensity", 255);
  return entry;
}

}  // namespace

Calibration parse_ros_yaml(std::string_view text, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    throw InputError(source_name + ": line " + std::to_string(e.mark.line + 1) +
                     ": not valid YAML: " + e.msg);
  }
  if (!root.IsMap())
    throw InputError(source_name +
                     ": not a ROS velodyne calibration: expected a YAML map with "
                     "num_lasers, distance_resolution and lasers");
  try {
    std::set<std::string> unknown;
    const Fields top(root, source_name, -1, kTopFields, unknown);
    top.check_keys();
    const int num_lasers = top.integer("num_lasers", 1, 1024);
    const double distance_resolution_m = top.number("distance_resolution");
    const YAML::Node lasers = top.required("lasers");
    if (!lasers.IsSequence()) top.fail(lasers, "lasers", "expected a list of laser entries");
    if (int(lasers.size()) != num_lasers)
      top.fail(lasers, "lasers",
               std::to_string(lasers.size()) + " entries but num_lasers is " +
                   std::to_string(num_lasers));
    std::vector<ParsedLaser> parsed;
    parsed.reserve(lasers.size());
    for (std::size_t i = 0; i < lasers.size(); ++i)
      parsed.push_back(parse_laser(lasers[i], i, source_name, unknown));
    std::vector<std::string> warnings;
    warnings.reserve(unknown.size());
    for (const std::string& key : unknown)
      warnings.push_back(source_name + ": unknown field '" + key + "' ignored");
    return detail::finish_calibration(std::move(parsed), distance_resolution_m, source_name,
                                      std::move(warnings));
  } catch (const YAML::Exception& e) {  // e.g. alias trouble inside yaml-cpp's node access
    throw InputError(source_name + ": line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

void write_ros_yaml(const Calibration& calibration, const std::filesystem::path& path) {
  YAML::Emitter out;
  out << YAML::Comment("ROS velodyne calibration (metres, radians), written by zenea from " +
                       calibration.source)
      << YAML::Newline;
  out << YAML::BeginMap;
  out << YAML::Key << "num_lasers" << YAML::Value << calibration.lasers.size();
  out << YAML::Key << "distance_resolution" << YAML::Value
      << exact(calibration.distance_resolution_m);
  out << YAML::Key << "lasers" << YAML::Value << YAML::BeginSeq;
  for (const LaserCalibration& l : calibration.lasers) {
    out << YAML::BeginMap;
    out << YAML::Key << "laser_id" << YAML::Value << l.laser_id;
    out << YAML::Key << "rot_correction" << YAML::Value << exact(l.rot_correction_rad);
    out << YAML::Key << "vert_correction" << YAML::Value << exact(l.vert_correction_rad);
    out << YAML::Key << "dist_correction" << YAML::Value << exact(l.dist_correction_m);
    out << YAML::Key << "dist_correction_x" << YAML::Value << exact(l.dist_correction_x_m);
    out << YAML::Key << "dist_correction_y" << YAML::Value << exact(l.dist_correction_y_m);
    out << YAML::Key << "two_pt_correction_available" << YAML::Value
        << l.two_pt_correction_available;
    out << YAML::Key << "vert_offset_correction" << YAML::Value
        << exact(l.vert_offset_correction_m);
    out << YAML::Key << "horiz_offset_correction" << YAML::Value
        << exact(l.horiz_offset_correction_m);
    out << YAML::Key << "focal_distance" << YAML::Value << exact(l.focal_distance_m);
    out << YAML::Key << "focal_slope" << YAML::Value << exact(l.focal_slope);
    out << YAML::Key << "min_intensity" << YAML::Value << l.min_intensity;
    out << YAML::Key << "max_intensity" << YAML::Value << l.max_intensity;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  if (!out.good()) throw InputError(path.string() + ": YAML emitter: " + out.GetLastError());
  write_file_atomically(path, [&](std::ostream& stream) { stream << out.c_str() << "\n"; });
}

}  // namespace zenea::sensor
