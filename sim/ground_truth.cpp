#include "sim/ground_truth.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstddef>
#include <cstring>
#include <iomanip>
#include <limits>

#include <Eigen/Geometry>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/firing_timing.hpp"
#include "sim/compact_truth.hpp"

namespace zenea::sim {

namespace {

// A ReturnTruth on disk: what the reader cannot derive from the record's position, the firing
// timing and the poses (docs/ground-truth-format.md).
struct ReturnRecord {
  std::uint8_t reason_flags = 0;  // ReturnReason in bits 0..3, kFlag* in bits 4..7
  std::uint8_t semantic = kNoSemantic;
  std::uint16_t material = 0xFFFF;
  std::uint32_t object = kNoObject;
  float true_range_m = 0.0f;
  float incidence_rad = 0.0f;
  std::array<float, 3> hit_sensor_m{};
};
static_assert(sizeof(ReturnRecord) == kReturnRecordBytes);
constexpr unsigned kFlagShift = 4;

// From the material on, a record holds the in-memory ReturnTruth's bytes: copied as one block.
constexpr std::size_t kSharedBytes = sizeof(ReturnRecord) - offsetof(ReturnRecord, material);
static_assert(offsetof(ReturnTruth, hit_sensor_m) + sizeof(ReturnTruth::hit_sensor_m) -
                      offsetof(ReturnTruth, material) ==
                  kSharedBytes &&
              offsetof(ReturnTruth, object) - offsetof(ReturnTruth, material) ==
                  offsetof(ReturnRecord, object) - offsetof(ReturnRecord, material) &&
              offsetof(ReturnTruth, true_range_m) - offsetof(ReturnTruth, material) ==
                  offsetof(ReturnRecord, true_range_m) - offsetof(ReturnRecord, material) &&
              offsetof(ReturnTruth, incidence_rad) - offsetof(ReturnTruth, material) ==
                  offsetof(ReturnRecord, incidence_rad) - offsetof(ReturnRecord, material) &&
              offsetof(ReturnTruth, hit_sensor_m) - offsetof(ReturnTruth, material) ==
                  offsetof(ReturnRecord, hit_sensor_m) - offsetof(ReturnRecord, material));

// Packet header, F + 1 firing poses (the last: the next packet's first firing), N returns.
std::size_t packet_record_bytes(const GroundTruthFileHeader& h) {
  return sizeof(PacketTruthHeader) + (h.firings_per_packet + 1) * sizeof(FiringPose) +
         h.returns_per_packet * sizeof(ReturnRecord);
}

template <typename T>
char* put(char* out, const T& value) {
  std::memcpy(out, &value, sizeof value);
  return out + sizeof value;
}

template <typename T>
const char* get(const char* in, T& value) {
  std::memcpy(&value, in, sizeof value);
  return in + sizeof value;
}

Eigen::Isometry3d pose_of(const FiringPose& f) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(f.quaternion_xyzw[3], f.quaternion_xyzw[0], f.quaternion_xyzw[1],
                                  f.quaternion_xyzw[2])
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(f.translation_m[0], f.translation_m[1], f.translation_m[2]);
  return T;
}

}  // namespace

static_assert(std::endian::native == std::endian::little,
              "the ground-truth records are written as in memory: little-endian hosts only");

const char* to_string(ReturnReason reason) {
  switch (reason) {
    case ReturnReason::kReturned:
      return "returned";
    case ReturnReason::kNoHit:
      return "no_hit";
    case ReturnReason::kOutOfRange:
      return "out_of_range";
    case ReturnReason::kTooWeak:
      return "too_weak";
    case ReturnReason::kDropped:
      return "dropped";
  }
  return "unknown";
}

namespace {

// `size` bytes at `offset` of the file, across partial writes and interrupts.
void write_at(int fd, const char* data, std::size_t size, off_t offset,
              const std::filesystem::path& path) {
  while (size > 0) {
    const ssize_t n = ::pwrite(fd, data, size, offset);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      throw InputError(path.string() + ": write failed at offset " + std::to_string(offset) + ": " +
                       std::strerror(n < 0 ? errno : ENOSPC));
    data += n;
    size -= static_cast<std::size_t>(n);
    offset += n;
  }
}

}  // namespace

