#pragma once
// The main (ground) plane of one revolution: the paper's method (section 1.1,
// mapping/paper_plane.hpp), the robust one (mapping/robust_plane.hpp) or the plane under the
// vehicle of the regional ground model (mapping/ground_model.hpp), chosen by
// GroundPlaneConfig::method. Frames, angles and the result type: mapping/plane.hpp.

#include "mapping/ground_model.hpp"
#include "mapping/paper_plane.hpp"
#include "mapping/plane.hpp"
#include "mapping/robust_plane.hpp"
#include "sensor_model/point.hpp"

namespace zenea::mapping {

/// kRegional: the ground model; the mapper seeds each revolution's with the previous one's.
enum class PlaneMethod { kPaper, kRobust, kRegional };

struct GroundPlaneConfig {
  PlaneMethod method = PlaneMethod::kPaper;  // used by estimate_ground_plane()
  PlaneLimits limits;                        // both methods
  PaperPlaneConfig paper;
  RobustPlaneConfig robust;
  GroundModelConfig regional;
  void validate() const;  // throws ConfigError naming the field and the allowed range
};

/// config.method: kPaper, kRobust seeded by the paper's estimate, or kRegional's plane under the
/// vehicle without a prior.
GroundPlane estimate_ground_plane(const sensor::Revolution& revolution,
                                  const GroundPlaneConfig& config);

}  // namespace zenea::mapping
