#include "sim/compact_truth.hpp"

#include <zstd.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <utility>

#include "sensor_model/errors.hpp"

namespace zenea::sim::compact_truth {
namespace {

// The full format's record (docs/ground-truth-format.md): packet header, F + 1 poses, N returns.
constexpr std::size_t kHeaderBytes = sizeof(PacketTruthHeader);
constexpr std::size_t kPoseBytes = sizeof(FiringPose);
constexpr std::size_t kPoseWords = kPoseBytes / 8;  // stamp, rotation, t[3], q[4]
constexpr std::size_t kRangeOffset = 8;             // in a 28-byte return record
constexpr std::size_t kIncidenceOffset = 12;
constexpr std::size_t kHitOffset = 16;
// Per return: reason and flags, semantic class, material (2), object (4), true range (4).
constexpr std::size_t kStoredReturnBytes = 12;
/// Their {offset in the full record, width} in storage order.
constexpr std::array<std::pair<std::size_t, std::size_t>, 5> kStoredFields = {
    {{0, 1}, {1, 1}, {2, 2}, {4, 4}, {kRangeOffset, 4}}};
constexpr int kCompressionLevel = 3;  // zstd's default: ~300 MB/s per core, this data 7x smaller

struct Layout {
  std::size_t packets, firings, returns, record_bytes;
  std::size_t poses() const { return packets * (firings + 1); }
  std::size_t payload_bytes() const {
    return packets * kHeaderBytes + poses() * kPoseBytes + packets * returns * kStoredReturnBytes;
  }
};

Layout layout_of(std::size_t packets, const GroundTruthFileHeader& h) {
  return {packets, h.firings_per_packet, h.returns_per_packet,
          kHeaderBytes + (h.firings_per_packet + 1) * kPoseBytes +
              h.returns_per_packet * kReturnRecordBytes};
}

/// Writes `count` values of `width` bytes (read at `stride` from `in`) as `width` byte planes.
void split_planes(const char* in, std::size_t stride, std::size_t width, std::size_t count,
                  char* out) {
  for (std::size_t b = 0; b < width; ++b)
    for (std::size_t i = 0; i < count; ++i) out[b * count + i] = in[i * stride + b];
}

void join_planes(const char* in, std::size_t stride, std::size_t width, std::size_t count,
                 char* out) {
  for (std::size_t b = 0; b < width; ++b)
    for (std::size_t i = 0; i < count; ++i) out[i * stride + b] = in[b * count + i];
}

/// The order returns are stored in: laser by laser, each over the chunk's packets and firings
/// (a laser sees the same surfaces from one firing to the next: runs for the compressor).
template <typename F>
void for_each_return(const Layout& l, F visit) {
  const std::size_t per_packet = l.returns / 64;  // firings x returns per firing
  std::size_t i = 0;
  for (std::size_t laser = 0; laser < 64; ++laser)
    for (std::size_t p = 0; p < l.packets; ++p)
      for (std::size_t k = 0; k < per_packet; ++k, ++i)
        visit(i, p * l.record_bytes + kHeaderBytes + (l.firings + 1) * kPoseBytes +
                     (k * 64 + laser) * kReturnRecordBytes);
}

/// Where the return lands at `range_m` from the beam origin: the first such point on the
/// decoder's locus, the simulator's ray (beam_geometry.hpp); before the first piece and past
/// the last, along them.
Eigen::Vector3d point_at_range(const sensor::BeamLocus& locus, double range_m) {
  for (std::size_t i = 0; i < locus.count; ++i) {
    const sensor::BeamSegment& piece = locus.segments[i];
    const double length = piece.end_distance_m - piece.start_distance_m;
    const Eigen::Vector3d v = (piece.end_m - piece.start_m) / length;
    const Eigen::Vector3d a = piece.start_m - locus.origin_m;
    // |a + t v| = range: the smaller root inside the piece (open-ended at the locus' ends)
    const double qa = v.squaredNorm(), qb = 2.0 * a.dot(v),
                 qc = a.squaredNorm() - range_m * range_m;
    const double disc = qb * qb - 4.0 * qa * qc;
    if (disc < 0.0) continue;
    const double q = -0.5 * (qb + std::copysign(std::sqrt(disc), qb));
    double roots[2] = {q / qa, q != 0.0 ? qc / q : -qb / (2.0 * qa)};
    if (roots[1] < roots[0]) std::swap(roots[0], roots[1]);
    // Before the first piece only forwards of the point nearest the origin (the other root is
    // behind the sensor).
    const double lo = i == 0 ? std::min(0.0, -a.dot(v) / qa) : 0.0;
    const double hi = i + 1 == locus.count ? std::numeric_limits<double>::infinity() : length;
    for (const double t : roots)
      if (t >= lo && t <= hi) return piece.start_m + t * v;
  }
  return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
}

template <typename T>
void append(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof value);
}

template <typename T>
T take(std::span<const char>& in, const std::string& source) {
  if (in.size() < sizeof(T)) throw InputError(source + ": truncated calibration block");
  T value;
  std::memcpy(&value, in.data(), sizeof value);
  in = in.subspan(sizeof value);
  return value;
}

}  // namespace

