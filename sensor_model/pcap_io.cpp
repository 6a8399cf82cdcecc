#include "sensor_model/pcap_io.hpp"

#include <pcap/pcap.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string_view>
#include <system_error>

#include "sensor_model/errors.hpp"

namespace zenea::sensor {
namespace {

constexpr std::uint16_t kEtherTypeIpv4 = 0x0800;
constexpr std::uint16_t kEtherTypeVlan = 0x8100;
constexpr std::uint8_t kIpProtocolUdp = 17;
constexpr std::size_t kLinuxCookedHeaderBytes = 16;  // DLT_LINUX_SLL

std::uint16_t be16(const std::uint8_t* p) { return static_cast<std::uint16_t>((p[0] << 8) | p[1]); }

void put_be16(std::uint8_t* p, std::uint16_t value) {
  p[0] = static_cast<std::uint8_t>(value >> 8);
  p[1] = static_cast<std::uint8_t>(value & 0xFF);
}

enum class FrameKind { kData, kPosition, kForeign, kTruncated, kWrongSize };

struct Classified {
  FrameKind kind = FrameKind::kForeign;
  std::size_t payload_offset = 0;
  std::size_t l3_offset = 0;
};

// Walks link, IPv4 and UDP headers, trusting no length field it has not checked against the
// captured bytes.
Classified classify(const std::uint8_t* data, std::size_t caplen, std::size_t len, int linktype,
                    const PcapReaderConfig& config) {
  Classified c;
  if (caplen < len) return {FrameKind::kTruncated};
  std::size_t l3 = 0;
  std::uint16_t ethertype = 0;
  if (linktype == DLT_EN10MB) {
    if (caplen < kEthernetHeaderBytes) return {FrameKind::kTruncated};
    ethertype = be16(data + 12);
    l3 = kEthernetHeaderBytes;
    if (ethertype == kEtherTypeVlan) {
      if (caplen < kEthernetHeaderBytes + 4) return {FrameKind::kTruncated};
      ethertype = be16(data + 16);
      l3 += 4;
    }
  } else {  // DLT_LINUX_SLL
    if (caplen < kLinuxCookedHeaderBytes) return {FrameKind::kTruncated};
    ethertype = be16(data + 14);
    l3 = kLinuxCookedHeaderBytes;
  }
  if (ethertype != kEtherTypeIpv4) return {FrameKind::kForeign};
  if (caplen < l3 + kIpv4HeaderBytes) return {FrameKind::kTruncated};
  const std::uint8_t* ip = data + l3;
  if ((ip[0] >> 4) != 4) return {FrameKind::kForeign};
  const std::size_t ihl = static_cast<std::size_t>(ip[0] & 0x0F) * 4;
  // The IP total length only bounds the datagram by what was captured: VeloView's writer (the
  // VLP-16 capture) gives its 554-byte position frames the data packets' total length of 1234.
  const std::size_t total = std::min<std::size_t>(be16(ip + 2), caplen - l3);
  if (ihl < kIpv4HeaderBytes || total < ihl) return {FrameKind::kTruncated};
  if (ip[9] != kIpProtocolUdp) return {FrameKind::kForeign};
  const std::uint16_t fragment = be16(ip + 6);
  if ((fragment & 0x3FFF) != 0) return {FrameKind::kForeign};  // a fragment (MF or offset)
  if (total < ihl + kUdpHeaderBytes) return {FrameKind::kTruncated};
  const std::uint8_t* udp = ip + ihl;
  const std::uint16_t destination_port = be16(udp + 2);
  const std::size_t udp_length = be16(udp + 4);
  if (udp_length < kUdpHeaderBytes || udp_length > total - ihl) return {FrameKind::kTruncated};
  c.l3_offset = l3;
  c.payload_offset = l3 + ihl + kUdpHeaderBytes;
  if (destination_port == config.position_port) {
    c.kind = FrameKind::kPosition;
  } else if (destination_port != config.data_port) {
    c.kind = FrameKind::kForeign;
  } else if (udp_length - kUdpHeaderBytes != kPacketBytes) {
    c.kind = FrameKind::kWrongSize;
  } else {
    c.kind = FrameKind::kData;
  }
  return c;
}

std::string printable(const char* message) { return message[0] != '\0' ? message : "(no detail)"; }

}  // namespace

void PcapReaderConfig::validate() const {
  if (data_port == 0) throw ConfigError("PcapReaderConfig.data_port: must be 1..65535, got 0");
  if (position_port == 0)
    throw ConfigError("PcapReaderConfig.position_port: must be 1..65535, got 0");
  if (data_port == position_port)
    throw ConfigError("PcapReaderConfig.position_port: must differ from data_port (" +
                      std::to_string(data_port) + ")");
}

struct PcapReader::Impl {
  std::string name;
  PcapReaderConfig config;
  std::vector<std::uint8_t> memory;  // backing store of an fmemopen stream
  pcap_t* pcap = nullptr;
  int linktype = DLT_EN10MB;
  bool nanosecond = false;
  std::uint64_t size = 0;
  std::uint64_t offset = 0;
  PcapStats stats;

