#include "mapping/kitti_scan.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {

sensor::Revolution read_kitti_scan(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open KITTI scan");
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  constexpr std::size_t kRecordBytes = 16;
  if (bytes.size() % kRecordBytes != 0) {
    throw InputError(path.string() + ": size " + std::to_string(bytes.size()) +
                     " bytes is not a multiple of 16 (float32 x, y, z, reflectance)");
  }
  sensor::Revolution scan;
  scan.points.reserve(bytes.size() / kRecordBytes);
  for (std::size_t offset = 0; offset < bytes.size(); offset += kRecordBytes) {
    std::array<float, 4> record{};
    std::memcpy(record.data(), bytes.data() + offset, kRecordBytes);
    if (!std::all_of(record.begin(), record.end(), [](float v) { return std::isfinite(v); })) {
      throw InputError(path.string() + ": offset " + std::to_string(offset) + ": non-finite value");
    }
    sensor::Point point;
    point.x_m = record[0];
    point.y_m = record[1];
    point.z_m = record[2];
    point.intensity = std::clamp(record[3], 0.0f, 1.0f) * 255.0f;
    scan.points.push_back(point);
  }
  return scan;
}

std::vector<std::filesystem::path> list_kitti_scans(const std::filesystem::path& folder) {
  std::vector<std::filesystem::path> scans;
  if (std::filesystem::is_directory(folder)) {
    for (const auto& entry : std::filesystem::directory_iterator(folder)) {
      if (entry.is_regular_file() && entry.path().extension() == ".bin")
        scans.push_back(entry.path());
    }
  }
  if (scans.empty()) throw InputError(folder.string() + ": no KITTI .bin scans in this folder");
  std::sort(scans.begin(), scans.end());
  return scans;
}

}  // namespace zenea::mapping
