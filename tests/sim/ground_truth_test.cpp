#include "sim/ground_truth.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <fstream>
#include <iterator>
#include <numbers>

#include "sensor_model/errors.hpp"
#include "sim/lidar_simulator.hpp"
#include "tests/sim/analytic_scenes.hpp"
#include "tests/test_support.hpp"

namespace zenea::sim {
namespace {

using test::calibration;

std::vector<std::uint8_t> read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// An independent decoder written from the format reference's formulas (section 2.5, ROS
// rawdata.cc), sharing no code with the sensor model: pcap records -> 1206-byte payloads ->
// points in the ROS frame, single-precision as ROS computes them.
struct ReferencePoint {
  int laser = 0;
  std::size_t packet = 0, block = 0;
  float x = 0, y = 0, z = 0;
};

std::uint16_t u16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | p[1] << 8); }
std::uint32_t u32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0] | p[1] << 8 | p[2] << 16) | std::uint32_t{p[3]} << 24;
}

std::vector<ReferencePoint> reference_decode(const std::vector<std::uint8_t>& pcap,
                                             const sensor::Calibration& cal) {
  std::vector<ReferencePoint> points;
  std::size_t offset = 24, packet = 0;  // pcap global header
  while (offset + 16 <= pcap.size()) {
    const std::uint32_t length = u32(&pcap[offset + 8]);
    const std::uint8_t* payload = &pcap[offset + 16 + 42];  // Ethernet + IPv4 + UDP
    for (std::size_t b = 0; b < 12; ++b) {
      const std::uint8_t* block = payload + 100 * b;
      const int base = u16(block) == 0xDDFF ? 32 : 0;
      const int rot = u16(block + 2);
      const float angle = static_cast<float>(rot) * 0.01f * std::numbers::pi_v<float> / 180.0f;
      const float cos_tab = std::cos(angle), sin_tab = std::sin(angle);
      for (int j = 0; j < 32; ++j) {
        const std::uint16_t raw = u16(block + 4 + 3 * j);
        if (raw == 0) continue;
        const int laser = base + j;
        const auto& c = cal.lasers[laser];
        const float dist_c = static_cast<float>(c.dist_correction_m);
        const float dist_x = static_cast<float>(c.dist_correction_x_m);
        const float dist_y = static_cast<float>(c.dist_correction_y_m);
        const float rc = static_cast<float>(c.rot_correction_rad);
        const float vc = static_cast<float>(c.vert_correction_rad);
        const float vo = static_cast<float>(c.vert_offset_correction_m);
        const float ho = static_cast<float>(c.horiz_offset_correction_m);
        const float distance = static_cast<float>(raw) * 0.002f + dist_c;
        const float cos_rot = cos_tab * std::cos(rc) + sin_tab * std::sin(rc);
        const float sin_rot = sin_tab * std::cos(rc) - cos_tab * std::sin(rc);
        const float cv = std::cos(vc), sv = std::sin(vc);
        const float xy = distance * cv - vo * sv;
        const float xx = std::fabs(xy * sin_rot - ho * cos_rot);
        const float yy = std::fabs(xy * cos_rot + ho * sin_rot);
        float dcx = 0, dcy = 0;
        if (c.two_pt_correction_available) {
          dcx = (dist_c - dist_x) * (xx - 2.4f) / (25.04f - 2.4f) + dist_x - dist_c;
          dcy = (dist_c - dist_y) * (yy - 1.93f) / (25.04f - 1.93f) + dist_y - dist_c;
        }
        const float x = ((distance + dcx) * cv - vo * sv) * sin_rot - ho * cos_rot;
        const float y = ((distance + dcy) * cv - vo * sv) * cos_rot + ho * sin_rot;
        const float z = (distance + dcy) * sv + vo * cv;
        points.push_back({laser, packet, b, y, -x, z});  // Velodyne-native -> ROS
      }
    }
    offset += 16 + length;
    ++packet;
  }
  return points;
}

sensor::Trajectory drive() {
  sensor::Trajectory trajectory;
  for (int k = 0; k <= 20; ++k) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(10.0 * 0.01 * k - 4.0, 0.5 * std::sin(k * 0.3), 0.0);
    T.linear() =
        Eigen::AngleAxisd(0.2 * std::sin(0.2 * k), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    trajectory.append({0.01 * k, T});
  }
  return trajectory;
}

scenes::Scene street() {
  scenes::Scene scene = test::box_room({-40, -12, -1.9}, {40, 14, 9});
  scene.materials.push_back({"sign", 0.5, true});
  test::add_plane(scene, {6, -4, 0.5}, {-1, 0.3, 0}, 1.5, 1,
                  scenes::SemanticClass::kStreetFurniture);
  scene.meshes.push_back(test::icosphere(1.0, 3));
  scene.objects.push_back({"ball", scenes::SemanticClass::kOther, false});
  for (int k = 0; k < 3; ++k) {  // an instanced mesh
    scenes::Instance instance;
    instance.mesh = static_cast<std::uint32_t>(scene.meshes.size() - 1);
    instance.object = static_cast<std::uint32_t>(scene.objects.size() - 1);
    instance.T_world_mesh.translation() = Eigen::Vector3d(-8.0 + 8.0 * k, 5.0, -0.9);
    scene.instances.push_back(instance);
  }
  return scene;
}

