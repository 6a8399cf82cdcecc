// The compact ground truth against the full record of the same plaza drive: every stored field
// the same bits, the hit points recomputed close to the simulator's, the same bytes whatever
// order the packets are written in, at most 5 MB per second of drive, corrupt files named.

#include "sim/compact_truth.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <thread>

#include "sensor_model/errors.hpp"
#include "sim/ground_truth.hpp"
#include "sim/scenario.hpp"
#include "tests/test_support.hpp"

namespace zenea::sim {
namespace {

namespace fs = std::filesystem;

constexpr double kDriveSeconds = 0.35;  // ~1200 packets: two full chunks and a partial one

/// The plaza drive's full ground truth, simulated into `dir`.
fs::path full_truth(const fs::path& dir) {
  Scenario scenario = load_scenario(test::source_dir("scenarios/plaza_loop.yaml"));
  scenario.run.duration_s = kDriveSeconds;
  scenario.outputs.occupancy = false;
  scenario.outputs.top_view = false;
  run_scenario(scenario, dir / "drive");
  return dir / "drive" / "ground_truth.bin";
}

/// The full file rewritten compact, its packets handed over in `order` (runs of `run` packets).
void write_compact(const fs::path& full_path, const fs::path& out,
                   const std::vector<std::uint64_t>& order, std::uint64_t run) {
  const GroundTruthReader full(full_path);
  GroundTruthWriter writer(out, full.header(), GroundTruthFormat::kCompact,
                           &sensor::default_hdl64e_calibration());
  std::vector<char> records;
  for (const std::uint64_t first : order) {
    const std::uint64_t end = std::min(first + run, full.packet_count());
    records.resize((end - first) * writer.packet_bytes());
    for (std::uint64_t p = first; p < end; ++p)
      writer.encode(full.packet(p), records.data() + (p - first) * writer.packet_bytes());
    writer.write_encoded(first, records);
  }
  writer.close();
}

std::vector<std::uint64_t> runs_in_order(std::uint64_t packets, std::uint64_t run) {
  std::vector<std::uint64_t> order;
  for (std::uint64_t p = 0; p < packets; p += run) order.push_back(p);
  return order;
}

std::vector<char> bytes_of(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(CompactTruth, KeepsEveryStoredFieldAndRecomputesTheHitPoints) {
  const auto dir = test::scratch_dir();
  const fs::path full_path = full_truth(dir), compact = dir / "compact.bin";
  const GroundTruthReader full(full_path);
  write_compact(full_path, compact, runs_in_order(full.packet_count(), 1), 1);
  const GroundTruthReader reader(compact);
  ASSERT_EQ(reader.format(), GroundTruthFormat::kCompact);
  ASSERT_EQ(reader.packet_count(), full.packet_count());
  EXPECT_EQ(reader.header().returns_per_packet, full.header().returns_per_packet);
  double worst_sensor_m = 0.0, worst_world_m = 0.0;
  std::size_t surfaces = 0;
  for (std::uint64_t p = 0; p < full.packet_count(); ++p) {
    const PacketTruth a = full.packet(p), b = reader.packet(p);
    ASSERT_EQ(std::memcmp(&a.header, &b.header, sizeof a.header), 0) << "packet " << p;
    ASSERT_EQ(
        std::memcmp(a.firings.data(), b.firings.data(), a.firings.size() * sizeof(FiringPose)), 0);
    ASSERT_EQ(std::memcmp(&a.next_firing, &b.next_firing, sizeof(FiringPose)), 0);
    for (std::size_t i = 0; i < a.returns.size(); ++i) {
      const ReturnTruth &x = a.returns[i], &y = b.returns[i];
      ASSERT_EQ(x.reason, y.reason);
      ASSERT_EQ(x.flags, y.flags);
      ASSERT_EQ(x.semantic, y.semantic);
      ASSERT_EQ(x.material, y.material);
      ASSERT_EQ(x.object, y.object);
      ASSERT_EQ(std::memcmp(&x.true_range_m, &y.true_range_m, sizeof(float)), 0);
      ASSERT_EQ(x.time_offset_s, y.time_offset_s);
      ASSERT_TRUE(std::isnan(y.incidence_rad));
      if (!std::isfinite(x.true_range_m)) {
        ASSERT_TRUE(std::isnan(y.hit_sensor_m[0]));
        continue;
      }
      ++surfaces;
      for (int k = 0; k < 3; ++k) {
        worst_sensor_m =
            std::max<double>(worst_sensor_m, std::abs(x.hit_sensor_m[k] - y.hit_sensor_m[k]));
        worst_world_m =
            std::max<double>(worst_world_m, std::abs(x.hit_world_m[k] - y.hit_world_m[k]));
      }
    }
  }
  EXPECT_GT(surfaces, full.packet_count() * 100);
  // The simulator's ray and the recomputed point meet on the same locus: float rounding apart.
  EXPECT_LT(worst_sensor_m, 1e-4);
  EXPECT_LT(worst_world_m, 1e-4);
}

TEST(CompactTruth, SameBytesWhateverOrderThePacketsComeIn) {
  const auto dir = test::scratch_dir();
  const fs::path full_path = full_truth(dir);
  const std::uint64_t packets = GroundTruthReader(full_path).packet_count();
  write_compact(full_path, dir / "in_order.bin", runs_in_order(packets, 37), 37);
  auto shuffled = runs_in_order(packets, 37);
  std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937(5));
  write_compact(full_path, dir / "shuffled.bin", shuffled, 37);
  EXPECT_EQ(bytes_of(dir / "in_order.bin"), bytes_of(dir / "shuffled.bin"));

  // From two threads at once, as the simulator's workers write.
  {
    const GroundTruthReader full(full_path);
    GroundTruthWriter writer(dir / "threads.bin", full.header(), GroundTruthFormat::kCompact,
                             &sensor::default_hdl64e_calibration());
    auto work = [&](std::uint64_t parity) {
      const GroundTruthReader mine(full_path);
      std::vector<char> record(writer.packet_bytes());
      for (std::uint64_t p = parity; p < packets; p += 2) {
        writer.encode(mine.packet(p), record.data());
        writer.write_encoded(p, record);
      }
    };
    std::thread odd(work, 1);
    work(0);
    odd.join();
    writer.close();
  }
  EXPECT_EQ(bytes_of(dir / "in_order.bin"), bytes_of(dir / "threads.bin"));
}

TEST(CompactTruth, AtMostFiveMegabytesPerSecondOfDrive) {
  const auto dir = test::scratch_dir();
  const fs::path full_path = full_truth(dir), compact = dir / "compact.bin";
  write_compact(full_path, compact, runs_in_order(GroundTruthReader(full_path).packet_count(), 64),
                64);
  const double per_second = static_cast<double>(fs::file_size(compact)) / kDriveSeconds;
  EXPECT_LT(per_second, 5e6);
  EXPECT_LT(static_cast<double>(fs::file_size(compact)),
            0.15 * static_cast<double>(fs::file_size(full_path)));
}

TEST(CompactTruth, WritingItNeedsTheCalibration) {
  EXPECT_THROW(GroundTruthWriter(test::scratch_dir() / "t.bin", GroundTruthFileHeader{},
                                 GroundTruthFormat::kCompact, nullptr),
               ConfigError);
}

std::string open_error(const fs::path& path) {
  try {
    GroundTruthReader reader(path);
    for (std::uint64_t p = 0; p < reader.packet_count(); ++p) reader.packet(p);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(CompactTruth, CorruptFilesAreNamed) {
  const auto dir = test::scratch_dir();
  const fs::path full_path = full_truth(dir);
  write_compact(full_path, dir / "good.bin",
                runs_in_order(GroundTruthReader(full_path).packet_count(), 64), 64);
  const auto good = bytes_of(dir / "good.bin");
  auto write = [&](const std::string& name, std::vector<char> bytes) {
    std::ofstream(dir / name, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
    return dir / name;
  };
  const auto truncated = write("truncated.bin", {good.begin(), good.begin() + good.size() / 2});
  EXPECT_NE(open_error(truncated).find("truncated.bin"), std::string::npos);
  EXPECT_NE(open_error(truncated).find("truncated or unfinished"), std::string::npos);
  auto flipped = good;
  for (std::size_t i = 0; i < 64; ++i) flipped[good.size() / 2 + i] ^= 0x5A;  // inside a chunk
  const auto corrupt = open_error(write("corrupt.bin", flipped));
  EXPECT_NE(corrupt.find("corrupt.bin: chunk"), std::string::npos) << corrupt;
  auto huge = good;
  const std::uint64_t packets = 1ULL << 40;
  std::memcpy(huge.data() + 24, &packets, sizeof packets);
  EXPECT_NE(open_error(write("huge.bin", huge)).find("huge.bin"), std::string::npos);
}

}  // namespace
}  // namespace zenea::sim
