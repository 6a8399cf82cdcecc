#pragma once
// The odometry's local map: a voxel hash map in the world frame holding, per voxel, the points
// that fell in it (as sums: count, mean, scatter), and the plane they lie on. The
// registration matches a point with the plane of the voxel it falls in (point-to-plane), so the
// map answers "which surface is here" with one hash lookup. Bounded as the car moves on: voxels
// farther than max_distance_m from the sensor are dropped.
//
// Only planar voxels are used: a voxel's points lie on a plane when the smallest eigenvalue of
// their scatter is small against the middle one and thin in metres, and they cover a patch (the
// middle eigenvalue is not that of a single laser ring). A ring crossing a voxel is a line
// fixed to the sensor: matching it point-to-line would pull the motion towards zero. Vertical
// lines are kept instead (posts, poles, thin trunks: a voxel's points thin across and long
// along a direction within max_line_tilt_deg of the world's z): on an open field they are what
// holds the horizontal position, and no ring on the ground is that steep.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace zenea::mapping {

struct VoxelPlaneMapConfig {
  double voxel_size_m = 1.0;
  int min_points = 6;             // fewer points: no plane
  double max_thickness_m = 0.03;  // sqrt of the smallest eigenvalue (HDL-64E noise ~2 cm)
  double max_flatness = 0.05;     // smallest / middle eigenvalue
  double min_patch_m = 0.08;      // sqrt of the middle eigenvalue: a patch, not a ring's line
  // A vertical line: sqrt of the middle eigenvalue at most max_line_radius_m (a post of 16 cm
  // seen from one side; wider trunks would match their near side to their middle), of the
  // largest at least min_line_length_m (0.4 m of it in the voxel).
  double max_line_radius_m = 0.08;
  // ... and at least min_line_radius_m: one azimuth's column of returns on a far wall is as
  // thin as the range noise, and fixed to the sensor.
  double min_line_radius_m = 0.03;
  double min_line_length_m = 0.12;
  double max_line_tilt_deg = 30.0;
  bool vertical_lines = true;     // off: planes only
  double max_distance_m = 100.0;  // voxels farther than this from the sensor are dropped
  void validate() const;          // throws ConfigError naming the field and the allowed range
};

/// A voxel's plane: n . (p - centroid) = 0, n unit.
struct VoxelPlane {
  Eigen::Vector3d centroid_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
};

/// A voxel's vertical line: through the centroid along `direction` (unit).
struct VoxelLine {
  Eigen::Vector3d centroid_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
};

/// What a point matches in the map (VoxelPlaneMap::match): a plane, else a vertical line, else
/// nothing (both null).
struct VoxelMatch {
  const VoxelPlane* plane = nullptr;
  double distance_m = 0.0;  // signed, along the plane's normal
  const VoxelLine* line = nullptr;
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();  // from the line, perpendicular to it
};

/// The packed key of the cell of size 1 / inverse_size_m holding p: 3 x 21 bits, x highest,
/// +-2^20 cells per axis.
constexpr int kVoxelKeyAxisBits = 21;
inline std::uint64_t voxel_key(const Eigen::Vector3d& p, double inverse_size_m) {
  constexpr std::int64_t kOffset = std::int64_t(1) << (kVoxelKeyAxisBits - 1);
  constexpr std::uint64_t kMask = (std::uint64_t(1) << kVoxelKeyAxisBits) - 1;
  std::uint64_t key = 0;
  for (int a = 0; a < 3; ++a) {
    // floor(), without the call to libm's (x86-64 before SSE4.1 has no instruction for it).
    const double scaled = p[a] * inverse_size_m;
    auto index = std::int64_t(scaled);
    if (double(index) > scaled) --index;
    key = (key << kVoxelKeyAxisBits) | (std::uint64_t(index + kOffset) & kMask);
  }
  return key;
}

/// The hash of a packed voxel key (3 x 21 bits), for open-addressing tables masked to their
/// low bits.
inline std::size_t voxel_hash(std::uint64_t key) {
  // splitmix64's finaliser: every bit of the key reaches the low bits the table uses (the
  // ground's voxels share their z field).
  key ^= key >> 30;
  key *= 0xBF58476D1CE4E5B9ull;
  key ^= key >> 27;
  key *= 0x94D049BB133111EBull;
  key ^= key >> 31;
  return std::size_t(key);
}

class VoxelPlaneMap {
 public:
  explicit VoxelPlaneMap(const VoxelPlaneMapConfig& config = {});

