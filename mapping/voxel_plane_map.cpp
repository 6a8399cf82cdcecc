#include "mapping/voxel_plane_map.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {
namespace {

constexpr int kAxisBits = kVoxelKeyAxisBits;
constexpr std::int64_t kAxisOffset = std::int64_t(1) << (kAxisBits - 1);
constexpr std::uint64_t kAxisMask = (std::uint64_t(1) << kAxisBits) - 1;

}  // namespace

void VoxelPlaneMapConfig::validate() const {
  require_config(voxel_size_m >= 0.05 && voxel_size_m <= 10.0, "odometry.map.voxel_size_m",
                 "in [0.05, 10]");
  require_config(min_points >= 3, "odometry.map.min_points", ">= 3");
  require_config(max_thickness_m > 0.0, "odometry.map.max_thickness_m", "> 0");
  require_config(max_flatness > 0.0 && max_flatness < 1.0, "odometry.map.max_flatness",
                 "in (0, 1)");
  require_config(min_patch_m >= 0.0 && min_patch_m < voxel_size_m, "odometry.map.min_patch_m",
                 "in [0, voxel_size_m)");
  require_config(max_distance_m > voxel_size_m, "odometry.map.max_distance_m", "> voxel_size_m");
  require_config(min_line_radius_m >= 0.0 && max_line_radius_m > min_line_radius_m &&
                     min_line_length_m > max_line_radius_m,
                 "odometry.map line radii and length", "0 <= min < max radius < length");
  require_config(max_line_tilt_deg >= 0.0 && max_line_tilt_deg < 60.0,
                 "odometry.map.max_line_tilt_deg", "in [0, 60)");
}

VoxelPlaneMap::VoxelPlaneMap(const VoxelPlaneMapConfig& config)
    : config_(config),
      inverse_size_(1.0 / config.voxel_size_m),
      min_line_cos_(std::cos(config.max_line_tilt_deg * std::numbers::pi / 180.0)) {
  config_.validate();
  slots_.resize(1024);
}

inline std::uint64_t VoxelPlaneMap::key_of(const Eigen::Vector3d& p) const {
  return voxel_key(p, inverse_size_);
}

Eigen::Vector3d VoxelPlaneMap::corner_of(std::uint64_t key) const {
  Eigen::Vector3d corner;
  for (int a = 2; a >= 0; --a) {
    corner[a] = double(std::int64_t(key & kAxisMask) - kAxisOffset) * config_.voxel_size_m;
    key >>= kAxisBits;
  }
  return corner;
}

inline std::size_t VoxelPlaneMap::slot_of(std::uint64_t key) const {
  const std::size_t mask = slots_.size() - 1;
  std::size_t slot = voxel_hash(key) & mask;
  while (slots_[slot].key != key && slots_[slot].key != kEmptyKey) slot = (slot + 1) & mask;
  return slot;
}

void VoxelPlaneMap::rebuild_slots(std::size_t capacity) {
  slots_.assign(capacity, Slot{});
  for (std::size_t k = 0; k < voxels_.size(); ++k)
    slots_[slot_of(voxels_[k].key)] = {voxels_[k].key, std::uint32_t(k), voxels_[k].fit};
}

void VoxelPlaneMap::insert(const std::vector<Eigen::Vector3d>& points_world_m) {
  changed_.clear();
  for (const Eigen::Vector3d& p : points_world_m) {
    const std::uint64_t key = key_of(p);
    const std::size_t slot = slot_of(key);
    auto v = slots_[slot].voxel;
    if (slots_[slot].key == kEmptyKey) {
      v = std::uint32_t(voxels_.size());
      voxels_.push_back(Voxel{});
      voxels_.back().key = key;
      planes_.emplace_back();
      lines_.emplace_back();
      // At most half full, grown as voxels open (not by the points: a table sized for every
      // point is several times larger and misses the cache on each lookup).
      if (2 * voxels_.size() > slots_.size()) {
        rebuild_slots(2 * slots_.size());
      } else {
        slots_[slot] = {key, v};
      }
    }
    Voxel& voxel = voxels_[v];
    const Eigen::Vector3d q = p - corner_of(key);
    ++voxel.count;
    voxel.sum += q;
    voxel.scatter.noalias() += q * q.transpose();
    if (!voxel.changed) changed_.push_back(v);
    voxel.changed = true;
  }
  // Each voxel's fit is independent of the others': the same planes at any thread count.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, changed_.size(), 256),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t k = range.begin(); k != range.end(); ++k) {
                        const std::uint32_t v = changed_[k];
                        voxels_[v].changed = false;
                        voxels_[v].fit = fit(voxels_[v], planes_[v], lines_[v]);
                      }
                    });
  for (const std::uint32_t v : changed_) slots_[slot_of(voxels_[v].key)].fit = voxels_[v].fit;
}

VoxelPlaneMap::Fit VoxelPlaneMap::fit(const Voxel& voxel, VoxelPlane& plane,
                                      VoxelLine& line) const {
  if (int(voxel.count) < config_.min_points) return Fit::kNone;
  const double n = voxel.count;
  const Eigen::Vector3d mean = voxel.sum / n;
  const Eigen::Matrix3d covariance = voxel.scatter / n - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(covariance);
  const Eigen::Vector3d& lambda = solver.eigenvalues();  // ascending
  const double thickness2 = config_.max_thickness_m * config_.max_thickness_m;
  const double patch2 = config_.min_patch_m * config_.min_patch_m;
  if (!(lambda[0] <= thickness2 && lambda[0] <= config_.max_flatness * lambda[1] &&
        lambda[1] >= patch2)) {
    const double radius2 = config_.max_line_radius_m * config_.max_line_radius_m;
    const double length2 = config_.min_line_length_m * config_.min_line_length_m;
    const Eigen::Vector3d direction = solver.eigenvectors().col(2).normalized();
    const double min_radius2 = config_.min_line_radius_m * config_.min_line_radius_m;
    if (config_.vertical_lines && lambda[1] <= radius2 && lambda[1] >= min_radius2 &&
        lambda[2] >= length2 && std::abs(direction.z()) >= min_line_cos_) {
      line.centroid_m = corner_of(voxel.key) + mean;
      line.direction = direction;
      return Fit::kLine;
    }
    return Fit::kNone;
  }
  plane.centroid_m = corner_of(voxel.key) + mean;
  plane.normal = solver.eigenvectors().col(0).normalized();
  return Fit::kPlane;
}

