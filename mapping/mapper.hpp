#pragma once
// The paper's pipeline (figure 2), one revolution at a time: main plane (section 1.1) ->
// segmentation -> local maps M_BI / M_INT (section 1.2) -> registration against the previous
// revolution (section 2) -> chaining to the first revolution (eq. 5) -> global maps.
//
// Beyond the paper, the registration can be the 6-DoF scan-to-map odometry instead
// (RegistrationMethod::kOdometry, mapping/odometry.hpp): each revolution deskewed and placed by
// its full pose, its plane and local maps on the ground under it, the local maps projected
// into the global 2D map by that pose and the deskewed points into the 3D map.
//
// Failures never stop the mapper nor produce a NaN pose: a revolution without a plane, or whose
// registration fails, is flagged (RevolutionResult::failure), gets the motion predicted from
// the previous step (constant velocity) and is not added to the global maps; the next revolution
// registers against the last one that had local maps. Across a gap in the capture (stop-and-go
// acquisitions) the prediction is the last step across a gap, and the velocity that motion
// compensation uses comes only from steps without a gap. Across a sensor-clock jump or reset
// (sensor::Revolution::segment_start) nothing is predicted: the revolution is registered from
// the reference's pose, and its step teaches no velocity.

#include <chrono>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mapping/global_map.hpp"
#include "mapping/ground_plane.hpp"
#include "mapping/local_maps.hpp"
#include "mapping/odometry.hpp"
#include "mapping/refinement.hpp"
#include "mapping/registration.hpp"
#include "mapping/segmentation.hpp"
#include "sensor_model/point.hpp"
#include "sensor_model/trajectory.hpp"

namespace zenea::mapping {

/// How consecutive revolutions are placed: the paper's Harris registration of M_INT (section
/// 2), or the 6-DoF scan-to-map odometry (beyond the paper).
enum class RegistrationMethod { kHarris, kOdometry };

struct MapperConfig {
  GroundPlaneConfig plane;  // plane.method selects the paper's or the robust plane
  SegmentationConfig segmentation;
  LocalMapConfig grids;
  RegistrationMethod method = RegistrationMethod::kHarris;
  RegistrationConfig registration;            // kHarris
  RefineMethod refine = RefineMethod::kNone;  // kHarris: kNone = the paper's registration alone
  IcpConfig icp;
  bool motion_compensation = false;  // kHarris: de-skew each revolution from the velocity
  OdometryConfig odometry;           // kOdometry (deskews every revolution itself)
  bool predict_motion = true;        // centre the corner search on the constant-velocity guess
  // kHarris, beyond the paper (docs/mapping.md, "Named variants"): each revolution is
  // registered against this many previous mapped revolutions, and its pose is one least-squares
  // fit of its inliers with all of them, their corners in the map frame by their poses (the
  // chain's errors averaged instead of added step by step). 1 = the paper: the previous one.
  int reference_revolutions = 1;
  GlobalMapConfig global;
  // Stamp of a revolution whose stamps do not increase (KITTI .bin files carry none).
  double nominal_period_s = 0.1;
  bool keep_local_maps = false;  // keep every revolution's LocalMaps (for exporting them)
  // Keep every revolution's RevolutionResult in results(); false: only the last one, for a
  // caller that streams them (zenea map: MapExport), so that memory does not grow with them.
  bool keep_results = true;
  void validate() const;  // validates every part; throws ConfigError naming the field
};

/// Wall time of each stage for one revolution (steady_clock), seconds.
struct StageTimes {
  double deskew_s = 0.0;
  double plane_s = 0.0;
  double segmentation_s = 0.0;
  double grids_s = 0.0;
  double registration_s = 0.0;
  double refinement_s = 0.0;
  double global_map_s = 0.0;
  double total_s = 0.0;
};

struct RevolutionResult {
  std::uint64_t index = 0;  // the revolution's own index
  double stamp_s = 0.0;     // trajectory stamp
  std::size_t points = 0;
  GroundPlane plane;  // without its per-azimuth profile
  int ground_points = 0;
  RegistrationResult registration;  // kHarris: against the reference (last mapped) revolution
  IcpResult icp;                    // kHarris with refine = kIcp
  OdometryResult odometry;          // kOdometry
  bool registered = false;          // T_reference_current came from registration (not prediction)
  bool first = false;               // the global reference
  bool in_global_map = false;       // its maps and points were accumulated
  std::string failure;              // empty when the revolution was mapped normally
  Transform2d T_reference_current;
  Transform2d T_reference_predicted;  // the motion model's guess, before registration
  Transform2d T_map_plane;            // eq. (5): plane frame -> first plane frame (kOdometry:
                                      // the pose's projection on the map plane)
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  StageTimes times;
};

class Mapper {
 public:
  explicit Mapper(const MapperConfig& config);

