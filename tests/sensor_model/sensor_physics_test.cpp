#include "sensor_model/sensor_physics.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace zenea::sensor {
namespace {

// detectable() decides most echoes from bounds on the attenuation; it must give echo()'s answer
// for every echo, above all those within rounding of the threshold. Clear air and thick fog (where
// the bounds are loose and exp() decides more often).
TEST(SensorPhysics, DetectableGivesEchoDetectedAnswerAroundTheThreshold) {
  for (const double visibility_km : {23.0, 0.2}) {
    IntensityModelConfig config;
    config.visibility_km = visibility_km;
    const SensorPhysics physics(config, RangeNoiseConfig{});
    int detected = 0, undetected = 0;
    for (double range_m = 0.5; range_m < 131.0; range_m *= 1.07) {
      // Reflectivity 1 at normal incidence: the apparent reflectivity is the reflectivity.
      const double threshold = 1.0 / physics.echo(1.0, false, 0.0, 1.0, range_m, 0).relative_power;
      for (const double relative : {-1e-6, -2e-9, -1e-9, -5e-10, -1e-12, -1e-15, 0.0, 1e-15, 1e-12,
                                    5e-10, 1e-9, 2e-9, 1e-6, 0.5, -0.5}) {
        const double reflectivity = threshold * (1.0 + relative);
        const bool expected = physics.echo(reflectivity, false, 0.0, 1.0, range_m, 0).detected();
        EXPECT_EQ(physics.detectable(reflectivity, range_m), expected)
            << "visibility " << visibility_km << " km, range " << range_m << " m, reflectivity "
            << reflectivity << " (threshold x (1 + " << relative << "))";
        ++(expected ? detected : undetected);
      }
    }
    EXPECT_GT(detected, 0);
    EXPECT_GT(undetected, 0);
  }
}

}  // namespace
}  // namespace zenea::sensor
