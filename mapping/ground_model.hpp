#pragma once
// Beyond the paper: the ground the car stands on, and the ground around it region by region.
//
// - The plane under the vehicle: the level of the returns near the car (within vehicle_radius_m
//   of the sensor's foot), seeded by a prior plane, the previous revolution's (the head is fixed
//   to the car and the car to the road, so the plane under it moves little in the sensor frame
//   from one revolution to the next), and fitted by least squares in a band that shrinks to a
//   few times the returns' own spread: a road between raised pavements (+0.15 m) and grass gives
//   the road's plane, not a compromise through all levels. Without a prior (the first
//   revolution, or after a failure) the robust plane of the near returns
//   (mapping/robust_plane.hpp) and then their lowest level seed it.
// - The ground frame of a revolution (T_ground_sensor = plane_from_sensor(under_vehicle),
//   mapping/plane.hpp): Z' = that plane's upward normal, X' = the sensor's x axis projected on
//   it, origin = the sensor's foot on it; the local maps, the segmentation and the 6-DoF
//   mapper's projections use it.
// - Regions beyond the car (concentric rings cut into sectors in the ground frame, the layout of
//   Patchwork++'s concentric zone model, Lim et al. 2021-2022): each region gets its own plane,
//   fitted on its lowest returns and accepted only if it continues the region inside it (the
//   next one towards the car, the vehicle's plane for the first ring): a step of at most
//   max_step_m at their common edge and a slope within max_slope_change_deg. A region that does
//   not continue it (a wall's foot, a car, the road far below a bridge deck the car is on)
//   inherits the inner region's plane. So hills and ramps bend the ground region by region and
//   under an overpass the road below stays the ground.

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "mapping/plane.hpp"
#include "mapping/robust_plane.hpp"
#include "sensor_model/point.hpp"

namespace zenea::mapping {

// Beyond the paper: the ground under the car as it was seen before the car got there. Its own
// body hides the ground within ~9 m ahead and behind it (the simulated car on the hills), so on
// a crest or in a trough the returns around the car are not the surface it stands on (on the
// hills' crosswise crests mostly terrain falling away beside the road); a moment earlier that
// ground lay ahead, in view. The memory keeps recent revolutions' returns of the ground under
// the vehicle (GroundModel::vehicle_returns), placed by their poses in a frame whose z is up
// (the mapper's map frame), as the mean point of each cell of a horizontal grid; the plane the
// car stands on is the least-squares plane through the cells about its foot, the patch its
// wheels touch.
struct GroundMemoryConfig {
  bool enabled = true;
  double cell_m = 0.5;
  // The cells about the wheels' centre a surface is fitted on: this far across the heading,
  // and along it sqrt(6) x half the wheelbase when that is farther (GroundMemory::plane_under).
  double footprint_radius_m = 2.0;
  int min_cells = 12;         // fewer remembered there (at rest, at the start): none
  double min_extent_m = 0.3;  // the cells' RMS spread on both axes, at least
  // Beyond the vehicle's radius, the returns within GroundModelConfig::min_band_m of their
  // fitted region's plane are remembered too, out to this: on a crest or a climb the car hides
  // the road within ~16 m ahead, so the road it drives onto was last seen farther out.
  double remember_radius_m = 30.0;
  double forget_radius_m = 30.0;  // cells farther from the car are forgotten ...
  double max_age_s = 5.0;         // ... and cells not seen again for this long
  void validate() const;          // throws ConfigError naming the field and the allowed range
};

/// Where the car's wheels are, in the ground frame of the sensor (X' the sensor's x axis on the
/// ground, Y' to its left, origin the sensor's foot): the plane the car stands on is the plane
/// of their four contact points (docs/vehicle.md), which on a crest or a ramp's bend is not the
/// tangent under the sensor (0.35 m off on a 40 m crest: 0.5 deg). Defaults: the simulated car
/// (the head 1.0 m ahead of the rear axle, wheelbase 2.7 m, track 1.55 m).
struct WheelFootprint {
  double center_x_m = 0.35;  // the wheels' centre from the sensor's foot
  double center_y_m = 0.0;
  double wheelbase_m = 2.7;
  double track_m = 1.55;
  void validate() const;  // throws ConfigError naming the field and the allowed range
};

struct GroundModelConfig {
  // --- The plane under the vehicle ---
  WheelFootprint wheels;
  double vehicle_radius_m = 12.0;     // returns this near the sensor's foot (horizontally) fix it
  bool curved_vehicle_ground = true;  // fit a quadratic surface; its tangent at the car's foot
  double prior_band_m = 0.10;         // the first band about the prior plane: below a 15 cm kerb
  double min_band_m = 0.04;           // the last band: max(min_band_m, band_sigmas x RMS residual)
  double band_sigmas = 3.0;
  int fit_iterations = 8;  // least-squares refits, each in the band of the last
  int min_inliers = 200;   // fewer: no plane (the bootstrap is tried, then it fails)
  // Inliers must spread this far (RMS) on both plane axes: on a ramp one lane wide the car hides
  // the ramp beside it and within 9 m ahead and behind, leaving two strips 0.9 m RMS across.
  double min_extent_m = 0.5;
  double max_prior_change_deg = 5.0;  // a fit turned farther from its prior is refused
  // The surface's bend is carried to the next revolution (and the regions within the vehicle's
  // radius follow it) when its band holds this many times the returns of its tangent plane's.
  double min_bend_gain = 1.25;
  // Seeded, the fits take at most this many returns near the car, evenly strided (an HDL-64E
  // sees ~60,000 there; the plane of 20,000 is within 0.2 mm of theirs at 2 cm noise).
  int max_vehicle_returns = 20000;
  // A remembered plane (GroundMemory) replaces the fit when it is within max_prior_change_deg
  // of it and its height within this.
  double max_remembered_step_m = 0.5;
  GroundMemoryConfig memory;  // the mapper's, with the 6-DoF odometry
  // Without a prior: the robust plane of the near returns, then their lowest level (the road
  // beside raised pavements): the lowest height about it whose +-level_half_width_m window holds
  // at least level_min_fraction of the fullest window's returns, within level_search_m.
  RobustPlaneConfig bootstrap;
  double level_search_m = 0.40;      // a bridge deck's road 5 m below is not a level of the car's
  double level_half_width_m = 0.03;  // about the returns' vertical spread near the car
  double level_min_fraction = 0.25;

