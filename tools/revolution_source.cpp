#include "tools/revolution_source.hpp"

#include <algorithm>

#include "mapping/kitti_scan.hpp"
#include "sensor_model/calibration.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/point_cloud_io.hpp"
#include "sensor_model/revolution.hpp"
#include "tools/rosbag/bag_file.hpp"

namespace zenea::cli {

namespace fs = std::filesystem;

std::vector<fs::path> list_scans(const fs::path& folder) {
  std::vector<fs::path> scans;
  for (const auto& entry : fs::directory_iterator(folder)) {
    const auto extension = entry.path().extension();
    if (entry.is_regular_file() &&
        (extension == ".bin" || extension == ".ply" || extension == ".pcd")) {
      scans.push_back(entry.path());
    }
  }
  if (scans.empty()) {
    throw InputError(folder.string() + ": no scans (.bin, .ply or .pcd files) in this folder");
  }
  std::sort(scans.begin(), scans.end());
  return scans;
}

sensor::Revolution read_scan(const fs::path& path, std::uint64_t index) {
  sensor::Revolution revolution;
  if (path.extension() == ".bin") {
    revolution = mapping::read_kitti_scan(path);
  } else {
    revolution.points = sensor::read_point_cloud(path);
    if (!revolution.points.empty()) {
      const auto [first, last] = std::minmax_element(
          revolution.points.begin(), revolution.points.end(),
          [](const sensor::Point& a, const sensor::Point& b) { return a.stamp_s < b.stamp_s; });
      revolution.start_stamp_s = first->stamp_s;
      revolution.end_stamp_s = last->stamp_s;
    }
  }
  revolution.index = index;
  return revolution;
}

struct RevolutionSource::Reader {
  virtual ~Reader() = default;
  virtual bool next(sensor::Revolution& revolution) = 0;
  virtual double fraction() const = 0;
  virtual std::optional<std::uint64_t> size() const = 0;
  virtual const char* unit() const = 0;
  virtual std::vector<std::string> warnings() const { return {}; }
};

namespace {

class ScanFolderReader final : public RevolutionSource::Reader {
 public:
  explicit ScanFolderReader(const fs::path& folder) : scans_(list_scans(folder)) {}
  bool next(sensor::Revolution& revolution) override {
    if (next_ == scans_.size()) return false;
    revolution = read_scan(scans_[next_], next_);
    ++next_;
    return true;
  }
  double fraction() const override { return double(next_) / double(scans_.size()); }
  std::optional<std::uint64_t> size() const override { return scans_.size(); }
  const char* unit() const override { return "scans"; }

 private:
  std::vector<fs::path> scans_;
  std::size_t next_ = 0;
};

class BagReader final : public RevolutionSource::Reader {
 public:
  BagReader(const fs::path& bag, const std::string& topic)
      : reader_(bag, {.topic = topic, .intensity_scale = std::nullopt}) {}
  bool next(sensor::Revolution& revolution) override {
    if (!reader_.next(revolution)) return false;
    ++read_;
    return true;
  }
  double fraction() const override {
    return reader_.size() > 0 ? double(read_) / double(reader_.size()) : 1.0;
  }
  std::optional<std::uint64_t> size() const override { return reader_.size(); }
  const char* unit() const override { return "clouds"; }

 private:
  rosbag::BagCloudReader reader_;
  std::uint64_t read_ = 0;
};

class CaptureFileReader final : public RevolutionSource::Reader {
 public:
  CaptureFileReader(const fs::path& capture, const RevolutionSourceConfig& config)
      : reader_(capture,
                config.calibration.empty() ? std::optional<sensor::Calibration>()
                                           : sensor::load_calibration(config.calibration),
                capture_config(config)) {
    reader_.set_progress_callback([this](std::uint64_t done, std::uint64_t total) {
      fraction_ = total > 0 ? double(done) / double(total) : 1.0;
    });
  }
  bool next(sensor::Revolution& revolution) override { return reader_.next(revolution); }
  double fraction() const override { return fraction_; }
  std::optional<std::uint64_t> size() const override { return {}; }
  const char* unit() const override { return "revolutions"; }
  std::vector<std::string> warnings() const override { return reader_.warnings(); }

 private:
  static sensor::CaptureConfig capture_config(const RevolutionSourceConfig& config) {
    sensor::CaptureConfig capture;
    capture.pcap.strict = config.strict;
    return capture;
  }
  sensor::CaptureReader reader_;
  double fraction_ = 0.0;
};

}  // namespace

RevolutionSource::RevolutionSource(const fs::path& input, RevolutionSourceConfig config) {
  if (fs::is_directory(input)) {
    reader_ = std::make_unique<ScanFolderReader>(input);
  } else if (!fs::is_regular_file(input)) {
    throw InputError(input.string() + ": no such capture, bag or scan folder");
  } else if (input.extension() == ".bag") {
    reader_ = std::make_unique<BagReader>(input, config.topic);
  } else {
    reader_ = std::make_unique<CaptureFileReader>(input, config);
  }
}

RevolutionSource::~RevolutionSource() = default;
RevolutionSource::RevolutionSource(RevolutionSource&&) noexcept = default;
RevolutionSource& RevolutionSource::operator=(RevolutionSource&&) noexcept = default;

bool RevolutionSource::next(sensor::Revolution& revolution) { return reader_->next(revolution); }
double RevolutionSource::fraction() const { return reader_->fraction(); }
std::optional<std::uint64_t> RevolutionSource::size() const { return reader_->size(); }
const char* RevolutionSource::unit() const { return reader_->unit(); }
std::vector<std::string> RevolutionSource::warnings() const { return reader_->warnings(); }

}  // namespace zenea::cli
