#include "sensor_model/pcap_io.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pcap/pcap.h>

#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "sensor_model/errors.hpp"
#include "sensor_model/packet_codec.hpp"
#include "tests/test_support.hpp"

namespace zenea::sensor {
namespace {

using ::testing::HasSubstr;

using test::kHdl32eCapture;
using test::kVlp16Capture;

std::filesystem::path bad(const std::string& name) {
  return test::source_dir("tests/data/pcap/" + name);
}

struct RawRecord {
  std::vector<std::uint8_t> frame;
  std::int64_t stamp_us = 0;
};

// The frames of a file as libpcap sees them, independently of PcapReader.
std::vector<RawRecord> raw_records(const std::filesystem::path& path) {
  char error[PCAP_ERRBUF_SIZE] = {};
  pcap_t* pcap = pcap_open_offline(path.c_str(), error);
  EXPECT_NE(pcap, nullptr) << error;
  std::vector<RawRecord> records;
  if (pcap == nullptr) return records;
  pcap_pkthdr* header = nullptr;
  const u_char* data = nullptr;
  while (pcap_next_ex(pcap, &header, &data) == 1) {
    records.push_back({{data, data + header->caplen},
                       std::int64_t{header->ts.tv_sec} * 1'000'000 + header->ts.tv_usec});
  }
  pcap_close(pcap);
  return records;
}

std::vector<CapturedPacket> read_all(PcapReader& reader) {
  std::vector<CapturedPacket> packets;
  CapturedPacket packet;
  while (reader.next(packet)) packets.push_back(packet);
  return packets;
}

std::string error_of(const std::filesystem::path& path, bool strict = false) {
  try {
    PcapReaderConfig config;
    config.strict = strict;
    PcapReader reader(path, config);
    CapturedPacket packet;
    while (reader.next(packet)) {
    }
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(PcapReader, RealCapturesYieldTheDocumentedPacketCounts) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  // Counts from the captures' README (../shared/data/pcap_hdl32e_vlp16/README.md, by tshark).
  struct Expected {
    const char* file;
    std::uint64_t data, position;
  };
  for (const Expected& e :
       {Expected{kHdl32eCapture, 2702, 299}, Expected{kVlp16Capture, 1902, 367}}) {
    PcapReader reader(test::shared_data(e.file));
    const auto packets = read_all(reader);
    EXPECT_EQ(packets.size(), e.data) << e.file;
    EXPECT_EQ(reader.stats().data_packets, e.data);
    EXPECT_EQ(reader.stats().position_packets, e.position);
    EXPECT_EQ(reader.stats().records, e.data + e.position);
    EXPECT_EQ(reader.stats().foreign_packets, 0u);
    EXPECT_EQ(reader.stats().truncated_frames, 0u);
    EXPECT_EQ(reader.bytes_read(), reader.file_size());
  }
}

TEST(PcapReader, EveryRealDataPacketDecodesAndReencodesByteExact) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  for (const char* file : {kHdl32eCapture, kVlp16Capture}) {
    PcapReader reader(test::shared_data(file));
    std::size_t packets = 0;
    CapturedPacket packet;
    while (reader.next(packet)) {
      ASSERT_EQ(encode_packet(decode_packet(packet.payload)), packet.payload)
          << file << " record " << packet.record_index;
      ++packets;
    }
    EXPECT_EQ(packets, reader.stats().data_packets);
    EXPECT_GT(packets, 1000u);
  }
}

TEST(PcapReader, PayloadsAndStampsMatchTheRawFrames) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  const auto path = test::shared_data(kHdl32eCapture);
  const auto raw = raw_records(path);
  PcapReader reader(path);
  const auto packets = read_all(reader);
  ASSERT_FALSE(packets.empty());
  for (const auto& packet : packets) {
    const RawRecord& record = raw.at(packet.record_index);
    ASSERT_EQ(record.frame.size(), kFrameBytes);
    EXPECT_TRUE(
        std::equal(packet.payload.begin(), packet.payload.end(), record.frame.begin() + 42));
    EXPECT_EQ(packet.record_stamp_ns, record.stamp_us * 1000);
  }
  EXPECT_EQ(packets.front().source_ip, (Ipv4Address{192, 168, 1, 201}));
  EXPECT_EQ(packets.front().destination_ip, (Ipv4Address{255, 255, 255, 255}));
  EXPECT_EQ(packets.front().source_mac, (MacAddress{0x60, 0x76, 0x88, 0x20, 0x12, 0x6e}));
}

TEST(PcapReader, ReadsPcapngLikeClassicPcap) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  if (std::system("which editcap > /dev/null 2>&1") != 0) GTEST_SKIP() << "editcap not installed";
  const auto dir = test::scratch_dir();
  const auto pcapng = dir / "vlp16.pcapng";
  const std::string command = "editcap -F pcapng '" + test::shared_data(kVlp16Capture).string() +
                              "' '" + pcapng.string() + "' > /dev/null 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0);
  {
    std::ifstream in(pcapng, std::ios::binary);
    char magic[4] = {};
    in.read(magic, 4);
    ASSERT_EQ(std::string(magic, 4), std::string("\x0a\x0d\x0d\x0a", 4)) << "not a pcapng";
  }
  PcapReader classic(test::shared_data(kVlp16Capture));
  PcapReader ng(pcapng);
  const auto a = read_all(classic);
  const auto b = read_all(ng);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].payload, b[i].payload);
    EXPECT_EQ(a[i].record_stamp_ns, b[i].record_stamp_ns);
  }
  EXPECT_EQ(ng.stats().position_packets, classic.stats().position_packets);
}