  // --- Regions (ground frame: horizontal distance from the sensor's foot, azimuth) ---
  // Ring edges from the vehicle's radius out; sectors per ring (one fewer entries than edges).
  std::vector<double> ring_edges_m = {4.0, 8.0, 12.0, 16.0, 20.0, 25.0, 30.0, 38.0, 46.0, 60.0};
  std::vector<int> ring_sectors = {16, 24, 32, 32, 40, 40, 40, 32, 32};
  int lowest_points = 10;         // a region's seed level: the mean of its lowest returns ...
  double seed_band_m = 0.10;      // ... and the returns up to this above it seed its plane
  double region_inlier_m = 0.08;  // then its plane's returns: within this of the plane
  int region_iterations = 3;
  int min_region_points = 20;
  double max_step_m = 0.30;            // a kerb, not a wall or a car (at the common edge)
  double max_slope_change_deg = 15.0;  // from the inner region's plane
  // A region's returns are searched within max_step_m + tan(max_slope_change) x its width
  // about the inner region's plane: a bridge deck 5 m above the road is never the road's ground.

  void validate() const;  // throws ConfigError naming the field and the allowed range
};

/// c a b d e f g of a GroundSurface.
using SurfaceCoefficients = Eigen::Matrix<double, 7, 1>;

/// The ground surface about the car: z' = c + a x' + b y' + d x'^2 + e x'y' + f y'^2 + g x'^3 in
/// the ground frame of `plane` (X' the sensor's x axis on it, origin the sensor's foot). The next
/// revolution's fit starts from it (moved by the car's motion): on a crest or a climb the
/// returns near the car are seen only where the surface has bent away from any plane (the car
/// hides the ground within ~4 m beside it and ~9 m ahead and behind), so a band about the prior's
/// plane alone holds no returns of the surface under the car. The cubic term is the road's
/// profile along the heading changing its bend (from a crest into a descent): with the returns
/// seen only 9-12 m ahead and behind, a quadratic took it into its slope at the car (the hills'
/// 20 % grades over 80 m: 0.35 m at 12 m, 0.3 deg).
struct GroundSurface {
  GroundPlane plane;
  SurfaceCoefficients coefficients = SurfaceCoefficients::Zero();
  double height_at(double x_m, double y_m) const;
};

/// `surface` (in the sensor frame of a revolution) in the sensor frame of another revolution,
/// the sensor at `T_old_new` (its pose in the old sensor frame): the same plane and the same
/// surface, in the new ground frame.
GroundSurface moved(const GroundSurface& surface, const Eigen::Isometry3d& T_old_new);

/// One region's ground in the ground frame: z' = slope_x x' + slope_y y' + offset_m.
struct RegionPlane {
  double slope_x = 0.0, slope_y = 0.0, offset_m = 0.0;
  int points = 0;       // returns it was fitted on (0: inherited)
  bool fitted = false;  // false: the inner region's plane, continued
  double height_at(double x_m, double y_m) const {
    return slope_x * x_m + slope_y * y_m + offset_m;
  }
};

struct GroundModel {
  bool valid = false;
  std::string failure;        // why not valid
  GroundPlane under_vehicle;  // the plane the car stands on, sensor frame
  bool from_prior = false;    // seeded by the prior (false: by the bootstrap)
  bool remembered = false;    // under_vehicle is the remembered plane (GroundMemory)
  GroundSurface surface;      // the fitted surface about the car, about under_vehicle
  // The returns the surface under the vehicle was fitted on (within its last band), then those
  // of the fitted regions out to memory.remember_radius_m within min_band_m of their planes,
  // sensor frame: what GroundMemory remembers.
  std::vector<Eigen::Vector3f> vehicle_returns;
  Eigen::Isometry3d T_ground_sensor = Eigen::Isometry3d::Identity();  // p_ground = T p_sensor
  // Regions ring by ring from the car out, each ring's sectors counter-clockwise from +X'.
  std::vector<RegionPlane> regions;
  std::vector<double> ring_edges_m;
  std::vector<int> ring_sectors, ring_first_region;
  // The region of each of the revolution's returns (-1: none), by its ground-frame (x', y'):
  // what the segmentation looks up instead of finding it again.
  std::vector<int> return_regions;

