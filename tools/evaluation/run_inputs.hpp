#pragma once
// The inputs of the evaluation of one simulated run (the directory `zenea simulate` wrote),
// read once and shared by every method and the oracle (docs/evaluation.md, "Inputs").

#include <filesystem>
#include <memory>
#include <string>

#include "mapping/occupancy_raster.hpp"
#include "sensor_model/calibration.hpp"
#include "sensor_model/trajectory.hpp"
#include "sim/embree_scene.hpp"
#include "sim/surface_distance.hpp"

namespace zenea::evaluation {

struct RunInputs {
  std::filesystem::path run_dir;
  std::filesystem::path pcap;                  // capture.pcap
  std::filesystem::path ground_truth;          // ground_truth.bin
  std::filesystem::path ground_under_vehicle;  // ground_under_vehicle.txt, empty if absent
  sensor::Trajectory trajectory;               // true T_world_sensor on the capture's clock
  mapping::OccupancyRaster footprint;          // occupancy.yaml: the scene's obstacle footprint
  sensor::Calibration calibration;             // calibration.yaml of the run, else the built-in
  std::string scenario_name;
  std::unique_ptr<sim::SurfaceDistance> surface;  // null when the scenario is not at hand
  std::unique_ptr<sim::EmbreeScene> rays;         // likewise
};

/// Reads RUN_DIR; throws InputError naming the file that is missing or unreadable. The run
/// directory is only read.
RunInputs read_run_inputs(const std::filesystem::path& run_dir);

/// RUN_DIR/name, or InputError saying it is missing and what writes it.
std::filesystem::path require_run_file(const std::filesystem::path& run_dir,
                                       const std::string& name);

}  // namespace zenea::evaluation
