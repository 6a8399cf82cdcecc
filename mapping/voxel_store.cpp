#include "mapping/voxel_store.hpp"

#include <fcntl.h>
#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <queue>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {
namespace {

static_assert(sizeof(VoxelStore::Voxel) == 48 && std::is_trivially_copyable_v<VoxelStore::Voxel>,
              "voxels are spilled as their bytes");

constexpr std::uint64_t kEmptySlot = ~std::uint64_t(0);  // voxel keys use 63 bits
constexpr int kTileBits = 6;                             // kTileVoxels = 1 << kTileBits
constexpr std::size_t kMergeBlockVoxels = 256;           // read per spilled tile in for_each

// splitmix64's finaliser: the key's bits mixed for open addressing.
std::size_t mixed(std::uint64_t key) {
  std::uint64_t h = key;
  h = (h ^ (h >> 30)) * 0xBF58476D1CE4E5B9ull;
  h = (h ^ (h >> 27)) * 0x94D049BB133111EBull;
  return std::size_t(h ^ (h >> 31));
}

std::string spill_name(const std::filesystem::path& directory) {
  return (directory / "(the 3D map's spill file)").string();
}

// An unnamed file in `directory` (O_TMPFILE), else a named one removed at once: either way
// nothing is left behind, whatever ends the process.
int open_spill_file(const std::filesystem::path& directory) {
  int fd = ::open(directory.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd >= 0) return fd;
  const auto path = directory / (".voxels-spill-" + std::to_string(::getpid()));
  fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0)
    throw InputError(spill_name(directory) + ": cannot create (" + std::strerror(errno) + ")");
  ::unlink(path.c_str());
  return fd;
}

}  // namespace

VoxelStore::VoxelStore(const VoxelStoreConfig& config) : config_(config) {
  tile_cache_.fill({~std::uint32_t(0), 0});
  if (!config_.spill_directory.empty()) spill_fd_ = open_spill_file(config_.spill_directory);
}

void VoxelStore::spill_into(const std::filesystem::path& directory) {
  if (spill_fd_ >= 0) throw std::logic_error("VoxelStore::spill_into: spills already");
  spill_fd_ = open_spill_file(directory);
  config_.spill_directory = directory;
}

VoxelStore::~VoxelStore() {
  if (spill_fd_ >= 0) ::close(spill_fd_);
}

void VoxelStore::add(double x_m, double y_m, double z_m, float intensity) {
  const auto index = [&](double v) {
    return std::uint64_t(std::int64_t(std::floor(v / config_.voxel_size_m)) + (1 << 20)) & 0x1FFFFF;
  };
  const std::uint64_t ix = index(x_m), iy = index(y_m);
  const auto tile_key = std::uint32_t(((ix >> kTileBits) << (21 - kTileBits)) | (iy >> kTileBits));
  Tile& tile = tile_of(tile_key);
  Voxel& voxel = voxel_at(tile, (ix << 42) | (iy << 21) | index(z_m));
  voxel.sum_x += x_m;
  voxel.sum_y += y_m;
  voxel.sum_z += z_m;
  voxel.intensity_sum += intensity;
  ++voxel.count;
}

VoxelStore::Tile& VoxelStore::tile_of(std::uint32_t tile_key) {
  // Consecutive points fall in a few tiles: a small direct-mapped cache before the hash map.
  auto& cached = tile_cache_[(tile_key * 0x9E3779B1u) >> (32 - kTileCacheBits)];
  if (cached.first != tile_key) {
    const auto [it, inserted] = tile_index_.try_emplace(tile_key, std::uint32_t(tiles_.size()));
    if (inserted) tiles_.emplace_back();
    cached = {tile_key, it->second};
  }
  Tile& tile = tiles_[cached.second];
  if (!tile.resident) load(tile);
  tile.last_revolution = revolution_;
  return tile;
}

VoxelStore::Voxel& VoxelStore::voxel_at(Tile& tile, std::uint64_t key) {
  if (tile.slots.empty()) {
    tile.slots.assign(64, Slot{kEmptySlot, 0});
    resident_bytes_ += tile.slots.capacity() * sizeof(Slot);
  }
  std::size_t mask = tile.slots.size() - 1;
  std::size_t slot = mixed(key) & mask;
  while (tile.slots[slot].key != key && tile.slots[slot].key != kEmptySlot)
    slot = (slot + 1) & mask;
  if (tile.slots[slot].key == key) return tile.voxels[tile.slots[slot].voxel];

  const std::size_t before = bytes_of(tile);
  tile.voxels.push_back({.key = key, .order = created_++});
  if (tile.voxels.size() * 2 > tile.slots.size()) {  // load factor <= 1/2: short probes
    rebuild_slots(tile);
  } else {
    tile.slots[slot] = {key, std::uint32_t(tile.voxels.size() - 1)};
  }
  resident_bytes_ += bytes_of(tile) - before;
  peak_resident_bytes_ = std::max(peak_resident_bytes_, resident_bytes_);
  return tile.voxels.back();
}