GroundTruthWriter::GroundTruthWriter(const std::filesystem::path& path,
                                     const GroundTruthFileHeader& header, GroundTruthFormat format,
                                     const sensor::Calibration* calibration)
    : path_(path),
      temporary_(path.string() + ".tmp-" + std::to_string(::getpid())),
      header_(header),
      format_(format),
      packet_bytes_(packet_record_bytes(header)),
      next_record_(packet_bytes_) {
  if (format_ == GroundTruthFormat::kCompact && calibration == nullptr)
    throw ConfigError(path_.string() + ": the compact ground truth needs the unit's calibration");
  fd_ = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw InputError(path_.string() + ": cannot open for writing: " + std::strerror(errno));
  header_.packet_count = 0;
  if (format_ == GroundTruthFormat::kFull) {
    write_at(fd_, reinterpret_cast<const char*>(&header_), sizeof header_, 0, path_);
    return;
  }
  // The compact file: its header (rewritten at close) and the calibration, then the chunks.
  const std::string block = compact_truth::encode_calibration(*calibration);
  calibration_bytes_ = static_cast<std::uint32_t>(block.size());
  const compact_truth::FileHeader placeholder = compact_truth::compact_header(header_);
  write_at(fd_, reinterpret_cast<const char*>(&placeholder), sizeof placeholder, 0, path_);
  write_at(fd_, block.data(), block.size(), sizeof placeholder, path_);
  end_offset_ = sizeof placeholder + block.size();
}

GroundTruthWriter::~GroundTruthWriter() {
  if (fd_ >= 0) {
    ::close(fd_);
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
  }
}

void GroundTruthWriter::write(const PacketTruth& packet) {
  encode(packet, next_record_.data());
  write_encoded(packets_end_, next_record_);
}

void GroundTruthWriter::encode(const PacketTruth& packet, char* out) const {
  if (packet.firings.size() != header_.firings_per_packet ||
      packet.returns.size() != header_.returns_per_packet)
    throw ConfigError(path_.string() + ": packet " + std::to_string(packet.header.packet_index) +
                      " has " + std::to_string(packet.firings.size()) + " firings and " +
                      std::to_string(packet.returns.size()) + " returns, the file " +
                      std::to_string(header_.firings_per_packet) + " and " +
                      std::to_string(header_.returns_per_packet));
  out = put(out, packet.header);
  for (const FiringPose& pose : packet.firings) out = put(out, pose);
  out = put(out, packet.next_firing);
  // Straight into `out` (a record built on the stack and copied out stalled on store
  // forwarding: 6 % of a drive's time).
  for (const ReturnTruth& t : packet.returns) {
    out[0] = static_cast<char>(static_cast<unsigned>(t.reason) | (unsigned{t.flags} << kFlagShift));
    out[1] = static_cast<char>(t.semantic);
    std::memcpy(out + offsetof(ReturnRecord, material), &t.material, kSharedBytes);
    out += sizeof(ReturnRecord);
  }
}

void GroundTruthWriter::write_encoded(std::uint64_t first_packet, std::span<const char> records) {
  if (records.size() % packet_bytes_ != 0)
    throw ConfigError(path_.string() + ": " + std::to_string(records.size()) +
                      " bytes of records, not a whole number of packets of " +
                      std::to_string(packet_bytes_));
  if (format_ == GroundTruthFormat::kCompact) return write_compact(first_packet, records);
  const std::uint64_t packets = records.size() / packet_bytes_;
  write_at(fd_, records.data(), records.size(),
           static_cast<off_t>(sizeof header_ + first_packet * packet_bytes_), path_);
  const std::lock_guard lock(mutex_);
  packets_written_ += packets;
  packets_end_ = std::max(packets_end_, first_packet + packets);
}

