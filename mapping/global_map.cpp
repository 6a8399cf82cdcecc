#include "mapping/global_map.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {

std::vector<Transform2d> chain_to_first(const std::vector<Transform2d>& T_previous_current) {
  std::vector<Transform2d> T_first_k{Transform2d{}};
  for (const auto& step : T_previous_current) {
    T_first_k.push_back(T_first_k.back() * step);  // eq. (5): [R,t]_{k->1} = prod [R,t]_{i->i-1}
  }
  return T_first_k;
}

Eigen::Isometry3d world_from_sensor(const Eigen::Isometry3d& T_plane_sensor_first,
                                    const Transform2d& T_map_plane,
                                    const Eigen::Isometry3d& T_plane_sensor) {
  return T_plane_sensor_first.inverse() * T_map_plane.to_isometry3d() * T_plane_sensor;
}

void GlobalMapConfig::validate() const {
  if (!(voxel_size_m >= 0.0 && voxel_size_m <= 10.0)) {
    throw ConfigError("global_map.voxel_size_m: must be in [0, 10] (0 = keep every point)");
  }
  if (!(max_range_m > 0.0)) throw ConfigError("global_map.max_range_m: must be > 0");
  if (canvas_margin_cells < 1) throw ConfigError("global_map.canvas_margin_cells: must be >= 1");
}

GlobalMap::GlobalMap(const GlobalMapConfig& config) : config_(config) { config_.validate(); }

Eigen::Affine2d GlobalMap::metres_from_cell() const {
  // x' = top - (row + 0.5) c, y' = left - (col + 0.5) c (the local maps' top view).
  Eigen::Affine2d A = Eigen::Affine2d::Identity();
  A.linear() << 0.0, -cell_size_m_, -cell_size_m_, 0.0;
  A.translation() << top_x_m_ - 0.5 * cell_size_m_, left_y_m_ - 0.5 * cell_size_m_;
  return A;
}

void GlobalMap::grow_to(double top_x_m, double bottom_x_m, double left_y_m, double right_y_m) {
  const double c = cell_size_m_;
  const int margin = config_.canvas_margin_cells;
  if (hits_.empty()) {
    top_x_m_ = top_x_m + margin * c;
    left_y_m_ = left_y_m + margin * c;
    const int rows = int(std::ceil((top_x_m_ - bottom_x_m) / c)) + margin;
    const int cols = int(std::ceil((left_y_m_ - right_y_m) / c)) + margin;
    hits_ = cv::Mat::zeros(rows, cols, CV_32S);
    seen_ = cv::Mat::zeros(rows, cols, CV_32S);
    intensity_seen_ = cv::Mat::zeros(rows, cols, CV_32S);
    intensity_sum_ = cv::Mat::zeros(rows, cols, CV_32F);
    return;
  }
  const auto cells_beyond = [&](double distance_m) {
    return distance_m > 0.0 ? int(std::ceil(distance_m / c)) + margin : 0;
  };
  const int add_top = cells_beyond(top_x_m - top_x_m_);
  const int add_left = cells_beyond(left_y_m - left_y_m_);
  const int add_bottom = cells_beyond((top_x_m_ - rows() * c) - bottom_x_m);
  const int add_right = cells_beyond((left_y_m_ - cols() * c) - right_y_m);
  if (add_top + add_left + add_bottom + add_right == 0) return;
  for (cv::Mat* layer : {&hits_, &seen_, &intensity_seen_, &intensity_sum_}) {
    cv::copyMakeBorder(*layer, *layer, add_top, add_bottom, add_left, add_right,
                       cv::BORDER_CONSTANT, cv::Scalar(0));
  }
  top_x_m_ += add_top * c;
  left_y_m_ += add_left * c;
}

