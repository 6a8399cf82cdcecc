#include "mapping/occupancy_raster.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::mapping {

Eigen::Vector2d OccupancyRaster::cell_center_m(int row, int col) const {
  return origin_m + resolution_m * Eigen::Vector2d(col + 0.5, cells.rows - 1 - row + 0.5);
}

bool OccupancyRaster::cell_of(const Eigen::Vector2d& position_m, int& row, int& col) const {
  const Eigen::Vector2d local = (position_m - origin_m) / resolution_m;
  col = static_cast<int>(std::floor(local.x()));
  row = cells.rows - 1 - static_cast<int>(std::floor(local.y()));
  return col >= 0 && col < cells.cols && row >= 0 && row < cells.rows;
}

namespace {

// A PGM's (P5 binary, P2 text) width and height against its file size, before OpenCV allocates
// the image for them: a few corrupt header bytes must not claim gigabytes.
void check_pgm_fits(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string magic;
  if (!(in >> magic) || (magic != "P5" && magic != "P2")) return;  // not a PGM: imread decides
  const auto number = [&]() -> unsigned long long {
    in >> std::ws;
    while (in.peek() == '#') {  // comments run to the end of their line
      std::string comment;
      std::getline(in, comment);
      in >> std::ws;
    }
    unsigned long long value = 0;
    if (!(in >> value)) throw InputError(path.string() + ": a PGM header without its numbers");
    return value;
  };
  const unsigned long long width = number(), height = number(), max_value = number();
  const std::uint64_t size = std::filesystem::file_size(path);
  const std::uint64_t header = static_cast<std::uint64_t>(in.tellg()) + 1;
  // A P2 pixel takes at least a digit and a separator; a P5 one 1 byte, or 2 above 255.
  const std::uint64_t bytes_per_pixel = magic == "P2" ? 2 : max_value > 255 ? 2 : 1;
  const std::uint64_t pixel_room = size > header ? (size - header) / bytes_per_pixel : 0;
  if (width == 0 || height == 0 || width > pixel_room || height > pixel_room / width)
    throw InputError(path.string() + ": its header says " + std::to_string(width) + " x " +
                     std::to_string(height) + " pixels, more than its " + std::to_string(size) +
                     " bytes hold");
}

template <typename T>
T required(const YAML::Node& root, const std::string& key, const std::filesystem::path& path) {
  const YAML::Node node = root[key];
  if (!node) throw InputError(path.string() + ": missing key '" + key + "'");
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(path.string() + ": key '" + key + "' has a value of the wrong type");
  }
}

}  // namespace

OccupancyRaster read_map_server(const std::filesystem::path& yaml_path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(yaml_path.string());
  } catch (const YAML::Exception& e) {
    throw InputError(yaml_path.string() + ": not a readable map YAML (" + e.what() + ")");
  }
  const auto image_path = yaml_path.parent_path() / required<std::string>(root, "image", yaml_path);
  OccupancyRaster raster;
  raster.resolution_m = required<double>(root, "resolution", yaml_path);
  const auto origin = required<std::vector<double>>(root, "origin", yaml_path);
  if (origin.size() != 3) throw InputError(yaml_path.string() + ": 'origin' must be [x, y, yaw]");
  if (!(raster.resolution_m > 0.0))
    throw InputError(yaml_path.string() + ": 'resolution' must be > 0");
  raster.origin_m = {origin[0], origin[1]};
  const bool negate = required<int>(root, "negate", yaml_path) != 0;
  const double occupied_thresh = required<double>(root, "occupied_thresh", yaml_path);
  const double free_thresh = required<double>(root, "free_thresh", yaml_path);

  if (std::filesystem::is_regular_file(image_path)) check_pgm_fits(image_path);
  const cv::Mat image = cv::imread(image_path.string(), cv::IMREAD_GRAYSCALE);
  if (image.empty()) throw InputError(image_path.string() + ": cannot read the map image");
  raster.cells = cv::Mat(image.size(), CV_8U);
  for (int r = 0; r < image.rows; ++r) {
    for (int c = 0; c < image.cols; ++c) {
      const double value = image.at<std::uint8_t>(r, c);
      const double p = negate ? value / 255.0 : (255.0 - value) / 255.0;
      raster.cells.at<std::uint8_t>(r, c) = p > occupied_thresh ? kOccupied
                                            : p < free_thresh   ? kFree
                                                                : kUnknown;
    }
  }
  return raster;
}

void write_map_server(const OccupancyRaster& raster, const std::filesystem::path& yaml_path) {
  cv::Mat image(raster.cells.size(), CV_8U);
  for (int r = 0; r < image.rows; ++r) {
    for (int c = 0; c < image.cols; ++c) {
      const auto cell = raster.cells.at<std::uint8_t>(r, c);
      image.at<std::uint8_t>(r, c) = cell == kOccupied ? 0 : cell == kFree ? 254 : 205;
    }
  }
  auto image_path = yaml_path;
  image_path.replace_extension(".pgm");
  std::vector<unsigned char> bytes;
  cv::imencode(".pgm", image, bytes);
  sensor::write_file_atomically(image_path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  });
  sensor::write_file_atomically(yaml_path, [&](std::ostream& out) {
    out.precision(10);
    out << "image: " << image_path.filename().string() << "\nresolution: " << raster.resolution_m
        << "\norigin: [" << raster.origin_m.x() << ", " << raster.origin_m.y()
        << ", 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  });
}

}  // namespace zenea::mapping
