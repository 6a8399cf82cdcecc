#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "sensor_model/calibration.hpp"
#include "sensor_model/packet_codec.hpp"
#include "sensor_model/pcap_io.hpp"
#include "tests/test_support.hpp"

namespace zenea {
namespace {

using ::testing::HasSubstr;

std::string capture(const char* name) {
  return "'" + test::shared_data(std::string("pcap_hdl32e_vlp16/") + name).string() + "'";
}

TEST(InfoCommand, SummarisesTheRealHdl32eCapture) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  const auto result =
      test::run_cli("info " + capture("veloview_monterey-first-100-packets_HDL-32E.pcap"));
  ASSERT_EQ(result.exit_code, 0) << result.output;
  // docs/pcap.md, "Real captures"; counts per class from the capture's README.
  EXPECT_THAT(result.output, HasSubstr("model: HDL-32E\n"));
  EXPECT_THAT(result.output, HasSubstr("return mode: strongest\n"));
  EXPECT_THAT(result.output, HasSubstr("records: 3001\n"));
  EXPECT_THAT(result.output, HasSubstr("data packets: 2702\n"));
  EXPECT_THAT(result.output, HasSubstr("position packets: 299\n"));
  EXPECT_THAT(result.output, HasSubstr("foreign packets: 0\n"));
  EXPECT_THAT(result.output, HasSubstr("revolutions: 17 (+2 partial)\n"));
  EXPECT_THAT(result.output, HasSubstr("points: 844738\n"));
  EXPECT_THAT(result.output, HasSubstr("rpm: 706.5\n"));
  EXPECT_THAT(result.output, HasSubstr("duration: 1.493545 s\n"));
  EXPECT_THAT(result.output, HasSubstr("dropped packets: 0 (in 0 gaps)\n"));
}

TEST(InfoCommand, ReportsTheStatusByteCalibrationOfAnHdl64eCapture) {
  const auto dir = test::scratch_dir();
  // A short HDL-64E stream without status bytes: counted with the default calibration.
  sensor::PcapWriter writer(dir / "bare.pcap");
  for (std::uint32_t i = 0; i < 400; ++i) {
    sensor::DataPacket packet;
    for (std::size_t b = 0; b < sensor::kBlocksPerPacket; ++b) {
      packet.blocks[b].block_id = b % 2 == 0 ? sensor::kUpperBlockId : sensor::kLowerBlockId;
      packet.blocks[b].rotation_raw = static_cast<std::uint16_t>((i * 104 + (b / 2) * 17) % 36000);
      for (auto& r : packet.blocks[b].returns) r = {5000, 50};
    }
    packet.stamp_us_since_hour = 288 * (i + 1);
    writer.write(sensor::encode_packet(packet));
  }
  writer.close();
  const auto result = test::run_cli("info '" + (dir / "bare.pcap").string() + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.output, HasSubstr("model: HDL-64E\n"));
  EXPECT_THAT(result.output, HasSubstr("data packets: 400\n"));
  EXPECT_THAT(result.output, HasSubstr("status-byte calibration: none"));
  EXPECT_THAT(result.output, HasSubstr("revolutions: 1 (+1 partial)\n"));
}

TEST(InfoCommand, BadInputFailsWithTheFileNamed) {
  const auto bad = test::source_dir("tests/data/pcap/truncated_record.pcap");
  const auto result = test::run_cli("info '" + bad.string() + "'");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("truncated_record.pcap: no Velodyne data packet"));
  EXPECT_THAT(result.output, HasSubstr("cut inside the record at byte offset 24"));
  const auto help = test::run_cli("info --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.output, HasSubstr("--calib"));
}

}  // namespace
}  // namespace zenea
