// Decoding throughput: HDL-64E packets (bytes) -> points in the ROS frame with the shipped
// calibration, on one core. Target: >= 50 million points per second (issue 2).
// Run: build/tests/benchmark/zenea_decode_benchmark --benchmark_repetitions=5

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "sensor_model/calibration.hpp"
#include "sensor_model/packet_codec.hpp"
#include "sensor_model/point_conversion.hpp"

namespace {

using namespace zenea::sensor;

// One revolution at 600 RPM (348 packets) of returns between 2 and 80 m; no zero distances,
// so every one of the 384 returns per packet becomes a point (the worst case).
std::vector<PacketBytes> revolution(bool dual) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> distance(1000, 40000);
  std::vector<PacketBytes> packets;
  std::uint16_t rotation = 0;
  for (int n = 0; n < 348; ++n) {
    DataPacket packet;
    for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
      FiringBlock& block = packet.blocks[b];
      block.block_id = b % 2 == 0 ? kUpperBlockId : kLowerBlockId;
      const std::size_t per_firing = dual ? 4 : 2;
      if (b % per_firing == 0 && !(n == 0 && b == 0)) {
        rotation = static_cast<std::uint16_t>((rotation + 17) % 36000);
      }
      block.rotation_raw = rotation;
      for (auto& r : block.returns) {
        r.distance_raw = static_cast<std::uint16_t>(distance(rng));
        r.intensity_raw = static_cast<std::uint8_t>(rng());
      }
    }
    packet.stamp_us_since_hour = static_cast<std::uint32_t>(288 * n);
    packets.push_back(encode_packet(packet));
  }
  return packets;
}

void decode_revolutions(benchmark::State& state, bool dual) {
  const std::vector<PacketBytes> packets = revolution(dual);
  const PointConverter converter(default_hdl64e_calibration());
  std::vector<Point> points;
  points.reserve(packets.size() * 384);
  std::size_t total = 0;
  for (auto _ : state) {
    points.clear();
    for (const PacketBytes& bytes : packets) {
      const DataPacket packet = decode_packet(bytes);
      converter.convert_packet(packet, packet.stamp_us_since_hour * 1e-6, points);
    }
    benchmark::DoNotOptimize(points.data());
    total += points.size();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(total));
  state.counters["points_per_s"] =
      benchmark::Counter(static_cast<double>(total), benchmark::Counter::kIsRate);
}

void BM_DecodeHdl64eSingleReturn(benchmark::State& state) { decode_revolutions(state, false); }
void BM_DecodeHdl64eDualReturn(benchmark::State& state) { decode_revolutions(state, true); }
BENCHMARK(BM_DecodeHdl64eSingleReturn)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DecodeHdl64eDualReturn)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
