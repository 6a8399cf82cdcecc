#pragma once
// Ground truth of a simulated capture, next to the pcap: per packet the sensor pose at each
// firing, per laser and return what was really there. Binary layout (little-endian, fixed-size
// records, random access by packet; 28 bytes per return on disk, the reader derives position,
// firing time and world point): docs/ground-truth-format.md. CSV on request.

#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "sensor_model/calibration.hpp"
#include "sensor_model/packet.hpp"

namespace zenea::sim {

/// The full record (every field, 11.3 kB a packet: 39 MB per second of drive) or the compact
/// one (sim/compact_truth.hpp: the fields eval needs, the hit points recomputed from the
/// calibration, no incidence angle; ~3.5 MB per second of drive). docs/ground-truth-format.md.
enum class GroundTruthFormat { kFull, kCompact };

/// Why a laser returned what it did (0 = a return, the others: distance 0 in the packet).
enum class ReturnReason : std::uint8_t {
  kReturned = 0,
  kNoHit = 1,       // nothing along the beam up to the largest encodable distance
  kOutOfRange = 2,  // a surface, but nearer than min_range_m or farther than max_range_m
  kTooWeak = 3,     // received power below the detection threshold
  kDropped = 4,     // detectable, lost to the random dropout model
};
const char* to_string(ReturnReason reason);

inline constexpr std::uint32_t kNoObject = 0xFFFFFFFFu;
inline constexpr std::uint32_t kOwnVehicleObject = 0xFFFFFFFEu;  // the car carrying the sensor
inline constexpr std::uint8_t kFlagGround = 1;                   // SemanticClass::kGround
inline constexpr std::uint8_t kFlagOwnVehicle = 2;
inline constexpr std::uint8_t kFlagRetroreflective = 4;
inline constexpr std::uint8_t kNoSemantic = 0xFF;

/// One laser of one firing, one return (in memory; 28 bytes on disk, see the format document).
struct ReturnTruth {
  std::uint8_t firing = 0;        // firing within the packet
  std::uint8_t laser = 0;         // laser id 0..63
  std::uint8_t return_index = 0;  // 0 strongest (or the only one), 1 last (dual)
  ReturnReason reason = ReturnReason::kNoHit;
  std::uint8_t semantic = kNoSemantic;  // scenes::SemanticClass of the object hit
  std::uint8_t flags = 0;               // kFlag*
  std::uint16_t material = 0xFFFF;      // scene material index (vehicle body: its own table)
  std::uint32_t object = kNoObject;     // scene object index, kOwnVehicleObject, kNoObject
  float true_range_m = 0.0f;            // beam origin -> hit point (NaN without a hit)
  float incidence_rad = 0.0f;           // between beam and surface normal
  std::array<float, 3> hit_sensor_m{};  // ROS sensor frame at this laser's firing time
  std::array<float, 3> hit_world_m{};
  float time_offset_s = 0.0f;  // this laser's firing time relative to the packet stamp
};
static_assert(sizeof(ReturnTruth) == 48);

/// The sensor pose at the start of one firing (laser channel 0).
struct FiringPose {
  double stamp_s = 0.0;
  std::uint16_t rotation_raw = 0;
  std::uint16_t reserved0 = 0;
  std::uint32_t reserved1 = 0;
  std::array<double, 3> translation_m{};
  std::array<double, 4> quaternion_xyzw{0, 0, 0, 1};
};
static_assert(sizeof(FiringPose) == 72);

struct PacketTruthHeader {
  std::uint64_t packet_index = 0;
  double stamp_s = 0.0;  // the packet's time (its last firing), trajectory clock
  std::uint32_t stamp_us_since_hour = 0;
  std::uint32_t reserved = 0;
};
static_assert(sizeof(PacketTruthHeader) == 24);

/// One packet's truth: 6 (single) or 3 (dual) firing poses, 384 returns in block order.
struct PacketTruth {
  PacketTruthHeader header;
  std::vector<FiringPose> firings;
  FiringPose next_firing;            // the next packet's first firing: ends the last blend
  std::vector<ReturnTruth> returns;  // firing-major, then return, then laser
};

inline constexpr std::uint32_t kReturnRecordBytes = 28;  // a ReturnTruth on disk

struct GroundTruthFileHeader {
  std::array<char, 8> magic{'Z', 'E', 'N', 'E', 'A', 'G', 'T', '\0'};
  std::uint32_t version = 2;
  std::uint32_t header_bytes = sizeof(GroundTruthFileHeader);
  std::uint32_t firing_pose_bytes = sizeof(FiringPose);
  std::uint32_t return_bytes = kReturnRecordBytes;
  std::uint32_t firings_per_packet = 6;
  std::uint32_t returns_per_packet = 384;
  std::uint64_t packet_count = 0;  // written at close
  std::uint32_t return_mode = 0;   // sensor::ReturnMode
  std::uint32_t lasers = 64;
  double rpm = 600.0;
  std::uint64_t seed = 0;
  double laser_time_rule = 0.0;  // reserved (0): poses between firings are interpolated linearly
  std::array<std::uint8_t, 8> reserved{};
};
static_assert(sizeof(GroundTruthFileHeader) == 80);

/// Writes "<path>.tmp-<pid>", renamed into place by close(). Packets go in one by one, in order
/// (write), or encoded, as runs of consecutive packets at their place in the file
/// (write_encoded: thread-safe, so that the simulator's workers write the chunks they simulated
/// while those are in their core's cache). Either way every packet 0 .. n-1 exactly once. The
/// compact format needs the unit's calibration (it is stored in the file); its chunks are
/// compressed by the thread that completes them and written in order: the same bytes whatever
/// the order the packets come in.
class GroundTruthWriter {
 public:
  GroundTruthWriter(const std::filesystem::path& path, const GroundTruthFileHeader& header,
                    GroundTruthFormat format = GroundTruthFormat::kFull,
                    const sensor::Calibration* calibration = nullptr);
  GroundTruthWriter(const GroundTruthWriter&) = delete;
  GroundTruthWriter& operator=(const GroundTruthWriter&) = delete;
  ~GroundTruthWriter();                   // without close(): removes the temporary
  void write(const PacketTruth& packet);  // the next packet
  std::size_t packet_bytes() const { return packet_bytes_; }
  /// `packet`'s record in the file (packet_bytes() long, at `out`); thread-safe.
  void encode(const PacketTruth& packet, char* out) const;
  /// The encoded records of packets first_packet, first_packet + 1, ...; thread-safe.
  void write_encoded(std::uint64_t first_packet, std::span<const char> records);
  /// Writes the header with the packet count; throws ConfigError if a packet is missing.
  void close();

