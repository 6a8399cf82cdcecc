#include "mapping/voxel_store.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tests/test_support.hpp"

namespace zenea::mapping {
namespace {

// One revolution's worth of points: 5,000 returns within 30 m of a vehicle at (x_m, y_m),
// on the ground and on walls up to 4 m, from a fixed seed.
void add_revolution(VoxelStore& store, double x_m, double y_m, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int k = 0; k < 5000; ++k) {
    const double range = 30.0 * std::sqrt(unit(random)), azimuth = 6.283185307 * unit(random);
    const double z = k % 3 == 0 ? 4.0 * unit(random) : 0.01 * unit(random);
    store.add(x_m + range * std::cos(azimuth), y_m + range * std::sin(azimuth), z, float(k % 256));
  }
  store.end_revolution();
}

// A drive along x at 2 m per revolution.
std::size_t peak_bytes_of_drive(int revolutions, const std::filesystem::path& spill) {
  VoxelStore store({.voxel_size_m = 0.1, .spill_directory = spill, .resident_revolutions = 10});
  for (int r = 0; r < revolutions; ++r) add_revolution(store, 2.0 * r, 0.0, unsigned(r));
  return store.peak_resident_bytes();
}

TEST(VoxelStore, MemoryDoesNotGrowWithTheDrive) {
  const auto spill = test::scratch_dir();
  const std::size_t short_drive = peak_bytes_of_drive(40, spill);
  const std::size_t long_drive = peak_bytes_of_drive(120, spill);
  EXPECT_LE(double(long_drive), 1.1 * double(short_drive))
      << "peak " << short_drive << " bytes over 40 revolutions, " << long_drive << " over 120";
  // Held in memory, the map grows with the drive: the test tells the two apart.
  EXPECT_GT(double(peak_bytes_of_drive(120, {})), 2.0 * double(peak_bytes_of_drive(40, {})));
  EXPECT_TRUE(std::filesystem::is_empty(spill));  // the spill file has no name
}

// Three laps of a circle of 40 m radius, 60 revolutions a lap: the tiles of every lap are
// come back to, each time with new voxels (the points fall elsewhere), as a drifting pose
// smears a second lap.
std::size_t peak_bytes_of_laps(int laps, const std::filesystem::path& spill) {
  VoxelStore store({.voxel_size_m = 0.1, .spill_directory = spill, .resident_revolutions = 10});
  for (int r = 0; r < 60 * laps; ++r) {
    const double angle = 6.283185307 * r / 60.0;
    add_revolution(store, 40.0 * std::cos(angle), 40.0 * std::sin(angle), unsigned(r));
  }
  return store.peak_resident_bytes();
}

TEST(VoxelStore, MemoryDoesNotGrowWhenTheDriveComesBackToItsTiles) {
  const auto spill = test::scratch_dir();
  const std::size_t one_lap = peak_bytes_of_laps(1, spill);
  const std::size_t three_laps = peak_bytes_of_laps(3, spill);
  EXPECT_LE(double(three_laps), 1.1 * double(one_lap))
      << "peak " << one_lap << " bytes over one lap, " << three_laps << " over three";
}

std::vector<VoxelStore::Voxel> voxels_of(VoxelStore& store) {
  std::vector<VoxelStore::Voxel> voxels;
  store.for_each([&](const VoxelStore::Voxel& voxel) { voxels.push_back(voxel); });
  return voxels;
}

// The same voxels in the same order as the store that kept everything in memory; a voxel split
// over spilled runs is a sum of partial sums, which may round differently in the last bits.
void expect_same_voxels(VoxelStore& spilling, VoxelStore& in_memory) {
  const auto expected = voxels_of(in_memory);
  const auto voxels = voxels_of(spilling);
  ASSERT_EQ(voxels.size(), expected.size());
  ASSERT_EQ(voxels.size(), in_memory.voxels());
  ASSERT_EQ(voxels.size(), spilling.voxels());
  for (std::size_t k = 0; k < voxels.size(); ++k) {
    ASSERT_EQ(voxels[k].order, k);
    ASSERT_EQ(voxels[k].key, expected[k].key) << k;
    ASSERT_EQ(voxels[k].count, expected[k].count) << k;
    for (const auto sum : {&VoxelStore::Voxel::sum_x, &VoxelStore::Voxel::sum_y,
                           &VoxelStore::Voxel::sum_z, &VoxelStore::Voxel::intensity_sum})
      ASSERT_NEAR(voxels[k].*sum, expected[k].*sum, 1e-9 * (1.0 + std::abs(expected[k].*sum))) << k;
  }
}

TEST(VoxelStore, SpilledTilesComeBackAsTheyWereInTheOrderOfCreation) {
  // Out 100 m and back: the tiles left behind are spilled, then read back and added to again.
  VoxelStore spilling(
      {.voxel_size_m = 0.1, .spill_directory = test::scratch_dir(), .resident_revolutions = 3});
  VoxelStore in_memory({.voxel_size_m = 0.1, .spill_directory = {}});
  for (int r = 0; r < 100; ++r) {
    const double x_m = r < 50 ? 2.0 * r : 2.0 * (100 - r);
    add_revolution(spilling, x_m, 0.5 * r, unsigned(r));
    add_revolution(in_memory, x_m, 0.5 * r, unsigned(r));
  }
  EXPECT_LT(spilling.resident_bytes(), in_memory.resident_bytes() / 2);
  expect_same_voxels(spilling, in_memory);
}

TEST(VoxelStore, AVehicleAtRestIsSpilledByAgeAndItsRunsMerged) {
  VoxelStore spilling({.voxel_size_m = 0.1,
                       .spill_directory = test::scratch_dir(),
                       .resident_revolutions = 10,
                       .max_resident_revolutions = 3});
  VoxelStore in_memory({.voxel_size_m = 0.1, .spill_directory = {}});
  // 40 revolutions at rest: a run every 3, merged at the 8th, then more runs on the merged one.
  for (int r = 0; r < 40; ++r) {
    add_revolution(spilling, 0.0, 0.0, unsigned(r));
    add_revolution(in_memory, 0.0, 0.0, unsigned(r));
  }
  EXPECT_LT(spilling.peak_resident_bytes(), in_memory.resident_bytes() / 3);
  expect_same_voxels(spilling, in_memory);
}

// add() holds the last few points back (their voxels' slots are prefetched meanwhile): the
// readers put them in first, so the map holds every point added, however few.
TEST(VoxelStore, ReadersHoldEveryPointAddedSinceTheLastRevolution) {
  for (const int points : {1, 5, 8, 9, 30}) {
    VoxelStore store(VoxelStoreConfig{});  // 0.1 m voxels, in memory
    // Pairs of points in one voxel, the pairs 0.5 m apart: points / 2 + points % 2 voxels.
    for (int k = 0; k < points; ++k)
      store.add(0.5 * (k / 2) + 0.02 + 0.01 * (k % 2), 0.05, 0.05, 10.0f);
    EXPECT_EQ(store.voxels(), std::size_t(points / 2 + points % 2)) << points << " points";
    std::uint32_t counted = 0;
    store.for_each([&](const VoxelStore::Voxel& voxel) { counted += voxel.count; });
    EXPECT_EQ(counted, std::uint32_t(points)) << points << " points";
  }
}

}  // namespace
}  // namespace zenea::mapping