void GroundTruthWriter::write_compact(std::uint64_t first_packet, std::span<const char> records) {
  constexpr std::uint64_t kChunk = compact_truth::kPacketsPerChunk;
  const std::uint64_t packets = records.size() / packet_bytes_;
  std::vector<std::pair<std::uint64_t, std::vector<char>>> complete;
  {
    const std::lock_guard lock(mutex_);
    packets_written_ += packets;
    packets_end_ = std::max(packets_end_, first_packet + packets);
    for (std::uint64_t p = first_packet; p < first_packet + packets;) {
      const std::uint64_t chunk = p / kChunk;
      const std::uint64_t end = std::min((chunk + 1) * kChunk, first_packet + packets);
      auto& [bytes, filled] = filling_[chunk];
      bytes.resize(kChunk * packet_bytes_);
      std::memcpy(bytes.data() + (p - chunk * kChunk) * packet_bytes_,
                  records.data() + (p - first_packet) * packet_bytes_, (end - p) * packet_bytes_);
      filled += end - p;
      if (filled == kChunk) {
        complete.emplace_back(chunk, std::move(bytes));
        filling_.erase(chunk);
      }
      p = end;
    }
  }
  // Compressed by this thread, outside the lock; appended in chunk order.
  for (auto& [chunk, bytes] : complete) {
    std::vector<char> compressed = compact_truth::encode_chunk(bytes, kChunk, header_);
    const std::lock_guard lock(mutex_);
    compressed_[chunk] = std::move(compressed);
    append_finished_chunks();
  }
}

void GroundTruthWriter::append_finished_chunks() {
  for (auto it = compressed_.find(next_chunk_); it != compressed_.end();
       it = compressed_.find(next_chunk_)) {
    write_at(fd_, it->second.data(), it->second.size(), static_cast<off_t>(end_offset_), path_);
    chunk_offsets_.push_back(end_offset_);
    end_offset_ += it->second.size();
    compressed_.erase(it);
    ++next_chunk_;
  }
}

void GroundTruthWriter::close() {
  if (fd_ < 0) return;
  if (packets_written_ != packets_end_)
    throw ConfigError(path_.string() + ": " + std::to_string(packets_written_) +
                      " packets written, but the last one is packet " +
                      std::to_string(packets_end_ - 1) + " (a packet is missing or twice)");
  header_.packet_count = packets_end_;
  if (format_ == GroundTruthFormat::kFull) {
    write_at(fd_, reinterpret_cast<const char*>(&header_), sizeof header_, 0, path_);
  } else {
    // The last chunk (the only one not full), then the chunk index and the header.
    constexpr std::uint64_t kChunk = compact_truth::kPacketsPerChunk;
    const std::uint64_t chunks = (packets_end_ + kChunk - 1) / kChunk;
    {
      const std::lock_guard lock(mutex_);
      for (auto& [chunk, entry] : filling_) {
        const std::uint64_t packets = std::min(kChunk, packets_end_ - chunk * kChunk);
        if (entry.second != packets)
          throw ConfigError(path_.string() + ": chunk " + std::to_string(chunk) + " has " +
                            std::to_string(entry.second) + " of its " + std::to_string(packets) +
                            " packets (a packet is missing or twice)");
        entry.first.resize(packets * packet_bytes_);
        compressed_[chunk] = compact_truth::encode_chunk(entry.first, packets, header_);
      }
      filling_.clear();
      append_finished_chunks();
    }
    if (next_chunk_ != chunks || !compressed_.empty())
      throw ConfigError(path_.string() + ": " + std::to_string(next_chunk_) +
                        " chunks written of " + std::to_string(chunks));
    compact_truth::FileHeader header = compact_truth::compact_header(header_);
    header.calibration_bytes = calibration_bytes_;
    header.index_offset = end_offset_;
    header.index_end = end_offset_ + chunk_offsets_.size() * sizeof(std::uint64_t);
    write_at(fd_, reinterpret_cast<const char*>(chunk_offsets_.data()),
             chunk_offsets_.size() * sizeof(std::uint64_t), static_cast<off_t>(end_offset_), path_);
    write_at(fd_, reinterpret_cast<const char*>(&header), sizeof header, 0, path_);
  }
  const int closed = ::close(fd_);
  fd_ = -1;
  if (closed != 0) {
    const int error = errno;
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
    throw InputError(path_.string() + ": write failed: " + std::strerror(error));
  }
  std::filesystem::rename(temporary_, path_);
}

namespace {

/// The header's packet shape for the HDL-64E in its return mode (both formats).
void check_packet_shape(const GroundTruthFileHeader& h, const std::filesystem::path& path) {
  if (h.return_mode > static_cast<std::uint32_t>(sensor::ReturnMode::kDual))
    throw InputError(path.string() + ": offset 40: return mode " + std::to_string(h.return_mode) +
                     " (0 strongest, 1 last, 2 dual)");
  const auto mode = static_cast<sensor::ReturnMode>(h.return_mode);
  const std::size_t firings = sensor::firings_per_packet(sensor::SensorModel::kHdl64e, mode);
  const std::size_t returns = mode == sensor::ReturnMode::kDual ? 2 : 1;
  if (h.lasers != 64 || h.firings_per_packet != firings ||
      h.returns_per_packet != firings * returns * 64)
    throw InputError(path.string() + ": offset 24: " + std::to_string(h.firings_per_packet) +
                     " firings, " + std::to_string(h.returns_per_packet) + " returns, " +
                     std::to_string(h.lasers) + " lasers per packet; the HDL-64E in this " +
                     "return mode has " + std::to_string(firings) + ", " +
                     std::to_string(firings * returns * 64) + ", 64");
}

}  // namespace