const VoxelPlane* VoxelPlaneMap::plane_at(const Eigen::Vector3d& p_world_m) const {
  const Slot& slot = slot_at(key_of(p_world_m));
  return slot.fit == Fit::kPlane ? &planes_[slot.voxel] : nullptr;
}

VoxelMatch VoxelPlaneMap::match(const Eigen::Vector3d& p_world_m, double max_distance_m,
                                Neighbourhood& known) const {
  VoxelMatch match;
  double best_abs = max_distance_m;
  const double along2 = config_.voxel_size_m * config_.voxel_size_m;
  const auto consider_plane = [&](std::size_t k) {
    if (known.fits[k] != Fit::kPlane) return;
    const VoxelPlane& plane = planes_[known.voxels[k]];
    const Eigen::Vector3d d = p_world_m - plane.centroid_m;
    const double distance = plane.normal.dot(d);
    if (std::abs(distance) >= best_abs || d.squaredNorm() - distance * distance > along2) return;
    match.plane = &plane;
    best_abs = std::abs(distance);
    match.distance_m = distance;
  };
  const auto look_up = [&](std::size_t k, std::uint64_t key) {
    const Slot& slot = slot_at(key);
    known.voxels[k] = slot.voxel;
    known.fits[k] = slot.fit;
  };
  // p's voxel, then its face neighbours: +-1 in one axis's 21-bit field (x is the highest).
  const std::uint64_t key = key_of(p_world_m);
  if (key != known.key) {
    known.key = key;
    known.neighbours = false;
    look_up(0, key);
  }
  consider_plane(0);
  if (match.plane != nullptr) return match;
  if (!known.neighbours) {
    for (int a = 0; a < 3; ++a) {
      const std::uint64_t unit = std::uint64_t(1) << (kAxisBits * (2 - a));
      look_up(std::size_t(1 + 2 * a), key + unit);
      look_up(std::size_t(2 + 2 * a), key - unit);
    }
    known.neighbours = true;
  }
  for (std::size_t k = 1; k < known.fits.size(); ++k) consider_plane(k);
  if (match.plane != nullptr) return match;
  const double reach_m = std::min(max_distance_m, 0.5 * config_.voxel_size_m);
  double best2 = reach_m * reach_m;
  for (std::size_t k = 0; k < known.fits.size(); ++k) {
    if (known.fits[k] != Fit::kLine) continue;
    const VoxelLine& line = lines_[known.voxels[k]];
    const Eigen::Vector3d d = p_world_m - line.centroid_m;
    const double along_m = line.direction.dot(d);
    const Eigen::Vector3d offset = d - along_m * line.direction;
    // Within the line's voxel along it: not the ground at the foot of a post.
    if (offset.squaredNorm() < best2 && std::abs(along_m) <= reach_m) {
      match.line = &line;
      best2 = offset.squaredNorm();
      match.offset_m = offset;
    }
  }
  return match;
}

template <typename Visit>
void VoxelPlaneMap::visit_neighbourhood(const Eigen::Vector3d& p_world_m, Visit&& visit) const {
  const std::uint64_t key = key_of(p_world_m);
  if (!visit(slot_at(key))) return;
  // The face neighbours: +-1 in one axis's 21-bit field (x is the highest field).
  for (int a = 0; a < 3; ++a) {
    const std::uint64_t unit = std::uint64_t(1) << (kAxisBits * (2 - a));
    if (!visit(slot_at(key + unit)) || !visit(slot_at(key - unit))) return;
  }
}

bool VoxelPlaneMap::near_line(const Eigen::Vector3d& p_world_m) const {
  bool found = false;
  visit_neighbourhood(p_world_m, [&](const Slot& slot) {
    found = slot.fit == Fit::kLine;
    return !found;
  });
  return found;
}

void VoxelPlaneMap::clear() {
  voxels_.clear();
  planes_.clear();
  lines_.clear();
  slots_.assign(1024, Slot{});
}

void VoxelPlaneMap::remove_far_from(const Eigen::Vector3d& sensor_world_m) {
  const double max2 = config_.max_distance_m * config_.max_distance_m;
  const Eigen::Vector3d half = Eigen::Vector3d::Constant(0.5 * config_.voxel_size_m);
  std::size_t kept = 0;
  for (std::size_t k = 0; k < voxels_.size(); ++k) {
    if ((corner_of(voxels_[k].key) + half - sensor_world_m).squaredNorm() > max2) continue;
    if (kept != k) {
      voxels_[kept] = voxels_[k];
      planes_[kept] = planes_[k];
      lines_[kept] = lines_[k];
    }
    ++kept;
  }
  if (kept == voxels_.size()) return;
  voxels_.resize(kept);
  planes_.resize(kept);
  lines_.resize(kept);
  rebuild_slots(slots_.size());
}

}  // namespace zenea::mapping
