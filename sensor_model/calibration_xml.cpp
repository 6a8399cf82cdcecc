// Velodyne db.xml calibrations (boost_serialization archive): centimetres and degrees.
// Conversions and the two-point rule follow ROS velodyne_pointcloud/scripts/gen_calibration.py
// (hdl64e-format.md 2.4): radians = degrees * pi/180, metres = centimetres * 0.01.

#include <pugixml.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/calibration.hpp"
#include "sensor_model/calibration_parse.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::sensor {
namespace {

using detail::exact;
using detail::laser_context;
using detail::ParsedLaser;

constexpr double kCmToM = 0.01;
constexpr double kDegToRad = std::numbers::pi / 180.0;

// Maps pugixml's byte offsets to line numbers for the messages.
class Lines {
 public:
  explicit Lines(std::string_view text) {
    for (std::size_t i = 0; i < text.size(); ++i)
      if (text[i] == '\n') newlines_.push_back(std::ptrdiff_t(i));
  }
  int at(std::ptrdiff_t offset) const {
    if (offset < 0) return 0;
    return 1 +
           int(std::lower_bound(newlines_.begin(), newlines_.end(), offset) - newlines_.begin());
  }
  int of(const pugi::xml_node& node) const { return at(node.offset_debug()); }

 private:
  std::vector<std::ptrdiff_t> newlines_;
};

class Reader {
 public:
  Reader(const std::string& source, const Lines& lines) : source_(source), lines_(lines) {}

  [[noreturn]] void fail(const pugi::xml_node& node, int laser_id, const std::string& field,
                         const std::string& what) const {
    throw InputError(laser_context(source_, lines_.of(node), laser_id) + field + ": " + what);
  }

  double number(const pugi::xml_node& node, int laser_id, const std::string& field) const {
    double value = 0.0;
    if (!node.first_child().empty() && node.first_child().type() != pugi::node_pcdata)
      fail(node, laser_id, field, "expected a number, got an element");
    const std::string_view text = node.child_value();
    if (!detail::parse_finite_number(text, value))
      fail(node, laser_id, field,
           "expected a finite number, got '" + std::string(text.substr(0, 40)) + "'");
    return value;
  }

  int integer(const pugi::xml_node& node, int laser_id, const std::string& field, int low,
              int high) const {
    const double value = number(node, laser_id, field);
    if (value != std::floor(value) || value < low || value > high)
      fail(node, laser_id, field,
           "expected an integer in " + std::to_string(low) + ".." + std::to_string(high) +
               ", got '" + std::string(node.child_value()).substr(0, 40) + "'");
    return int(value);
  }

  // The <item> children of a boost_serialization list, checked against its <count>.
  std::vector<pugi::xml_node> items(const pugi::xml_node& list, const std::string& field) const {
    std::vector<pugi::xml_node> found;
    for (const pugi::xml_node& item : list.children("item")) found.push_back(item);
    if (const pugi::xml_node count = list.child("count")) {
      const int declared = integer(count, -1, field + "/count", 0, 1 << 20);
      if (declared != int(found.size()))
        fail(list, -1, field,
             "<count> says " + std::to_string(declared) + " but there are " +
                 std::to_string(found.size()) + " <item>s");
    }
    return found;
  }

  // A per-laser list (minIntensity_, enabled_, ...): one integer per laser, in id order.
  std::vector<int> laser_list(const pugi::xml_node& db, const char* field, std::size_t lasers,
                              int low, int high) const {
    std::vector<int> values;
    const pugi::xml_node list = db.child(field);
    if (!list) return values;
    const auto entries = items(list, field);
    if (entries.size() != lasers)
      fail(list, -1, field,
           std::to_string(entries.size()) + " items for " + std::to_string(lasers) + " lasers");
    for (std::size_t i = 0; i < entries.size(); ++i)
      values.push_back(integer(entries[i], int(i), field, low, high));
    return values;
  }

