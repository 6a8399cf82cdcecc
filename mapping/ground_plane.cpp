#include "mapping/ground_plane.hpp"

namespace zenea::mapping {

void GroundPlaneConfig::validate() const {
  limits.validate();
  paper.validate();
  robust.validate();
}

GroundPlane estimate_ground_plane(const sensor::Revolution& revolution,
                                  const GroundPlaneConfig& config) {
  GroundPlane paper = estimate_ground_plane_paper(revolution, config.paper, config.limits);
  if (config.method == PlaneMethod::kPaper) return paper;
  return estimate_ground_plane_robust(revolution, config.robust, config.limits, &paper);
}

}  // namespace zenea::mapping
