#include "mapping/voxel_store.hpp"

#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <stdexcept>
#include <type_traits>
#include <utility>

namespace zenea::mapping {
namespace {

static_assert(sizeof(VoxelStore::Voxel) == 48 && std::is_trivially_copyable_v<VoxelStore::Voxel>,
              "voxels are spilled as their bytes");

constexpr std::uint64_t kEmptySlot = ~std::uint64_t(0);  // voxel keys use 63 bits
constexpr int kTileBits = 6;                             // kTileVoxels = 1 << kTileBits
constexpr std::size_t kMergeBlockVoxels = 256;           // read per spilled tile in for_each
// Spilled tiles' bytes, after which the heap is trimmed (end_revolution).
constexpr std::size_t kTrimBytes = std::size_t(32) << 20;

// splitmix64's finaliser: the key's bits mixed for open addressing.
std::size_t mixed(std::uint64_t key) {
  std::uint64_t h = key;
  h = (h ^ (h >> 30)) * 0xBF58476D1CE4E5B9ull;
  h = (h ^ (h >> 27)) * 0x94D049BB133111EBull;
  return std::size_t(h ^ (h >> 31));
}

}  // namespace

VoxelStore::VoxelStore(const VoxelStoreConfig& config) : config_(config) {
  tile_cache_.fill({~std::uint32_t(0), 0});
  if (!config_.spill_directory.empty()) spill_into(config_.spill_directory);
}

void VoxelStore::spill_into(const std::filesystem::path& directory) {
  if (spill_.is_open()) throw std::logic_error("VoxelStore::spill_into: spills already");
  spill_ = SpillFile(directory, "the 3D map's spill file");
  config_.spill_directory = directory;
}

VoxelStore::Keys VoxelStore::keys_of(double x_m, double y_m, double z_m) const {
  const auto index = [&](double v) {
    // floor(), without the call to libm's (x86-64 before SSE4.1 has no instruction for it).
    const double scaled = v / config_.voxel_size_m;
    auto floored = std::int64_t(scaled);
    if (double(floored) > scaled) --floored;
    return std::uint64_t(floored + (1 << 20)) & 0x1FFFFF;
  };
  const std::uint64_t ix = index(x_m), iy = index(y_m);
  return {(ix << 42) | (iy << 21) | index(z_m),
          std::uint32_t(((ix >> kTileBits) << (21 - kTileBits)) | (iy >> kTileBits))};
}

void VoxelStore::add(double x_m, double y_m, double z_m, float intensity) {
  const Keys keys = keys_of(x_m, y_m, z_m);
  Pending& oldest = pending_[queued_ % kPrefetchPoints];
  if (queued_ >= kPrefetchPoints) put(oldest);
  if (queued_ == 0 || keys.voxel != pending_[(queued_ - 1) % kPrefetchPoints].keys.voxel)
    prefetch(keys);
  oldest = {keys, x_m, y_m, z_m, intensity};
  ++queued_;
}

void VoxelStore::prefetch(const Keys& keys) const {
  const auto& cached = tile_cache_[cache_entry(keys.tile)];
  if (cached.first != keys.tile) return;  // a tile not in the cache: no table to look into
  const std::vector<Slot>& slots = tiles_[cached.second].slots;
  if (!slots.empty()) __builtin_prefetch(&slots[mixed(keys.voxel) & (slots.size() - 1)]);
}

void VoxelStore::put_pending() {
  const std::size_t first = queued_ > kPrefetchPoints ? queued_ - kPrefetchPoints : 0;
  for (std::size_t k = first; k < queued_; ++k) put(pending_[k % kPrefetchPoints]);
  queued_ = 0;
}

void VoxelStore::put(const Pending& point) {
  const Keys& keys = point.keys;
  // Consecutive returns of a laser often fall in one voxel (half of KITTI's at 0.1 m).
  if (keys.voxel != last_.key) {
    Tile& tile = tile_of(keys.tile);
    const Voxel& found = voxel_at(tile, keys.voxel);
    last_ = {keys.voxel, std::size_t(&tile - tiles_.data()),
             std::size_t(&found - tile.voxels.data())};
  }
  Voxel& voxel = tiles_[last_.tile].voxels[last_.voxel];
  voxel.sum_x += point.x_m;
  voxel.sum_y += point.y_m;
  voxel.sum_z += point.z_m;
  voxel.intensity_sum += point.intensity;
  ++voxel.count;
}

VoxelStore::Tile& VoxelStore::tile_of(std::uint32_t tile_key) {
  // Consecutive points fall in a few tiles: a small direct-mapped cache before the hash map.
  auto& cached = tile_cache_[cache_entry(tile_key)];
  if (cached.first != tile_key) {
    const auto [it, inserted] = tile_index_.try_emplace(tile_key, std::uint32_t(tiles_.size()));
    if (inserted) tiles_.emplace_back();
    cached = {tile_key, it->second};
  }
  Tile& tile = tiles_[cached.second];
  tile.last_revolution = revolution_;
  return tile;
}

std::size_t VoxelStore::find_slot(const std::vector<Slot>& slots, std::uint64_t key) {
  const std::size_t mask = slots.size() - 1;
  std::size_t slot = mixed(key) & mask;
  while (slots[slot].key != key && slots[slot].key != kEmptySlot) slot = (slot + 1) & mask;
  return slot;
}

VoxelStore::Voxel& VoxelStore::voxel_at(Tile& tile, std::uint64_t key) {
  if (tile.slots.empty()) {
    tile.slots.assign(64, Slot{kEmptySlot, 0});
    tile.first_revolution = revolution_;
    count_resident(0, tile.slots.capacity() * sizeof(Slot));
  }
  const std::size_t slot = find_slot(tile.slots, key);
  if (tile.slots[slot].key == key) return tile.voxels[tile.slots[slot].voxel];

  if (created_ == std::numeric_limits<std::uint32_t>::max())
    throw std::length_error("the 3D map: more than 4.29e9 voxels made (use a larger --voxel)");
  const std::size_t before = bytes_of(tile.voxels, tile.slots);
  tile.voxels.push_back({.key = key, .order = created_++});
  if (tile.voxels.size() * 2 > tile.slots.size()) {  // load factor <= 1/2: short probes
    rebuild_slots(tile.voxels, tile.slots);
  } else {
    tile.slots[slot] = {key, std::uint32_t(tile.voxels.size() - 1)};
  }
  count_resident(before, bytes_of(tile.voxels, tile.slots));
  return tile.voxels.back();
}

void VoxelStore::rebuild_slots(const std::vector<Voxel>& voxels, std::vector<Slot>& slots) {
  std::size_t capacity = 64;
  while (capacity < voxels.size() * 2) capacity *= 2;
  slots.assign(capacity, Slot{kEmptySlot, 0});
  for (std::uint32_t v = 0; v < voxels.size(); ++v)
    slots[find_slot(slots, voxels[v].key)] = {voxels[v].key, v};
}

std::size_t VoxelStore::bytes_of(const std::vector<Voxel>& voxels, const std::vector<Slot>& slots) {
  return voxels.capacity() * sizeof(Voxel) + slots.capacity() * sizeof(Slot);
}

void VoxelStore::count_resident(std::size_t bytes_before, std::size_t bytes_after) {
  resident_bytes_ = resident_bytes_ - bytes_before + bytes_after;
  peak_resident_bytes_ = std::max(peak_resident_bytes_, resident_bytes_);
}

void VoxelStore::end_revolution() {
  put_pending();
  last_ = LastVoxel{};  // a tile touched next revolution is marked so (tile_of), and may spill
  const std::size_t held_before = resident_bytes_;
  if (spill_.is_open()) {
    for (Tile& tile : tiles_) {
      if (tile.slots.empty()) continue;
      const bool idle =
          revolution_ - tile.last_revolution >= std::uint64_t(config_.resident_revolutions);
      const bool old = revolution_ + 1 - tile.first_revolution >=
                       std::uint64_t(config_.max_resident_revolutions);
      if (!idle && !old) continue;
      spill(tile);
    }
  }
  // Freed tiles lie all over the heap; glibc returns their pages to the system only when asked.
  // Asking walks the whole heap (~3 ms) and hands back the other components' free scratch too,
  // which then faults back in: asked once the spilled tiles add up to kTrimBytes.
  if (resident_bytes_ < held_before) released_since_trim_ += held_before - resident_bytes_;
  if (released_since_trim_ >= kTrimBytes) {
    ::malloc_trim(0);
    released_since_trim_ = 0;
  }
  ++revolution_;
}

void VoxelStore::spill(Tile& tile) {
  if (tile.runs.size() + 1 >= kMergeRuns) {
    merge(tile);
    return;
  }
  tile.runs.push_back(append_run(tile.voxels));
  count_resident(bytes_of(tile.voxels, tile.slots), 0);
  std::vector<Voxel>().swap(tile.voxels);
  std::vector<Slot>().swap(tile.slots);
}

VoxelStore::Run VoxelStore::append_run(const std::vector<Voxel>& voxels) {
  return {spill_.append(voxels.data(), voxels.size() * sizeof(Voxel)),
          std::uint32_t(voxels.size())};
}

void VoxelStore::merge(Tile& tile) {
  // The runs, oldest first, then the voxels in memory: a voxel's parts summed in the order they
  // were made, the first part's order kept. Each part list is in the order of creation and
  // every part of a later list was made after those of an earlier one, so the merged voxels
  // are in the order of creation too.
  std::vector<Voxel> merged;
  std::vector<Slot> slots;
  rebuild_slots(merged, slots);
  std::size_t counted = 0;  // the merge's bytes, resident while it runs
  const auto recount = [&] {
    const std::size_t now = bytes_of(merged, slots);
    count_resident(counted, now);
    counted = now;
  };
  recount();
  const auto add_part = [&](const Voxel& part) {
    const std::size_t slot = find_slot(slots, part.key);
    if (slots[slot].key == part.key) {
      Voxel& voxel = merged[slots[slot].voxel];
      voxel.sum_x += part.sum_x;
      voxel.sum_y += part.sum_y;
      voxel.sum_z += part.sum_z;
      voxel.intensity_sum += part.intensity_sum;
      voxel.count += part.count;
      return;
    }
    merged.push_back(part);
    if (merged.size() * 2 > slots.size()) {
      rebuild_slots(merged, slots);
    } else {
      slots[slot] = {part.key, std::uint32_t(merged.size() - 1)};
    }
    recount();
  };
  std::vector<Voxel> block(kMergeBlockVoxels);
  for (const Run& run : tile.runs) {
    for (std::size_t done = 0; done < run.voxels;) {
      const std::size_t n = std::min(kMergeBlockVoxels, std::size_t(run.voxels) - done);
      read_spilled(run.offset + done * sizeof(Voxel), block.data(), n);
      for (std::size_t k = 0; k < n; ++k) add_part(block[k]);
      done += n;
    }
  }
  for (const Voxel& part : tile.voxels) add_part(part);
  // Runs exist only with a spill file: the merged voxels go there as the tile's one run.
  tile.runs = {append_run(merged)};
  count_resident(counted + bytes_of(tile.voxels, tile.slots), 0);
  std::vector<Voxel>().swap(tile.voxels);
  std::vector<Slot>().swap(tile.slots);
}

void VoxelStore::merge_all() {
  put_pending();
  last_ = LastVoxel{};
  for (Tile& tile : tiles_)
    if (tile.runs.size() > 1 || (!tile.runs.empty() && !tile.voxels.empty())) merge(tile);
}

std::size_t VoxelStore::voxels() {
  merge_all();
  std::size_t count = 0;
  for (const Tile& tile : tiles_)
    count += tile.runs.empty() ? tile.voxels.size() : tile.runs[0].voxels;
  return count;
}

void VoxelStore::read_spilled(std::uint64_t offset, Voxel* out, std::size_t count) const {
  spill_.read_at(offset, out, count * sizeof(Voxel));
}

void VoxelStore::for_each(const std::function<void(const Voxel&)>& visit) {
  merge_all();  // every tile now in memory or in one run
  // A k-way merge of the tiles by order of creation: each tile holds its voxels in that order.
  struct Cursor {
    const Tile* tile;
    std::vector<Voxel> block;  // spilled tiles: the next voxels read from the file
    std::size_t next = 0, read = 0;
    bool spilled() const { return !tile->runs.empty(); }
    const Voxel* data() const { return spilled() ? block.data() : tile->voxels.data(); }
    std::size_t size() const { return spilled() ? block.size() : tile->voxels.size(); }
  };
  std::vector<Cursor> cursors;
  cursors.reserve(tiles_.size());
  const auto refill = [&](Cursor& cursor) {
    if (!cursor.spilled() || cursor.next < cursor.block.size()) return;
    const Run& run = cursor.tile->runs.front();
    const std::size_t count = std::min(kMergeBlockVoxels, std::size_t(run.voxels) - cursor.read);
    cursor.block.resize(count);
    read_spilled(run.offset + cursor.read * sizeof(Voxel), cursor.block.data(), count);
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
  std::uint32_t order = 0;  // the parts' numbers have gaps where a voxel was split
  while (!heap.empty()) {
    Cursor& cursor = cursors[heap.top().second];
    heap.pop();
    Voxel voxel = cursor.data()[cursor.next++];
    voxel.order = order++;
    visit(voxel);
    refill(cursor);
    if (cursor.next < cursor.size())
      heap.emplace(cursor.data()[cursor.next].order, std::uint32_t(&cursor - cursors.data()));
  }
}

}  // namespace zenea::mapping
