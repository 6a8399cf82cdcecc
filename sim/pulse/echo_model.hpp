#pragma once
// The echo model (docs/simulator.md, steps 6-8 and "Sensor physics"): what the sensor receives
// from each surface a pulse's (sub-)rays strike, the sub-rays' hits merged into echoes, the
// echoes the return mode reports, and each reported echo measured into the packet's raw distance
// and intensity. What a surface sends back and how an echo is measured are written once, as
// templates over T = double (one echo: the general path) and T = sensor::BeamLanes (one laser's
// pulses over 16 firings, a pulse per lane: the lane path), and why a return is what it is is
// one function for both, so the two paths cannot drift apart (tests compare their bytes).

#include <algorithm>
#include <array>
#include <type_traits>

#include "sim/pulse/isa.hpp"
#include "sim/simulator_internals.hpp"

namespace zenea::sim::ZENEA_PULSE_NAMESPACE {

// The mask and integer types beside T: one value (double) or a lane each (sensor::BeamLanes).
template <class T>
struct LaneTypes {
  using Mask = sensor::BeamLaneMask;
  using Ints = sensor::BeamLaneInts;
};
template <>
struct LaneTypes<double> {
  using Mask = bool;
  using Ints = int;
};
template <class T>
using MaskOf = typename LaneTypes<T>::Mask;
template <class T>
using IntsOf = typename LaneTypes<T>::Ints;

// A reported echo as the sensor measures it.
template <class T>
struct Measurement {
  IntsOf<T> distance_raw;   // 2 mm quanta; 0: outside the encodable distances
  IntsOf<T> intensity_raw;  // the byte, where distance_raw is not 0
};

// One surface struck by one sub-ray (the general path's).
struct RayHit {
  double distance_m = 0.0;  // decoded distance on the locus (the sensor's measured quantity)
  double range_m = 0.0;     // beam origin -> hit
  double incidence_rad = 0.0;
  double cos_incidence = 1.0;
  Eigen::Vector3d hit_sensor_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d hit_world_m = Eigen::Vector3d::Zero();
  SurfaceHit surface;
  bool own_vehicle = false;
};

// An echo: the merged sub-ray hits closer than echo_separation_m.
struct Echo {
  double distance_m = 0.0;
  double power = 0.0;       // relative to the detection threshold
  double intensity = 0.0;   // calibrated
  int representative = -1;  // the sub-ray hit giving the truth fields
  bool detected() const { return !(power < 1.0); }
};

// The echoes a pulse reports: chosen[r] for its return r, -1 for none.
using ChosenEchoes = std::array<int, 2>;

class EchoModel {
 public:
  EchoModel(const LidarSimulator::Impl& impl, const SimulatorConfig& config)
      : s_(impl),
        mode_(config.return_mode),
        returns_(impl.framer.returns_per_firing()),
        noise_enabled_(config.noise_enabled),
        dropouts_(impl.physics.intensity_config().dropout_probability > 0.0),
        min_range_m_(config.min_range_m),
        max_range_m_(config.max_range_m),
        echo_separation_m_(config.echo_separation_m),
        sub_ray_weight_(1.0 / static_cast<double>(impl.sub_ray_offsets.size())) {}

  // Reflectivity at 905 nm times the surface's response to the incidence (Lambert, the
  // retroreflective lobe) and the laser's gain.
  template <class T>
  T apparent_reflectivity(const T& reflectivity, const MaskOf<T>& retroreflective,
                          const T& incidence_rad, const T& cos_incidence, int laser) const {
    return s_.physics.apparent_reflectivity(reflectivity, retroreflective, incidence_rad,
                                            cos_incidence, laser);
  }
  // Whether the power received from `apparent` at range_m reaches the detection threshold (in
  // lanes most are decided without exp(), with the same answers).
  template <class T>
  MaskOf<T> detected(const T& apparent, const T& range_m) const {
    if constexpr (std::is_same_v<T, double>)
      return !(s_.physics.relative_power(apparent, range_m) < 1.0);
    else
      return s_.physics.detectable(apparent, range_m);
  }
  // What the ROS driver should report for `apparent`, 0..255.
  template <class T>
  T calibrated_intensity(const T& apparent) const {
    if constexpr (std::is_same_v<T, double>)
      return s_.physics.calibrated_intensity(sensor::EchoPhysics{apparent, 0.0});
    else
      return s_.physics.calibrated_intensity(apparent);
  }

  // A detected echo at decoded distance true_distance_m with calibrated `intensity`, measured
  // with its standard normal draw: range noise, the decoder's exact inverse to the 2 mm quantum
  // (BeamGeometry::raw_distance), and the byte whose ROS focal correction gives the intensity.
  template <class T>
  Measurement<T> measure(std::size_t laser_index, const T& true_distance_m, const T& intensity,
                         const T& standard_normal) const {
    const T distance_m = noise_enabled_
                             ? s_.physics.noisy_distance(true_distance_m, standard_normal)
                             : true_distance_m;
    Measurement<T> m;
    m.distance_raw = raw_distance(laser_index, distance_m);
    m.intensity_raw = raw_intensity(laser_index, m.distance_raw, intensity);
    return m;
  }

