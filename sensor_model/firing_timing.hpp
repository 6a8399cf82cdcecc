#pragma once
// When each laser fires, relative to the packet's timestamp. HDL-64E: the packet stamp is the
// time of the packet's LAST firing and the offsets are negative (VeloView's HDL64 timing,
// ../shared/reference/hdl64e-format.md section 2.6). HDL-32E and VLP-16: see docs/packet-format.md.
// The simulator uses the same functions to decide when each firing happens, so decoder and
// simulator agree by construction.

#include <cstddef>

#include "sensor_model/packet.hpp"

namespace zenea::sensor {

// HDL-64E S2/S3 data rates (S2/S2.1 manual p.13; ROS velodyne driver.cc packet rates).
inline constexpr double kHdl64ePointsPerSecond = 1333312.0;       // single return
inline constexpr double kHdl64ePacketsPerSecondSingle = 3472.17;  // 1333312 / 384
inline constexpr double kHdl64ePacketsPerSecondDual = 5787.03;    // S3 dual return
inline constexpr double kHdl64eFiringPeriodSingle_s = 48.0e-6;    // 6 firings per packet
inline constexpr double kHdl64eFiringPeriodDual_s = 57.6e-6;      // 3 firings per packet
// HDL-32E: 40 x 1.152 us per firing sequence, one sequence per block (HDL-32E manual, ROS).
inline constexpr double kHdl32eFiringPeriod_s = 46.08e-6;
inline constexpr double kHdl32eChannelPeriod_s = 1.152e-6;
// VLP-16: 16 x 2.304 us of firing then recharge = 55.296 us per sequence, two sequences per
// block (VLP-16 manual section 9, ROS VLP16_FIRING_TOFFSET / VLP16_DSR_TOFFSET).
inline constexpr double kVlp16SequencePeriod_s = 55.296e-6;
inline constexpr double kVlp16ChannelPeriod_s = 2.304e-6;

/// Number of distinct firings (encoder readings) in one packet: 64E 6 (single) or 3 (dual);
/// HDL-32E 12 (single) or 6 (dual); VLP-16 24 sequences (single) or 12 (dual).
std::size_t firings_per_packet(SensorModel model, ReturnMode mode);

/// Time between two packets: 64E 288 us single, 172.8 us dual; HDL-32E 552.96 us;
/// VLP-16 1327.104 us (dual modes of 32E/VLP: the same period, half the firings).
double packet_period_s(SensorModel model, ReturnMode mode);

/// Time of the laser in `channel` (0..31) of `block` (0..11), relative to the packet stamp.
/// HDL-64E single: -(floor((11-block)/2)*48 + T[(31-ch)%4] + ((31-ch)/4)*6) us,
/// T = {2.34, 3.54, 4.74, 6.0}; dual: -(floor((11-block)/4)*57.6 + T[(31-ch)%4] + ((31-ch)/4)*7.2),
/// T = {3.5, 4.7, 5.9, 7.2}. Throws ConfigError for block > 11 or channel > 31.
double firing_time_offset_s(SensorModel model, ReturnMode mode, std::size_t block,
                            std::size_t channel);

/// Which firing (0..firings_per_packet-1) of the packet a block belongs to (64E single: b/2,
/// dual: b/4; 32E: b (single) or b/2 (dual)). VLP-16: the first of the block's two sequences.
std::size_t firing_of_block(SensorModel model, ReturnMode mode, std::size_t block);

/// Time of the first laser of firing `firing` relative to the packet stamp (the simulator's
/// "when does firing k happen"); for the 64E, laser channel 0 of the firing.
double firing_start_offset_s(SensorModel model, ReturnMode mode, std::size_t firing);

/// HDL-64E: the time of `laser` (0..63; upper and lower blocks fire together) in firing
/// `firing`, relative to the packet stamp.
double hdl64e_laser_time_offset_s(ReturnMode mode, std::size_t firing, int laser);

}  // namespace zenea::sensor
