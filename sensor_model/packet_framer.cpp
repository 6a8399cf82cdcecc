#include "sensor_model/packet_framer.hpp"

#include <algorithm>
#include <cmath>

#include "sensor_model/errors.hpp"
#include "sensor_model/firing_timing.hpp"

namespace zenea::sensor {
namespace {

StatusConfig status_config(const PacketFramerConfig& config) {
  StatusConfig status;
  status.motor_rpm = static_cast<int>(std::lround(config.rpm));
  status.return_mode = config.return_mode;
  return status;
}

const PacketFramerConfig& validated(const PacketFramerConfig& config) {
  config.validate();
  return config;
}

std::uint32_t stamp_us_since_hour(double stamp_s) {
  const auto us = static_cast<std::int64_t>(std::llround(stamp_s * 1.0e6));
  constexpr std::int64_t kHourUs = 3600LL * 1000000LL;
  return static_cast<std::uint32_t>(((us % kHourUs) + kHourUs) % kHourUs);
}

}  // namespace

void PacketFramerConfig::validate() const {
  require_config(rpm >= 300.0 && rpm <= 1200.0, "packet_framer.rpm", "in [300, 1200]");
  require_config(std::isfinite(start_rotation_deg), "packet_framer.start_rotation_deg", "finite");
  require_config(hour_start_unix_s >= 0 && hour_start_unix_s % 3600 == 0,
                 "packet_framer.hour_start_unix_s", "a non-negative multiple of 3600");
}

PacketFramer::PacketFramer(const Calibration& calibration, PacketFramerConfig config)
    : config_(validated(config)),
      status_(calibration, status_config(config_)),
      firings_(sensor::firings_per_packet(SensorModel::kHdl64e, config.return_mode)),
      returns_(config.return_mode == ReturnMode::kDual ? 2 : 1),
      packet_period_s_(sensor::packet_period_s(SensorModel::kHdl64e, config.return_mode)),
      first_firing_offset_s_(firing_start_offset_s(SensorModel::kHdl64e, config.return_mode, 0)) {}

double PacketFramer::firing_start_s(double stamp_s, std::size_t firing) const {
  return firing < firings_
             ? stamp_s + firing_start_offset_s(SensorModel::kHdl64e, config_.return_mode, firing)
             : stamp_s + packet_period_s_ + first_firing_offset_s_;
}

PacketFrame PacketFramer::frame(double run_start_s, std::uint64_t packet_index) const {
  PacketFrame frame;
  frame.index = packet_index;
  frame.stamp_s =
      run_start_s + static_cast<double>(packet_index) * packet_period_s_ - first_firing_offset_s_;
  frame.stamp_us_since_hour = stamp_us_since_hour(frame.stamp_s);
  frame.firing_count = firings_;
  for (std::size_t f = 0; f < firings_; ++f) {
    FiringFrame& firing = frame.firings[f];
    firing.start_s = firing_start_s(frame.stamp_s, f);
    // The encoder angle at the firing's start, in 0.01 deg, counted from the run's start.
    const double units =
        (config_.start_rotation_deg + 360.0 * config_.rpm / 60.0 * (firing.start_s - run_start_s)) *
        100.0;
    const auto total_units = static_cast<std::int64_t>(std::llround(units));
    firing.rotation_raw = static_cast<std::uint16_t>(
        ((total_units % kRotationUnitsPerTurn) + kRotationUnitsPerTurn) % kRotationUnitsPerTurn);
    firing.revolution = static_cast<std::uint64_t>(
        std::floor(static_cast<double>(total_units) / kRotationUnitsPerTurn) + (1 << 30));
    firing.index = packet_index * firings_ + f;
  }
  frame.next_firing_s = firing_start_s(frame.stamp_s, firings_);
  return frame;
}

void PacketFramer::write_frame(const PacketFrame& frame, DataPacket& packet) const {
  packet.stamp_us_since_hour = frame.stamp_us_since_hour;
  const StatusBytes status = status_.bytes_for_packet(
      frame.index, status_time_from_unix(static_cast<double>(config_.hour_start_unix_s) +
                                         std::fmod(std::max(frame.stamp_s, 0.0), 3600.0)));
  packet.status_type = status.type;
  packet.status_value = status.value;
  // Per firing its blocks: upper and lower lasers of each return ([upper r1, lower r1, upper r2,
  // lower r2] in dual return), all at the firing's encoder angle.
  for (std::size_t f = 0; f < frame.firing_count; ++f)
    for (std::size_t block = f * 2 * returns_; block < (f + 1) * 2 * returns_; ++block) {
      packet.blocks[block].block_id = block % 2 == 0 ? kUpperBlockId : kLowerBlockId;
      packet.blocks[block].rotation_raw = frame.firings[f].rotation_raw;
    }
}

}  // namespace zenea::sensor
