#include "mapping/global_map.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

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

Eigen::AlignedBox2d roi_bounds_in_map(double half_extent_m, const Eigen::Affine2d& map_from_plane) {
  const double d = half_extent_m;
  Eigen::AlignedBox2d bounds;  // empty
  for (const Eigen::Vector2d& corner : {Eigen::Vector2d(d, d), Eigen::Vector2d(d, -d),
                                        Eigen::Vector2d(-d, d), Eigen::Vector2d(-d, -d)}) {
    bounds.extend(map_from_plane * corner);
  }
  return bounds;
}

void GlobalMapConfig::validate() const {
  if (!(voxel_size_m >= 0.0 && voxel_size_m <= 10.0)) {
    throw ConfigError("global_map.voxel_size_m: must be in [0, 10] (0 = keep every point)");
  }
  if (!(max_range_m > 0.0)) throw ConfigError("global_map.max_range_m: must be > 0");
  if (canvas_margin_cells < 1) throw ConfigError("global_map.canvas_margin_cells: must be >= 1");
  if (resident_revolutions < 1) throw ConfigError("global_map.resident_revolutions: must be >= 1");
}

GlobalMap::GlobalMap(const GlobalMapConfig& config) : config_(config) {
  config_.validate();
  if (config_.voxel_size_m > 0.0)
    voxels_ = std::make_unique<VoxelStore>(VoxelStoreConfig{
        config_.voxel_size_m, config_.spill_directory, config_.resident_revolutions});
}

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
                    const Eigen::Isometry3d& T_world_sensor, const sensor::Revolution& revolution,
                    const std::vector<std::uint8_t>& labels) {
  if (!T_map_plane.is_finite()) return false;
  return add_projected(local, Eigen::Affine2d(T_map_plane.matrix()), T_world_sensor, revolution,
                       labels);
}