TEST(GroundTruth, ReferenceDecoderGivesTheGroundTruthPoints) {
  const scenes::Scene scene = street();
  SimulatorConfig config = test::exact_config();
  const LidarSimulator simulator(scene, calibration(), config);
  const auto dir = test::scratch_dir();
  const SimulationReport report =
      simulate_to_directory(simulator, drive(), std::vector<TimeWindow>{{0.0, 0.05}}, dir);
  const GroundTruthReader truth(dir / "ground_truth.bin");
  ASSERT_EQ(truth.packet_count(), report.packets);
  const auto points = reference_decode(read_bytes(dir / "capture.pcap"), calibration());
  ASSERT_EQ(points.size(), report.returns_by_reason[0]);  // every return and nothing else
  std::size_t index = 0;
  std::uint64_t last_packet = ~0ull;
  PacketTruth packet;
  for (const auto& p : points) {
    if (p.packet != last_packet) packet = truth.packet(last_packet = p.packet);
    const ReturnTruth& t = packet.returns[(p.block / 2) * 64 + p.laser];
    ASSERT_EQ(t.reason, ReturnReason::kReturned) << "point " << index;
    const Eigen::Vector3d decoded(p.x, p.y, p.z);
    const Eigen::Vector3d expected(t.hit_sensor_m[0], t.hit_sensor_m[1], t.hit_sensor_m[2]);
    ASSERT_LE((decoded - expected).norm(), 1.05e-3 + 4e-6 * expected.norm() + 2e-5)
        << "point " << index << " laser " << p.laser;
    ++index;
  }
}

TEST(GroundTruth, SameSeedSameBytesAtOneAndTwoThreads) {
  const scenes::Scene scene = street();
  std::vector<std::vector<std::uint8_t>> pcaps, truths, poses;
  for (int threads : {1, 2}) {
    SimulatorConfig config;
    config.threads = threads;
    config.seed = 42;
    config.sub_rays = 4;
    config.return_mode = sensor::ReturnMode::kDual;
    config.intensity.dropout_probability = 0.01;
    const LidarSimulator simulator(scene, calibration(), config);
    const auto dir = test::scratch_dir() / std::to_string(threads);
    simulate_to_directory(simulator, drive(), std::vector<TimeWindow>{{0.0, 0.06}}, dir);
    pcaps.push_back(read_bytes(dir / "capture.pcap"));
    truths.push_back(read_bytes(dir / "ground_truth.bin"));
    poses.push_back(read_bytes(dir / "poses_tum.txt"));
  }
  ASSERT_GT(pcaps[0].size(), 100000u);
  EXPECT_TRUE(pcaps[0] == pcaps[1]);
  EXPECT_TRUE(truths[0] == truths[1]);
  EXPECT_TRUE(poses[0] == poses[1]);
}

TEST(GroundTruth, ReaderGivesBackTheSimulatorsRecords) {
  // The file keeps 28 bytes per return; the reader derives position, firing time and world point.
  const scenes::Scene scene = street();
  for (const auto mode : {sensor::ReturnMode::kStrongest, sensor::ReturnMode::kDual}) {
    SimulatorConfig config;
    config.return_mode = mode;
    const LidarSimulator simulator(scene, calibration(), config);
    const auto dir = test::scratch_dir();
    simulate_to_directory(simulator, drive(), std::vector<TimeWindow>{{0.0, 0.02}}, dir);
    const auto packets = test::simulate(simulator, drive(), 0.02);
    const GroundTruthReader reader(dir / "ground_truth.bin");
    ASSERT_EQ(reader.packet_count(), packets.size());
    std::size_t surfaces = 0;
    for (std::size_t p = 0; p < packets.size(); ++p) {
      const PacketTruth read = reader.packet(p);
      const PacketTruth& simulated = packets[p].truth;
      ASSERT_EQ(read.header.stamp_s, simulated.header.stamp_s);
      ASSERT_EQ(read.firings.size(), simulated.firings.size());
      ASSERT_EQ(read.next_firing.stamp_s, simulated.next_firing.stamp_s);
      ASSERT_EQ(read.returns.size(), simulated.returns.size());
      for (std::size_t i = 0; i < read.returns.size(); ++i) {
        const ReturnTruth& a = read.returns[i];
        const ReturnTruth& b = simulated.returns[i];
        ASSERT_EQ(a.firing, b.firing);
        ASSERT_EQ(a.laser, b.laser);
        ASSERT_EQ(a.return_index, b.return_index);
        ASSERT_EQ(a.reason, b.reason);
        ASSERT_EQ(a.flags, b.flags);
        ASSERT_EQ(a.semantic, b.semantic);
        ASSERT_EQ(a.material, b.material);
        ASSERT_EQ(a.object, b.object);
        ASSERT_EQ(a.time_offset_s, b.time_offset_s);
        if (b.object == kNoObject) {
          ASSERT_TRUE(std::isnan(a.hit_world_m[0]) && std::isnan(a.true_range_m));
          continue;
        }
        ++surfaces;
        ASSERT_EQ(a.true_range_m, b.true_range_m);
        ASSERT_EQ(a.incidence_rad, b.incidence_rad);
        ASSERT_EQ(a.hit_sensor_m, b.hit_sensor_m);
        // The world point from the float sensor point and the stored poses: float rounding.
        for (int k = 0; k < 3; ++k)
          ASSERT_NEAR(a.hit_world_m[k], b.hit_world_m[k], 2e-5) << "return " << i;
      }
    }
    EXPECT_GT(surfaces, 10000u);
  }
}

