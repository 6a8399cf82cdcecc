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
    voxels_ = std::make_unique<VoxelStore>(
        VoxelStoreConfig{.voxel_size_m = config_.voxel_size_m,
                         .spill_directory = config_.spill_directory,
                         .resident_revolutions = config_.resident_revolutions,
                         .max_resident_revolutions = VoxelStoreConfig{}.max_resident_revolutions});
  if (!config_.spill_directory.empty())
    canvas_spill_ = SpillFile(config_.spill_directory, "the 2D map's spill file");
}

Eigen::Affine2d GlobalMap::metres_from_cell() const {
  // x' = top - (row + 0.5) c, y' = left - (col + 0.5) c (the local maps' top view).
  Eigen::Affine2d A = Eigen::Affine2d::Identity();
  A.linear() << 0.0, -cell_size_m_, -cell_size_m_, 0.0;
  A.translation() << top_x_m_ - 0.5 * cell_size_m_, left_y_m_ - 0.5 * cell_size_m_;
  return A;
}

void GlobalMap::grow_to(double top_x_m, double bottom_x_m, double left_y_m, double right_y_m) {
  // Only the canvas's extent: its cells are made tile by tile as revolutions touch them.
  const double c = cell_size_m_;
  const int margin = config_.canvas_margin_cells;
  if (rows_ == 0) {
    top_x_m_ = top_x_m + margin * c;
    left_y_m_ = left_y_m + margin * c;
    rows_ = int(std::ceil((top_x_m_ - bottom_x_m) / c)) + margin;
    cols_ = int(std::ceil((left_y_m_ - right_y_m) / c)) + margin;
    return;
  }
  const auto cells_beyond = [&](double distance_m) {
    return distance_m > 0.0 ? int(std::ceil(distance_m / c)) + margin : 0;
  };
  const int add_top = cells_beyond(top_x_m - top_x_m_);
  const int add_left = cells_beyond(left_y_m - left_y_m_);
  const int add_bottom = cells_beyond((top_x_m_ - rows() * c) - bottom_x_m);
  const int add_right = cells_beyond((left_y_m_ - cols() * c) - right_y_m);
  rows_ += add_top + add_bottom;
  cols_ += add_left + add_right;
  first_row_ += add_top;
  first_col_ += add_left;
  top_x_m_ += add_top * c;
  left_y_m_ += add_left * c;
}

CanvasCell* GlobalMap::cells_from(int row, int col, int& cells_left) {
  constexpr int n = kCanvasTileCells;
  const int fixed_row = row - first_row_, fixed_col = col - first_col_;
  const int tile_row = fixed_row >= 0 ? fixed_row / n : -((-fixed_row + n - 1) / n);
  const int tile_col = fixed_col >= 0 ? fixed_col / n : -((-fixed_col + n - 1) / n);
  const std::uint64_t key =
      (std::uint64_t(std::uint32_t(tile_row)) << 32) | std::uint32_t(tile_col);
  const auto [it, inserted] = canvas_index_.try_emplace(key, std::uint32_t(canvas_tiles_.size()));
  if (inserted) {
    CanvasTile& made = canvas_tiles_.emplace_back();
    made.row = tile_row * n;
    made.col = tile_col * n;
  }
  CanvasTile& tile = canvas_tiles_[it->second];
  if (tile.cells.empty()) {
    tile.cells.resize(std::size_t(n) * n);
    if (tile.spilled_once)
      canvas_spill_.read_at(tile.spill_offset, tile.cells.data(),
                            tile.cells.size() * sizeof(CanvasCell));
    canvas_bytes_ += tile.cells.size() * sizeof(CanvasCell);
    peak_canvas_bytes_ = std::max(peak_canvas_bytes_, canvas_bytes_);
  }
  tile.last_revolution = revolutions_;
  const int in_row = fixed_row - tile.row, in_col = fixed_col - tile.col;
  cells_left = n - in_col;
  return tile.cells.data() + std::size_t(in_row) * n + in_col;
}

