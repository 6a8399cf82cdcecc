#pragma once
// The global 3D map's voxels (count, sums of position and intensity per voxel), held in tiles of
// kTileVoxels x kTileVoxels voxel columns so that memory stays bounded however long the drive:
// a tile's voxels that no revolution touched for `resident_revolutions` revolutions, or that
// are `max_resident_revolutions` old, are appended to a spill file (unnamed, in the output's
// staging directory: it vanishes with the process) as one more run of that tile, and memory
// starts afresh for it. A tile the vehicle comes back to is never read back while mapping: its
// new points go into new voxels in memory, so memory holds what the last revolutions touched,
// not what the tiles they touched hold. A voxel may so be split over a tile's runs; its parts
// are summed when the tile is merged (after kMergeRuns runs, and before the map is read), and
// it keeps the number of its first part in the order of creation, so the map (for_each) has the
// same voxels in the same order whether or not, and however often, its tiles were spilled. Only
// the sums' rounding can differ (a sum of partial sums), in the last bits of a double.

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <unordered_map>
#include <utility>
#include <vector>

#include "mapping/spill_file.hpp"

namespace zenea::mapping {

struct VoxelStoreConfig {
  double voxel_size_m = 0.10;
  // Where tiles away from the vehicle go; empty: every tile stays in memory.
  std::filesystem::path spill_directory;
  // A tile's voxels no revolution touched for this many revolutions are spilled (1 s at 10 Hz),
  int resident_revolutions = 10;
  // and so are those this many revolutions old however often touched (a vehicle at rest).
  int max_resident_revolutions = 50;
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
  static constexpr int kTileVoxels = 64;        // a tile's edge in voxels (6.4 m at 0.1 m)
  static constexpr std::size_t kMergeRuns = 8;  // a tile's runs are merged into one beyond this

  explicit VoxelStore(const VoxelStoreConfig& config);
  VoxelStore(const VoxelStore&) = delete;
  VoxelStore& operator=(const VoxelStore&) = delete;

  /// From now on, spills into `directory` (config.spill_directory, given later: the output's
  /// staging directory is made after the mapper). Throws std::logic_error if it spills already.
  void spill_into(const std::filesystem::path& directory);
  /// Adds a point (world frame, metres) to its voxel, created on first use. The point goes
  /// in kPrefetchPoints points later, its voxel's slot fetched into the cache meanwhile (a
  /// cache miss each otherwise); end_revolution() and the readers put in the rest first.
  void add(double x_m, double y_m, double z_m, float intensity);
  /// Ends a revolution: spills the tiles' voxels that it and the resident_revolutions - 1
  /// before it did not touch, or that are max_resident_revolutions old (nothing without a
  /// spill directory).
  void end_revolution();

  /// The number of voxels (merges the tiles' runs first).
  std::size_t voxels();
  /// Bytes the store holds in memory now, and the most it held (merges included), as of the
  /// last end_revolution() or reader.
  std::size_t resident_bytes() const { return resident_bytes_; }
  std::size_t peak_resident_bytes() const { return peak_resident_bytes_; }
  /// Every voxel once, in the order of creation, `order` numbered 0, 1, 2, ... (merges the
  /// tiles' runs first; spilled tiles are read back a block at a time, not loaded whole).
  void for_each(const std::function<void(const Voxel&)>& visit);

 private:
  struct Slot {
    std::uint64_t key;
    std::uint32_t voxel;  // index into the voxels it indexes
  };
  struct Run {
    std::uint64_t offset;  // where in the spill file
    std::uint32_t voxels;
  };
  struct Tile {
    std::vector<Voxel> voxels;  // in memory, since it was last spilled: in the order of creation
    std::vector<Slot> slots;    // open addressing: key -> index into voxels
    std::vector<Run> runs;      // spilled, oldest first (a voxel may have a part in several)
    std::uint64_t first_revolution = 0;  // the revolution that made its first voxel in memory
    std::uint64_t last_revolution = 0;   // the last revolution that touched it
  };

  struct Keys {
    std::uint64_t voxel;
    std::uint32_t tile;
  };
  struct Pending {
    Keys keys;
    double x_m, y_m, z_m;
    float intensity;
  };
  static constexpr std::size_t kPrefetchPoints = 8;
  Keys keys_of(double x_m, double y_m, double z_m) const;
  void prefetch(const Keys& keys) const;
  void put(const Pending& point);
  void put_pending();
  static std::size_t cache_entry(std::uint32_t tile_key) {
    return (tile_key * 0x9E3779B1u) >> (32 - kTileCacheBits);
  }
  Tile& tile_of(std::uint32_t tile_key);
  Voxel& voxel_at(Tile& tile, std::uint64_t key);
  static std::size_t find_slot(const std::vector<Slot>& slots, std::uint64_t key);
  static void rebuild_slots(const std::vector<Voxel>& voxels, std::vector<Slot>& slots);
  static std::size_t bytes_of(const std::vector<Voxel>& voxels, const std::vector<Slot>& slots);
  void spill(Tile& tile);
  void merge(Tile& tile);
  void merge_all();
  Run append_run(const std::vector<Voxel>& voxels);
  void count_resident(std::size_t bytes_before, std::size_t bytes_after);
  void read_spilled(std::uint64_t offset, Voxel* out, std::size_t count) const;

  VoxelStoreConfig config_;
  std::vector<Tile> tiles_;
  std::unordered_map<std::uint32_t, std::uint32_t> tile_index_;  // tile key -> index in tiles_
  static constexpr int kTileCacheBits = 8;
  std::array<std::pair<std::uint32_t, std::uint32_t>, 1 << kTileCacheBits> tile_cache_;  // ditto
  // The voxel the last point went to, by index (tiles_ and a tile's voxels grow): forgotten at
  // the end of a revolution and when tiles are merged.
  struct LastVoxel {
    std::uint64_t key = ~std::uint64_t(0);  // voxel keys use 63 bits
    std::size_t tile = 0, voxel = 0;
  };
  LastVoxel last_;
  std::array<Pending, kPrefetchPoints> pending_{};  // a ring: the points add() holds back
  std::size_t queued_ = 0;                          // points add() took since put_pending()
  std::uint32_t created_ = 0;  // voxel parts made so far (the next one's order)
  std::uint64_t revolution_ = 0;
  std::size_t resident_bytes_ = 0, peak_resident_bytes_ = 0;
  std::size_t released_since_trim_ = 0;  // bytes spilled since the heap was last trimmed
  SpillFile spill_;
};

}  // namespace zenea::mapping
