#pragma once
// The observable truth (docs/evaluation.md, "Occupancy truth"): what the sensor really hit, read
// from ground_truth.bin return by return, turned into the occupancy truth of the grids the
// mapper builds. A cell is occupied where a return hit an obstacle surface within M_BI's height
// window above the level the car drives on, free where returns hit the ground (or a surface
// within the window of the level) and no obstacle, unknown where no return reached: a perfect
// mapper can know what a return reached and nothing else. Heights are taken from the level of
// each revolution, so under an overpass the road the car drives on keeps its own truth.

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "mapping/global_map.hpp"
#include "mapping/local_maps.hpp"
#include "sensor_model/point.hpp"
#include "sim/ground_truth.hpp"
#include "tools/evaluation/true_plane.hpp"

namespace zenea::evaluation {

/// What the truth says of one decoded return.
struct TrueReturn {
  Eigen::Vector3f hit_world_m = Eigen::Vector3f::Zero();
  Eigen::Vector3f hit_sensor_m = Eigen::Vector3f::Zero();  // sensor frame at its firing
  std::uint8_t flags = 0;                                  // sim::kFlag*
};

/// Reads ground_truth.bin alongside the capture, each packet's record once and in order, and
/// gives every decoded point its record.
class TruthStream {
 public:
  explicit TruthStream(const std::filesystem::path& ground_truth_bin);
  const sim::GroundTruthFileHeader& header() const { return reader_.header(); }
  /// The truth of each point of `revolution`, in its order. InputError when a point's record
  /// does not match it (the capture and the truth are not from one run).
  void returns_of(const sensor::Revolution& revolution, std::vector<TrueReturn>& out);

 private:
  sim::GroundTruthReader reader_;
  std::optional<sim::PacketTruth> packet_;  // the packet of the last point looked up
  std::uint64_t record_ = 0;                // its record number in the file
};

struct OccupancyTruthConfig {
  /// M_BI's height window: a non-ground return counts as an obstacle when it lies farther than
  /// this from the level the car drives on, with no upper limit (eq. 2 counts every return off
  /// the main plane). The mapper's segmentation threshold (SegmentationConfig's default).
  double min_obstacle_height_m = 0.20;
  /// Obstacle returns a cell needs in one revolution to be occupied in the truth; 0 = eq. (2)'s
  /// tau of the map under test (a cell with fewer is unknown: eq. 2 cannot mark it).
  int min_obstacle_returns = 0;
  /// The evidence threshold for a map whose eq. (2) threshold is `tau`.
  int evidence_for(int tau) const { return min_obstacle_returns > 0 ? min_obstacle_returns : tau; }
  void validate() const;
};

enum class ReturnClass : std::uint8_t {
  kGround,      // the scene's ground class: road, sidewalk, paving, grass, kerbs, ramps
  kObstacle,    // any other surface, farther than the window from the level
  kNearLevel,   // any other surface within the window of the level (below M_BI's threshold)
  kOwnVehicle,  // the car carrying the sensor
};

ReturnClass classify_return(const TrueReturn& truth, const WorldPlane& level,
                            const OccupancyTruthConfig& config);

/// The label the mapper's grid code would need for the return (mapping/segmentation.hpp):
/// kOtherLabel for an obstacle, kOwnVehicleLabel for the car, kGroundLabel for the rest.
std::uint8_t mapper_label(ReturnClass c);

/// Evidence a cell collects, as bits.
inline constexpr std::uint8_t kSawLevel = 1;      // ground, or a surface within the window
inline constexpr std::uint8_t kSawObstacle = 2;   // an obstacle surface
inline constexpr std::uint8_t kSawObstacles = 4;  // at least tau obstacle returns in one revolution
std::uint8_t evidence_of(ReturnClass c);
/// mapping::Occupancy of a cell's evidence: occupied with tau obstacle returns in a revolution;
/// unknown with fewer (eq. 2 cannot mark it, even with perfect labels; nor is it free); free
/// with the level seen and no obstacle; unknown where no return reached.
std::uint8_t occupancy_of(std::uint8_t evidence);

/// One revolution's evidence on a local map's cells (CV_8U, the bits above): each return's TRUE
/// hit point placed into the grid's plane frame by `T_plane_world`; `tau` is eq. (2)'s threshold
/// of the map under test.
cv::Mat local_evidence(const mapping::LocalMaps& grid, const Eigen::Isometry3d& T_plane_world,
                       const std::vector<TrueReturn>& returns,
                       const std::vector<ReturnClass>& classes, int tau);
/// Evidence as mapping::Occupancy, cell by cell (occupancy_of).
cv::Mat occupancy_of(const cv::Mat& evidence);

/// A plane frame's pose in a map frame projected on the map plane, the affine map from the
/// plane's (x', y') to the map's (x, y) that GlobalMap::add_projected places local maps with (a
/// planar motion gives the rigid transform GlobalMap::add uses).
Eigen::Affine2d projected(const Eigen::Isometry3d& T_map_plane);

/// A run's truth in a map frame: the union of the revolutions' local evidence, each placed with
/// the true pose onto the global map's lattice exactly as GlobalMap::add places M_BI (each
/// canvas cell takes the local cell under its centre), so that it differs from the map only
/// where the local maps or their poses do. Square cells of `cell_m`, edges at
/// lattice_origin_m + k cell_m on both axes (for the mapper's global map: the local maps' half
/// extent); it grows as revolutions arrive.
class GlobalTruth {
 public:
  GlobalTruth(double cell_m, double lattice_origin_m);
  /// One revolution's evidence (local_evidence()) on `grid`'s cells, its plane frame's (x', y')
  /// taken to the map frame's (x, y) by `map_from_plane` (projected()).
  void add(const cv::Mat& evidence, const mapping::LocalMaps& grid,
           const Eigen::Affine2d& map_from_plane);
  /// The truth on `map`'s canvas cells (CV_8U, mapping::Occupancy).
  cv::Mat on(const mapping::GlobalMap& map) const;

 private:
  std::int64_t lattice_index(double coordinate_m) const {
    return static_cast<std::int64_t>(std::floor((coordinate_m - origin_m_) / cell_m_));
  }
  double cell_m_, origin_m_;
  std::int64_t kx0_ = 0, ky0_ = 0;  // lattice index of cells_(0, 0): column x', row y'
  cv::Mat cells_;                   // CV_8U evidence bits
  cv::Mat warped_;                  // add()'s scratch
};

}  // namespace zenea::evaluation