void VoxelStore::rebuild_slots(Tile& tile) const {
  std::size_t capacity = 64;
  while (capacity < tile.voxels.size() * 2) capacity *= 2;
  tile.slots.assign(capacity, Slot{kEmptySlot, 0});
  const std::size_t mask = capacity - 1;
  for (std::uint32_t v = 0; v < tile.voxels.size(); ++v) {
    std::size_t slot = mixed(tile.voxels[v].key) & mask;
    while (tile.slots[slot].key != kEmptySlot) slot = (slot + 1) & mask;
    tile.slots[slot] = {tile.voxels[v].key, v};
  }
}

std::size_t VoxelStore::bytes_of(const Tile& tile) const {
  return tile.voxels.capacity() * sizeof(Voxel) + tile.slots.capacity() * sizeof(Slot);
}

void VoxelStore::end_revolution() {
  bool spilled = false;
  if (spill_fd_ >= 0) {
    for (Tile& tile : tiles_) {
      if (!tile.resident ||
          revolution_ - tile.last_revolution < std::uint64_t(config_.resident_revolutions))
        continue;
      spill(tile);
      spilled = true;
    }
  }
  // Freed tiles lie all over the heap; glibc returns their pages to the system only when asked.
  if (spilled) ::malloc_trim(0);
  ++revolution_;
}

void VoxelStore::spill(Tile& tile) {
  const std::size_t bytes = tile.voxels.size() * sizeof(Voxel);
  const auto* data = reinterpret_cast<const char*>(tile.voxels.data());
  for (std::size_t done = 0; done < bytes;) {
    const ssize_t n = ::pwrite(spill_fd_, data + done, bytes - done, off_t(spill_end_ + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      throw InputError(spill_name(config_.spill_directory) + ": write failed (disk full?)");
    done += std::size_t(n);
  }
  resident_bytes_ -= bytes_of(tile);
  tile.spill_offset = spill_end_;
  tile.spilled_voxels = std::uint32_t(tile.voxels.size());
  spill_end_ += bytes;
  std::vector<Voxel>().swap(tile.voxels);
  std::vector<Slot>().swap(tile.slots);
  tile.resident = false;
}

void VoxelStore::load(Tile& tile) {
  tile.voxels.resize(tile.spilled_voxels);
  read_spilled(tile.spill_offset, tile.voxels.data(), tile.spilled_voxels);
  rebuild_slots(tile);
  tile.resident = true;
  resident_bytes_ += bytes_of(tile);
  peak_resident_bytes_ = std::max(peak_resident_bytes_, resident_bytes_);
}

void VoxelStore::read_spilled(std::uint64_t offset, Voxel* out, std::size_t count) const {
  const std::size_t bytes = count * sizeof(Voxel);
  auto* data = reinterpret_cast<char*>(out);
  for (std::size_t done = 0; done < bytes;) {
    const ssize_t n = ::pread(spill_fd_, data + done, bytes - done, off_t(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      throw InputError(spill_name(config_.spill_directory) + ": read failed (" +
                       (n < 0 ? std::strerror(errno) : "cut short") + ")");
    done += std::size_t(n);
  }
}

void VoxelStore::for_each(const std::function<void(const Voxel&)>& visit) const {
  // A k-way merge of the tiles by order of creation: each tile holds its voxels in that order.
  struct Cursor {
    const Tile* tile;
    std::vector<Voxel> block;  // spilled tiles: the next voxels read from the file
    std::size_t next = 0, read = 0;
    const Voxel* data() const { return tile->resident ? tile->voxels.data() : block.data(); }
    std::size_t size() const { return tile->resident ? tile->voxels.size() : block.size(); }
  };
  std::vector<Cursor> cursors;
  cursors.reserve(tiles_.size());
  const auto refill = [&](Cursor& cursor) {
    if (cursor.tile->resident || cursor.next < cursor.block.size()) return;
    const std::size_t count =
        std::min(kMergeBlockVoxels, std::size_t(cursor.tile->spilled_voxels) - cursor.read);
    cursor.block.resize(count);
    read_spilled(cursor.tile->spill_offset + cursor.read * sizeof(Voxel), cursor.block.data(),
                 count);
    cursor.read += count;
    cursor.next = 0;
  };
  using Entry = std::pair<std::uint32_t, std::uint32_t>;  // (order, cursor)
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> heap;
  for (const Tile& tile : tiles_) {
    cursors.push_back({&tile, {}, 0, 0});
    Cursor& cursor = cursors.back();
    refill(cursor);
    if (cursor.size() > 0) heap.emplace(cursor.data()[0].order, std::uint32_t(cursors.size() - 1));
  }
  while (!heap.empty()) {
    Cursor& cursor = cursors[heap.top().second];
    heap.pop();
    visit(cursor.data()[cursor.next++]);
    refill(cursor);
    if (cursor.next < cursor.size())
      heap.emplace(cursor.data()[cursor.next].order, std::uint32_t(&cursor - cursors.data()));
  }
}

}  // namespace zenea::mapping