 private:
  void write_compact(std::uint64_t first_packet, std::span<const char> records);
  void append_finished_chunks();  // with mutex_ held

  std::filesystem::path path_, temporary_;
  GroundTruthFileHeader header_;
  GroundTruthFormat format_;
  std::size_t packet_bytes_ = 0;
  int fd_ = -1;
  std::mutex mutex_;  // guards the counts and the compact chunks below
  std::uint64_t packets_written_ = 0, packets_end_ = 0;
  std::vector<char> next_record_;  // write()'s
  // The compact format: chunks being filled (records, packets in), compressed chunks waiting for
  // the ones before them, and where the next one goes.
  std::map<std::uint64_t, std::pair<std::vector<char>, std::size_t>> filling_;
  std::map<std::uint64_t, std::vector<char>> compressed_;
  std::uint64_t next_chunk_ = 0;
  std::uint64_t end_offset_ = 0;
  std::uint32_t calibration_bytes_ = 0;
  std::vector<std::uint64_t> chunk_offsets_;
};

/// Reads a ground-truth file, full or compact (by its magic); throws InputError naming the file
/// and the offset on a bad magic, version, record size or truncation. Each return is expanded to
/// a full ReturnTruth: firing, laser and return index from its position, time_offset_s from the
/// HDL-64E firing timing, hit_world_m = T(t) * hit_sensor_m with the documented interpolation
/// rule (compact files: hit_sensor_m recomputed, incidence_rad NaN).
class GroundTruthReader {
 public:
  explicit GroundTruthReader(const std::filesystem::path& path);
  GroundTruthReader(GroundTruthReader&&) noexcept;
  GroundTruthReader& operator=(GroundTruthReader&&) noexcept;
  ~GroundTruthReader();
  const GroundTruthFileHeader& header() const { return header_; }  // compact: its equivalent
  GroundTruthFormat format() const {
    return compact_ ? GroundTruthFormat::kCompact : GroundTruthFormat::kFull;
  }
  std::uint64_t packet_count() const { return header_.packet_count; }
  /// Packet `index` (random access; compact files decode a chunk of packets at a time).
  PacketTruth packet(std::uint64_t index) const;

 private:
  struct Compact;
  void open_compact();
  const char* full_record(std::uint64_t index) const;  // the packet's full-format record

  std::filesystem::path path_;
  GroundTruthFileHeader header_;
  mutable std::ifstream in_;
  mutable std::vector<char> buffer_;
  std::size_t packet_bytes_ = 0;
  double firing_period_s_ = 0.0;
  std::unique_ptr<Compact> compact_;
};

/// One CSV line per return (header line first); written atomically.
void write_ground_truth_csv(const GroundTruthReader& reader, const std::filesystem::path& path);

}  // namespace zenea::sim
