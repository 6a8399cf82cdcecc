#pragma once
// A top-view picture (PNG) of a scene with the route and the driven trajectory: triangles drawn
// from above lowest first (so roofs and crowns cover what is under them), coloured by semantic
// class and shaded by 905 nm reflectivity; the route in yellow, the driven rear-axle path in red,
// the acquisitions as white dots. North (world +y) up, 1 pixel = resolution_m. Encoded with
// OpenCV imgcodecs, a PRIVATE dependency of zenea::sim (docs/scenarios.md, "Top view").

#include <Eigen/Core>
#include <filesystem>
#include <string>

#include "scenes/scene.hpp"
#include "sim/vehicle_dynamics.hpp"

namespace zenea::sim {

struct TopViewConfig {
  double resolution_m = 0.1;
  double margin_m = 2.0;
  void validate() const;
};

/// The picture's extent: the scene's and the route's xy bounds grown by the margin.
struct TopViewFrame {
  Eigen::Vector2d lo_m = Eigen::Vector2d::Zero(), hi_m = Eigen::Vector2d::Zero();
  int width_px = 0, height_px = 0;
  double megapixels() const { return static_cast<double>(width_px) * height_px / 1e6; }
};
/// The largest picture write_top_view() draws (3 bytes per pixel in memory).
constexpr double kTopViewMaxMegapixels = 100.0;
/// Throws InputError for a scene without triangles; the size is not checked (the caller does).
TopViewFrame top_view_frame(const scenes::Scene& scene, const DrivePath& route,
                            const TopViewConfig& config);

/// What is wrong when `frame` exceeds kTopViewMaxMegapixels, and the resolution that fits.
std::string top_view_size_problem(const TopViewFrame& frame, const TopViewConfig& config);

/// Throws ConfigError (top_view_size_problem) when the picture would exceed the limit.
void write_top_view(const scenes::Scene& scene, const DrivePath& route, const DriveResult& drive,
                    const TopViewConfig& config, const std::filesystem::path& png_path);

}  // namespace zenea::sim
