#pragma once
// A top-view picture (PNG) of a scene with the route and the driven trajectory: triangles drawn
// from above lowest first (so roofs and crowns cover what is under them), coloured by semantic
// class and shaded by 905 nm reflectivity; the route in yellow, the driven rear-axle path in red,
// the acquisitions as white dots. North (world +y) up, 1 pixel = resolution_m. Encoded with
// OpenCV imgcodecs, a PRIVATE dependency of zenea::sim (docs/scenarios.md, "Top view").

#include <filesystem>

#include "scenes/scene.hpp"
#include "sim/vehicle_dynamics.hpp"

namespace zenea::sim {

struct TopViewConfig {
  double resolution_m = 0.1;
  double margin_m = 2.0;
  void validate() const;
};

void write_top_view(const scenes::Scene& scene, const DrivePath& route, const DriveResult& drive,
                    const TopViewConfig& config, const std::filesystem::path& png_path);

}  // namespace zenea::sim