TEST(PcapReader, CountsAndSkipsEverythingButDataPackets) {
  PcapReader reader(bad("foreign_packets.pcap"));
  const auto packets = read_all(reader);
  // README.md of tests/data/pcap: record 0 and record 8 (802.1Q tagged) are the data packets.
  ASSERT_EQ(packets.size(), 2u);
  EXPECT_EQ(packets[0].record_index, 0u);
  EXPECT_EQ(packets[1].record_index, 8u);
  const PcapStats& s = reader.stats();
  EXPECT_EQ(s.records, 11u);
  EXPECT_EQ(s.position_packets, 1u);
  EXPECT_EQ(s.foreign_packets, 5u);  // other port, ARP, IPv6, TCP, IP fragment
  EXPECT_EQ(s.wrong_size_packets, 1u);
  EXPECT_EQ(s.truncated_frames, 2u);  // caplen < len, IP header cut short
}

// A file cut inside a record, as a killed recorder leaves it: every record before the cut is
// read, and the cut is reported (as tcpdump and Wireshark do); strict refuses it (above).
TEST(PcapReader, ACutFileIsReadUpToItsLastCompleteRecord) {
  PcapReader cut_in_data(bad("truncated_record.pcap"));
  EXPECT_TRUE(read_all(cut_in_data).empty());
  EXPECT_EQ(cut_in_data.stats().cut_at_offset, std::optional<std::uint64_t>(24));
  EXPECT_EQ(cut_in_data.stats().cut_bytes, 16u + 100u);
  PcapReader cut_in_header(bad("truncated_record_header.pcap"));
  EXPECT_EQ(read_all(cut_in_header).size(), 1u);
  EXPECT_EQ(cut_in_header.stats().cut_at_offset, std::optional<std::uint64_t>(1288));
}

TEST(PcapReader, AWholeCaptureReportsNoCut) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA(kVlp16Capture);
  PcapReader whole(test::shared_data(kVlp16Capture));
  read_all(whole);
  EXPECT_FALSE(whole.stats().cut_at_offset.has_value());
}

TEST(PcapReader, OtherDataPortIsConfigurable) {
  PcapReaderConfig config;
  config.data_port = 9999;
  PcapReader reader(bad("foreign_packets.pcap"), config);
  const auto packets = read_all(reader);
  ASSERT_EQ(packets.size(), 1u);
  EXPECT_EQ(packets[0].record_index, 2u);
  config.position_port = 9999;
  EXPECT_THROW(PcapReader(bad("foreign_packets.pcap"), config), ConfigError);
}