  ~Impl() {
    if (pcap != nullptr) pcap_close(pcap);  // also closes the FILE
  }

  // Takes ownership of `file`.
  void open(FILE* file) {
    char error[PCAP_ERRBUF_SIZE] = {};
    pcap = pcap_fopen_offline_with_tstamp_precision(file, PCAP_TSTAMP_PRECISION_NANO, error);
    if (pcap == nullptr) {
      std::fclose(file);
      throw InputError(name + ": not a readable pcap/pcapng file at byte offset 0 (libpcap: " +
                       printable(error) + ")");
    }
    nanosecond = pcap_get_tstamp_precision(pcap) == PCAP_TSTAMP_PRECISION_NANO;
    linktype = pcap_datalink(pcap);
    if (linktype != DLT_EN10MB && linktype != DLT_LINUX_SLL) {
      const char* link_name = pcap_datalink_val_to_name(linktype);
      throw InputError(name + ": link type " + std::to_string(linktype) + " (" +
                       (link_name != nullptr ? link_name : "unknown") +
                       ") is not supported; expected Ethernet (1) or Linux cooked (113)");
    }
    offset = static_cast<std::uint64_t>(std::ftell(pcap_file(pcap)));
  }

  // libpcap says "truncated" when the file ends inside a record (header or data, pcap and
  // pcapng); anything else (a record longer than the snapshot length, a bad block) is corrupt.
  bool is_cut(const char* error, std::uint64_t record_offset) const {
    return record_offset < size && std::string_view(error).find("truncated") != std::string::npos;
  }

  bool next(CapturedPacket& packet) {
    for (;;) {
      pcap_pkthdr* header = nullptr;
      const u_char* data = nullptr;
      const std::uint64_t record_offset = offset;
      if (stats.cut_at_offset) return false;
      const int status = pcap_next_ex(pcap, &header, &data);
      if (status == PCAP_ERROR_BREAK) return false;
      if (status != 1 && !config.strict && is_cut(pcap_geterr(pcap), record_offset)) {
        stats.cut_at_offset = record_offset;
        stats.cut_bytes = size - record_offset;
        return false;
      }
      if (status != 1) {
        throw InputError(name + ": corrupt or truncated record " + std::to_string(stats.records) +
                         " at byte offset " + std::to_string(record_offset) +
                         " (libpcap: " + printable(pcap_geterr(pcap)) + ")");
      }
      offset = static_cast<std::uint64_t>(std::ftell(pcap_file(pcap)));
      const std::uint64_t index = stats.records++;
      const Classified c = classify(data, header->caplen, header->len, linktype, config);
      switch (c.kind) {
        case FrameKind::kTruncated:
          ++stats.truncated_frames;
          continue;
        case FrameKind::kForeign:
          ++stats.foreign_packets;
          continue;
        case FrameKind::kPosition:
          ++stats.position_packets;
          continue;
        case FrameKind::kWrongSize:
          ++stats.wrong_size_packets;
          continue;
        case FrameKind::kData:
          break;
      }
      ++stats.data_packets;
      std::memcpy(packet.payload.data(), data + c.payload_offset, kPacketBytes);
      const std::int64_t fraction = header->ts.tv_usec;
      packet.record_stamp_ns = static_cast<std::int64_t>(header->ts.tv_sec) * 1'000'000'000 +
                               (nanosecond ? fraction : fraction * 1000);
      packet.record_index = index;
      if (linktype == DLT_EN10MB) {
        std::memcpy(packet.source_mac.data(), data + 6, packet.source_mac.size());
      } else {
        packet.source_mac = {};
      }
      std::memcpy(packet.source_ip.data(), data + c.l3_offset + 12, 4);
      std::memcpy(packet.destination_ip.data(), data + c.l3_offset + 16, 4);
      return true;
    }
  }
};

PcapReader::PcapReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

PcapReader::PcapReader(const std::filesystem::path& path, PcapReaderConfig config)
    : impl_(std::make_unique<Impl>()) {
  config.validate();
  impl_->name = path.string();
  impl_->config = config;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError(impl_->name + ": no such capture file");
  impl_->size = std::filesystem::file_size(path, ec);
  FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) throw InputError(impl_->name + ": cannot open for reading");
  impl_->open(file);
}

