#include "sensor_model/sensor_physics.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>

namespace zenea::sensor {
namespace {

// detectable() decides most echoes from bounds on the attenuation; it must give echo()'s answer
// for every echo, above all those within rounding of the threshold. Clear air and thick fog (where
// the bounds are loose and exp() decides more often). Each lane holds another reflectivity.
TEST(SensorPhysics, DetectableGivesEchoDetectedAnswerAroundTheThreshold) {
  constexpr std::array<double, kBeamLanes> kRelative{-1e-6, -2e-9, -1e-9, -5e-10, -1e-12, -1e-15,
                                                     0.0,   1e-15, 1e-12, 5e-10,  1e-9,   2e-9,
                                                     1e-6,  0.5,   -0.5,  3e-10};
  for (const double visibility_km : {23.0, 0.2}) {
    IntensityModelConfig config;
    config.visibility_km = visibility_km;
    const SensorPhysics physics(config, RangeNoiseConfig{});
    int detected = 0, undetected = 0;
    for (double range_m = 0.5; range_m < 131.0; range_m *= 1.07) {
      // Reflectivity 1 at normal incidence: the apparent reflectivity is the reflectivity.
      const double threshold = 1.0 / physics.echo(1.0, false, 0.0, 1.0, range_m, 0).relative_power;
      BeamLanes reflectivity;
      for (Eigen::Index j = 0; j < reflectivity.size(); ++j)
        reflectivity[j] = threshold * (1.0 + kRelative[static_cast<std::size_t>(j)]);
      const BeamLaneMask answers = physics.detectable(reflectivity, BeamLanes::Constant(range_m));
      for (Eigen::Index j = 0; j < reflectivity.size(); ++j) {
        const bool expected = physics.echo(reflectivity[j], false, 0.0, 1.0, range_m, 0).detected();
        EXPECT_EQ(answers[j], expected)
            << "visibility " << visibility_km << " km, range " << range_m << " m, reflectivity "
            << reflectivity[j] << " (threshold x (1 + " << kRelative[static_cast<std::size_t>(j)]
            << "))";
        ++(expected ? detected : undetected);
      }
    }
    EXPECT_GT(detected, 0);
    EXPECT_GT(undetected, 0);
  }
}

// The simulator measures 16 pulses at once: the lane functions must give, bit for bit, what the
// one-at-a-time functions give for each lane, retroreflective lanes mixed with diffuse ones.
TEST(SensorPhysics, LaneFunctionsGiveTheScalarAnswersLaneByLane) {
  IntensityModelConfig config;
  config.laser_gain.assign(64, 1.0);
  config.laser_gain[5] = 0.83;
  const SensorPhysics physics(config, RangeNoiseConfig{});
  FocalCorrection focal;
  focal.offset = 256.0f * 0.6f * 0.6f;
  focal.slope = 1.3f;
  BeamLanes reflectivity, incidence_rad, cos_incidence, calibrated;
  BeamLaneMask retroreflective;
  BeamLaneInts distance_raw;
  for (Eigen::Index j = 0; j < reflectivity.size(); ++j) {
    reflectivity[j] = 0.05 + 0.06 * static_cast<double>(j);
    incidence_rad[j] = 0.09 * static_cast<double>(j);
    cos_incidence[j] = std::cos(incidence_rad[j]);
    retroreflective[j] = j % 5 == 2;
    distance_raw[j] = static_cast<int>(1 + 4093 * j);
    calibrated[j] = -20.0 + 19.0 * static_cast<double>(j);  // below 0 and above 255 too
  }
  const BeamLanes apparent =
      physics.apparent_reflectivity(reflectivity, retroreflective, incidence_rad, cos_incidence, 5);
  const BeamLanes calibrated_of_apparent = physics.calibrated_intensity(apparent);
  const BeamLaneInts intensity = SensorPhysics::raw_intensity_for(focal, distance_raw, calibrated);
  for (Eigen::Index j = 0; j < reflectivity.size(); ++j) {
    EchoPhysics echo;
    echo.apparent_reflectivity = physics.apparent_reflectivity(
        reflectivity[j], retroreflective[j], incidence_rad[j], cos_incidence[j], 5);
    EXPECT_EQ(apparent[j], echo.apparent_reflectivity) << "lane " << j;
    EXPECT_EQ(calibrated_of_apparent[j], physics.calibrated_intensity(echo)) << "lane " << j;
    EXPECT_EQ(intensity[j], SensorPhysics::raw_intensity_for(
                                focal, static_cast<std::uint16_t>(distance_raw[j]), calibrated[j]))
        << "lane " << j;
  }
  EXPECT_GT(apparent[2], 10.0 * apparent[1]);  // the retroreflective lobe is in the lanes
}

// The simulator computes every lane, also those without a return (NaN intensity): they must
// give a defined raw value (converting NaN to int is undefined; clang's UBSan reports it).
TEST(SensorPhysics, RawIntensityLanesWithoutAReturnGiveZero) {
  FocalCorrection focal;
  focal.offset = 256.0f * 0.6f * 0.6f;
  focal.slope = 1.3f;
  BeamLanes calibrated = BeamLanes::Constant(std::numeric_limits<double>::quiet_NaN());
  calibrated[3] = 120.0;
  const BeamLaneInts intensity =
      SensorPhysics::raw_intensity_for(focal, BeamLaneInts::Constant(5000), calibrated);
  for (Eigen::Index j = 0; j < intensity.size(); ++j)
    EXPECT_EQ(intensity[j], j == 3 ? SensorPhysics::raw_intensity_for(focal, 5000, 120.0) : 0)
        << "lane " << j;
}

}  // namespace
}  // namespace zenea::sensor
