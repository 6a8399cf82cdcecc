#pragma once
// The HDL-64E's packets as the simulator frames them, before any return is known: when the packet
// and each of its firings happen (firing_timing.hpp), the encoder angle at each firing (from the
// RPM, quantised to 0.01 deg), the block identifiers and the status bytes (status_cycle.hpp),
// with UTC time from the packet clock. The returns are the simulator's per-pulse path's to fill.
// docs/simulator.md, "What happens for each packet", steps 1, 2 and 9.

#include <array>
#include <cstddef>
#include <cstdint>

#include "sensor_model/calibration.hpp"
#include "sensor_model/packet.hpp"
#include "sensor_model/status_cycle.hpp"

namespace zenea::sensor {

struct PacketFramerConfig {
  ReturnMode return_mode = ReturnMode::kStrongest;
  double rpm = 600.0;                           // the encoder's rate; the data rate is fixed
  double start_rotation_deg = 0.0;              // encoder angle at the run's start
  std::int64_t hour_start_unix_s = 1325376000;  // UTC of the status cycle's time entries
  void validate() const;  // ConfigError: rpm in [300, 1200], angle finite, hour whole
};

/// One firing of the 64 lasers: when, at which encoder angle, and which one (the words of its
/// counter-based random keys).
struct FiringFrame {
  double start_s = 0.0;            // the firing's first laser, on the run's clock
  std::uint16_t rotation_raw = 0;  // encoder angle, 0.01 deg
  std::uint64_t revolution = 0;    // the encoder's turn count, + 2^30 (positive for any start)
  std::uint64_t index = 0;         // firings since the run's start
};

inline constexpr std::size_t kMaxFiringsPerPacket = 6;  // HDL-64E, single return

/// One packet's timing and firings.
struct PacketFrame {
  std::uint64_t index = 0;  // packets since the run's start
  double stamp_s = 0.0;     // the packet's time (its last firing), the run's clock
  std::uint32_t stamp_us_since_hour = 0;
  std::size_t firing_count = 0;
  std::array<FiringFrame, kMaxFiringsPerPacket> firings{};
  double next_firing_s = 0.0;  // the next packet's first firing
};

class PacketFramer {
 public:
  /// `calibration`: what the status cycle carries (64 lasers). Throws ConfigError on a bad
  /// config.
  PacketFramer(const Calibration& calibration, PacketFramerConfig config);

  /// Packet `packet_index` of a run whose packet 0's window starts at `run_start_s`.
  PacketFrame frame(double run_start_s, std::uint64_t packet_index) const;
  /// The packet's stamp, every block's identifier and encoder angle, and its status bytes; the
  /// returns are left as they are.
  void write_frame(const PacketFrame& frame, DataPacket& packet) const;
  /// Where return r (0, or 1 in dual return) of `laser` (0..63) in firing `firing` goes, in a
  /// packet of `returns_per_firing` returns per firing.
  static LaserReturnRaw& return_of(DataPacket& packet, std::size_t returns_per_firing,
                                   std::size_t firing, std::size_t r, int laser) {
    const std::size_t block = (firing * returns_per_firing + r) * 2 + (laser < 32 ? 0 : 1);
    return packet.blocks[block].returns[static_cast<std::size_t>(laser) % kLasersPerBlock];
  }

  std::size_t firings_per_packet() const { return firings_; }
  std::size_t returns_per_firing() const { return returns_; }
  double packet_period_s() const { return packet_period_s_; }
  double firing_period_s() const { return packet_period_s_ / static_cast<double>(firings_); }
  const PacketFramerConfig& config() const { return config_; }

 private:
  double firing_start_s(double stamp_s, std::size_t firing) const;

  PacketFramerConfig config_;
  StatusCycleWriter status_;
  std::size_t firings_ = 6, returns_ = 1;
  double packet_period_s_ = 0.0, first_firing_offset_s_ = 0.0;
};

}  // namespace zenea::sensor