PcapReader PcapReader::from_memory(std::span<const std::uint8_t> bytes, std::string name,
                                   PcapReaderConfig config) {
  config.validate();
  auto impl = std::make_unique<Impl>();
  impl->name = std::move(name);
  impl->config = config;
  impl->memory.assign(bytes.begin(), bytes.end());
  impl->size = bytes.size();
  if (impl->memory.empty())
    throw InputError(impl->name + ": empty file, expected a pcap/pcapng header at byte offset 0");
  FILE* file = fmemopen(impl->memory.data(), impl->memory.size(), "rb");
  if (file == nullptr) throw InputError(impl->name + ": cannot open memory stream");
  impl->open(file);
  return PcapReader(std::move(impl));
}

PcapReader::PcapReader(PcapReader&&) noexcept = default;
PcapReader& PcapReader::operator=(PcapReader&&) noexcept = default;
PcapReader::~PcapReader() = default;

bool PcapReader::next(CapturedPacket& packet) { return impl_->next(packet); }
const PcapStats& PcapReader::stats() const { return impl_->stats; }
std::uint64_t PcapReader::bytes_read() const { return impl_->offset; }
std::uint64_t PcapReader::file_size() const { return impl_->size; }
const std::string& PcapReader::name() const { return impl_->name; }

// ---------------------------------------------------------------------------------------------

void PcapWriterConfig::validate() const {
  if (port == 0) throw ConfigError("PcapWriterConfig.port: must be 1..65535, got 0");
  if (hour_start_unix_s < 0 || hour_start_unix_s % 3600 != 0)
    throw ConfigError(
        "PcapWriterConfig.hour_start_unix_s: must be >= 0 and a multiple of 3600, got " +
        std::to_string(hour_start_unix_s));
}

std::uint16_t ipv4_header_checksum(std::span<const std::uint8_t> header) {
  std::uint32_t sum = 0;  // RFC 791: one's complement of the one's complement sum of 16-bit words
  for (std::size_t i = 0; i + 1 < header.size(); i += 2) sum += be16(header.data() + i);
  while ((sum >> 16) != 0) sum = (sum & 0xFFFF) + (sum >> 16);
  return static_cast<std::uint16_t>(~sum & 0xFFFF);
}

std::array<std::uint8_t, kFrameBytes> make_frame(const PacketBytes& payload,
                                                 const PcapWriterConfig& config) {
  std::array<std::uint8_t, kFrameBytes> frame{};
  std::uint8_t* eth = frame.data();
  std::memset(eth, 0xFF, 6);  // broadcast
  std::memcpy(eth + 6, config.source_mac.data(), 6);
  put_be16(eth + 12, kEtherTypeIpv4);

  std::uint8_t* ip = eth + kEthernetHeaderBytes;  // format doc 2.1: 45 00 04 d2 00 00 40 00 ff 11
  ip[0] = 0x45;
  put_be16(ip + 2, static_cast<std::uint16_t>(kIpv4HeaderBytes + kUdpHeaderBytes + kPacketBytes));
  put_be16(ip + 6, 0x4000);  // ID 0 (bytes 4-5), DF
  ip[8] = 255;               // TTL
  ip[9] = kIpProtocolUdp;
  std::memcpy(ip + 12, config.source_ip.data(), 4);
  std::memcpy(ip + 16, config.destination_ip.data(), 4);
  put_be16(ip + 10, ipv4_header_checksum({ip, kIpv4HeaderBytes}));

  std::uint8_t* udp = ip + kIpv4HeaderBytes;
  put_be16(udp, config.port);
  put_be16(udp + 2, config.port);
  put_be16(udp + 4, static_cast<std::uint16_t>(kUdpHeaderBytes + kPacketBytes));
  // UDP checksum 0 = not computed, as the sensors send it.
  std::memcpy(udp + kUdpHeaderBytes, payload.data(), kPacketBytes);
  return frame;
}