TEST(PcapReader, CorruptFilesThrowNamingFileAndOffset) {
  EXPECT_THAT(error_of(bad("empty.pcap")), HasSubstr("empty.pcap: not a readable pcap"));
  EXPECT_THAT(error_of(bad("truncated_header.pcap")),
              HasSubstr("truncated_header.pcap: not a readable pcap/pcapng file at byte offset 0"));
  EXPECT_THAT(error_of(bad("truncated_header.pcap")), HasSubstr("truncated"));
  EXPECT_THAT(error_of(bad("bad_magic.pcap")), HasSubstr("bad_magic.pcap: not a readable pcap"));
  EXPECT_THAT(error_of(bad("bad_magic.pcap")), HasSubstr("unknown file format"));
  EXPECT_THAT(error_of(bad("truncated_record.pcap"), true),
              HasSubstr("truncated_record.pcap: corrupt or truncated record 0 at byte offset 24"));
  EXPECT_THAT(error_of(bad("truncated_record_header.pcap"), true),
              HasSubstr("corrupt or truncated record 1 at byte offset 1288"));
  EXPECT_THAT(error_of(bad("bad_record_length.pcap")),
              HasSubstr("bad_record_length.pcap: corrupt or truncated record 0 at byte offset 24"));
  EXPECT_THAT(error_of(bad("unsupported_linktype.pcap")),
              HasSubstr("unsupported_linktype.pcap: link type 105"));
  EXPECT_THAT(error_of(bad("missing.pcap")), HasSubstr("missing.pcap: no such capture file"));
}

TEST(PcapReader, ReadsFromMemoryWithTheSameResult) {
  const std::string text = test::read_text(bad("foreign_packets.pcap"));
  const std::vector<std::uint8_t> bytes(text.begin(), text.end());
  auto reader = PcapReader::from_memory(bytes, "memory");
  EXPECT_EQ(read_all(reader).size(), 2u);
  EXPECT_EQ(reader.stats().records, 11u);
  // Cut inside its first record: read up to the cut, or refused when strict.
  const std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + 100);
  auto truncated = PcapReader::from_memory(cut, "cut");
  CapturedPacket packet;
  EXPECT_FALSE(truncated.next(packet));
  EXPECT_EQ(truncated.stats().cut_at_offset, std::optional<std::uint64_t>(24));
  PcapReaderConfig strict;
  strict.strict = true;
  auto refused = PcapReader::from_memory(cut, "cut", strict);
  EXPECT_THROW(refused.next(packet), InputError);
}

TEST(PcapWriter, FrameHeaderMatchesTheRealSensorByteForByte) {
  // format doc 2.1, the real HDL-32E capture: 45 00 04 d2 00 00 40 00 ff 11 b4 a9 c0 a8 01 c9 ff...
  PcapWriterConfig config;
  const auto frame = make_frame(PacketBytes{}, config);
  const std::vector<std::uint8_t> ip(frame.begin() + 14, frame.begin() + 34);
  EXPECT_EQ(
      ip, (std::vector<std::uint8_t>{0x45, 0x00, 0x04, 0xd2, 0x00, 0x00, 0x40, 0x00, 0xff, 0x11,
                                     0xb4, 0xa9, 0xc0, 0xa8, 0x01, 0xc9, 0xff, 0xff, 0xff, 0xff}));
  EXPECT_EQ(ipv4_header_checksum({frame.data() + 14, 20}), 0) << "a correct checksum sums to 0";
  const std::vector<std::uint8_t> udp(frame.begin() + 34, frame.begin() + 42);
  EXPECT_EQ(udp, (std::vector<std::uint8_t>{0x09, 0x40, 0x09, 0x40, 0x04, 0xbe, 0x00, 0x00}));
  config.source_ip = {192, 168, 1, 200};  // VeloView's writer: checksum 0xb4aa
  const auto veloview = make_frame(PacketBytes{}, config);
  EXPECT_EQ(veloview[24], 0xb4);
  EXPECT_EQ(veloview[25], 0xaa);
}