FileHeader compact_header(const GroundTruthFileHeader& full) {
  FileHeader h;
  h.firings_per_packet = full.firings_per_packet;
  h.returns_per_packet = full.returns_per_packet;
  h.packet_count = full.packet_count;
  h.return_mode = full.return_mode;
  h.lasers = full.lasers;
  h.rpm = full.rpm;
  h.seed = full.seed;
  return h;
}

GroundTruthFileHeader full_header(const FileHeader& compact) {
  GroundTruthFileHeader h;
  h.firings_per_packet = compact.firings_per_packet;
  h.returns_per_packet = compact.returns_per_packet;
  h.packet_count = compact.packet_count;
  h.return_mode = compact.return_mode;
  h.lasers = compact.lasers;
  h.rpm = compact.rpm;
  h.seed = compact.seed;
  return h;
}

std::string encode_calibration(const sensor::Calibration& calibration) {
  std::string out;
  append(out, static_cast<std::uint32_t>(calibration.lasers.size()));
  append(out, calibration.distance_resolution_m);
  for (const auto& l : calibration.lasers) {
    append(out, static_cast<std::int32_t>(l.laser_id));
    for (const double v : {l.rot_correction_rad, l.vert_correction_rad, l.dist_correction_m,
                           l.dist_correction_x_m, l.dist_correction_y_m, l.vert_offset_correction_m,
                           l.horiz_offset_correction_m, l.focal_distance_m, l.focal_slope})
      append(out, v);
    append(out, static_cast<std::uint8_t>(l.two_pt_correction_available));
    append(out, static_cast<std::int32_t>(l.min_intensity));
    append(out, static_cast<std::int32_t>(l.max_intensity));
  }
  return out;
}

sensor::Calibration decode_calibration(std::span<const char> bytes, const std::string& source) {
  sensor::Calibration calibration;
  calibration.source = source;
  const auto lasers = take<std::uint32_t>(bytes, source);
  if (lasers != 64)
    throw InputError(source + ": calibration block of " + std::to_string(lasers) +
                     " lasers, the HDL-64E has 64");
  calibration.distance_resolution_m = take<double>(bytes, source);
  for (std::uint32_t i = 0; i < lasers; ++i) {
    sensor::LaserCalibration l;
    l.laser_id = take<std::int32_t>(bytes, source);
    for (double* v : {&l.rot_correction_rad, &l.vert_correction_rad, &l.dist_correction_m,
                      &l.dist_correction_x_m, &l.dist_correction_y_m, &l.vert_offset_correction_m,
                      &l.horiz_offset_correction_m, &l.focal_distance_m, &l.focal_slope})
      *v = take<double>(bytes, source);
    l.two_pt_correction_available = take<std::uint8_t>(bytes, source) != 0;
    l.min_intensity = take<std::int32_t>(bytes, source);
    l.max_intensity = take<std::int32_t>(bytes, source);
    if (l.laser_id != static_cast<int>(i))
      throw InputError(source + ": calibration block: laser " + std::to_string(i) + " has id " +
                       std::to_string(l.laser_id));
    calibration.lasers.push_back(l);
  }
  if (!bytes.empty()) throw InputError(source + ": calibration block longer than its lasers");
  return calibration;
}

std::vector<char> encode_chunk(std::span<const char> records, std::size_t packets,
                               const GroundTruthFileHeader& header) {
  const Layout l = layout_of(packets, header);
  if (records.size() != packets * l.record_bytes)
    throw ConfigError("compact ground truth: " + std::to_string(records.size()) +
                      " bytes are not " + std::to_string(packets) + " packet records");
  std::vector<char> payload(l.payload_bytes());
  char* out = payload.data();
  for (std::size_t p = 0; p < packets; ++p, out += kHeaderBytes)
    std::memcpy(out, records.data() + p * l.record_bytes, kHeaderBytes);
  // Poses: each 8-byte word as its difference (xor) to the previous pose's, in byte planes.
  std::vector<std::uint64_t> words(l.poses());
  for (std::size_t w = 0; w < kPoseWords; ++w) {
    std::uint64_t previous = 0;
    std::size_t k = 0;
    for (std::size_t p = 0; p < packets; ++p)
      for (std::size_t f = 0; f <= l.firings; ++f, ++k) {
        std::uint64_t word;
        std::memcpy(&word,
                    records.data() + p * l.record_bytes + kHeaderBytes + f * kPoseBytes + w * 8, 8);
        words[k] = word ^ previous;
        previous = word;
      }
    split_planes(reinterpret_cast<const char*>(words.data()), 8, 8, words.size(), out);
    out += 8 * words.size();
  }
  // Returns: the stored fields, each in byte planes over every return in storage order.
  const std::size_t count = packets * l.returns;
  std::vector<char> field(count * 4);
  for (const auto& [field_offset, field_width] : kStoredFields) {
    const std::size_t offset = field_offset, width = field_width;  // captured below (clang < 16)
    for_each_return(l, [&](std::size_t i, std::size_t at) {
      std::memcpy(field.data() + i * width, records.data() + at + offset, width);
    });
    split_planes(field.data(), width, width, count, out);
    out += width * count;
  }
  // One zstd frame with its content size and checksum (a corrupt chunk fails to decode).
  const std::unique_ptr<ZSTD_CCtx, decltype(&ZSTD_freeCCtx)> context(ZSTD_createCCtx(),
                                                                     &ZSTD_freeCCtx);
  ZSTD_CCtx_setParameter(context.get(), ZSTD_c_compressionLevel, kCompressionLevel);
  ZSTD_CCtx_setParameter(context.get(), ZSTD_c_checksumFlag, 1);
  std::vector<char> chunk(ZSTD_compressBound(payload.size()));
  const std::size_t size =
      ZSTD_compress2(context.get(), chunk.data(), chunk.size(), payload.data(), payload.size());
  if (ZSTD_isError(size))
    throw ConfigError(std::string("compact ground truth: zstd: ") + ZSTD_getErrorName(size));
  chunk.resize(size);
  return chunk;
}

