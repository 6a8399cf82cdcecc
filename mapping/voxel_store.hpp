#pragma once
// The global 3D map's voxels (count, sums of position and intensity per voxel), held in tiles of
// kTileVoxels x kTileVoxels voxel columns so that memory stays bounded however long the drive:
// a tile that none of the last `resident_revolutions` revolutions touched is written to a spill
// file (unnamed, in the output's staging directory: it vanishes with the process) and read back
// when a point falls in it again. A voxel's sums are carried on exactly as they were, and every
// voxel keeps its number in the order of creation, so the map (for_each) is the same bytes
// whether or not, and however often, its tiles were spilled.

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <unordered_map>
#include <utility>
#include <vector>

namespace zenea::mapping {

struct VoxelStoreConfig {
  double voxel_size_m = 0.10;
  // Where tiles away from the vehicle go; empty: every tile stays in memory.
  std::filesystem::path spill_directory;
  // A tile no revolution touched for this many revolutions is spilled (1 s at 10 Hz).
  int resident_revolutions = 10;
};

class VoxelStore {
 public:
  /// One voxel as held and as spilled (48 bytes, no padding).
  struct Voxel {
    double sum_x = 0.0, sum_y = 0.0, sum_z = 0.0;
    double intensity_sum = 0.0;
    std::uint64_t key = 0;
    std::uint32_t count = 0;
    std::uint32_t order = 0;  // number in the order of creation over the whole map
  };
  static constexpr int kTileVoxels = 64;  // a tile's edge in voxels (6.4 m at 0.1 m)

  explicit VoxelStore(const VoxelStoreConfig& config);
  ~VoxelStore();
  VoxelStore(const VoxelStore&) = delete;
  VoxelStore& operator=(const VoxelStore&) = delete;

  /// From now on, spills into `directory` (config.spill_directory, given later: the output's
  /// staging directory is made after the mapper). Throws std::logic_error if it spills already.
  void spill_into(const std::filesystem::path& directory);
  /// Adds a point (world frame, metres) to its voxel, created on first use.
  void add(double x_m, double y_m, double z_m, float intensity);
  /// Ends a revolution: spills the tiles that it and the resident_revolutions - 1 before it did
  /// not touch (nothing without a spill directory).
  void end_revolution();

  std::size_t voxels() const { return created_; }
  /// Bytes the store holds in memory now, and the most it held.
  std::size_t resident_bytes() const { return resident_bytes_; }
  std::size_t peak_resident_bytes() const { return peak_resident_bytes_; }
  /// Every voxel once, in the order of creation (spilled tiles are read back a block at a
  /// time, not loaded whole).
  void for_each(const std::function<void(const Voxel&)>& visit) const;

 private:
  struct Slot {
    std::uint64_t key;
    std::uint32_t voxel;  // index into Tile::voxels
  };
  struct Tile {
    std::vector<Voxel> voxels;  // in memory: in the order of creation
    std::vector<Slot> slots;    // open addressing: key -> index into voxels
    bool resident = true;
    std::uint64_t spill_offset = 0;  // spilled: where its voxels are in the file, how many
    std::uint32_t spilled_voxels = 0;
    std::uint64_t last_revolution = 0;  // the last revolution that touched it
  };

  Voxel& voxel_at(Tile& tile, std::uint64_t key);
  void rebuild_slots(Tile& tile) const;
  Tile& tile_of(std::uint32_t tile_key);
  void spill(Tile& tile);
  void load(Tile& tile);
  std::size_t bytes_of(const Tile& tile) const;
  void read_spilled(std::uint64_t offset, Voxel* out, std::size_t count) const;

  VoxelStoreConfig config_;
  std::vector<Tile> tiles_;
  std::unordered_map<std::uint32_t, std::uint32_t> tile_index_;  // tile key -> index in tiles_
  static constexpr int kTileCacheBits = 8;
  std::array<std::pair<std::uint32_t, std::uint32_t>, 1 << kTileCacheBits> tile_cache_;  // ditto
  std::uint32_t created_ = 0;
  std::uint64_t revolution_ = 0;
  std::size_t resident_bytes_ = 0, peak_resident_bytes_ = 0;
  int spill_fd_ = -1;
  std::uint64_t spill_end_ = 0;
};

}  // namespace zenea::mapping
