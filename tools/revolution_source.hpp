#pragma once
// Where `zenea map` (and the Python package's readers) take revolutions from: a Velodyne
// capture (pcap/pcapng), a ROS bag's PointCloud2 topic, or a folder of scans (KITTI .bin, PLY
// or PCD files, in name order). One type, so that every reader of inputs reads them alike.

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sensor_model/point.hpp"

namespace zenea::cli {

struct RevolutionSourceConfig {
  std::filesystem::path calibration;       // captures: .yaml/.xml; empty = built-in or status bytes
  bool strict = false;                     // captures: refuse one cut inside its last record
  std::string topic = "/velodyne_points";  // bags
};

class RevolutionSource {
 public:
  /// Opens `input` by what it is: a folder, a .bag file, else a capture. Throws InputError
  /// naming it if it is none of these or cannot be read.
  explicit RevolutionSource(const std::filesystem::path& input, RevolutionSourceConfig config = {});
  ~RevolutionSource();
  RevolutionSource(RevolutionSource&&) noexcept;
  RevolutionSource& operator=(RevolutionSource&&) noexcept;

  /// The next revolution (index = its position in the input); false after the last.
  bool next(sensor::Revolution& revolution);
  /// The fraction of the input read so far, in [0, 1].
  double fraction() const;
  /// How many revolutions the input holds, when known before reading (scans, bag clouds).
  std::optional<std::uint64_t> size() const;
  /// What one revolution is called in this input: "revolutions", "scans" or "clouds".
  const char* unit() const;
  /// What was salvaged from a damaged capture so far, one line each (docs/pcap.md); none for
  /// other inputs.
  std::vector<std::string> warnings() const;

  struct Reader;  // one per kind of input (revolution_source.cpp)

 private:
  std::unique_ptr<Reader> reader_;
};

/// The scan files of a folder (.bin, .ply and .pcd), sorted by name; throws InputError if there
/// are none.
std::vector<std::filesystem::path> list_scans(const std::filesystem::path& folder);
/// One scan file as a revolution (start and end: its earliest and latest point stamps).
sensor::Revolution read_scan(const std::filesystem::path& path, std::uint64_t index);

}  // namespace zenea::cli
