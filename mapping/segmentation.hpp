#pragma once
// Segmentation of a revolution into the main plane's points and the rest (paper section 1.2,
// figure 5), by the signed distance to the ground plane, or beyond the paper by the height above
// the ground model's region under each return (mapping/ground_model.hpp); also beyond the paper,
// the returns from the sensor's own vehicle, by their range.

#include <cstdint>
#include <vector>

#include "mapping/ground_model.hpp"
#include "mapping/plane.hpp"
#include "sensor_model/point.hpp"

namespace zenea::mapping {

inline constexpr std::uint8_t kOtherLabel = 0;   // "the rest of the points" (obstacles)
inline constexpr std::uint8_t kGroundLabel = 1;  // on the main plane
// The car carrying the sensor (roof, bonnet, mirrors): fixed in the sensor frame, so the maps
// and the registration leave these out (they would pull every transform towards zero motion).
inline constexpr std::uint8_t kOwnVehicleLabel = 2;

struct SegmentationConfig {
  double ground_threshold_m = 0.20;  // |signed distance| <= this is ground (HDL-64E +-5 cm noise,
                                     // kerbs and road camber)
  // Returns off the plane nearer than this (3D range from the sensor origin) are
  // kOwnVehicleLabel. 3 m: the
  // roof of a car under a roof-mounted head is within 2.6 m (a 4.5 m car, the head 1 m ahead of
  // its centre), and the HDL-64E's lowest laser (-24.8 deg) meets level ground 1.73 m below at
  // 4.1 m. 0 keeps every return (a head that sees no vehicle).
  double own_vehicle_range_m = 3.0;
  void validate() const;  // throws ConfigError naming the field and the allowed range
};

/// One label per point of `revolution` (same order). An invalid plane puts no point on the
/// ground.
std::vector<std::uint8_t> segment_ground(const sensor::Revolution& revolution,
                                         const GroundPlane& plane,
                                         const SegmentationConfig& config);

/// The same with the ground model: ground where |height above its region's plane| <= the
/// threshold. An invalid model puts no point on the ground.
std::vector<std::uint8_t> segment_ground(const sensor::Revolution& revolution,
                                         const GroundModel& model,
                                         const SegmentationConfig& config);

}  // namespace zenea::mapping
