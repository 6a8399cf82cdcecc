#include "mapping/ground_plane.hpp"

namespace zenea::mapping {

void GroundPlaneConfig::validate() const {
  limits.validate();
  paper.validate();
  robust.validate();
  regional.validate();
}

GroundPlane estimate_ground_plane(const sensor::Revolution& revolution,
                                  const GroundPlaneConfig& config) {
  if (config.method == PlaneMethod::kRegional)
    return estimate_ground_model(revolution, config.regional, config.limits).under_vehicle;
  GroundPlane paper = estimate_ground_plane_paper(revolution, config.paper, config.limits);
  if (config.method == PlaneMethod::kPaper) return paper;
  return estimate_ground_plane_robust(revolution, config.robust, config.limits, &paper);
}

}  // namespace zenea::mapping