TEST(GroundTruth, WriterPutsChunksInTheirPlaceInAnyOrder) {
  const LidarSimulator simulator(street(), calibration());
  const auto packets = test::simulate(simulator, drive(), 0.01);
  ASSERT_EQ(packets.size(), 34u);
  const std::span<const SimulatedPacket> all(packets);
  const auto dir = test::scratch_dir();
  const GroundTruthFileHeader header;
  GroundTruthWriter in_order(dir / "in_order.bin", header);
  for (const auto& packet : packets) in_order.write(packet.truth);
  in_order.close();
  // As the simulator's workers would: chunks of 16 packets, the last first.
  GroundTruthWriter chunked(dir / "chunked.bin", header);
  write_truth_chunk(chunked, 32, all.subspan(32));
  write_truth_chunk(chunked, 16, all.subspan(16, 16));
  write_truth_chunk(chunked, 0, all.first(16));
  chunked.close();
  EXPECT_TRUE(read_bytes(dir / "in_order.bin") == read_bytes(dir / "chunked.bin"));

  // A missing chunk: no file, an error naming it.
  {
    GroundTruthWriter gap(dir / "gap.bin", header);
    write_truth_chunk(gap, 0, all.first(16));
    write_truth_chunk(gap, 32, all.subspan(32));
    try {
      gap.close();
      FAIL() << "a file with missing packets was closed";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("gap.bin"), std::string::npos) << e.what();
    }
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "gap.bin"));
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(entry.path().string().find(".tmp-"), std::string::npos) << entry.path();
}

TEST(GroundTruth, ReaderRoundTripCsvAndCorruptFiles) {
  const scenes::Scene scene = street();
  const LidarSimulator simulator(scene, calibration(), test::exact_config());
  const auto dir = test::scratch_dir();
  OutputOptions options;
  options.ground_truth_csv = true;
  simulate_to_directory(simulator, drive(), std::vector<TimeWindow>{{0.0, 0.01}}, dir, options);
  const GroundTruthReader reader(dir / "ground_truth.bin");
  ASSERT_EQ(reader.packet_count(), 34u);
  const PacketTruth last = reader.packet(33);
  EXPECT_EQ(last.header.packet_index, 33u);
  EXPECT_EQ(last.firings.size(), 6u);
  EXPECT_NEAR(last.firings[5].stamp_s - last.firings[0].stamp_s, 5 * 48e-6, 1e-9);
  const std::string csv = test::read_text(dir / "ground_truth.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 34 * 384);
  EXPECT_NE(csv.find(",retroreflective\n"), std::string::npos);

  // Truncated and foreign files are rejected with the file name.
  auto bytes = read_bytes(dir / "ground_truth.bin");
  const auto cut = dir / "cut.bin";
  std::ofstream(cut, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), 5000);
  EXPECT_THROW(GroundTruthReader{cut}, InputError);
  bytes[0] = 'X';
  const auto bad = dir / "bad.bin";
  std::ofstream(bad, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
  try {
    GroundTruthReader{bad};
    FAIL() << "bad magic accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.bin"), std::string::npos);
  }
  EXPECT_THROW(GroundTruthReader{dir / "missing.bin"}, InputError);
  // A packet count too large for the file (here so large that count x record size overflows).
  bytes[0] = 'Z';
  const std::uint64_t huge = (std::uint64_t{1} << 63) + 3;
  std::memcpy(bytes.data() + offsetof(GroundTruthFileHeader, packet_count), &huge, sizeof huge);
  const auto counted = dir / "counted.bin";
  std::ofstream(counted, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
  EXPECT_THAT([&] { GroundTruthReader{counted}; },
              ::testing::ThrowsMessage<InputError>(::testing::HasSubstr(
                  "counted.bin: " + std::to_string(bytes.size()) + " bytes, too few for the")));

  // KITTI poses: one per revolution start (the first firing, then each encoder wrap).
  const std::string kitti = test::read_text(dir / "poses_kitti.txt");
  EXPECT_EQ(std::count(kitti.begin(), kitti.end(), '\n'), 1);
}

}  // namespace
}  // namespace zenea::sim