struct GroundTruthReader::Compact {
  std::vector<std::uint64_t> offsets;  // chunk i: offsets[i] .. offsets[i + 1]; last: the index
  std::unique_ptr<sensor::BeamGeometry> beams;
  std::uint64_t cached_chunk = std::numeric_limits<std::uint64_t>::max();
  std::vector<char> compressed, records;
};

GroundTruthReader::GroundTruthReader(GroundTruthReader&&) noexcept = default;
GroundTruthReader& GroundTruthReader::operator=(GroundTruthReader&&) noexcept = default;
GroundTruthReader::~GroundTruthReader() = default;

GroundTruthReader::GroundTruthReader(const std::filesystem::path& path)
    : path_(path), in_(path, std::ios::binary) {
  if (!in_) throw InputError(path.string() + ": cannot open ground-truth file");
  GroundTruthFileHeader expected;
  if (!in_.read(reinterpret_cast<char*>(&header_), sizeof header_))
    throw InputError(path.string() + ": truncated header (" + std::to_string(sizeof header_) +
                     " bytes expected at offset 0)");
  if (header_.magic == compact_truth::kMagic) {
    open_compact();
  } else {
    if (header_.magic != expected.magic)
      throw InputError(path.string() + ": offset 0: not a zenea ground-truth file (bad magic)");
    if (header_.version != 2)
      throw InputError(path.string() + ": offset 8: version " + std::to_string(header_.version) +
                       ", this reader knows 2 (version 1 files: re-run the simulation)");
    if (header_.header_bytes != sizeof header_ || header_.firing_pose_bytes != sizeof(FiringPose) ||
        header_.return_bytes != kReturnRecordBytes)
      throw InputError(path.string() + ": offset 12: record sizes " +
                       std::to_string(header_.header_bytes) + "/" +
                       std::to_string(header_.firing_pose_bytes) + "/" +
                       std::to_string(header_.return_bytes) + " do not match this reader");
    check_packet_shape(header_, path);
    packet_bytes_ = packet_record_bytes(header_);
    const auto size = std::filesystem::file_size(path);
    // The header's count against the file's size first: a corrupt count must not overflow.
    if (size < sizeof header_ || header_.packet_count > (size - sizeof header_) / packet_bytes_)
      throw InputError(path.string() + ": " + std::to_string(size) + " bytes, too few for the " +
                       std::to_string(header_.packet_count) + " packets of " +
                       std::to_string(packet_bytes_) +
                       " bytes its header declares (truncated or unfinished)");
    const std::uint64_t expected_size = sizeof header_ + header_.packet_count * packet_bytes_;
    if (size != expected_size)
      throw InputError(path.string() + ": " + std::to_string(size) + " bytes, the header's " +
                       std::to_string(header_.packet_count) + " packets need " +
                       std::to_string(expected_size) + " (truncated or unfinished)");
  }
  const auto mode = static_cast<sensor::ReturnMode>(header_.return_mode);
  firing_period_s_ = sensor::packet_period_s(sensor::SensorModel::kHdl64e, mode) /
                     static_cast<double>(header_.firings_per_packet);
}