  ParsedLaser laser(const pugi::xml_node& item, std::size_t index) const {
    const pugi::xml_node px = item.child("px");
    if (!px) fail(item, -1, "points_/item[" + std::to_string(index) + "]", "no <px> element");
    ParsedLaser entry;
    entry.line = lines_.of(px);
    const auto field = [&](const char* name, int laser_id, bool required) -> pugi::xml_node {
      pugi::xml_node found;
      for (const pugi::xml_node& child : px.children(name)) {
        if (found) fail(child, laser_id, name, "duplicate field");
        found = child;
      }
      if (!found && required) fail(px, laser_id, name, "required field missing");
      return found;
    };
    LaserCalibration& l = entry.laser;
    l.laser_id = integer(field("id_", -1, true), -1, "id_", -1000000, 1000000);
    const int id = l.laser_id;
    const auto degrees = [&](const char* name) {
      return number(field(name, id, true), id, name) * kDegToRad;
    };
    const auto centimetres = [&](const char* name, bool required) {
      const pugi::xml_node node = field(name, id, required);
      return node ? number(node, id, name) * kCmToM : 0.0;
    };
    l.rot_correction_rad = degrees("rotCorrection_");
    l.vert_correction_rad = degrees("vertCorrection_");
    l.dist_correction_m = centimetres("distCorrection_", true);
    l.dist_correction_x_m = centimetres("distCorrectionX_", true);
    l.dist_correction_y_m = centimetres("distCorrectionY_", true);
    l.vert_offset_correction_m = centimetres("vertOffsetCorrection_", true);
    l.horiz_offset_correction_m = centimetres("horizOffsetCorrection_", false);
    l.focal_distance_m = centimetres("focalDistance_", true);
    l.focal_slope = number(field("focalSlope_", id, true), id, "focalSlope_");
    // gen_calibration.py: two-point correction only when both corrections are given.
    l.two_pt_correction_available = l.dist_correction_x_m != 0.0 && l.dist_correction_y_m != 0.0;
    return entry;
  }

 private:
  const std::string& source_;
  const Lines& lines_;
};

void add_text(pugi::xml_node parent, const char* name, const std::string& value) {
  parent.append_child(name).append_child(pugi::node_pcdata).set_value(value.c_str());
}

void add_list(pugi::xml_node db, const char* name, const std::vector<int>& values,
              bool item_version) {
  pugi::xml_node list = db.append_child(name);
  add_text(list, "count", std::to_string(values.size()));
  if (item_version) add_text(list, "item_version", "0");
  for (const int value : values) add_text(list, "item", std::to_string(value));
}

}  // namespace

Calibration parse_db_xml(std::string_view text, const std::string& source_name) {
  const Lines lines(text);
  pugi::xml_document document;
  const pugi::xml_parse_result parsed =
      document.load_buffer(text.data(), text.size(), pugi::parse_default, pugi::encoding_utf8);
  if (!parsed)
    throw InputError(source_name + ": line " + std::to_string(lines.at(parsed.offset)) +
                     ": not valid XML: " + parsed.description());
  const pugi::xml_node db = document.child("boost_serialization").child("DB");
  if (!db)
    throw InputError(source_name + ": not a Velodyne db.xml: no <boost_serialization><DB> element");
  const Reader reader(source_name, lines);

  double distance_resolution_m = 0.002;  // gen_calibration.py's default without distLSB_
  if (const pugi::xml_node lsb = db.child("distLSB_"))
    distance_resolution_m = reader.number(lsb, -1, "distLSB_") * kCmToM;

  const pugi::xml_node points = db.child("points_");
  if (!points) throw InputError(source_name + ": DB/points_: required element missing");
  std::vector<ParsedLaser> lasers;
  const auto items = reader.items(points, "points_");
  for (std::size_t i = 0; i < items.size(); ++i) lasers.push_back(reader.laser(items[i], i));

  // The per-laser lists are in laser-id order (gen_calibration.py indexes them so).
  const auto min_intensity = reader.laser_list(db, "minIntensity_", lasers.size(), 0, 255);
  const auto max_intensity = reader.laser_list(db, "maxIntensity_", lasers.size(), 0, 255);
  const auto enabled = reader.laser_list(db, "enabled_", lasers.size(), 0, 1);
  std::vector<std::string> warnings;
  std::string disabled;
  for (std::size_t i = 0; i < enabled.size(); ++i)
    if (enabled[i] == 0) disabled += (disabled.empty() ? "" : ",") + std::to_string(i);
  if (!disabled.empty())
    warnings.push_back(source_name + ": enabled_ marks lasers " + disabled +
                       " disabled; they are kept (gen_calibration.py would drop them)");
  for (ParsedLaser& entry : lasers) {
    const auto id = std::size_t(entry.laser.laser_id);
    if (id >= lasers.size()) continue;  // finish_calibration reports the bad id
    entry.has_min_intensity = !min_intensity.empty();
    entry.has_max_intensity = !max_intensity.empty();
    if (!min_intensity.empty()) entry.laser.min_intensity = min_intensity[id];
    if (!max_intensity.empty()) entry.laser.max_intensity = max_intensity[id];
  }
  return detail::finish_calibration(std::move(lasers), distance_resolution_m, source_name,
                                    std::move(warnings));
}

