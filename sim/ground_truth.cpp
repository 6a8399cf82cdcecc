#include "sim/ground_truth.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstddef>
#include <cstring>
#include <iomanip>

#include <Eigen/Geometry>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/firing_timing.hpp"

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
                                     const GroundTruthFileHeader& header)
    : path_(path),
      temporary_(path.string() + ".tmp-" + std::to_string(::getpid())),
      header_(header),
      packet_bytes_(packet_record_bytes(header)),
      next_record_(packet_bytes_) {
  fd_ = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw InputError(path_.string() + ": cannot open for writing: " + std::strerror(errno));
  header_.packet_count = 0;
  write_at(fd_, reinterpret_cast<const char*>(&header_), sizeof header_, 0, path_);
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
  const std::uint64_t packets = records.size() / packet_bytes_;
  write_at(fd_, records.data(), records.size(),
           static_cast<off_t>(sizeof header_ + first_packet * packet_bytes_), path_);
  const std::lock_guard lock(mutex_);
  packets_written_ += packets;
  packets_end_ = std::max(packets_end_, first_packet + packets);
}

void GroundTruthWriter::close() {
  if (fd_ < 0) return;
  if (packets_written_ != packets_end_)
    throw ConfigError(path_.string() + ": " + std::to_string(packets_written_) +
                      " packets written, but the last one is packet " +
                      std::to_string(packets_end_ - 1) + " (a packet is missing or twice)");
  header_.packet_count = packets_end_;
  write_at(fd_, reinterpret_cast<const char*>(&header_), sizeof header_, 0, path_);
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

GroundTruthReader::GroundTruthReader(const std::filesystem::path& path)
    : path_(path), in_(path, std::ios::binary) {
  if (!in_) throw InputError(path.string() + ": cannot open ground-truth file");
  GroundTruthFileHeader expected;
  if (!in_.read(reinterpret_cast<char*>(&header_), sizeof header_))
    throw InputError(path.string() + ": truncated header (" + std::to_string(sizeof header_) +
                     " bytes expected at offset 0)");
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
  if (header_.return_mode > static_cast<std::uint32_t>(sensor::ReturnMode::kDual))
    throw InputError(path.string() + ": offset 40: return mode " +
                     std::to_string(header_.return_mode) + " (0 strongest, 1 last, 2 dual)");
  const auto mode = static_cast<sensor::ReturnMode>(header_.return_mode);
  const std::size_t firings = sensor::firings_per_packet(sensor::SensorModel::kHdl64e, mode);
  const std::size_t returns = mode == sensor::ReturnMode::kDual ? 2 : 1;
  if (header_.lasers != 64 || header_.firings_per_packet != firings ||
      header_.returns_per_packet != firings * returns * 64)
    throw InputError(path.string() + ": offset 24: " + std::to_string(header_.firings_per_packet) +
                     " firings, " + std::to_string(header_.returns_per_packet) + " returns, " +
                     std::to_string(header_.lasers) + " lasers per packet; the HDL-64E in this " +
                     "return mode has " + std::to_string(firings) + ", " +
                     std::to_string(firings * returns * 64) + ", 64");
  firing_period_s_ =
      sensor::packet_period_s(sensor::SensorModel::kHdl64e, mode) / static_cast<double>(firings);
  packet_bytes_ = packet_record_bytes(header_);
  const auto size = std::filesystem::file_size(path);
  const std::uint64_t expected_size = sizeof header_ + header_.packet_count * packet_bytes_;
  if (size != expected_size)
    throw InputError(path.string() + ": " + std::to_string(size) + " bytes, the header's " +
                     std::to_string(header_.packet_count) + " packets need " +
                     std::to_string(expected_size) + " (truncated or unfinished)");
}

PacketTruth GroundTruthReader::packet(std::uint64_t index) const {
  if (index >= header_.packet_count)
    throw ConfigError(path_.string() + ": packet " + std::to_string(index) + " of " +
                      std::to_string(header_.packet_count));
  const auto offset = sizeof header_ + index * packet_bytes_;
  buffer_.resize(packet_bytes_);
  in_.seekg(static_cast<std::streamoff>(offset));
  in_.read(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
  if (!in_) throw InputError(path_.string() + ": read failed at offset " + std::to_string(offset));

  const auto mode = static_cast<sensor::ReturnMode>(header_.return_mode);
  const std::size_t F = header_.firings_per_packet;
  const std::size_t R = header_.returns_per_packet / (F * 64);
  PacketTruth packet;
  const char* in = get(buffer_.data(), packet.header);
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