  // Why a return is what it is: from its echo (`detected`, at decoded distance true_distance_m,
  // measured to distance_raw) or, when no echo was detected, from the nearest surface (at
  // true_distance_m). `dropped()`: the dropout model's draw, made only when it decides.
  template <class Dropped>
  ReturnReason reason(bool detected, double true_distance_m, int distance_raw,
                      const Dropped& dropped) const {
    if (!detected)  // too weak, or inside the blocking zone, which the sensor cannot range
      return true_distance_m < min_range_m_ ? ReturnReason::kOutOfRange : ReturnReason::kTooWeak;
    if (true_distance_m < min_range_m_ || true_distance_m > max_range_m_ || distance_raw == 0)
      return ReturnReason::kOutOfRange;
    if (dropouts_ && dropped()) return ReturnReason::kDropped;
    return ReturnReason::kReturned;
  }

  // The echoes of one pulse of `laser` from its sub-rays' hits[0, hit_count), sorted by
  // distance here: a hit farther than echo_separation_m beyond the last echo starts a new one,
  // a nearer one merges into it (power-weighted distance, summed power and intensity, the
  // strongest hit representing it). Returns the number of echoes written to `echoes`.
  std::size_t merge_echoes(int laser, RayHit* hits, std::size_t hit_count, Echo* echoes) const {
    if (hit_count > 1)  // one sub-ray: nothing to sort
      std::sort(hits, hits + hit_count,
                [](const RayHit& a, const RayHit& b) { return a.distance_m < b.distance_m; });
    std::size_t count = 0;
    for (std::size_t k = 0; k < hit_count; ++k) {
      const RayHit& hit = hits[k];
      const scenes::Material& material = s_.material_of(hit.surface, hit.own_vehicle);
      const double apparent =
          apparent_reflectivity(material.reflectivity_905nm, material.retroreflective,
                                hit.incidence_rad, hit.cos_incidence, laser);
      const double power = sub_ray_weight_ * s_.physics.relative_power(apparent, hit.range_m);
      const double intensity = sub_ray_weight_ * calibrated_intensity(apparent);
      if (count == 0 || hit.distance_m - echoes[count - 1].distance_m > echo_separation_m_) {
        // A new echo: this hit's values as they are (no weighted average of one value).
        echoes[count++] = {hit.distance_m, power, intensity, static_cast<int>(k)};
        continue;
      }
      Echo& echo = echoes[count - 1];
      const double total = echo.power + power;
      if (total > 0)
        echo.distance_m = (echo.distance_m * echo.power + hit.distance_m * power) / total;
      echo.intensity += intensity;
      if (power > echo.power) echo.representative = static_cast<int>(k);
      echo.power = total;
    }
    return count;
  }

  // The echoes the return mode reports: strongest (the largest power), last (the farthest
  // detected), or dual: both, and when they coincide the second strongest stands in for the
  // last (HDL-32E/VLP-16 manuals' dual-return rule).
  ChosenEchoes choose(const Echo* echoes, std::size_t count) const {
    ChosenEchoes chosen{-1, -1};
    int strongest = -1, last = -1;
    for (std::size_t e = 0; e < count; ++e) {
      if (!echoes[e].detected()) continue;
      if (strongest < 0 || echoes[e].power > echoes[strongest].power)
        strongest = static_cast<int>(e);
      last = static_cast<int>(e);
    }
    chosen[0] = mode_ == sensor::ReturnMode::kLast ? last : strongest;
    if (returns_ == 2) {
      chosen[1] = last;
      if (last == strongest) {
        int second = -1;
        for (std::size_t e = 0; e < count; ++e)
          if (static_cast<int>(e) != strongest && echoes[e].power >= 1.0 &&
              (second < 0 || echoes[e].power > echoes[second].power))
            second = static_cast<int>(e);
        if (second >= 0) chosen[1] = second;
      }
    }
    return chosen;
  }

  bool noise_enabled() const { return noise_enabled_; }

 private:
  int raw_distance(std::size_t laser_index, double distance_m) const {
    return s_.geometry.raw_distance(laser_index, distance_m).value_or(0);
  }
  sensor::BeamLaneInts raw_distance(std::size_t laser_index,
                                    const sensor::BeamLanes& distance_m) const {
    return s_.geometry.raw_distance(laser_index, distance_m);
  }
  int raw_intensity(std::size_t laser_index, int distance_raw, double intensity) const {
    return sensor::SensorPhysics::raw_intensity_for(
        s_.focal[laser_index], static_cast<std::uint16_t>(distance_raw), intensity);
  }
  sensor::BeamLaneInts raw_intensity(std::size_t laser_index,
                                     const sensor::BeamLaneInts& distance_raw,
                                     const sensor::BeamLanes& intensity) const {
    return sensor::SensorPhysics::raw_intensity_for(s_.focal[laser_index], distance_raw, intensity);
  }

  const LidarSimulator::Impl& s_;
  sensor::ReturnMode mode_;
  std::size_t returns_;  // per firing: 2 in dual return
  bool noise_enabled_, dropouts_;
  double min_range_m_, max_range_m_;  // decoded distances
  double echo_separation_m_;
  double sub_ray_weight_;  // equal weights: a top-hat beam
};

}  // namespace zenea::sim::ZENEA_PULSE_NAMESPACE
