#include "sensor_model/firing_timing.hpp"

#include <array>
#include <string>

#include "sensor_model/errors.hpp"

namespace zenea::sensor {
namespace {

constexpr double kMicro = 1.0e-6;
// VeloView HDL64EAdjustTimeStamp: the 32 channels of a firing fire in 8 groups of 4; these are
// the sub-offsets (us) within a group, indexed by (31 - channel) % 4.
constexpr std::array<double, 4> kHdl64eSingleGroupUs{2.34, 3.54, 4.74, 6.0};
constexpr std::array<double, 4> kHdl64eDualGroupUs{3.5, 4.7, 5.9, 7.2};
constexpr double kHdl64eSingleGroupStepUs = 6.0;
constexpr double kHdl64eDualGroupStepUs = 7.2;

bool dual(ReturnMode mode) { return mode == ReturnMode::kDual; }

void check_model(SensorModel model) {
  if (model == SensorModel::kUnknown) throw ConfigError("firing timing: unknown sensor model");
}

void check_indices(std::size_t block, std::size_t channel) {
  if (block >= kBlocksPerPacket || channel >= kLasersPerBlock) {
    throw ConfigError("firing timing: block " + std::to_string(block) + " (0..11) / channel " +
                      std::to_string(channel) + " (0..31) out of range");
  }
}

}  // namespace

std::size_t firings_per_packet(SensorModel model, ReturnMode mode) {
  check_model(model);
  switch (model) {
    case SensorModel::kHdl64e:
      return dual(mode) ? 3 : 6;
    case SensorModel::kHdl32e:
      return dual(mode) ? 6 : 12;
    default:
      return dual(mode) ? 12 : 24;
  }
}

double packet_period_s(SensorModel model, ReturnMode mode) {
  check_model(model);
  switch (model) {
    case SensorModel::kHdl64e:
      return dual(mode) ? 3 * kHdl64eFiringPeriodDual_s : 6 * kHdl64eFiringPeriodSingle_s;
    case SensorModel::kHdl32e:
      return kBlocksPerPacket * kHdl32eFiringPeriod_s;
    default:
      return kBlocksPerPacket * 2 * kVlp16SequencePeriod_s;
  }
}

std::size_t firing_of_block(SensorModel model, ReturnMode mode, std::size_t block) {
  check_model(model);
  check_indices(block, 0);
  switch (model) {
    case SensorModel::kHdl64e:
      return dual(mode) ? block / 4 : block / 2;
    case SensorModel::kHdl32e:
      return dual(mode) ? block / 2 : block;
    default:
      return dual(mode) ? 2 * (block / 2) : 2 * block;
  }
}

double firing_time_offset_s(SensorModel model, ReturnMode mode, std::size_t block,
                            std::size_t channel) {
  check_model(model);
  check_indices(block, channel);
  if (model == SensorModel::kHdl64e) {
    // Stamp = last firing; offsets negative (format reference section 2.6).
    const std::size_t dsr_rev = 31 - channel;
    const std::size_t block_rev = 11 - block;
    const double us =
        dual(mode) ? static_cast<double>(block_rev / 4) * 57.6 + kHdl64eDualGroupUs[dsr_rev % 4] +
                         static_cast<double>(dsr_rev / 4) * kHdl64eDualGroupStepUs
                   : static_cast<double>(block_rev / 2) * 48.0 + kHdl64eSingleGroupUs[dsr_rev % 4] +
                         static_cast<double>(dsr_rev / 4) * kHdl64eSingleGroupStepUs;
    return -us * kMicro;
  }
  const std::size_t firing = firing_of_block(model, mode, block);
  if (model == SensorModel::kHdl32e) {
    // Stamp = first firing; 1.152 us per channel (ROS HDL32E_DSR_TOFFSET / FIRING_TOFFSET).
    return static_cast<double>(firing) * kHdl32eFiringPeriod_s +
           static_cast<double>(channel) * kHdl32eChannelPeriod_s;
  }
  // VLP-16: channel c is laser c % 16 of sequence c / 16 (VLP-16 manual section 9.5).
  return static_cast<double>(firing + channel / 16) * kVlp16SequencePeriod_s +
         static_cast<double>(channel % 16) * kVlp16ChannelPeriod_s;
}

double firing_start_offset_s(SensorModel model, ReturnMode mode, std::size_t firing) {
  const std::size_t count = firings_per_packet(model, mode);
  if (firing >= count) {
    throw ConfigError("firing timing: firing " + std::to_string(firing) + " out of range 0.." +
                      std::to_string(count - 1));
  }
  switch (model) {
    case SensorModel::kHdl64e:
      return firing_time_offset_s(model, mode, firing * (dual(mode) ? 4 : 2), 0);
    case SensorModel::kHdl32e:
      return static_cast<double>(firing) * kHdl32eFiringPeriod_s;
    default:
      return static_cast<double>(firing) * kVlp16SequencePeriod_s;
  }
}

double hdl64e_laser_time_offset_s(ReturnMode mode, std::size_t firing, int laser) {
  if (laser < 0 || laser >= 64) {
    throw ConfigError("firing timing: laser " + std::to_string(laser) + " out of range 0..63");
  }
  const std::size_t count = firings_per_packet(SensorModel::kHdl64e, mode);
  if (firing >= count) {
    throw ConfigError("firing timing: firing " + std::to_string(firing) + " out of range 0.." +
                      std::to_string(count - 1));
  }
  const std::size_t block = firing * (dual(mode) ? 4 : 2) + (laser >= 32 ? 1 : 0);
  return firing_time_offset_s(SensorModel::kHdl64e, mode, block,
                              static_cast<std::size_t>(laser % 32));
}

}  // namespace zenea::sensor