  /// What a voxel's points fit.
  enum class Fit : std::uint8_t { kNone, kPlane, kLine };
  /// What match() found of a point's voxel and its six face neighbours.
  struct Neighbourhood {
    std::uint64_t key = ~std::uint64_t(0);  // the voxel it was found for (keys use 63 bits)
    bool neighbours = false;                // the six face neighbours found too
    std::array<Fit, 7> fits{};              // the voxel's, then the neighbours'
    std::array<std::uint32_t, 7> voxels{};
  };

  /// Sums the world-frame points into their voxels and fits the planes of the voxels that
  /// changed. Every point counts: a voxel at the foot of a wall whose first points were all
  /// ground must stop being a plane once the wall's points arrive.
  void insert(const std::vector<Eigen::Vector3d>& points_world_m);
  /// The plane of the voxel that holds p, or null if that voxel is empty or not planar.
  /// Read-only: safe to call from several threads.
  const VoxelPlane* plane_at(const Eigen::Vector3d& p_world_m) const;
  /// What p matches: the plane nearest p (the smallest |n . (p - centroid)|, below
  /// max_distance_m) among the planes of p's voxel and, if that has none so near, of its six
  /// face neighbours (a point off its surface by a fraction of a voxel falls in the voxel next
  /// to it); only planes whose centroid is within a voxel of p along the plane count. Where no
  /// plane is that near, the vertical line nearest p (distance from the line below
  /// max_distance_m and half a voxel, and at most half a voxel from its centroid along it)
  /// among the lines of the same seven voxels. Each voxel is looked up once.
  /// `known`: what the last match of a point found of these voxels, kept by the caller per
  /// point between matches against the unchanged map (a registration's iterations move a point
  /// by centimetres, mostly within its voxel: the lookups are spared); default for none.
  VoxelMatch match(const Eigen::Vector3d& p_world_m, double max_distance_m,
                   Neighbourhood& known) const;
  /// True when p's voxel or one of its six face neighbours holds a vertical line.
  bool near_line(const Eigen::Vector3d& p_world_m) const;
  /// Drops the voxels whose centre is farther than max_distance_m from `sensor_world_m`.
  void remove_far_from(const Eigen::Vector3d& sensor_world_m);

  void clear();
  std::size_t voxels() const { return voxels_.size(); }
  bool empty() const { return voxels_.empty(); }
  const VoxelPlaneMapConfig& config() const { return config_; }

 private:
  // A voxel's sums: read only when points are added, apart from the fits that lookups read.
  struct Voxel {
    std::uint64_t key = 0;
    std::uint32_t count = 0;
    bool changed = false;  // since it was fitted
    Fit fit = Fit::kNone;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();      // relative to the voxel's corner
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();  // sum of outer products, same origin
  };
  // Open addressing, the key and the voxel's fit beside the index: a lookup reads the slot,
  // and the plane or line only where there is one.
  static constexpr std::uint64_t kEmptyKey = ~std::uint64_t(0);  // keys use 63 bits
  struct Slot {
    std::uint64_t key = kEmptyKey;
    std::uint32_t voxel = 0;  // index into voxels_, planes_, lines_
    Fit fit = Fit::kNone;
  };

  std::uint64_t key_of(const Eigen::Vector3d& p) const;
  const Slot& slot_at(std::uint64_t key) const { return slots_[slot_of(key)]; }
  Eigen::Vector3d corner_of(std::uint64_t key) const;
  std::size_t slot_of(std::uint64_t key) const;  // its slot, or the empty slot to fill
  void rebuild_slots(std::size_t capacity);
  Fit fit(const Voxel& voxel, VoxelPlane& plane, VoxelLine& line) const;
  /// `visit(slot)` for p's voxel, then its six face neighbours while it returns true.
  template <typename Visit>
  void visit_neighbourhood(const Eigen::Vector3d& p_world_m, Visit&& visit) const;

  VoxelPlaneMapConfig config_;
  double inverse_size_ = 1.0;
  double min_line_cos_ = 1.0;  // cos(max_line_tilt_deg)
  std::vector<Voxel> voxels_;
  std::vector<VoxelPlane> planes_;      // per voxel, where its fit is a plane
  std::vector<VoxelLine> lines_;        // per voxel, where its fit is a vertical line
  std::vector<Slot> slots_;             // a power of two, at most half full
  std::vector<std::uint32_t> changed_;  // scratch of insert(): the voxels to refit
};

}  // namespace zenea::mapping
