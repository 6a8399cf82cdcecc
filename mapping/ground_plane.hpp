#pragma once
// The main (ground) plane of one revolution: the paper's method (section 1.1,
// mapping/paper_plane.hpp) or the robust one (mapping/robust_plane.hpp), chosen by
// GroundPlaneConfig::method. Frames, angles and the result type: mapping/plane.hpp.

#include "mapping/paper_plane.hpp"
#include "mapping/plane.hpp"
#include "mapping/robust_plane.hpp"
#include "sensor_model/point.hpp"

namespace zenea::mapping {

enum class PlaneMethod { kPaper, kRobust };

struct GroundPlaneConfig {
  PlaneMethod method = PlaneMethod::kPaper;  // used by estimate_ground_plane()
  PlaneLimits limits;                        // both methods
  PaperPlaneConfig paper;
  RobustPlaneConfig robust;
  void validate() const;  // throws ConfigError naming the field and the allowed range
};

/// config.method: kPaper, or kRobust seeded by the paper's estimate.
GroundPlane estimate_ground_plane(const sensor::Revolution& revolution,
                                  const GroundPlaneConfig& config);

}  // namespace zenea::mapping