void GroundTruthReader::open_compact() {
  const auto h = std::bit_cast<compact_truth::FileHeader>(header_);
  const std::string name = path_.string();
  if (h.version != compact_truth::kVersion || h.header_bytes != sizeof h)
    throw InputError(name + ": offset 8: compact version " + std::to_string(h.version) + " of " +
                     std::to_string(h.header_bytes) + " header bytes, this reader knows " +
                     std::to_string(compact_truth::kVersion) + " of 80");
  header_ = compact_truth::full_header(h);
  check_packet_shape(header_, path_);
  packet_bytes_ = packet_record_bytes(header_);
  // Every size against the file's before anything is allocated for it.
  const std::uint64_t size = std::filesystem::file_size(path_);
  if (h.packets_per_chunk == 0 || h.packets_per_chunk > 65536 ||
      h.packet_count > size * std::uint64_t{h.packets_per_chunk})
    throw InputError(name + ": offset 16: " + std::to_string(h.packet_count) + " packets in " +
                     std::to_string(h.packets_per_chunk) + "-packet chunks: not a compact file " +
                     "of " + std::to_string(size) + " bytes");
  const std::uint64_t chunks = (h.packet_count + h.packets_per_chunk - 1) / h.packets_per_chunk;
  const std::uint64_t data_offset = sizeof h + std::uint64_t{h.calibration_bytes};
  if (h.index_end != size || h.index_offset < data_offset || h.index_offset > size ||
      (size - h.index_offset) != chunks * sizeof(std::uint64_t))
    throw InputError(name + ": " + std::to_string(size) + " bytes, the header's index of " +
                     std::to_string(chunks) + " chunks at offset " +
                     std::to_string(h.index_offset) + " does not fit (truncated or unfinished)");
  compact_ = std::make_unique<Compact>();
  std::vector<char> block(h.calibration_bytes);
  in_.seekg(static_cast<std::streamoff>(sizeof h));
  in_.read(block.data(), static_cast<std::streamsize>(block.size()));
  compact_->offsets.resize(chunks);
  in_.seekg(static_cast<std::streamoff>(h.index_offset));
  in_.read(reinterpret_cast<char*>(compact_->offsets.data()),
           static_cast<std::streamsize>(chunks * sizeof(std::uint64_t)));
  if (!in_) throw InputError(name + ": read failed in the calibration block or the chunk index");
  compact_->offsets.push_back(h.index_offset);
  for (std::size_t i = 0; i < chunks; ++i)
    if (compact_->offsets[i] > compact_->offsets[i + 1] ||
        (i == 0 && compact_->offsets[0] != data_offset))
      throw InputError(name + ": chunk index entry " + std::to_string(i) + " (offset " +
                       std::to_string(compact_->offsets[i]) + ") out of order");
  compact_->beams = std::make_unique<sensor::BeamGeometry>(
      compact_truth::decode_calibration(block, name + " (calibration block)"));
}

