#pragma once
// The HDL-64E's physical measurement models, used by the simulator: range noise, received power
// at 905 nm (reflectivity, incidence angle, range, atmosphere, per-laser gain), the detection
// threshold, random dropouts, and the choice of the raw intensity byte so that the ROS driver's
// focal intensity correction (point_conversion.hpp) yields the modelled calibrated intensity.
// Model, figures and sources: docs/simulator.md, section "Sensor physics".

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "sensor_model/beam_geometry.hpp"
#include "sensor_model/point_conversion.hpp"

namespace zenea::sensor {

struct RangeNoiseConfig {
  // Gaussian range error. sigma = 5/3 cm puts 99.73 % of the errors within +-5 cm (3 sigma),
  // the seed paper's accuracy figure; the S2 datasheet states "< 2 cm (1 sigma)" at 25 m.
  double sigma_m = 0.05 / 3.0;
  double bias_m = 0.0;
  void validate() const;  // sigma_m in [0, 1], |bias_m| <= 1
};

struct IntensityModelConfig {
  // Detection threshold, fixed by the datasheet's ranges: "50 m for pavement (0.10
  // reflectivity), 120 m for cars and foliage (0.80)" (HDL-64E S2 datasheet). A Lambertian
  // target of threshold_reflectivity at normal incidence is just detected at threshold_range_m.
  double threshold_reflectivity = 0.10;
  double threshold_range_m = 50.0;
  // Clear-air extinction from the meteorological visibility, Kruse model at 905 nm
  // (Kim, McArthur, Korevaar 2001): 23 km ("clear") -> 0.089 /km, i.e. 0.39 dB/km one way.
  double visibility_km = 23.0;
  // Retroreflective sheeting: a lobe around the incidence direction, peak gain relative to a
  // white Lambertian target of the same albedo, Gaussian half width in incidence angle.
  double retroreflective_gain = 30.0;
  double retroreflective_lobe_rad = 0.52;  // ~30 deg: sheeting entrance-angle range
  // Calibrated intensity 255 at this apparent reflectivity (rho * cos(incidence) * gain).
  double full_scale_reflectivity = 1.0;
  // Random loss of a detectable return (no echo for reasons not modelled: speckle, crosstalk).
  double dropout_probability = 0.0;
  // Per-laser transmit/receive gain (empty = all 1); real units differ by laser, which is why
  // intensities need per-beam calibration (Levinson & Thrun, RSS 2010).
  std::vector<double> laser_gain;

  void validate() const;  // ConfigError naming the field and its range
};

/// Clear-air extinction coefficient at 905 nm in 1/m from the visibility (Kruse:
/// alpha = 3.912 / V * (lambda / 550 nm)^-q, q = 1.6 for V > 50 km, 1.3 for 6..50 km,
/// 0.585 V^(1/3) below).
double atmospheric_extinction_per_m(double visibility_km);

/// What the physics says about one echo.
struct EchoPhysics {
  double apparent_reflectivity = 0.0;  // rho * (cos(i) [+ retro lobe]) * laser gain
  double relative_power = 0.0;         // received power / detection threshold power
  bool detected() const { return relative_power >= 1.0; }
};

/// A laser's constants in the ROS focal intensity correction (point_conversion.cpp).
struct FocalCorrection {
  float offset = 0.0f;  // 256 (1 - focal_distance / 13100)^2
  float slope = 0.0f;
};
FocalCorrection focal_correction(const LaserCorrectionF& correction);

class SensorPhysics {
 public:
  SensorPhysics(IntensityModelConfig intensity, RangeNoiseConfig noise, std::size_t lasers = 64);

  /// Received power of a surface of diffuse 905 nm `reflectivity` seen at `incidence_rad`
  /// (angle between the beam and the surface normal) from `range_m`, relative to the
  /// detection threshold: P ~ gain * rho_app * exp(-2 alpha r) / r^2 (lidar equation for an
  /// extended Lambertian target; the receiver sees the target fill the beam).
  EchoPhysics echo(double reflectivity, bool retroreflective, double incidence_rad, double range_m,
                   int laser) const;
  /// As echo(), given also cos(incidence_rad) (the simulator has it from a dot product; inline:
  /// once per simulated echo).
  EchoPhysics echo(double reflectivity, bool retroreflective, double incidence_rad,
                   double cos_incidence, double range_m, int laser) const {
    EchoPhysics echo;
    echo.apparent_reflectivity =
        apparent_reflectivity(reflectivity, retroreflective, incidence_rad, cos_incidence, laser);
    echo.relative_power = relative_power(echo.apparent_reflectivity, range_m);
    return echo;
  }

  /// EchoPhysics::relative_power of echo() from its apparent reflectivity: P ~ rho_app
  /// exp(-2 alpha r) / r^2 relative to the threshold power.
  double relative_power(double apparent_reflectivity, double range_m) const {
    const double r = std::max(range_m, 1.0e-3);
    return apparent_reflectivity * std::exp(-2.0 * extinction_per_m_ * r) / (r * r) /
           threshold_power_;
  }

  /// EchoPhysics::apparent_reflectivity of echo() (inline: once per simulated echo).
  double apparent_reflectivity(double reflectivity, bool retroreflective, double incidence_rad,
                               double cos_incidence, int laser) const {
    double response = std::max(0.0, cos_incidence);  // Lambert
    if (retroreflective) {
      const double x = incidence_rad / intensity_.retroreflective_lobe_rad;
      response += intensity_.retroreflective_gain * std::exp(-x * x);
    }
    return reflectivity * response * gain_[static_cast<std::size_t>(laser)];
  }

