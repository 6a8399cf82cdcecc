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
#include <string>
#include <vector>

#include "mapping/plane.hpp"
#include "mapping/robust_plane.hpp"
#include "sensor_model/point.hpp"

namespace zenea::mapping {

struct GroundModelConfig {
  // --- The plane under the vehicle ---
  double vehicle_radius_m = 12.0;     // returns this near the sensor's foot (horizontally) fix it
  bool curved_vehicle_ground = true;  // fit a quadratic surface; its tangent at the car's foot
  double prior_band_m = 0.10;         // the first band about the prior plane: below a 15 cm kerb
  double min_band_m = 0.04;           // the last band: max(min_band_m, band_sigmas x RMS residual)
  double band_sigmas = 3.0;
  int fit_iterations = 8;             // least-squares refits, each in the band of the last
  int min_inliers = 200;              // fewer: no plane (the bootstrap is tried, then it fails)
  double min_extent_m = 1.0;          // inliers must spread this far (RMS) on both plane axes
  double max_prior_change_deg = 5.0;  // a fit turned farther from its prior is refused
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
  Eigen::Isometry3d T_ground_sensor = Eigen::Isometry3d::Identity();  // p_ground = T p_sensor
  // Regions ring by ring from the car out, each ring's sectors counter-clockwise from +X'.
  std::vector<RegionPlane> regions;
  std::vector<double> ring_edges_m;
  std::vector<int> ring_sectors, ring_first_region;

  /// The region holding ground-frame (x', y'), or -1 inside the first ring (the vehicle's plane
  /// holds there) and beyond the last.
  int region_of(double x_m, double y_m) const;
  /// Height of a ground-frame point above the ground under it (its region's, else the
  /// vehicle's plane).
  double height_above_ground(const Eigen::Vector3d& p_ground) const;
};

/// The ground model of one revolution. `prior` (may be null or invalid): the plane the car stood
/// on in the previous revolution, in this revolution's sensor frame. Invalid with a failure
/// message when no plane under the vehicle is found; never NaN.
GroundModel estimate_ground_model(const sensor::Revolution& revolution,
                                  const GroundModelConfig& config, const PlaneLimits& limits = {},
                                  const GroundPlane* prior = nullptr);

}  // namespace zenea::mapping
