#include "tools/evaluation/observable_truth.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>

#include "mapping/occupancy_raster.hpp"
#include "mapping/segmentation.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::evaluation {

TruthStream::TruthStream(const std::filesystem::path& ground_truth_bin)
    : reader_(ground_truth_bin) {
  if (reader_.packet_count() == 0) throw InputError(ground_truth_bin.string() + ": no packets");
}

void TruthStream::returns_of(const sensor::Revolution& revolution, std::vector<TrueReturn>& out) {
  out.resize(revolution.points.size());
  const std::size_t firings = reader_.header().firings_per_packet;
  const std::size_t blocks_per_firing = sensor::kBlocksPerPacket / firings;
  for (std::size_t i = 0; i < revolution.points.size(); ++i) {
    const auto& point = revolution.points[i];
    // Records match the capture's packets by position (their packet_index restarts at every
    // stop of an acquisitions capture).
    if (!packet_ || record_ != point.packet) {
      if (point.packet >= reader_.packet_count()) {
        throw InputError("ground_truth.bin: " + std::to_string(reader_.packet_count()) +
                         " packets, but capture.pcap has more: they are not from the same run");
      }
      packet_ = reader_.packet(point.packet);
      record_ = point.packet;
    }
    const std::size_t firing = point.block / blocks_per_firing;
    const std::size_t returns_per_firing = packet_->returns.size() / firings / 64;
    const std::size_t index = (firing * returns_per_firing + point.return_index) * 64 + point.laser;
    if (index >= packet_->returns.size() || packet_->returns[index].laser != point.laser ||
        packet_->returns[index].firing != firing ||
        packet_->returns[index].reason != sim::ReturnReason::kReturned) {
      throw InputError("ground_truth.bin: packet " + std::to_string(point.packet) +
                       " does not match capture.pcap (laser " + std::to_string(point.laser) +
                       ", block " + std::to_string(point.block) +
                       "): they are not from the same run");
    }
    const auto& record = packet_->returns[index];
    out[i].hit_world_m =
        Eigen::Vector3f(record.hit_world_m[0], record.hit_world_m[1], record.hit_world_m[2]);
    out[i].hit_sensor_m =
        Eigen::Vector3f(record.hit_sensor_m[0], record.hit_sensor_m[1], record.hit_sensor_m[2]);
    out[i].flags = record.flags;
  }
}

void OccupancyTruthConfig::validate() const {
  if (!(min_obstacle_height_m > 0.0 && min_obstacle_height_m <= 5.0))
    throw ConfigError("evaluation.occupancy.min_obstacle_height_m: must be in (0, 5] m");
  if (min_obstacle_returns < 0)
    throw ConfigError("evaluation.occupancy.min_obstacle_returns: must be >= 0 (0 = tau)");
}

ReturnClass classify_return(const TrueReturn& truth, const WorldPlane& level,
                            const OccupancyTruthConfig& config) {
  if ((truth.flags & sim::kFlagOwnVehicle) != 0) return ReturnClass::kOwnVehicle;
  if ((truth.flags & sim::kFlagGround) != 0) return ReturnClass::kGround;
  const double height_m = level.height_of(truth.hit_world_m.cast<double>());
  return std::abs(height_m) > config.min_obstacle_height_m ? ReturnClass::kObstacle
                                                           : ReturnClass::kNearLevel;
}

std::uint8_t mapper_label(ReturnClass c) {
  switch (c) {
    case ReturnClass::kObstacle:
      return mapping::kOtherLabel;
    case ReturnClass::kOwnVehicle:
      return mapping::kOwnVehicleLabel;
    default:
      return mapping::kGroundLabel;
  }
}

std::uint8_t evidence_of(ReturnClass c) {
  switch (c) {
    case ReturnClass::kObstacle:
      return kSawObstacle;
    case ReturnClass::kOwnVehicle:
      return 0;
    default:
      return kSawLevel;
  }
}

std::uint8_t occupancy_of(std::uint8_t evidence) {
  if ((evidence & kSawObstacles) != 0) return mapping::kOccupied;
  if ((evidence & kSawObstacle) != 0) return mapping::kUnknown;
  return (evidence & kSawLevel) != 0 ? mapping::kFree : mapping::kUnknown;
}

cv::Mat local_evidence(const mapping::LocalMaps& grid, const Eigen::Isometry3d& T_plane_world,
                       const std::vector<TrueReturn>& returns,
                       const std::vector<ReturnClass>& classes, int tau) {
  cv::Mat evidence = cv::Mat::zeros(grid.rows(), grid.cols(), CV_8U);
  cv::Mat obstacles = cv::Mat::zeros(grid.rows(), grid.cols(), CV_32S);
  const Eigen::Matrix<double, 2, 3> R = T_plane_world.linear().topRows<2>();
  const Eigen::Vector2d t = T_plane_world.translation().head<2>();
  for (std::size_t i = 0; i < returns.size(); ++i) {
    const std::uint8_t bit = evidence_of(classes[i]);
    if (bit == 0) continue;
    const Eigen::Vector2d p = R * returns[i].hit_world_m.cast<double>() + t;
    int row = 0, col = 0;
    if (!grid.cell_of(p.x(), p.y(), row, col)) continue;
    evidence.at<std::uint8_t>(row, col) |= bit;
    if (bit == kSawObstacle && ++obstacles.at<int>(row, col) == tau)
      evidence.at<std::uint8_t>(row, col) |= kSawObstacles;
  }
  return evidence;
}