  /// Runs the pipeline on one revolution and returns its result.
  const RevolutionResult& add(const sensor::Revolution& revolution);

  const MapperConfig& config() const { return config_; }
  /// Every revolution's result (only the last one with config.keep_results = false).
  const std::vector<RevolutionResult>& results() const { return results_; }
  const GlobalMap& global_map() const { return global_; }
  /// The global 3D map's tiles away from the vehicle spill into `directory` from now on
  /// (GlobalMap::spill_into): memory that does not grow with the drive.
  void spill_global_map_into(const std::filesystem::path& directory) {
    global_.spill_into(directory);
  }
  /// T_world_sensor per revolution of results() (world = first revolution's sensor frame).
  sensor::Trajectory trajectory() const;
  /// Every revolution's local maps when config.keep_local_maps, else empty.
  const std::vector<LocalMaps>& local_maps() const { return kept_local_maps_; }
  /// The last revolution's local maps (empty before the first add()).
  const LocalMaps& last_local_maps() const { return last_maps_; }
  /// The last revolution's segmentation (segment_ground()'s labels, one per point of the
  /// revolution as mapped: after motion compensation when that is on; empty before add()).
  const std::vector<std::uint8_t>& last_labels() const { return last_labels_; }

 private:
  MapperConfig config_;
  std::vector<RevolutionResult> results_;
  GlobalMap global_;
  std::vector<LocalMaps> kept_local_maps_;
  LocalMaps last_maps_;
  std::vector<std::uint8_t> last_labels_;
  // kRegional: the plane the car stood on in the last revolution that had one, the next one's
  // prior (the head is fixed to the car: in the sensor frame it moves little).
  GroundPlane ground_prior_;
  // kRegional: the surface about the car about ground_prior_ (its coefficients), the next fit's
  // start with the odometry.
  SurfaceCoefficients ground_surface_ = SurfaceCoefficients::Zero();
  // kOdometry: the pose of the revolution ground_prior_ came from, if registered.
  Eigen::Isometry3d T_world_prior_ = Eigen::Isometry3d::Identity();
  bool have_prior_pose_ = false;

  // kRegional with kOdometry: the ground under the car as seen before it got there.
  std::optional<GroundMemory> ground_memory_;

  /// The revolution's plane (the regional model seeded by `prior`, else the configured plane
  /// method) into result.plane, and its segmentation labels. With `T_map_sensor` (the
  /// odometry's registered pose) the ground memory gives the plane under the car where it
  /// remembers it, and remembers this revolution's ground. `prior_surface` (may be null): the
  /// regional model's start (its plane replaces `prior`); the fitted one goes to ground_surface_.
  std::vector<std::uint8_t> ground_and_labels(const sensor::Revolution& revolution,
                                              const GroundPlane* prior, RevolutionResult& result,
                                              const Eigen::Isometry3d* T_map_sensor = nullptr,
                                              const GroundSurface* prior_surface = nullptr);

  // The reference: the last revolution that had local maps.
  bool have_reference_ = false;
  struct Reference {
    IntensityCorners corners;  // its M_INT's Harris corners, detected once
    Transform2d T_map_plane;
  };
  // The last config.reference_revolutions revolutions that had local maps, the reference last.
  std::deque<Reference> references_;
  std::vector<Eigen::Vector2d> reference_icp_points_;
  Transform2d reference_T_map_plane_;
  double reference_stamp_s_ = 0.0;
  Eigen::Isometry3d T_plane_sensor_first_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d last_T_plane_sensor_ = Eigen::Isometry3d::Identity();
  Transform2d velocity_;  // per second, from the last registered step without a gap
  bool have_velocity_ = false;
  Transform2d gap_step_;  // the last registered step across a gap, its duration and stamp
  double gap_step_dt_s_ = 0.0, gap_step_stamp_s_ = 0.0;
  bool have_gap_step_ = false;

  // kOdometry.
  std::unique_ptr<LidarOdometry> odometry_;
  std::optional<Eigen::Isometry3d> T_map_world_;  // from the first revolution with a plane
  sensor::Revolution deskewed_;                   // scratch: the revolution being mapped

  Transform2d predicted_motion(double dt_s, bool across_gap, double stamp_s) const;
  Transform2d registered_to_references(const IntensityCorners& corners,
                                       const Transform2d& T_reference_current,
                                       std::vector<CornerMatch> reference_inliers) const;
  void add_by_odometry(const sensor::Revolution& input, RevolutionResult& result);
};

}  // namespace zenea::mapping