void GlobalMap::spill_idle_canvas_tiles() {
  if (!canvas_spill_.is_open()) return;
  for (CanvasTile& tile : canvas_tiles_) {
    if (tile.cells.empty() || revolutions_ - tile.last_revolution < config_.resident_revolutions)
      continue;
    const std::size_t bytes = tile.cells.size() * sizeof(CanvasCell);
    if (tile.spilled_once) {
      canvas_spill_.write_at(tile.spill_offset, tile.cells.data(), bytes);
    } else {
      tile.spill_offset = canvas_spill_.append(tile.cells.data(), bytes);
      tile.spilled_once = true;
    }
    std::vector<CanvasCell>().swap(tile.cells);
    canvas_bytes_ -= bytes;
  }
}

void GlobalMap::for_each_canvas_tile(
    const std::function<void(const CanvasTile&, const CanvasCell*)>& visit) const {
  std::vector<CanvasCell> scratch;
  for (const CanvasTile& tile : canvas_tiles_) {
    if (!tile.cells.empty()) {
      visit(tile, tile.cells.data());
      continue;
    }
    scratch.resize(std::size_t(kCanvasTileCells) * kCanvasTileCells);
    canvas_spill_.read_at(tile.spill_offset, scratch.data(), scratch.size() * sizeof(CanvasCell));
    visit(tile, scratch.data());
  }
}

void GlobalMap::for_each_cell(
    const std::function<void(int row, int col, const CanvasCell&)>& visit) const {
  constexpr int n = kCanvasTileCells;
  for_each_canvas_tile([&](const CanvasTile& tile, const CanvasCell* cells) {
    const int row0 = tile.row + first_row_, col0 = tile.col + first_col_;
    for (int r = std::max(0, -row0); r < n && row0 + r < rows_; ++r)
      for (int c = std::max(0, -col0); c < n && col0 + c < cols_; ++c)
        visit(row0 + r, col0 + c, cells[std::size_t(r) * n + c]);
  });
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
    for (int c = 0; c < roi.width;) {
      int cells_left = 0;
      CanvasCell* out = cells_from(roi.y + r, roi.x + c, cells_left);
      for (const int end = std::min(roi.width, c + cells_left); c < end; ++c, ++out) {
        out->hits += cell[c][0];
        out->seen += cell[c][1];
        out->intensity_seen += cell[c][2];
        out->intensity_sum += float(cell[c][3]);  // M_INT is 0 where it saw nothing
      }
    }
  }
  spill_idle_canvas_tiles();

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
  cv::Mat probability(rows_, cols_, CV_32F, cv::Scalar(-1.0f));
  for_each_cell([&](int row, int col, const CanvasCell& cell) {
    if (cell.seen > 0) probability.at<float>(row, col) = float(cell.hits) / float(cell.seen);
  });
  return probability;
}

cv::Mat GlobalMap::intensity() const {
  cv::Mat mean = cv::Mat::zeros(rows_, cols_, CV_8U);
  for_each_cell([&](int row, int col, const CanvasCell& cell) {
    if (cell.intensity_seen > 0)
      mean.at<std::uint8_t>(row, col) =
          cv::saturate_cast<std::uint8_t>(cell.intensity_sum / float(cell.intensity_seen));
  });
  return mean;
}

cv::Mat GlobalMap::obstacle_hits() const {
  cv::Mat hits = cv::Mat::zeros(rows_, cols_, CV_32S);
  for_each_cell(
      [&](int row, int col, const CanvasCell& cell) { hits.at<int>(row, col) = cell.hits; });
  return hits;
}

cv::Mat GlobalMap::seen() const {
  cv::Mat seen = cv::Mat::zeros(rows_, cols_, CV_32S);
  for_each_cell(
      [&](int row, int col, const CanvasCell& cell) { seen.at<int>(row, col) = cell.seen; });
  return seen;
}

void GlobalMap::spill_into(const std::filesystem::path& directory) {
  if (canvas_spill_.is_open()) throw std::logic_error("GlobalMap::spill_into: spills already");
  if (voxels_) voxels_->spill_into(directory);
  canvas_spill_ = SpillFile(directory, "the 2D map's spill file");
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
  // The store merges its tiles' spilled parts before it reads them: the map's content stays.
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
  return canvas_bytes_ +
         (voxels_ ? voxels_->resident_bytes() : all_points_.capacity() * sizeof(MapPoint));
}

std::size_t GlobalMap::peak_resident_bytes() const {
  return peak_canvas_bytes_ +
         (voxels_ ? voxels_->peak_resident_bytes() : all_points_.capacity() * sizeof(MapPoint));
}

}  // namespace zenea::mapping