bool GlobalMap::add_projected(const LocalMaps& local, const Eigen::Affine2d& map_from_plane,
                              const Eigen::Isometry3d& T_world_sensor,
                              const sensor::Revolution& revolution,
                              const std::vector<std::uint8_t>& labels) {
  if (!local.valid || local.count.empty() || !map_from_plane.matrix().allFinite()) return false;
  if (!labels.empty() && labels.size() != revolution.points.size()) {
    throw std::invalid_argument("GlobalMap::add: " + std::to_string(labels.size()) +
                                " labels for " + std::to_string(revolution.points.size()) +
                                " points");
  }
  if (cell_size_m_ == 0.0) cell_size_m_ = std::min(local.cell_size_x_m, local.cell_size_y_m);

  const Eigen::AlignedBox2d bounds = roi_bounds_in_map(local.half_extent_m, map_from_plane);
  const Eigen::Vector2d& low = bounds.min();
  const Eigen::Vector2d& high = bounds.max();
  grow_to(high.x(), low.x(), high.y(), low.y());
  const int row0 = std::max(0, int(std::floor((top_x_m_ - high.x()) / cell_size_m_)));
  const int row1 = std::min(rows(), int(std::ceil((top_x_m_ - low.x()) / cell_size_m_)) + 1);
  const int col0 = std::max(0, int(std::floor((left_y_m_ - high.y()) / cell_size_m_)));
  const int col1 = std::min(cols(), int(std::ceil((left_y_m_ - low.y()) / cell_size_m_)) + 1);
  const cv::Rect roi(col0, row0, col1 - col0, row1 - row0);

  // Global cell -> local cell: L^-1 * T_map_plane^-1 * G, resampled with warpAffine (nearest).
  const Eigen::Affine2d local_from_global = local.metres_from_cell().inverse() *
                                            map_from_plane.inverse() * metres_from_cell() *
                                            Eigen::Translation2d(double(col0), double(row0));
  cv::Mat M(2, 3, CV_64F);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) M.at<double>(r, c) = local_from_global.matrix()(r, c);
  // The four layers as the channels of one image: one warp (the same coordinates for all).
  // Both images are kept between revolutions: fresh ones of this size are mmap'ed and
  // page-faulted every time, which cost more than the warp itself.
  layers_.create(local.binary.size(), CV_8UC4);
  for (int r = 0; r < layers_.rows; ++r) {
    const auto* binary = local.binary.ptr<std::uint8_t>(r);
    const auto* count = local.count.ptr<int>(r);
    const auto* intensity_count = local.intensity_count.ptr<int>(r);
    const auto* intensity = local.intensity.ptr<std::uint8_t>(r);
    auto* out = layers_.ptr<cv::Vec4b>(r);
    for (int c = 0; c < layers_.cols; ++c) {
      out[c] = {binary[c], std::uint8_t(count[c] > 0 || intensity_count[c] > 0),
                std::uint8_t(intensity_count[c] > 0), intensity[c]};
    }
  }
  if (warped_.rows < roi.height || warped_.cols < roi.width) {
    warped_.create(std::max(warped_.rows, roi.height), std::max(warped_.cols, roi.width), CV_8UC4);
  }
  cv::Mat warped = warped_(cv::Rect(0, 0, roi.width, roi.height));
  cv::warpAffine(layers_, warped, M, roi.size(), cv::INTER_NEAREST | cv::WARP_INVERSE_MAP,
                 cv::BORDER_CONSTANT, cv::Scalar::all(0));
  for (int r = 0; r < roi.height; ++r) {
    const auto* cell = warped.ptr<cv::Vec4b>(r);
    int* hits = hits_.ptr<int>(roi.y + r) + roi.x;
    int* seen = seen_.ptr<int>(roi.y + r) + roi.x;
    int* intensity_seen = intensity_seen_.ptr<int>(roi.y + r) + roi.x;
    float* intensity_sum = intensity_sum_.ptr<float>(roi.y + r) + roi.x;
    for (int c = 0; c < roi.width; ++c) {
      hits[c] += cell[c][0];
      seen[c] += cell[c][1];
      intensity_seen[c] += cell[c][2];
      intensity_sum[c] += float(cell[c][3]);  // M_INT is 0 where it saw nothing
    }
  }

  // The 3D map: the cloud at its pose (section 2: the same planar motion).
  const double max_range2 = config_.max_range_m * config_.max_range_m;
  const Eigen::Matrix3d R = T_world_sensor.linear();
  const Eigen::Vector3d t = T_world_sensor.translation();
  for (std::size_t k = 0; k < revolution.points.size(); ++k) {
    if (!labels.empty() && labels[k] == kOwnVehicleLabel) continue;
    const auto& point = revolution.points[k];
    const double x = point.x_m, y = point.y_m, z = point.z_m;
    if (x * x + y * y + z * z > max_range2) continue;
    // T_world_sensor * p, written out (Eigen's fixed-size product costs ~3x more at -O2).
    const double wx = R(0, 0) * x + R(0, 1) * y + R(0, 2) * z + t.x();
    const double wy = R(1, 0) * x + R(1, 1) * y + R(1, 2) * z + t.y();
    const double wz = R(2, 0) * x + R(2, 1) * y + R(2, 2) * z + t.z();
    if (!voxels_) {
      all_points_.push_back({Eigen::Vector3f(float(wx), float(wy), float(wz)), point.intensity});
      continue;
    }
    voxels_->add(wx, wy, wz, point.intensity);
  }
  if (voxels_) voxels_->end_revolution();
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

void GlobalMap::spill_into(const std::filesystem::path& directory) {
  if (voxels_) voxels_->spill_into(directory);
}

std::vector<MapPoint> GlobalMap::points() const {
  if (!voxels_) return all_points_;
  std::vector<MapPoint> points;
  points.reserve(point_count());
  for_each_point([&](const MapPoint& point) { points.push_back(point); });
  return points;
}

void GlobalMap::for_each_point(const std::function<void(const MapPoint&)>& visit) const {
  if (!voxels_) {
    for (const auto& point : all_points_) visit(point);
    return;
  }
  voxels_->for_each([&](const VoxelStore::Voxel& voxel) {
    const double n = double(voxel.count);
    visit({Eigen::Vector3f(float(voxel.sum_x / n), float(voxel.sum_y / n), float(voxel.sum_z / n)),
           float(voxel.intensity_sum / n)});
  });
}

std::size_t GlobalMap::point_count() const {
  return voxels_ ? voxels_->voxels() : all_points_.size();
}

std::size_t GlobalMap::resident_bytes() const {
  return voxels_ ? voxels_->resident_bytes() : all_points_.capacity() * sizeof(MapPoint);
}

std::size_t GlobalMap::peak_resident_bytes() const {
  return voxels_ ? voxels_->peak_resident_bytes() : all_points_.capacity() * sizeof(MapPoint);
}

}  // namespace zenea::mapping