PcapWriter::PcapWriter(const std::filesystem::path& path, PcapWriterConfig config)
    : path_(path), temporary_(path.string() + ".tmp-" + std::to_string(getpid())), config_(config) {
  config_.validate();
  hour_start_unix_s_ = config_.hour_start_unix_s;
  if (path_.has_parent_path()) std::filesystem::create_directories(path_.parent_path());
  pcap_t* dead =
      pcap_open_dead_with_tstamp_precision(DLT_EN10MB, 65535, PCAP_TSTAMP_PRECISION_MICRO);
  if (dead == nullptr) throw InputError(path_.string() + ": libpcap could not create a writer");
  pcap_ = dead;
  pcap_dumper_t* dumper = pcap_dump_open(dead, temporary_.c_str());
  if (dumper == nullptr) {
    const std::string why = printable(pcap_geterr(dead));
    pcap_close(dead);
    pcap_ = nullptr;
    throw InputError(path_.string() + ": cannot open for writing (libpcap: " + why + ")");
  }
  dumper_ = dumper;
}

PcapWriter::~PcapWriter() {
  if (dumper_ != nullptr) {
    pcap_dump_close(static_cast<pcap_dumper_t*>(dumper_));
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
  }
  if (pcap_ != nullptr) pcap_close(static_cast<pcap_t*>(pcap_));
}

void PcapWriter::write(const PacketBytes& payload) {
  if (dumper_ == nullptr) throw InputError(path_.string() + ": write after close");
  const std::uint8_t* p = payload.data() + 1200;  // format doc 2.2: uint32 LE, us since the hour
  const std::uint32_t stamp_us = p[0] | (p[1] << 8) | (p[2] << 16) | (std::uint32_t{p[3]} << 24);
  // The sensor's clock restarts at the top of every hour; a large backwards step is the wrap.
  constexpr std::uint32_t kHalfHourUs = 1'800'000'000;
  if (packets_written_ > 0 && stamp_us < last_stamp_us_ && last_stamp_us_ - stamp_us > kHalfHourUs)
    hour_start_unix_s_ += 3600;
  last_stamp_us_ = stamp_us;

  const auto frame = make_frame(payload, config_);
  pcap_pkthdr header{};
  header.ts.tv_sec = static_cast<time_t>(hour_start_unix_s_ + stamp_us / 1'000'000);
  header.ts.tv_usec = static_cast<suseconds_t>(stamp_us % 1'000'000);
  header.caplen = static_cast<bpf_u_int32>(frame.size());
  header.len = header.caplen;
  pcap_dump(static_cast<u_char*>(dumper_), &header, frame.data());
  ++packets_written_;
}

void PcapWriter::close() {
  if (dumper_ == nullptr) return;
  auto* dumper = static_cast<pcap_dumper_t*>(dumper_);
  // pcap_dump() reports nothing: a failed fwrite() shows in the stream's error flag.
  const bool flushed = pcap_dump_flush(dumper) == 0 && std::ferror(pcap_dump_file(dumper)) == 0;
  pcap_dump_close(dumper);
  dumper_ = nullptr;
  std::error_code ec;
  if (!flushed) {
    std::filesystem::remove(temporary_, ec);
    throw InputError(path_.string() + ": write failed (disk full?)");
  }
  std::filesystem::rename(temporary_, path_, ec);
  if (ec) {
    std::filesystem::remove(temporary_, ec);
    throw InputError(path_.string() + ": cannot rename the temporary file into place");
  }
}

}  // namespace zenea::sensor