void write_db_xml(const Calibration& calibration, const std::filesystem::path& path) {
  pugi::xml_document document;
  pugi::xml_node declaration = document.append_child(pugi::node_declaration);
  declaration.append_attribute("version") = "1.0";
  declaration.append_attribute("encoding") = "UTF-8";
  declaration.append_attribute("standalone") = "yes";
  document.append_child(pugi::node_doctype).set_value("boost_serialization");
  document.append_child(pugi::node_comment)
      .set_value((" Velodyne db.xml (centimetres, degrees), written by zenea from " +
                  calibration.source + " ")
                     .c_str());
  pugi::xml_node archive = document.append_child("boost_serialization");
  archive.append_attribute("signature") = "serialization::archive";
  archive.append_attribute("version") = "4";
  pugi::xml_node db = archive.append_child("DB");
  db.append_attribute("class_id") = "0";
  db.append_attribute("tracking_level") = "1";
  db.append_attribute("version") = "0";
  db.append_attribute("object_id") = "_0";
  add_text(db, "distLSB_", exact(calibration.distance_resolution_m / kCmToM));

  std::vector<int> enabled, min_intensity, max_intensity;
  for (const LaserCalibration& l : calibration.lasers) {
    enabled.push_back(1);
    min_intensity.push_back(l.min_intensity);
    max_intensity.push_back(l.max_intensity);
  }
  add_list(db, "enabled_", enabled, false);
  add_list(db, "minIntensity_", min_intensity, true);
  add_list(db, "maxIntensity_", max_intensity, true);

  pugi::xml_node points = db.append_child("points_");
  points.append_attribute("class_id") = "7";
  points.append_attribute("tracking_level") = "0";
  points.append_attribute("version") = "0";
  add_text(points, "count", std::to_string(calibration.lasers.size()));
  add_text(points, "item_version", "1");
  for (std::size_t i = 0; i < calibration.lasers.size(); ++i) {
    const LaserCalibration& l = calibration.lasers[i];
    pugi::xml_node item = points.append_child("item");
    pugi::xml_node px = item.append_child("px");
    if (i == 0) {  // boost_serialization names the class once, then refers to it
      item.append_attribute("class_id") = "8";
      item.append_attribute("tracking_level") = "0";
      item.append_attribute("version") = "1";
      px.append_attribute("class_id") = "9";
      px.append_attribute("tracking_level") = "1";
      px.append_attribute("version") = "1";
    } else {
      px.append_attribute("class_id_reference") = "9";
    }
    const std::string object_id = std::string("_").append(std::to_string(i + 1));  // GCC bug 105329
    px.append_attribute("object_id") = object_id.c_str();
    add_text(px, "id_", std::to_string(l.laser_id));
    add_text(px, "rotCorrection_", exact(l.rot_correction_rad / kDegToRad));
    add_text(px, "vertCorrection_", exact(l.vert_correction_rad / kDegToRad));
    add_text(px, "distCorrection_", exact(l.dist_correction_m / kCmToM));
    add_text(px, "distCorrectionX_", exact(l.dist_correction_x_m / kCmToM));
    add_text(px, "distCorrectionY_", exact(l.dist_correction_y_m / kCmToM));
    add_text(px, "vertOffsetCorrection_", exact(l.vert_offset_correction_m / kCmToM));
    add_text(px, "horizOffsetCorrection_", exact(l.horiz_offset_correction_m / kCmToM));
    add_text(px, "focalDistance_", exact(l.focal_distance_m / kCmToM));
    add_text(px, "focalSlope_", exact(l.focal_slope));
  }
  write_file_atomically(path, [&](std::ostream& stream) {
    document.save(stream, "\t", pugi::format_default, pugi::encoding_utf8);
  });
}

}  // namespace zenea::sensor
