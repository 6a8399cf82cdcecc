#include "sensor_model/sensor_physics.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "sensor_model/errors.hpp"

namespace zenea::sensor {

void RangeNoiseConfig::validate() const {
  require_config(sigma_m >= 0.0 && sigma_m <= 1.0, "noise.sigma_m", "in [0, 1] m");
  require_config(std::abs(bias_m) <= 1.0, "noise.bias_m", "in [-1, 1] m");
}

void IntensityModelConfig::validate() const {
  require_config(threshold_reflectivity > 0.0 && threshold_reflectivity <= 1.0,
                 "intensity.threshold_reflectivity", "in (0, 1]");
  require_config(threshold_range_m >= 1.0 && threshold_range_m <= 1000.0,
                 "intensity.threshold_range_m", "in [1, 1000] m");
  require_config(visibility_km >= 0.05 && visibility_km <= 1000.0, "intensity.visibility_km",
                 "in [0.05, 1000] km");
  require_config(retroreflective_gain >= 1.0 && retroreflective_gain <= 1000.0,
                 "intensity.retroreflective_gain", "in [1, 1000]");
  require_config(retroreflective_lobe_rad > 0.0 && retroreflective_lobe_rad <= 1.6,
                 "intensity.retroreflective_lobe_rad", "in (0, 1.6] rad");
  require_config(full_scale_reflectivity > 0.0 && full_scale_reflectivity <= 100.0,
                 "intensity.full_scale_reflectivity", "in (0, 100]");
  require_config(dropout_probability >= 0.0 && dropout_probability <= 1.0,
                 "intensity.dropout_probability", "in [0, 1]");
  for (std::size_t i = 0; i < laser_gain.size(); ++i)
    require_config(laser_gain[i] > 0.0 && laser_gain[i] <= 10.0,
                   "intensity.laser_gain[" + std::to_string(i) + "]", "in (0, 10]");
}

double atmospheric_extinction_per_m(double visibility_km) {
  const double q = visibility_km > 50.0  ? 1.6
                   : visibility_km > 6.0 ? 1.3
                                         : 0.585 * std::cbrt(visibility_km);
  const double alpha_per_km = 3.912 / visibility_km * std::pow(905.0 / 550.0, -q);
  return alpha_per_km * 1.0e-3;
}

SensorPhysics::SensorPhysics(IntensityModelConfig intensity, RangeNoiseConfig noise,
                             std::size_t lasers)
    : intensity_(std::move(intensity)), noise_(noise) {
  intensity_.validate();
  noise_.validate();
  if (!intensity_.laser_gain.empty() && intensity_.laser_gain.size() != lasers)
    throw ConfigError("intensity.laser_gain: " + std::to_string(intensity_.laser_gain.size()) +
                      " values for " + std::to_string(lasers) + " lasers");
  gain_ = intensity_.laser_gain.empty() ? std::vector<double>(lasers, 1.0) : intensity_.laser_gain;
  extinction_per_m_ = atmospheric_extinction_per_m(intensity_.visibility_km);
  const double r = intensity_.threshold_range_m;
  threshold_power_ =
      intensity_.threshold_reflectivity * std::exp(-2.0 * extinction_per_m_ * r) / (r * r);
}

EchoPhysics SensorPhysics::echo(double reflectivity, bool retroreflective, double incidence_rad,
                                double range_m, int laser) const {
  return echo(reflectivity, retroreflective, incidence_rad, std::cos(incidence_rad), range_m,
              laser);
}

FocalCorrection focal_correction(const LaserCorrectionF& c) {
  // ROS's focal offset (point_conversion.cpp, format reference section 2.5), in its float
  // arithmetic.
  return {256 * (1 - c.focal_distance / 13100) * (1 - c.focal_distance / 13100), c.focal_slope};
}

}  // namespace zenea::sensor