  /// apparent_reflectivity() of 16 echoes of one laser, in lanes (the same IEEE operations).
  BeamLanes apparent_reflectivity(const BeamLanes& reflectivity,
                                  const BeamLaneMask& retroreflective,
                                  const BeamLanes& incidence_rad, const BeamLanes& cos_incidence,
                                  int laser) const {
    BeamLanes apparent =
        reflectivity * cos_incidence.max(0.0) * gain_[static_cast<std::size_t>(laser)];
    if (!retroreflective.any()) return apparent;        // unrolled: cheaper than the loop's tests
    for (Eigen::Index j = 0; j < apparent.size(); ++j)  // rare: the retroreflective lobe's exp()
      if (retroreflective[j])
        apparent[j] =
            apparent_reflectivity(reflectivity[j], true, incidence_rad[j], cos_incidence[j], laser);
    return apparent;
  }
  /// echo(...).detected() of 16 echoes from their apparent reflectivities, with the same answers,
  /// but exp() only near the threshold: the attenuation e^-x lies in [1 - x, 1], so most echoes
  /// are decided by the bounds (the relative margin of 1e-9 is far above the rounding of either
  /// side).
  BeamLaneMask detectable(const BeamLanes& apparent_reflectivity, const BeamLanes& range_m) const {
    const BeamLanes r = range_m.max(1.0e-3);
    const BeamLanes unattenuated = apparent_reflectivity / (r * r) / threshold_power_;
    const BeamLanes lower_bound = unattenuated * (1.0 - 2.0 * extinction_per_m_ * r);
    BeamLaneMask detectable;  // compared in a plain loop: Eigen's comparisons are not vectorised
    for (Eigen::Index j = 0; j < r.size(); ++j) {
      detectable[j] = lower_bound[j] >= 1.0 + 1.0e-9;
      if (!detectable[j] && !(unattenuated[j] < 1.0 - 1.0e-9))  // undecided: as echo() decides
        detectable[j] = !(relative_power(apparent_reflectivity[j], range_m[j]) < 1.0);
    }
    return detectable;
  }
  /// Calibrated intensity (what the ROS driver should report), 0..255, range independent:
  /// 255 * min(1, rho_app / full_scale_reflectivity).
  double calibrated_intensity(const EchoPhysics& echo) const {
    return 255.0 * std::min(1.0, echo.apparent_reflectivity / intensity_.full_scale_reflectivity);
  }
  /// calibrated_intensity() of 16 apparent reflectivities.
  BeamLanes calibrated_intensity(const BeamLanes& apparent_reflectivity) const {
    return 255.0 * (apparent_reflectivity / intensity_.full_scale_reflectivity).min(1.0);
  }
  /// The raw intensity byte whose ROS focal correction at `distance_raw` gives
  /// `calibrated_intensity` (clamped to 0..255 where the correction alone overshoots); inline,
  /// with the laser's focal constants computed once: once per simulated return.
  static std::uint8_t raw_intensity_for(const FocalCorrection& focal, std::uint16_t distance_raw,
                                        double calibrated_intensity) {
    // Inverse of the ROS correction in the same float arithmetic:
    // I = raw + slope * |focal_offset - 256 (1 - raw_d / 65535)^2|.
    const float t = 1 - static_cast<float>(distance_raw) / 65535;
    const float correction = focal.slope * std::fabs(focal.offset - 256 * (t * t));
    // Rounded half up, then clamped to 0..255: std::round of the clamped value for every value,
    // without its libm call. Clamped as an integer (conditional moves): std::clamp of the double
    // compiled to branches, which the returns' data made unpredictable. The bounds keep the
    // conversion defined; no valid calibration reaches them.
    const double raw =
        std::clamp(calibrated_intensity - static_cast<double>(correction), -1.0e6, 1.0e6);
    return static_cast<std::uint8_t>(std::clamp(static_cast<int>(raw + 0.5), 0, 255));
  }
  /// raw_intensity_for() of 16 returns of one laser (the same float and double operations).
  static BeamLaneInts raw_intensity_for(const FocalCorrection& focal,
                                        const BeamLaneInts& distance_raw,
                                        const BeamLanes& calibrated_intensity) {
    const BeamLanesF t = 1.0f - distance_raw.cast<float>() / 65535.0f;
    const BeamLanesF correction = focal.slope * (focal.offset - 256.0f * (t * t)).abs();
    // Clamped before the truncation, which is monotonic: the same integers, in double lanes. A
    // lane without a return (NaN) clamps to 0, as max(0, NaN) is 0: converting NaN to int is
    // undefined.
    const BeamLanes clamped =
        BeamLanes::Zero().max((calibrated_intensity - correction.cast<double>()) + 0.5).min(255.0);
    return clamped.cast<int>();
  }

  /// The measured distance for true decoded distance `distance_m` and a standard normal draw.
  /// (T: double, or BeamLanes for 16 at once.)
  template <class T>
  T noisy_distance(const T& distance_m, const T& standard_normal) const {
    return distance_m + noise_.bias_m + noise_.sigma_m * standard_normal;
  }
  bool dropped(double uniform01) const { return uniform01 < intensity_.dropout_probability; }

  const IntensityModelConfig& intensity_config() const { return intensity_; }
  const RangeNoiseConfig& noise_config() const { return noise_; }

 private:
  IntensityModelConfig intensity_;
  RangeNoiseConfig noise_;
  double extinction_per_m_ = 0.0;
  double threshold_power_ = 0.0;  // rho_th * exp(-2 alpha r_th) / r_th^2
  std::vector<double> gain_;
};

}  // namespace zenea::sensor