cv::Mat occupancy_of(const cv::Mat& evidence) {
  cv::Mat cells(evidence.size(), CV_8U);
  for (int r = 0; r < evidence.rows; ++r) {
    const auto* in = evidence.ptr<std::uint8_t>(r);
    auto* out = cells.ptr<std::uint8_t>(r);
    for (int c = 0; c < evidence.cols; ++c) out[c] = occupancy_of(in[c]);
  }
  return cells;
}

GlobalTruth::GlobalTruth(double cell_m, double lattice_origin_m)
    : cell_m_(cell_m), origin_m_(lattice_origin_m) {
  if (!(cell_m > 0.0)) throw ConfigError("GlobalTruth: the cell size must be > 0");
}

Eigen::Affine2d projected(const Eigen::Isometry3d& T_map_plane) {
  Eigen::Affine2d map_from_plane = Eigen::Affine2d::Identity();
  map_from_plane.linear() = T_map_plane.linear().topLeftCorner<2, 2>();
  map_from_plane.translation() = T_map_plane.translation().head<2>();
  return map_from_plane;
}

void GlobalTruth::add(const cv::Mat& evidence, const mapping::LocalMaps& grid,
                      const Eigen::Affine2d& map_from_plane) {
  // The lattice cells the local ROI covers.
  const Eigen::AlignedBox2d bounds = mapping::roi_bounds_in_map(grid.half_extent_m, map_from_plane);
  const Eigen::Vector2d& low = bounds.min();
  const Eigen::Vector2d& high = bounds.max();
  const std::int64_t kx0 = lattice_index(low.x()), kx1 = lattice_index(high.x());
  const std::int64_t ky0 = lattice_index(low.y()), ky1 = lattice_index(high.y());
  // Grow the canvas to hold them, with a margin against frequent regrowth.
  constexpr std::int64_t kMargin = 64;
  if (cells_.empty()) {
    kx0_ = kx0 - kMargin;
    ky0_ = ky0 - kMargin;
    cells_ = cv::Mat::zeros(static_cast<int>(ky1 - ky0_ + 1 + kMargin),
                            static_cast<int>(kx1 - kx0_ + 1 + kMargin), CV_8U);
  } else {
    const auto beyond = [&](std::int64_t need) {
      return need > 0 ? static_cast<int>(need + kMargin) : 0;
    };
    const int left = beyond(kx0_ - kx0), top = beyond(ky0_ - ky0);
    const int right = beyond(kx1 - (kx0_ + cells_.cols - 1));
    const int bottom = beyond(ky1 - (ky0_ + cells_.rows - 1));
    if (left + top + right + bottom > 0) {
      cv::copyMakeBorder(cells_, cells_, top, bottom, left, right, cv::BORDER_CONSTANT,
                         cv::Scalar(0));
      kx0_ -= left;
      ky0_ -= top;
    }
  }
  // Lattice cell (kx, ky) -> its centre in the map frame -> the plane frame -> the local cell,
  // sampled at the nearest cell as GlobalMap::add_projected samples M_BI (warpAffine, nearest).
  const cv::Rect roi(static_cast<int>(kx0 - kx0_), static_cast<int>(ky0 - ky0_),
                     static_cast<int>(kx1 - kx0 + 1), static_cast<int>(ky1 - ky0 + 1));
  Eigen::Affine2d metres = Eigen::Affine2d::Identity();  // (column, row) -> map-frame centre
  metres.linear() = cell_m_ * Eigen::Matrix2d::Identity();
  metres.translation() << origin_m_ + (static_cast<double>(kx0) + 0.5) * cell_m_,
      origin_m_ + (static_cast<double>(ky0) + 0.5) * cell_m_;
  const Eigen::Affine2d local_from_lattice =
      grid.metres_from_cell().inverse() * map_from_plane.inverse() * metres;
  cv::Mat M(2, 3, CV_64F);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) M.at<double>(r, c) = local_from_lattice.matrix()(r, c);
  cv::warpAffine(evidence, warped_, M, roi.size(), cv::INTER_NEAREST | cv::WARP_INVERSE_MAP,
                 cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat window = cells_(roi);
  cv::bitwise_or(window, warped_, window);
}

cv::Mat GlobalTruth::on(const mapping::GlobalMap& map) const {
  cv::Mat truth(map.rows(), map.cols(), CV_8U, cv::Scalar(mapping::kUnknown));
  if (cells_.empty()) return truth;
  const Eigen::Affine2d metres = map.metres_from_cell();
  for (int r = 0; r < map.rows(); ++r) {
    auto* row = truth.ptr<std::uint8_t>(r);
    for (int c = 0; c < map.cols(); ++c) {
      const Eigen::Vector2d p = metres * Eigen::Vector2d(c, r);  // the cell's centre
      const std::int64_t kx = lattice_index(p.x()) - kx0_, ky = lattice_index(p.y()) - ky0_;
      if (kx < 0 || ky < 0 || kx >= cells_.cols || ky >= cells_.rows) continue;
      row[c] = occupancy_of(cells_.at<std::uint8_t>(static_cast<int>(ky), static_cast<int>(kx)));
    }
  }
  return truth;
}

}  // namespace zenea::evaluation
