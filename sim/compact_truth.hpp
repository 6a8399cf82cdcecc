#pragma once
// The compact ground-truth file: the full format's packet records (docs/ground-truth-format.md)
// in chunks of consecutive packets, each chunk column by column (every return's fields laser by
// laser over the chunk's packets, the poses as differences to the previous pose) and
// zstd-compressed, without the two fields a reader recomputes or does without: the hit point
// (from the true range along the calibration's beam, the locus the simulator casts along) and
// the incidence angle (NaN). GroundTruthWriter writes it and GroundTruthReader reads it like the
// full file; this header holds their shared codec.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "sensor_model/beam_geometry.hpp"
#include "sensor_model/calibration.hpp"
#include "sim/ground_truth.hpp"

namespace zenea::sim::compact_truth {

inline constexpr std::array<char, 8> kMagic{'Z', 'E', 'N', 'E', 'A', 'G', 'C', '\0'};
inline constexpr std::uint32_t kVersion = 1;
inline constexpr std::uint32_t kPacketsPerChunk = 512;  // ~1.5 revolutions, 5.8 MB decoded

/// The compact file's header, 80 bytes, little-endian (docs/ground-truth-format.md).
struct FileHeader {
  std::array<char, 8> magic = kMagic;
  std::uint32_t version = kVersion;
  std::uint32_t header_bytes = 80;
  std::uint32_t firings_per_packet = 6;
  std::uint32_t returns_per_packet = 384;
  std::uint64_t packet_count = 0;  // written at close, as the two offsets below
  std::uint32_t return_mode = 0;
  std::uint32_t lasers = 64;
  double rpm = 600.0;
  std::uint64_t seed = 0;
  std::uint32_t packets_per_chunk = kPacketsPerChunk;
  std::uint32_t calibration_bytes = 0;  // the calibration block right after this header
  std::uint64_t index_offset = 0;       // the chunk index: one uint64 file offset per chunk
  std::uint64_t index_end = 0;          // = the file size
};
static_assert(sizeof(FileHeader) == 80);

FileHeader compact_header(const GroundTruthFileHeader& full);
GroundTruthFileHeader full_header(const FileHeader& compact);

/// The calibration, field by field as raw little-endian values (the reader recomputes hit
/// points with exactly the corrections the simulator cast along).
std::string encode_calibration(const sensor::Calibration& calibration);
sensor::Calibration decode_calibration(std::span<const char> bytes, const std::string& source);

/// `packets` full-format packet records (GroundTruthWriter::encode's) as one compressed chunk.
std::vector<char> encode_chunk(std::span<const char> records, std::size_t packets,
                               const GroundTruthFileHeader& header);

/// A chunk back to full-format records: hit_sensor_m recomputed, incidence_rad NaN. Throws
/// InputError naming `source` if the chunk does not decompress to `packets` packets.
void decode_chunk(std::span<const char> chunk, std::size_t packets,
                  const GroundTruthFileHeader& header, const sensor::BeamGeometry& beams,
                  const std::string& source, std::vector<char>& records);

}  // namespace zenea::sim::compact_truth
