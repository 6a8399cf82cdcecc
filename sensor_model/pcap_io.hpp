#pragma once
// pcap I/O on libpcap. The reader opens classic pcap and pcapng and yields the UDP datagrams
// sent to the data port; everything else is counted and skipped. The writer emits frames
// byte-exact to a real sensor's (../shared/reference/hdl64e-format.md section 2.1): Ethernet
// broadcast, IPv4 (ID 0, DF, TTL 255, correct header checksum), UDP 2368 -> 2368 with checksum 0,
// and pcap record timestamps derived from the packet's own microseconds-since-the-hour stamp.

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sensor_model/packet.hpp"

namespace zenea::sensor {

inline constexpr std::uint16_t kDataPort = 2368;      // ROS DATA_PORT_NUMBER
inline constexpr std::uint16_t kPositionPort = 8308;  // HDL-32E/VLP-16 GPS/position packets
inline constexpr std::size_t kEthernetHeaderBytes = 14;
inline constexpr std::size_t kIpv4HeaderBytes = 20;
inline constexpr std::size_t kUdpHeaderBytes = 8;
inline constexpr std::size_t kFrameBytes =
    kEthernetHeaderBytes + kIpv4HeaderBytes + kUdpHeaderBytes + kPacketBytes;  // 1248

using MacAddress = std::array<std::uint8_t, 6>;
using Ipv4Address = std::array<std::uint8_t, 4>;

struct PcapReaderConfig {
  std::uint16_t data_port = kDataPort;          // UDP destination port of data packets
  std::uint16_t position_port = kPositionPort;  // counted separately, then skipped
  /// A file cut inside its last record (a recorder killed mid-write): false reads every
  /// complete record before the cut and reports where it was (PcapStats::cut_at_offset), as
  /// tcpdump and Wireshark do; true throws InputError naming the offset (--strict).
  bool strict = false;
  void validate() const;  // ports 1..65535 and distinct
};

/// One data packet as it was captured.
struct CapturedPacket {
  PacketBytes payload{};
  std::int64_t record_stamp_ns = 0;  // pcap record timestamp, nanoseconds since the Unix epoch
  std::uint64_t record_index = 0;    // 0-based record number in the file
  MacAddress source_mac{};           // as found in the frame (for rewriting it identically)
  Ipv4Address source_ip{};
  Ipv4Address destination_ip{};
};

struct PcapStats {
  std::uint64_t records = 0;             // every record in the file
  std::uint64_t data_packets = 0;        // yielded: UDP to the data port with a 1206-byte payload
  std::uint64_t position_packets = 0;    // UDP to the position port
  std::uint64_t foreign_packets = 0;     // non-IPv4, non-UDP, IP fragments, other ports
  std::uint64_t truncated_frames = 0;    // caplen < len, or shorter than its headers say
  std::uint64_t wrong_size_packets = 0;  // to the data port, but payload != 1206 bytes
  /// Set when the file ends inside a record (not strict): that record's byte offset; the
  /// cut_bytes from there to the end were not read.
  std::optional<std::uint64_t> cut_at_offset;
  std::uint64_t cut_bytes = 0;
};

/// Reads a pcap or pcapng file with Ethernet (optionally one 802.1Q tag) or Linux "cooked"
/// link layer. A corrupt FILE (bad magic, truncated file header, a record libpcap cannot read)
/// throws InputError naming the file, the record number and the byte offset; a file cut inside
/// its last record ends there (PcapReaderConfig::strict).
class PcapReader {
 public:
  explicit PcapReader(const std::filesystem::path& path, PcapReaderConfig config = {});
  /// Reads from memory (fuzzing, tests); `name` stands in for the file name in messages.
  static PcapReader from_memory(std::span<const std::uint8_t> bytes, std::string name,
                                PcapReaderConfig config = {});
  PcapReader(PcapReader&&) noexcept;
  PcapReader& operator=(PcapReader&&) noexcept;
  ~PcapReader();

  /// The next data packet; false at the end of the file.
  bool next(CapturedPacket& packet);
  const PcapStats& stats() const;
  std::uint64_t bytes_read() const;  // offset in the file of the next record
  std::uint64_t file_size() const;
  const std::string& name() const;

 private:
  struct Impl;
  explicit PcapReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

struct PcapWriterConfig {
  MacAddress source_mac{0x60, 0x76, 0x88, 0x00, 0x00, 0x00};  // Velodyne OUI (VeloView writer)
  Ipv4Address source_ip{192, 168, 1, 201};         // the real HDL-32E capture's sensor address
  Ipv4Address destination_ip{255, 255, 255, 255};  // broadcast
  std::uint16_t port = kDataPort;                  // UDP source and destination port
  /// Unix time of the top of the hour in which the first packet is stamped; records get
  /// hour_start_unix_s + the packet's microseconds since the hour (the hour advances when the
  /// packet clock wraps). A fixed default keeps the output deterministic.
  std::int64_t hour_start_unix_s = 1325376000;  // 2012-01-01T00:00:00Z
  void validate() const;  // port 1..65535, hour_start_unix_s >= 0 and a multiple of 3600
};

/// Builds the 1248-byte Ethernet/IPv4/UDP frame of one data packet.
std::array<std::uint8_t, kFrameBytes> make_frame(const PacketBytes& payload,
                                                 const PcapWriterConfig& config);
/// RFC 791 header checksum over `header` (checksum field included as stored).
std::uint16_t ipv4_header_checksum(std::span<const std::uint8_t> header);

/// Writes a classic pcap (microsecond, linktype Ethernet, snaplen 65535) to a temporary file
/// beside `path`, renamed into place by close(); destroyed without close() it leaves nothing.
class PcapWriter {
 public:
  explicit PcapWriter(const std::filesystem::path& path, PcapWriterConfig config = {});
  PcapWriter(const PcapWriter&) = delete;
  PcapWriter& operator=(const PcapWriter&) = delete;
  ~PcapWriter();

  void write(const PacketBytes& payload);
  void close();
  std::uint64_t packets_written() const { return packets_written_; }

 private:
  std::filesystem::path path_, temporary_;
  PcapWriterConfig config_;
  void* pcap_ = nullptr;    // pcap_t* (pcap_open_dead)
  void* dumper_ = nullptr;  // pcap_dumper_t*
  std::int64_t hour_start_unix_s_ = 0;
  std::uint32_t last_stamp_us_ = 0;
  std::uint64_t packets_written_ = 0;
};

}  // namespace zenea::sensor