const char* GroundTruthReader::full_record(std::uint64_t index) const {
  if (!compact_) {
    const auto offset = sizeof header_ + index * packet_bytes_;
    buffer_.resize(packet_bytes_);
    in_.seekg(static_cast<std::streamoff>(offset));
    in_.read(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
    if (!in_)
      throw InputError(path_.string() + ": read failed at offset " + std::to_string(offset));
    return buffer_.data();
  }
  Compact& c = *compact_;
  const std::uint64_t chunk = index / compact_truth::kPacketsPerChunk;
  if (chunk != c.cached_chunk) {
    c.compressed.resize(c.offsets[chunk + 1] - c.offsets[chunk]);
    in_.seekg(static_cast<std::streamoff>(c.offsets[chunk]));
    in_.read(c.compressed.data(), static_cast<std::streamsize>(c.compressed.size()));
    if (!in_)
      throw InputError(path_.string() + ": read failed at offset " +
                       std::to_string(c.offsets[chunk]));
    const std::uint64_t first = chunk * compact_truth::kPacketsPerChunk;
    const std::size_t packets = static_cast<std::size_t>(
        std::min<std::uint64_t>(compact_truth::kPacketsPerChunk, header_.packet_count - first));
    c.cached_chunk = std::numeric_limits<std::uint64_t>::max();  // until it decodes
    compact_truth::decode_chunk(c.compressed, packets, header_, *c.beams,
                                path_.string() + ": chunk " + std::to_string(chunk), c.records);
    c.cached_chunk = chunk;
  }
  return c.records.data() + (index % compact_truth::kPacketsPerChunk) * packet_bytes_;
}

PacketTruth GroundTruthReader::packet(std::uint64_t index) const {
  if (index >= header_.packet_count)
    throw ConfigError(path_.string() + ": packet " + std::to_string(index) + " of " +
                      std::to_string(header_.packet_count));
  const auto mode = static_cast<sensor::ReturnMode>(header_.return_mode);
  const std::size_t F = header_.firings_per_packet;
  const std::size_t R = header_.returns_per_packet / (F * 64);
  PacketTruth packet;
  const char* in = get(full_record(index), packet.header);
  packet.firings.resize(F);
  for (FiringPose& pose : packet.firings) in = get(in, pose);
  in = get(in, packet.next_firing);
  packet.returns.resize(header_.returns_per_packet);
  for (std::size_t f = 0; f < F; ++f) {
    // The pose of each laser: linear between this firing's pose and the next's (the format
    // document's interpolation rule, the simulator's own).
    const Eigen::Isometry3d T0 = pose_of(packet.firings[f]);
    const Eigen::Isometry3d T1 = pose_of(f + 1 < F ? packet.firings[f + 1] : packet.next_firing);
    for (std::size_t r = 0; r < R; ++r)
      for (int laser = 0; laser < 64; ++laser) {
        ReturnRecord record;
        in = get(in, record);
        ReturnTruth& t = packet.returns[(f * R + r) * 64 + static_cast<std::size_t>(laser)];
        t.firing = static_cast<std::uint8_t>(f);
        t.laser = static_cast<std::uint8_t>(laser);
        t.return_index = static_cast<std::uint8_t>(r);
        t.reason = static_cast<ReturnReason>(record.reason_flags & 0x0F);
        t.flags = static_cast<std::uint8_t>(record.reason_flags >> kFlagShift);
        t.semantic = record.semantic;
        t.material = record.material;
        t.object = record.object;
        t.true_range_m = record.true_range_m;
        t.incidence_rad = record.incidence_rad;
        t.hit_sensor_m = record.hit_sensor_m;
        const double offset_s = sensor::hdl64e_laser_time_offset_s(mode, f, laser);
        t.time_offset_s = static_cast<float>(offset_s);
        const double s =
            (packet.header.stamp_s + offset_s - packet.firings[f].stamp_s) / firing_period_s_;
        const Eigen::Matrix3d R_ws = T0.linear() + s * (T1.linear() - T0.linear());
        const Eigen::Vector3d t_ws = T0.translation() + s * (T1.translation() - T0.translation());
        const Eigen::Vector3d world =
            R_ws * Eigen::Vector3d(t.hit_sensor_m[0], t.hit_sensor_m[1], t.hit_sensor_m[2]) + t_ws;
        for (int k = 0; k < 3; ++k) t.hit_world_m[k] = static_cast<float>(world[k]);
      }
  }
  return packet;
}

void write_ground_truth_csv(const GroundTruthReader& reader, const std::filesystem::path& path) {
  sensor::write_file_atomically(path, [&](std::ostream& out) {
    out << "packet,stamp_s,firing,laser,return_index,reason,time_offset_s,true_range_m,"
           "incidence_rad,sensor_x_m,sensor_y_m,sensor_z_m,world_x_m,world_y_m,world_z_m,"
           "object,material,semantic,ground,own_vehicle,retroreflective\n";
    out << std::setprecision(9);
    for (std::uint64_t p = 0; p < reader.packet_count(); ++p) {
      const PacketTruth packet = reader.packet(p);
      for (const ReturnTruth& t : packet.returns) {
        out << packet.header.packet_index << ',' << std::setprecision(15) << packet.header.stamp_s
            << std::setprecision(9) << ',' << int{t.firing} << ',' << int{t.laser} << ','
            << int{t.return_index} << ',' << to_string(t.reason) << ',' << t.time_offset_s << ','
            << t.true_range_m << ',' << t.incidence_rad << ',' << t.hit_sensor_m[0] << ','
            << t.hit_sensor_m[1] << ',' << t.hit_sensor_m[2] << ',' << t.hit_world_m[0] << ','
            << t.hit_world_m[1] << ',' << t.hit_world_m[2] << ',';
        if (t.object == kNoObject)
          out << -1;
        else if (t.object == kOwnVehicleObject)
          out << "vehicle";
        else
          out << t.object;
        out << ',' << (t.material == 0xFFFF ? -1 : int{t.material}) << ','
            << (t.semantic == kNoSemantic ? -1 : int{t.semantic}) << ','
            << ((t.flags & kFlagGround) ? 1 : 0) << ',' << ((t.flags & kFlagOwnVehicle) ? 1 : 0)
            << ',' << ((t.flags & kFlagRetroreflective) ? 1 : 0) << '\n';
      }
    }
  });
}

}  // namespace zenea::sim