  /// The region holding ground-frame (x', y'), or -1 inside the first ring (the vehicle's plane
  /// holds there) and beyond the last.
  int region_of(double x_m, double y_m) const;
  /// Height of a ground-frame point above the ground under it (its region's, else the
  /// vehicle's plane).
  double height_above_ground(const Eigen::Vector3d& p_ground) const;
  /// The same, its region (region_of) known.
  double height_above_ground(const Eigen::Vector3d& p_ground, int region) const;

  /// region_of's tables, from the ring fields: the squared edges, each ring's sectors per
  /// radian, and the ring at the start of each of equal bins of the squared radius (each return
  /// is looked up: a search through the edges mispredicted).
  struct RegionLookup {
    std::vector<double> edges2_m2;
    std::vector<double> sectors_per_rad;
    std::vector<int> ring_of_bin;
    double bins_per_m2 = 0.0;
  };
  RegionLookup lookup;
};

/// The ground model of one revolution. `prior` (may be null or invalid): the plane the car stood
/// on in the previous revolution, in this revolution's sensor frame. `remembered` (may be null
/// or invalid): the plane under the car as GroundMemory remembers it, in the same frame; it
/// replaces the fit of the plane under the vehicle when it is near it. `prior_surface` (may be
/// null; its plane is then `prior`): the previous revolution's surface about the car, moved, whose
/// band the fit starts in. Invalid with a failure message when no plane under the vehicle is
/// found; never NaN.
GroundModel estimate_ground_model(const sensor::Revolution& revolution,
                                  const GroundModelConfig& config, const PlaneLimits& limits = {},
                                  const GroundPlane* prior = nullptr,
                                  const GroundPlane* remembered = nullptr,
                                  const GroundSurface* prior_surface = nullptr);

class GroundMemory {
 public:
  /// config.memory and config.wheels.
  explicit GroundMemory(const GroundModelConfig& config = {});

  /// The remembered plane under the wheels of a sensor at `T_frame_sensor` at `stamp_s` (a
  /// quadratic surface through the cells about the wheels' centre, and the plane through its
  /// points under the four wheels), placed by `estimate` (a plane near it, sensor frame), in
  /// the sensor frame; invalid (with the reason) when too few cells are remembered there.
  GroundPlane plane_under(const Eigen::Isometry3d& T_frame_sensor, const GroundPlane& estimate,
                          double stamp_s) const;
  /// Remembers ground returns (sensor frame) seen at `T_frame_sensor` at `stamp_s`; forgets the
  /// cells far from it or not seen for max_age_s.
  void add(const std::vector<Eigen::Vector3f>& ground_sensor,
           const Eigen::Isometry3d& T_frame_sensor, double stamp_s);
  std::size_t cells() const { return cells_.size(); }

 private:
  struct Cell {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();  // of the points in it, frame coordinates
    int count = 0;
    double stamp_s = 0.0;  // last seen
  };
  GroundMemoryConfig config_;
  WheelFootprint wheels_;
  std::unordered_map<std::int64_t, Cell> cells_;
  std::int64_t key(const Eigen::Vector3d& p_frame) const;
  static std::int64_t key_of(std::int64_t ix, std::int64_t iy);
};

}  // namespace zenea::mapping
