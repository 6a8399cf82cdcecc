#include "sensor_model/firing_timing.hpp"

#include <gtest/gtest.h>

#include "sensor_model/errors.hpp"

namespace zenea::sensor {
namespace {

constexpr double kUs = 1e-6;

TEST(FiringTiming, Hdl64eRatesAgreeWithTheManualAndRos) {
  EXPECT_NEAR(kHdl64ePointsPerSecond / 384.0, kHdl64ePacketsPerSecondSingle, 0.005);
  EXPECT_DOUBLE_EQ(packet_period_s(SensorModel::kHdl64e, ReturnMode::kStrongest), 288 * kUs);
  EXPECT_DOUBLE_EQ(packet_period_s(SensorModel::kHdl64e, ReturnMode::kDual), 172.8 * kUs);
  // 6 x 48 us is 0.0015 % off ROS's 3472.17 packets/s (48 us is the rounded firing period).
  EXPECT_NEAR(1.0 / packet_period_s(SensorModel::kHdl64e, ReturnMode::kStrongest),
              kHdl64ePacketsPerSecondSingle, 0.1);
  EXPECT_NEAR(1.0 / packet_period_s(SensorModel::kHdl64e, ReturnMode::kDual),
              kHdl64ePacketsPerSecondDual, 0.1);
  EXPECT_EQ(firings_per_packet(SensorModel::kHdl64e, ReturnMode::kStrongest), 6u);
  EXPECT_EQ(firings_per_packet(SensorModel::kHdl64e, ReturnMode::kDual), 3u);
}

TEST(FiringTiming, Hdl64eSingleReturnTable) {
  const auto t = [](std::size_t block, std::size_t channel) {
    return firing_time_offset_s(SensorModel::kHdl64e, ReturnMode::kStrongest, block, channel);
  };
  EXPECT_NEAR(t(11, 31), -2.34 * kUs, 1e-12);  // last laser of the last firing
  EXPECT_NEAR(t(10, 31), -2.34 * kUs, 1e-12);  // upper and lower blocks fire together
  EXPECT_NEAR(t(11, 0), -48.0 * kUs, 1e-12);
  EXPECT_NEAR(t(11, 1), -(42 + 4.74) * kUs, 1e-12);
  EXPECT_NEAR(t(0, 0), -288.0 * kUs, 1e-12);  // first laser of the packet: 6 x 48 us earlier
  EXPECT_NEAR(t(2, 5) - t(0, 5), 48.0 * kUs, 1e-12);
  for (std::size_t b = 0; b < 12; ++b) {
    for (std::size_t j = 1; j < 32; ++j) EXPECT_GT(t(b, j), t(b, j - 1));
  }
  EXPECT_NEAR(firing_start_offset_s(SensorModel::kHdl64e, ReturnMode::kStrongest, 5), -48.0 * kUs,
              1e-12);
  EXPECT_NEAR(hdl64e_laser_time_offset_s(ReturnMode::kStrongest, 2, 40), t(5, 8), 1e-15);
}

TEST(FiringTiming, Hdl64eDualReturnTable) {
  const auto t = [](std::size_t block, std::size_t channel) {
    return firing_time_offset_s(SensorModel::kHdl64e, ReturnMode::kDual, block, channel);
  };
  EXPECT_NEAR(t(11, 31), -3.5 * kUs, 1e-12);
  EXPECT_NEAR(t(8, 31), -3.5 * kUs, 1e-12);  // both returns of one firing share its time
  EXPECT_NEAR(t(0, 0), -(2 * 57.6 + 7.2 + 7 * 7.2) * kUs, 1e-12);
  EXPECT_EQ(firing_of_block(SensorModel::kHdl64e, ReturnMode::kDual, 7), 1u);
}

TEST(FiringTiming, Hdl32eAndVlp16) {
  EXPECT_NEAR(firing_time_offset_s(SensorModel::kHdl32e, ReturnMode::kStrongest, 3, 10),
              (3 * 46.08 + 10 * 1.152) * kUs, 1e-12);
  EXPECT_NEAR(firing_time_offset_s(SensorModel::kVlp16, ReturnMode::kStrongest, 3, 20),
              (3 * 110.592 + 55.296 + 4 * 2.304) * kUs, 1e-12);
  EXPECT_NEAR(firing_time_offset_s(SensorModel::kVlp16, ReturnMode::kDual, 3, 20),
              (110.592 + 55.296 + 4 * 2.304) * kUs, 1e-12);
  EXPECT_NEAR(packet_period_s(SensorModel::kVlp16, ReturnMode::kStrongest), 1327.104 * kUs, 1e-12);
  EXPECT_NEAR(packet_period_s(SensorModel::kHdl32e, ReturnMode::kStrongest), 552.96 * kUs, 1e-12);
  EXPECT_EQ(firings_per_packet(SensorModel::kVlp16, ReturnMode::kStrongest), 24u);
}

TEST(FiringTiming, RejectsOutOfRangeIndices) {
  EXPECT_THROW(firing_time_offset_s(SensorModel::kHdl64e, ReturnMode::kStrongest, 12, 0),
               ConfigError);
  EXPECT_THROW(firing_time_offset_s(SensorModel::kHdl64e, ReturnMode::kStrongest, 0, 32),
               ConfigError);
  EXPECT_THROW(firing_start_offset_s(SensorModel::kHdl64e, ReturnMode::kDual, 3), ConfigError);
  EXPECT_THROW(hdl64e_laser_time_offset_s(ReturnMode::kStrongest, 0, 64), ConfigError);
  EXPECT_THROW(packet_period_s(SensorModel::kUnknown, ReturnMode::kStrongest), ConfigError);
}

}  // namespace
}  // namespace zenea::sensor