void decode_chunk(std::span<const char> chunk, std::size_t packets,
                  const GroundTruthFileHeader& header, const sensor::BeamGeometry& beams,
                  const std::string& source, std::vector<char>& records) {
  const Layout l = layout_of(packets, header);
  std::vector<char> payload(l.payload_bytes());
  if (ZSTD_getFrameContentSize(chunk.data(), chunk.size()) != payload.size())
    throw InputError(source + ": a chunk that does not hold " + std::to_string(packets) +
                     " packets (corrupt or truncated)");
  const std::size_t size =
      ZSTD_decompress(payload.data(), payload.size(), chunk.data(), chunk.size());
  if (ZSTD_isError(size) || size != payload.size())
    throw InputError(source + ": a chunk does not decompress (" +
                     (ZSTD_isError(size) ? ZSTD_getErrorName(size) : "short") + ")");
  records.assign(packets * l.record_bytes, 0);
  const char* in = payload.data();
  for (std::size_t p = 0; p < packets; ++p, in += kHeaderBytes)
    std::memcpy(records.data() + p * l.record_bytes, in, kHeaderBytes);
  std::vector<std::uint64_t> words(l.poses());
  for (std::size_t w = 0; w < kPoseWords; ++w) {
    join_planes(in, 8, 8, words.size(), reinterpret_cast<char*>(words.data()));
    in += 8 * words.size();
    std::uint64_t previous = 0;
    std::size_t k = 0;
    for (std::size_t p = 0; p < packets; ++p)
      for (std::size_t f = 0; f <= l.firings; ++f, ++k) {
        previous ^= words[k];
        std::memcpy(records.data() + p * l.record_bytes + kHeaderBytes + f * kPoseBytes + w * 8,
                    &previous, 8);
      }
  }
  const std::size_t count = packets * l.returns;
  std::vector<char> field(count * 4);
  for (const auto& [field_offset, field_width] : kStoredFields) {
    const std::size_t offset = field_offset, width = field_width;  // captured below (clang < 16)
    join_planes(in, width, width, count, field.data());
    in += width * count;
    for_each_return(l, [&](std::size_t i, std::size_t at) {
      std::memcpy(records.data() + at + offset, field.data() + i * width, width);
    });
  }

  // The recomputed fields: each hit point on its laser's locus at the firing's encoder angle.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::size_t returns_per_firing = l.returns / l.firings;
  for (std::size_t p = 0; p < packets; ++p) {
    char* record = records.data() + p * l.record_bytes;
    char* returns = record + kHeaderBytes + (l.firings + 1) * kPoseBytes;
    for (std::size_t f = 0; f < l.firings; ++f) {
      std::uint16_t rotation_raw;
      std::memcpy(&rotation_raw, record + kHeaderBytes + f * kPoseBytes + 8, sizeof rotation_raw);
      if (rotation_raw > 35999)
        throw InputError(source + ": firing rotation " + std::to_string(rotation_raw) +
                         " out of range 0..35999");
      for (std::size_t laser = 0; laser < 64; ++laser) {
        const sensor::BeamLocus locus = beams.locus(
            laser, rotation_raw, beams.min_encodable_m(laser), beams.max_encodable_m(laser));
        for (std::size_t r = 0; r < returns_per_firing / 64; ++r) {
          char* t = returns + ((f * returns_per_firing) + r * 64 + laser) * kReturnRecordBytes;
          float range_m;
          std::memcpy(&range_m, t + kRangeOffset, sizeof range_m);
          std::array<float, 3> hit{nan, nan, nan};
          if (std::isfinite(range_m)) {
            const Eigen::Vector3d point = point_at_range(locus, range_m);
            for (int k = 0; k < 3; ++k)
              hit[static_cast<std::size_t>(k)] = static_cast<float>(point[k]);
          }
          std::memcpy(t + kIncidenceOffset, &nan, sizeof nan);
          std::memcpy(t + kHitOffset, hit.data(), sizeof hit);
        }
      }
    }
  }
}

}  // namespace zenea::sim::compact_truth
