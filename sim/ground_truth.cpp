#include "sim/ground_truth.hpp"

#include <unistd.h>

#include <bit>
#include <cstring>
#include <iomanip>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::sim {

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

GroundTruthWriter::GroundTruthWriter(const std::filesystem::path& path,
                                     const GroundTruthFileHeader& header)
    : path_(path),
      temporary_(path.string() + ".tmp-" + std::to_string(::getpid())),
      header_(header),
      buffer_(std::size_t{1} << 22) {
  file_ = std::fopen(temporary_.c_str(), "wb");
  if (!file_) throw InputError(path_.string() + ": cannot open for writing");
  std::setvbuf(file_, buffer_.data(), _IOFBF, buffer_.size());
  header_.packet_count = 0;
  if (std::fwrite(&header_, sizeof header_, 1, file_) != 1)
    throw InputError(path_.string() + ": cannot write the header");
}

GroundTruthWriter::~GroundTruthWriter() {
  if (file_) {
    std::fclose(file_);
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
  }
}

void GroundTruthWriter::write(const PacketTruth& packet) {
  if (packet.firings.size() != header_.firings_per_packet ||
      packet.returns.size() != header_.returns_per_packet)
    throw ConfigError(path_.string() + ": packet " + std::to_string(packet.header.packet_index) +
                      " has " + std::to_string(packet.firings.size()) + " firings and " +
                      std::to_string(packet.returns.size()) + " returns, the file " +
                      std::to_string(header_.firings_per_packet) + " and " +
                      std::to_string(header_.returns_per_packet));
  const bool ok = std::fwrite(&packet.header, sizeof packet.header, 1, file_) == 1 &&
                  std::fwrite(packet.firings.data(), sizeof(FiringPose), packet.firings.size(),
                              file_) == packet.firings.size() &&
                  std::fwrite(packet.returns.data(), sizeof(ReturnTruth), packet.returns.size(),
                              file_) == packet.returns.size();
  if (!ok) throw InputError(path_.string() + ": write failed (disk full?)");
  ++header_.packet_count;
}

void GroundTruthWriter::close() {
  if (!file_) return;
  const bool ok = std::fseek(file_, 0, SEEK_SET) == 0 &&
                  std::fwrite(&header_, sizeof header_, 1, file_) == 1 && std::fflush(file_) == 0;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!ok || !closed) {
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
    throw InputError(path_.string() + ": write failed");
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
  if (header_.version != 1)
    throw InputError(path.string() + ": offset 8: version " + std::to_string(header_.version) +
                     ", this reader knows 1");
  if (header_.header_bytes != sizeof header_ || header_.firing_pose_bytes != sizeof(FiringPose) ||
      header_.return_bytes != sizeof(ReturnTruth))
    throw InputError(path.string() + ": offset 12: record sizes " +
                     std::to_string(header_.header_bytes) + "/" +
                     std::to_string(header_.firing_pose_bytes) + "/" +
                     std::to_string(header_.return_bytes) + " do not match this reader");
  if (header_.firings_per_packet == 0 || header_.firings_per_packet > 12 ||
      header_.returns_per_packet == 0 || header_.returns_per_packet > 768)
    throw InputError(path.string() + ": offset 24: implausible firings/returns per packet");
  packet_bytes_ = sizeof(PacketTruthHeader) + header_.firings_per_packet * sizeof(FiringPose) +
                  header_.returns_per_packet * sizeof(ReturnTruth);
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
  PacketTruth packet;
  packet.firings.resize(header_.firings_per_packet);
  packet.returns.resize(header_.returns_per_packet);
  const auto offset = sizeof header_ + index * packet_bytes_;
  in_.seekg(static_cast<std::streamoff>(offset));
  in_.read(reinterpret_cast<char*>(&packet.header), sizeof packet.header);
  in_.read(reinterpret_cast<char*>(packet.firings.data()),
           static_cast<std::streamsize>(packet.firings.size() * sizeof(FiringPose)));
  in_.read(reinterpret_cast<char*>(packet.returns.data()),
           static_cast<std::streamsize>(packet.returns.size() * sizeof(ReturnTruth)));
  if (!in_) throw InputError(path_.string() + ": read failed at offset " + std::to_string(offset));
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
