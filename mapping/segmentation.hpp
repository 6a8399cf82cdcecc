#pragma once
// Segmentation of a revolution into the main plane's points and the rest (paper section 1.2,
// figure 5), by the signed distance to the ground plane.

#include <cstdint>
#include <vector>

#include "mapping/ground_plane.hpp"
#include "sensor_model/point.hpp"

namespace zenea::mapping {

inline constexpr std::uint8_t kOtherLabel = 0;   // "the rest of the points" (obstacles)
inline constexpr std::uint8_t kGroundLabel = 1;  // on the main plane

struct SegmentationConfig {
  double ground_threshold_m = 0.20;  // |signed distance| <= this is ground (HDL-64E +-5 cm noise,
                                     // kerbs and road camber)
  void validate() const;             // throws ConfigError naming the field and the allowed range
};

/// One label per point of `revolution` (same order). An invalid plane labels every point
/// kOtherLabel.
std::vector<std::uint8_t> segment_ground(const sensor::Revolution& revolution,
                                         const GroundPlane& plane,
                                         const SegmentationConfig& config);

}  // namespace zenea::mapping