bool GlobalMap::add(const LocalMaps& local, const Transform2d& T_map_plane,
                    const Eigen::Isometry3d& T_world_sensor, const sensor::Revolution& revolution) {
  if (!local.valid || local.count.empty() || !T_map_plane.is_finite()) return false;
  if (cell_size_m_ == 0.0) cell_size_m_ = std::min(local.cell_size_x_m, local.cell_size_y_m);

  // The local ROI's corners in the map frame bound the cells it covers.
  const double d = local.half_extent_m;
  Eigen::Vector2d low(1e300, 1e300), high(-1e300, -1e300);
  for (const Eigen::Vector2d& corner : {Eigen::Vector2d(d, d), Eigen::Vector2d(d, -d),
                                        Eigen::Vector2d(-d, d), Eigen::Vector2d(-d, -d)}) {
    const Eigen::Vector2d m = T_map_plane.apply(corner);
    low = low.cwiseMin(m);
    high = high.cwiseMax(m);
  }
  grow_to(high.x(), low.x(), high.y(), low.y());
  const int row0 = std::max(0, int(std::floor((top_x_m_ - high.x()) / cell_size_m_)));
  const int row1 = std::min(rows(), int(std::ceil((top_x_m_ - low.x()) / cell_size_m_)) + 1);
  const int col0 = std::max(0, int(std::floor((left_y_m_ - high.y()) / cell_size_m_)));
  const int col1 = std::min(cols(), int(std::ceil((left_y_m_ - low.y()) / cell_size_m_)) + 1);
  const cv::Rect roi(col0, row0, col1 - col0, row1 - row0);

  // Global cell -> local cell: L^-1 * T_map_plane^-1 * G, resampled with warpAffine (nearest).
  const Eigen::Affine2d T(T_map_plane.matrix());
  const Eigen::Affine2d local_from_global = local.metres_from_cell().inverse() * T.inverse() *
                                            metres_from_cell() *
                                            Eigen::Translation2d(double(col0), double(row0));
  cv::Mat M(2, 3, CV_64F);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) M.at<double>(r, c) = local_from_global.matrix()(r, c);
  const auto warp = [&](const cv::Mat& source) {
    cv::Mat warped;
    cv::warpAffine(source, warped, M, roi.size(), cv::INTER_NEAREST | cv::WARP_INVERSE_MAP,
                   cv::BORDER_CONSTANT, cv::Scalar(0));
    return warped;
  };
  const cv::Mat seen_local = (local.count > 0) | (local.intensity_count > 0);
  const cv::Mat intensity_seen_local = local.intensity_count > 0;
  cv::Mat binary, seen, intensity_seen, intensity;
  warp(local.binary).convertTo(binary, CV_32S);
  warp(seen_local / 255).convertTo(seen, CV_32S);
  warp(intensity_seen_local / 255).convertTo(intensity_seen, CV_32S);
  warp(local.intensity).convertTo(intensity, CV_32F);
  hits_(roi) += binary;
  seen_(roi) += seen;
  intensity_seen_(roi) += intensity_seen;
  intensity_sum_(roi) += intensity;  // M_INT is 0 where it saw nothing

  // The 3D map: the same planar motion applied to the cloud (section 2).
  const double max_range2 = config_.max_range_m * config_.max_range_m;
  for (const auto& point : revolution.points) {
    const Eigen::Vector3d p(point.x_m, point.y_m, point.z_m);
    if (p.squaredNorm() > max_range2) continue;
    const Eigen::Vector3d w = T_world_sensor * p;
    if (config_.voxel_size_m == 0.0) {
      all_points_.push_back({w.cast<float>(), point.intensity});
      continue;
    }
    const auto index = [&](double v) {
      return std::uint64_t(std::int64_t(std::floor(v / config_.voxel_size_m)) + (1 << 20)) &
             0x1FFFFF;
    };
    const std::uint64_t key = (index(w.x()) << 42) | (index(w.y()) << 21) | index(w.z());
    const auto [it, inserted] = voxel_of_key_.try_emplace(key, std::uint32_t(voxels_.size()));
    if (inserted) voxels_.emplace_back();
    Voxel& voxel = voxels_[it->second];
    voxel.sum += w;
    voxel.intensity_sum += point.intensity;
    ++voxel.count;
  }
  ++revolutions_;
  return true;
}

cv::Mat GlobalMap::occupancy() const {
  cv::Mat probability(hits_.size(), CV_32F, cv::Scalar(-1.0f));
  for (int r = 0; r < rows(); ++r) {
    for (int c = 0; c < cols(); ++c) {
      const int seen = seen_.at<int>(r, c);
      if (seen > 0) probability.at<float>(r, c) = float(hits_.at<int>(r, c)) / float(seen);
    }
  }
  return probability;
}

cv::Mat GlobalMap::intensity() const {
  cv::Mat mean = cv::Mat::zeros(hits_.size(), CV_8U);
  for (int r = 0; r < rows(); ++r) {
    for (int c = 0; c < cols(); ++c) {
      const int n = intensity_seen_.at<int>(r, c);
      if (n > 0) {
        mean.at<std::uint8_t>(r, c) =
            cv::saturate_cast<std::uint8_t>(intensity_sum_.at<float>(r, c) / float(n));
      }
    }
  }
  return mean;
}

std::vector<MapPoint> GlobalMap::points() const {
  if (config_.voxel_size_m == 0.0) return all_points_;
  std::vector<MapPoint> points;
  points.reserve(voxels_.size());
  for (const auto& voxel : voxels_) {
    points.push_back({(voxel.sum / double(voxel.count)).cast<float>(),
                      float(voxel.intensity_sum / double(voxel.count))});
  }
  return points;
}

}  // namespace zenea::mapping