TEST(PcapWriter, RewritingRealCapturesGivesBackTheSameFrames) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  for (const char* file : {kHdl32eCapture, kVlp16Capture}) {
    const auto source = test::shared_data(file);
    const auto raw = raw_records(source);
    PcapReader reader(source);
    const auto packets = read_all(reader);
    ASSERT_FALSE(packets.empty());
    PcapWriterConfig config;
    config.source_mac = packets.front().source_mac;
    config.source_ip = packets.front().source_ip;
    config.destination_ip = packets.front().destination_ip;
    const auto written = test::scratch_dir() / "rewritten.pcap";
    PcapWriter writer(written, config);
    for (const auto& packet : packets) writer.write(packet.payload);
    writer.close();

    const auto copy = raw_records(written);
    ASSERT_EQ(copy.size(), packets.size()) << file;
    for (std::size_t i = 0; i < packets.size(); ++i) {
      ASSERT_EQ(copy[i].frame, raw[packets[i].record_index].frame) << file << " packet " << i;
    }
  }
}

TEST(PcapWriter, RecordStampsFollowThePacketClockAcrossTheHour) {
  auto with_stamp = [](std::uint32_t stamp_us) {
    PacketBytes payload{};
    for (int i = 0; i < 4; ++i) payload[1200 + i] = static_cast<std::uint8_t>(stamp_us >> (8 * i));
    return payload;
  };
  PcapWriterConfig config;
  config.hour_start_unix_s = 1'600'000'000 / 3600 * 3600;
  const auto path = test::scratch_dir() / "hour.pcap";
  PcapWriter writer(path, config);
  writer.write(with_stamp(3'599'999'000));
  writer.write(with_stamp(288));  // the next hour
  writer.close();
  const auto records = raw_records(path);
  ASSERT_EQ(records.size(), 2u);
  const std::int64_t hour_us = config.hour_start_unix_s * 1'000'000;
  EXPECT_EQ(records[0].stamp_us, hour_us + 3'599'999'000);
  EXPECT_EQ(records[1].stamp_us, hour_us + 3'600'000'000 + 288);
  PcapWriterConfig bad_hour;
  bad_hour.hour_start_unix_s = 1800;
  EXPECT_THROW(PcapWriter(path, bad_hour), ConfigError);
}

TEST(PcapWriter, LeavesNoFileUnlessClosed) {
  const auto dir = test::scratch_dir();
  {
    PcapWriter writer(dir / "abandoned.pcap");
    writer.write(PacketBytes{});
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir)) << "neither the file nor its temporary remain";
  PcapWriter writer(dir / "kept.pcap");
  writer.write(PacketBytes{});
  EXPECT_FALSE(std::filesystem::exists(dir / "kept.pcap"));
  writer.close();
  EXPECT_EQ(std::filesystem::file_size(dir / "kept.pcap"), 24u + 16u + kFrameBytes);
}

TEST(PcapWriter, TsharkFindsNoMalformedFrameOrBadChecksum) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("pcap_hdl32e_vlp16");
  if (std::system("which tshark > /dev/null 2>&1") != 0) GTEST_SKIP() << "tshark not installed";
  const auto dir = test::scratch_dir();
  PcapReader reader(test::shared_data(kHdl32eCapture));
  const auto packets = read_all(reader);
  PcapWriter writer(dir / "written.pcap");
  for (std::size_t i = 0; i < 200; ++i) writer.write(packets[i].payload);
  writer.close();
  const auto report = dir / "tshark.txt";
  const std::string command = "tshark -n -r '" + (dir / "written.pcap").string() +
                              "' -o ip.check_checksum:TRUE -z expert,note > '" + report.string() +
                              "' 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << test::read_text(report);
  const std::string text = test::read_text(report);
  EXPECT_THAT(text, HasSubstr("2368 → 2368 Len=1206"));
  EXPECT_THAT(text, ::testing::Not(HasSubstr("Malformed")));
  EXPECT_THAT(text, ::testing::Not(HasSubstr("incorrect")));
  EXPECT_THAT(text, ::testing::Not(HasSubstr("Bad checksum")));
  EXPECT_THAT(text, ::testing::Not(HasSubstr("Errors (")));
  EXPECT_THAT(text, ::testing::Not(HasSubstr("Warnings (")));
  // Each of the 200 frames is listed once.
  std::size_t frames = 0;
  for (std::size_t at = text.find("Len=1206"); at != std::string::npos;
       at = text.find("Len=1206", at + 1))
    ++frames;
  EXPECT_EQ(frames, 200u);
}

}  // namespace
}  // namespace zenea::sensor
