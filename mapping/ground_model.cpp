#include "mapping/ground_model.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <utility>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {
namespace {

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

/// Squared horizontal distance from the sensor's foot on `plane` of a point at signed distance
/// `distance_m` from it.
double foot_distance2(const GroundPlane& plane, const Eigen::Vector3d& p, double distance_m) {
  return (p - (distance_m - plane.height_m) * plane.normal_sensor).squaredNorm();
}

// The bins of the returns' heights when their levels are searched (1 cm).
constexpr double kLevelBinM = 0.01;

/// The terms of the curved surface z' = c + a x' + b y' + d x'^2 + e x'y' + f y'^2 + g x'^3.
Eigen::Matrix<double, 7, 1> surface_row(double x, double y) {
  Eigen::Matrix<double, 7, 1> row;
  row << 1.0, x, y, x * x, x * y, y * y, x * x * x;
  return row;
}

/// A return within the band of a fitted surface (fit_two_levels): its surface terms at
/// ground-frame x', y' (kept: every round of the fit reads them), its z' and its height above
/// the surface.
struct BandReturn {
  Eigen::Matrix<double, 7, 1> row;
  double z, above;
};

/// The model's point buffers, kept per thread between calls (an HDL-64E revolution is ~3 MB of
/// points: freeing them every call let glibc trim its heap and the next call fault them back).
struct ModelScratch {
  std::vector<Eigen::Vector3d> points;   // in range, sensor frame (for the regions, ground frame)
  std::vector<sensor::Point> near;       // the bootstrap's input
  std::vector<Eigen::Vector3d> vehicle;  // what a fit seeded by a prior can take (sensor frame)
  std::vector<Eigen::Vector3d> ground;   // ground frame, grouped by region
  std::vector<int> region_start;         // region r holds ground[region_start[r], [r + 1])
  std::vector<int> region_of_point;      // of each of `points`
  std::vector<double> residuals;
  std::vector<double> above_inner;     // a region's returns' heights above its inner plane
  std::vector<int> histogram, window;  // heights of the returns about a surface
  std::vector<BandReturn> band;        // the returns in a fitted surface's band
};

ModelScratch& model_scratch() {
  thread_local ModelScratch scratch;
  return scratch;
}

/// A surface z' = c + a x' + b y' + d x'^2 + e x'y' + f y'^2 in a plane's ground frame (the
/// ground memory's, about the wheels).
using Surface = Eigen::Matrix<double, 6, 1>;

/// The bend of a surface about its tangent plane at the sensor's foot: d, e, f, g of
/// d x'^2 + e x'y' + f y'^2 + g x'^3 (GroundSurface).
using Bend = Eigen::Vector4d;

double bend_at(const Bend& bend, double x, double y) {
  return bend(0) * x * x + bend(1) * x * y + bend(2) * y * y + bend(3) * x * x * x;
}

/// The least-squares sums of the returns on a surface: its normal equations (the first Terms
/// rows and columns filled), sum z'^2, and the inliers' mean and scatter on the plane.
struct SurfaceSums {
  Eigen::Matrix<double, 7, 7> normal = Eigen::Matrix<double, 7, 7>::Zero();
  SurfaceCoefficients rhs = SurfaceCoefficients::Zero();
  double sum_z2 = 0.0;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();  // sums, not yet divided
  Eigen::Matrix2d spread = Eigen::Matrix2d::Zero();
  std::size_t inliers = 0;
};

/// The sums over the returns within `radius2` of the sensor's foot on `plane` (in its ground
/// frame X', Y') and within `band_m` of the surface bent by `bend` about it; one pass, the
/// fit's first Terms terms (3: the plane, 7: the curved surface).
template <int Terms>
SurfaceSums sum_surface(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& x_axis,
                        const Eigen::Vector3d& y_axis, const GroundPlane& plane, const Bend& bend,
                        double radius2, double band_m) {
  Eigen::Matrix<double, Terms, Terms> normal = Eigen::Matrix<double, Terms, Terms>::Zero();
  Eigen::Matrix<double, Terms, 1> rhs = Eigen::Matrix<double, Terms, 1>::Zero();
  SurfaceSums sums;
  const Eigen::Vector3d& n = plane.normal_sensor;
  for (const Eigen::Vector3d& p : points) {
    const double x = x_axis.dot(p), y = y_axis.dot(p);
    if (x * x + y * y > radius2) continue;
    const double z = n.dot(p) + plane.height_m;
    const double bent = bend_at(bend, x, y);
    if (std::abs(z - bent) > band_m) continue;
    // The plane's terms fit the height above the bend; the curved surface's, the height.
    Eigen::Matrix<double, Terms, 1> row;
    double target = z;
    if constexpr (Terms == 3) {
      row << 1.0, x, y;
      target = z - bent;
    } else {
      row = surface_row(x, y);
    }
    normal.noalias() += row * row.transpose();
    rhs += target * row;
    sums.sum_z2 += target * target;
    sums.mean += Eigen::Vector2d(x, y);
    sums.spread += Eigen::Vector2d(x, y) * Eigen::Vector2d(x, y).transpose();
    ++sums.inliers;
  }
  sums.normal.topLeftCorner<Terms, Terms>() = normal;
  sums.rhs.head<Terms>() = rhs;
  return sums;
}

/// The surface a fit ended on: z' = d x'^2 + e x'y' + f y'^2 + g x'^3 in the ground frame of its
/// tangent plane at the sensor's foot, and the band its returns lie in.
struct VehicleSurface {
  GroundPlane tangent;
  Bend bend = Bend::Zero();
  double band_m = 0.0;
};

/// The plane z' = c + a x' + b y' in the ground frame of `plane` (axes x_axis, y_axis), in the
/// sensor frame: normal n - a X' - b Y', the sensor (at z' = h over the foot) (h - c) / |(-a, -b,
/// 1)| above it. Invalid when not below the sensor.
GroundPlane plane_in_ground_frame(const GroundPlane& plane, const Eigen::Vector3d& x_axis,
                                  const Eigen::Vector3d& y_axis, double c, double a, double b) {
  const double norm = std::sqrt(1.0 + a * a + b * b);
  const Eigen::Vector3d normal = (plane.normal_sensor - a * x_axis - b * y_axis) / norm;
  const double height_m = (plane.height_m - c) / norm;
  if (!(height_m > 0.0) || !normal.allFinite())
    return invalid_plane("ground model: the plane under the vehicle is not below the sensor");
  return plane_from_normal(normal, height_m);
}

/// The ground frame's X' (the sensor's x axis on the plane) and Y'.
std::pair<Eigen::Vector3d, Eigen::Vector3d> ground_axes(const Eigen::Vector3d& n) {
  const Eigen::Vector3d x_axis = (Eigen::Vector3d::UnitX() - n.x() * n).normalized();
  return {x_axis, n.cross(x_axis)};
}

/// The plane of the four wheels' contact points on the surface z' = q(x', y') = d x'^2 +
/// e x'y' + f y'^2 + g x'^3 about `tangent`, as the simulator defines the ground under the
/// vehicle: the mean of q's gradients (its normals) at the wheels, through the mean of q there.
/// At the wheels (c_x +- l, c_y +- w), l and w half the wheelbase and the track, the means are
/// q(c) + d l^2 + f w^2 + 3 g c_x l^2 and q's gradient at c plus (3 g l^2, 0).
GroundPlane wheel_plane(const GroundPlane& tangent, const Bend& bend,
                        const WheelFootprint& wheels) {
  const double d = bend(0), e = bend(1), f = bend(2), g = bend(3);
  const double cx = wheels.center_x_m, cy = wheels.center_y_m;
  const double l = 0.5 * wheels.wheelbase_m, w = 0.5 * wheels.track_m;
  const double a = 2.0 * d * cx + e * cy + 3.0 * g * (cx * cx + l * l), b = e * cx + 2.0 * f * cy;
  const double at_wheels = bend_at(bend, cx, cy) + d * l * l + f * w * w + 3.0 * g * cx * l * l;
  const auto [x_axis, y_axis] = ground_axes(tangent.normal_sensor);
  GroundPlane plane =
      plane_in_ground_frame(tangent, x_axis, y_axis, at_wheels - a * cx - b * cy, a, b);
  plane.residual = tangent.residual;
  plane.support = tangent.support;
  return plane;
}

/// The returns' heights split at a threshold: the two sides' sums, then (means()) their means.
struct LevelSplit {
  double lower_m = 0.0, upper_m = 0.0;
  std::size_t lower = 0, upper = 0;
  void add(double above_m, double threshold_m) {
    if (above_m > threshold_m) {
      upper_m += above_m;
      ++upper;
    } else {
      lower_m += above_m;
      ++lower;
    }
  }
  LevelSplit& means() {
    if (lower == 0 || upper == 0) return *this;
    lower_m /= static_cast<double>(lower);
    upper_m /= static_cast<double>(upper);
    return *this;
  }
};

LevelSplit split_at(const std::vector<BandReturn>& returns, double threshold_m) {
  LevelSplit split;
  for (const BandReturn& r : returns) split.add(r.above, threshold_m);
  return split.means();
}

/// The returns' heights above the surface `q` (the lower level's terms), split at `threshold_m`
/// in the same pass.
LevelSplit refit_heights(std::vector<BandReturn>& returns, const Eigen::Matrix<double, 7, 1>& q,
                         double threshold_m) {
  LevelSplit split;
  for (BandReturn& r : returns) {
    r.above = r.z - r.row.dot(q);
    split.add(r.above, threshold_m);
  }
  return split.means();
}

/// Whether fewer returns lie at the middle between the split's means (within +-half a level
/// bin) than at either mean: a valley between two levels (one level split in two has its peak
/// at the middle).
bool has_valley(const std::vector<BandReturn>& returns, const LevelSplit& split) {
  if (split.lower == 0 || split.upper == 0) return false;
  const double half_bin_m = 0.5 * kLevelBinM;
  const double middle_m = 0.5 * (split.lower_m + split.upper_m);
  std::size_t at_lower = 0, at_upper = 0, at_middle = 0;
  for (const BandReturn& r : returns) {
    at_lower += std::abs(r.above - split.lower_m) < half_bin_m ? 1 : 0;
    at_upper += std::abs(r.above - split.upper_m) < half_bin_m ? 1 : 0;
    at_middle += std::abs(r.above - middle_m) < half_bin_m ? 1 : 0;
  }
  return at_middle < std::min(at_lower, at_upper);
}

/// Two levels a step apart within the band of the fitted surface `plane` + `bend` (the hills'
/// road, a slab 3 cm above the terrain beside it, both ~0.5 cm sharp near the car): one surface
/// through both lies between them, tilted towards the side where more of the upper level is seen
/// (on the hills the far lane, the car hiding its own). The surface is refitted with a step for
/// the returns above the middle of the two levels, split again about the new surface, until the
/// split holds; when the heights then have a valley between two levels of at least min_inliers
/// returns each, `plane` and `bend` become the surface at the level whose plane of the wheels is
/// nearer `stood_on` (the plane the car stood on in the last revolution, which the ground memory
/// placed on the road). A single level stays as it was.
void fit_two_levels(const std::vector<Eigen::Vector3d>& points, const GroundPlane& stood_on,
                    const GroundModelConfig& config, double radius2, double band_m,
                    GroundPlane& plane, Bend& bend) {
  const auto [x_axis, y_axis] = ground_axes(plane.normal_sensor);
  std::vector<BandReturn>& returns = model_scratch().band;
  returns.clear();
  double sum_above = 0.0;
  // The surface's normal equations, the same in every round; the step's terms are added.
  Eigen::Matrix<double, 8, 8> surface_normal = Eigen::Matrix<double, 8, 8>::Zero();
  Eigen::Matrix<double, 8, 1> surface_rhs = Eigen::Matrix<double, 8, 1>::Zero();
  for (const Eigen::Vector3d& p : points) {
    const double x = x_axis.dot(p), y = y_axis.dot(p);
    if (x * x + y * y > radius2) continue;
    const double z = plane.normal_sensor.dot(p) + plane.height_m;
    const double above = z - bend_at(bend, x, y);
    if (std::abs(above) > band_m) continue;
    const Eigen::Matrix<double, 7, 1> row = surface_row(x, y);
    returns.push_back({row, z, above});
    sum_above += above;
    surface_normal.topLeftCorner<7, 7>().noalias() += row * row.transpose();
    surface_rhs.head<7>() += z * row;
  }
  const std::size_t min_level = static_cast<std::size_t>(config.min_inliers);
  if (returns.size() < 2 * min_level) return;
  LevelSplit split = split_at(returns, sum_above / static_cast<double>(returns.size()));
  // z' = c + a x' + b y' + d x'^2 + e x'y' + f y'^2 + g x'^3 + step (above the middle).
  Eigen::Matrix<double, 8, 1> q = Eigen::Matrix<double, 8, 1>::Zero();
  bool fitted = false;
  for (int iteration = 0; iteration < config.fit_iterations; ++iteration) {
    if (split.lower < min_level || split.upper < min_level) return;
    const double threshold_m = 0.5 * (split.lower_m + split.upper_m);
    Eigen::Matrix<double, 7, 1> upper_terms = Eigen::Matrix<double, 7, 1>::Zero();
    double upper_z = 0.0, upper_count = 0.0;
    for (const BandReturn& r : returns) {
      if (r.above <= threshold_m) continue;
      upper_terms += r.row;
      upper_z += r.z;
      upper_count += 1.0;
    }
    Eigen::Matrix<double, 8, 8> normal = surface_normal;
    normal.col(7).head<7>() = upper_terms;
    normal.row(7).head<7>() = upper_terms.transpose();
    normal(7, 7) = upper_count;
    Eigen::Matrix<double, 8, 1> rhs = surface_rhs;
    rhs(7) = upper_z;
    q = normal.ldlt().solve(rhs);
    if (!q.allFinite()) return;
    fitted = true;
    // The heights above the new lower level, split at the middle of the step.
    const LevelSplit next = refit_heights(returns, q.head<7>(), 0.5 * q(7));
    const bool settled = next.lower == split.lower;
    split = next;
    if (settled) break;
  }
  if (!fitted || split.lower < min_level || split.upper < min_level) return;
  if (!has_valley(returns, split)) return;
  const GroundPlane lower = plane_in_ground_frame(plane, x_axis, y_axis, q(0), q(1), q(2));
  const GroundPlane upper = plane_in_ground_frame(plane, x_axis, y_axis, q(0) + q(7), q(1), q(2));
  if (!lower.valid || !upper.valid) return;
  const Bend level_bend = q.segment<4>(3);
  const auto off_m = [&](const GroundPlane& level) {
    return std::abs(wheel_plane(level, level_bend, config.wheels).height_m - stood_on.height_m);
  };
  const bool on_upper = off_m(upper) < off_m(lower);
  const double residual_m = plane.residual;
  const int support = plane.support;
  plane = on_upper ? upper : lower;
  plane.residual = residual_m;
  plane.support = support;
  bend = level_bend;
}

/// The plane under the vehicle from the returns within `band_m` of the ground surface about
/// `plane` and within `radius_m` of the sensor's foot on it, repeated with the band shrunk to a
/// few times the residual spread. The surface is, in the plane's ground frame (x', y', z'),
/// z' = c + a x' + b y' (+ d x'^2 + e x'y' + f y'^2 + g x'^3 with config.curved_vehicle_ground,
/// GroundSurface): the car
/// stands about x' = y' = 0 and its own body hides the ground there, so on a hill's crest or in
/// a trough the plane it stands on is the plane of its wheels on the surface (wheel_plane), not
/// the best plane through the returns around it. `surface` gets the surface the fit ended on.
/// Invalid when too few returns remain or they lie on a line.
/// With `start_bend` (a prior surface's bend about `plane`) the plane's rounds fit its
/// tangent under that bend, in a band about the bent surface (on a crest the returns within a
/// band about a plane are not those of the surface under the car); the curved surface follows.
/// Two levels in its band (fit_two_levels) give the one nearer `stood_on` (default: `plane`).
GroundPlane fit_vehicle_plane(const std::vector<Eigen::Vector3d>& points, GroundPlane plane,
                              const GroundModelConfig& config, VehicleSurface* surface = nullptr,
                              const Bend* start_bend = nullptr,
                              const GroundPlane* stood_on = nullptr) {
  const GroundPlane start = stood_on != nullptr ? *stood_on : plane;
  double band_m = config.prior_band_m;
  const double radius2 = config.vehicle_radius_m * config.vehicle_radius_m;
  const bool curved_start = start_bend != nullptr && config.curved_vehicle_ground;
  int terms = 3;  // the plane first; then, converged, the curved surface in its band
  Bend bend = curved_start ? *start_bend : Bend::Zero();  // in the current plane's frame
  std::size_t last_inliers = 0;
  for (int iteration = 0; iteration < config.fit_iterations; ++iteration) {
    const auto [x_axis, y_axis] = ground_axes(plane.normal_sensor);
    const SurfaceSums sums =
        terms == 3 ? sum_surface<3>(points, x_axis, y_axis, plane, bend, radius2, band_m)
                   : sum_surface<7>(points, x_axis, y_axis, plane, bend, radius2, band_m);
    const std::size_t inliers = sums.inliers;
    if (inliers < static_cast<std::size_t>(config.min_inliers)) {
      return invalid_plane("ground model: " + std::to_string(inliers) + " returns within " +
                           std::to_string(band_m) + " m of the plane under the vehicle (need " +
                           std::to_string(config.min_inliers) + ")");
    }
    const double count = static_cast<double>(inliers);
    const Eigen::Vector2d mean = sums.mean / count;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> extent(sums.spread / count -
                                                                mean * mean.transpose());
    if (!(std::sqrt(std::max(0.0, extent.eigenvalues()(0))) >= config.min_extent_m)) {
      return invalid_plane("ground model: the returns under the vehicle lie on a line");
    }
    SurfaceCoefficients coefficients = SurfaceCoefficients::Zero();
    if (terms == 3) {
      coefficients.head<3>() =
          sums.normal.topLeftCorner<3, 3>().ldlt().solve(Eigen::Vector3d(sums.rhs.head<3>()));
    } else {
      coefficients = sums.normal.ldlt().solve(sums.rhs);
    }
    // The residual spread about the fitted surface from the same sums: at the least-squares
    // solution sum (z - row.c)^2 = sum z^2 - c.rhs.
    const double rms_m = std::sqrt(std::max(0.0, sums.sum_z2 - coefficients.dot(sums.rhs)) / count);
    // The tangent at the foot, z' = c + a x' + b y'.
    GroundPlane tangent = plane_in_ground_frame(plane, x_axis, y_axis, coefficients(0),
                                                coefficients(1), coefficients(2));
    if (!tangent.valid) return tangent;
    if (terms == 7) bend = coefficients.tail<4>();
    plane = std::move(tangent);
    plane.residual = rms_m;
    plane.support = static_cast<int>(inliers);
    const double next_band_m =
        std::clamp(config.band_sigmas * rms_m, config.min_band_m, config.prior_band_m);
    const bool converged = inliers == last_inliers && next_band_m == band_m;
    last_inliers = inliers;
    if (terms == 3) band_m = next_band_m;
    if (converged || iteration + 2 == config.fit_iterations) {
      if (terms == 7 || !config.curved_vehicle_ground) break;
      terms = 7;
    }
  }
  if (terms == 7) fit_two_levels(points, start, config, radius2, band_m, plane, bend);
  if (surface != nullptr) *surface = {plane, bend, band_m};
  return terms == 7 ? wheel_plane(plane, bend, config.wheels) : plane;
}

/// The tangent plane at the sensor's foot of `surface` lowered by `lower_m` (<= 0), sensor frame.
GroundPlane tangent_at_foot(const GroundSurface& surface, double lower_m) {
  const auto& q = surface.coefficients;
  const auto [x_axis, y_axis] = ground_axes(surface.plane.normal_sensor);
  return plane_in_ground_frame(surface.plane, x_axis, y_axis, q(0) + lower_m, q(1), q(2));
}

/// The fitted surface about `target` (a plane near its tangent, the plane of the wheels or the
/// remembered one): the target in the tangent's ground frame is z' = c0 + a x' + b y', so the
/// surface is its bend - (c0 + a x' + b y') above it (the frames' tilt of a fraction of a degree
/// neglected).
GroundSurface surface_about(const GroundPlane& target, const VehicleSurface& fitted) {
  const GroundPlane& tangent = fitted.tangent;
  const auto [x_axis, y_axis] = ground_axes(tangent.normal_sensor);
  const Eigen::Vector3d n(target.normal_sensor.dot(x_axis), target.normal_sensor.dot(y_axis),
                          target.normal_sensor.dot(tangent.normal_sensor));
  GroundSurface surface{target, {}};
  surface.coefficients << -(tangent.height_m * n.z() - target.height_m) / n.z(), n.x() / n.z(),
      n.y() / n.z(), fitted.bend(0), fitted.bend(1), fitted.bend(2), fitted.bend(3);
  if (!surface.coefficients.allFinite()) surface.coefficients.setZero();
  return surface;
}

/// The returns within the band of the surface and the vehicle's radius of the foot: the ground
/// the surface under the vehicle was fitted on. Returns how many lie within the band of its
/// tangent plane at the foot alone.
std::size_t collect_vehicle_returns(const std::vector<Eigen::Vector3d>& points,
                                    const VehicleSurface& surface, const GroundModelConfig& config,
                                    std::vector<Eigen::Vector3f>& out) {
  const GroundPlane& plane = surface.tangent;
  const Eigen::Vector3d& n = plane.normal_sensor;
  const auto [x_axis, y_axis] = ground_axes(n);
  const double radius2 = config.vehicle_radius_m * config.vehicle_radius_m;
  out.clear();
  std::size_t on_the_plane = 0;
  for (const Eigen::Vector3d& p : points) {
    const double x = x_axis.dot(p), y = y_axis.dot(p);
    if (x * x + y * y > radius2) continue;
    const double above = n.dot(p) + plane.height_m;
    if (std::abs(above - bend_at(surface.bend, x, y)) <= surface.band_m)
      out.push_back(p.cast<float>());
    if (std::abs(above) <= surface.band_m) ++on_the_plane;
  }
  return on_the_plane;
}

/// The lowest height of a histogram of heights (kLevelBinM bins from -level_search_m) whose
/// +-level_half_width_m window is a local maximum holding at least level_min_fraction of the
/// fullest window's returns; none when the histogram is empty.
std::optional<double> lowest_peak_m(const std::vector<int>& histogram, std::vector<int>& window,
                                    const GroundModelConfig& config) {
  const int bins = static_cast<int>(histogram.size());
  const int half_window =
      std::max(1, static_cast<int>(std::lround(config.level_half_width_m / kLevelBinM)));
  window.resize(histogram.size());
  int fullest = 0;
  for (int b = 0; b < bins; ++b) {
    int sum = 0;
    for (int k = std::max(0, b - half_window); k <= std::min(bins - 1, b + half_window); ++k)
      sum += histogram[static_cast<std::size_t>(k)];
    window[static_cast<std::size_t>(b)] = sum;
    fullest = std::max(fullest, sum);
  }
  if (fullest == 0) return std::nullopt;
  int level = 0;
  for (; level < bins; ++level) {
    const int here = window[static_cast<std::size_t>(level)];
    const bool peak = (level == 0 || here >= window[static_cast<std::size_t>(level - 1)]) &&
                      (level == bins - 1 || here >= window[static_cast<std::size_t>(level + 1)]);
    if (peak && here >= config.level_min_fraction * fullest) break;
  }
  return (level + 0.5) * kLevelBinM - config.level_search_m;
}

/// The lowest level of the returns about a curved prior surface (heights above the surface, not
/// its plane: on a crest everything beside the car lies below its tangent plane), within the
/// vehicle's radius: how far below the surface the lowest level lies (0 when it is the surface's).
double lowest_surface_level_m(const std::vector<Eigen::Vector3d>& points,
                              const GroundSurface& surface, const GroundModelConfig& config,
                              std::vector<int>& histogram, std::vector<int>& window) {
  const GroundPlane& plane = surface.plane;
  const auto [x_axis, y_axis] = ground_axes(plane.normal_sensor);
  const double radius2 = config.vehicle_radius_m * config.vehicle_radius_m;
  histogram.assign(static_cast<std::size_t>(std::ceil(2.0 * config.level_search_m / kLevelBinM)),
                   0);
  for (const Eigen::Vector3d& p : points) {
    const double x = x_axis.dot(p), y = y_axis.dot(p);
    if (x * x + y * y > radius2) continue;
    const double above = plane.signed_distance(p) - surface.height_at(x, y);
    if (std::abs(above) >= config.level_search_m) continue;
    ++histogram[static_cast<std::size_t>((above + config.level_search_m) / kLevelBinM)];
  }
  return lowest_peak_m(histogram, window, config).value_or(0.0);
}

/// The lowest level near the car: from `plane` (a rough ground plane), the returns within
/// level_search_m of it and radius_m of the sensor's foot, by their height in 1 cm bins; the
/// lowest height whose +-level_half_width_m window is a local maximum holding at least
/// level_min_fraction of the fullest window's returns (the road beside raised pavements, not a
/// few returns of noise below it) gives the returns the plane is refitted on. Repeated, the
/// radius growing, so that a tilted seed's smear of the levels shrinks as the tilt is fixed.
GroundPlane lowest_level(const std::vector<Eigen::Vector3d>& points, GroundPlane plane,
                         const GroundModelConfig& config) {
  const std::size_t bins =
      static_cast<std::size_t>(std::ceil(2.0 * config.level_search_m / kLevelBinM));
  std::vector<int> histogram(bins), window(bins);
  for (const double fraction : {0.5, 0.75, 1.0}) {
    const double radius2 = std::pow(fraction * config.vehicle_radius_m, 2);
    for (int round = 0; round < 2; ++round) {
      std::fill(histogram.begin(), histogram.end(), 0);
      for (const Eigen::Vector3d& p : points) {
        const double distance = plane.signed_distance(p);
        if (std::abs(distance) >= config.level_search_m) continue;
        if (foot_distance2(plane, p, distance) > radius2) continue;
        ++histogram[static_cast<std::size_t>((distance + config.level_search_m) / kLevelBinM)];
      }
      const std::optional<double> lowest = lowest_peak_m(histogram, window, config);
      if (!lowest) return plane;
      const double level_m = *lowest;
      // Least squares on the level's returns.
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
      std::size_t used = 0;
      for (const Eigen::Vector3d& p : points) {
        const double distance = plane.signed_distance(p);
        if (std::abs(distance - level_m) > config.level_half_width_m) continue;
        if (foot_distance2(plane, p, distance) > radius2) continue;
        sum += p;
        outer += p * p.transpose();
        ++used;
      }
      if (used < static_cast<std::size_t>(config.min_inliers)) return plane;
      const Eigen::Vector3d centroid = sum / static_cast<double>(used);
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(outer / static_cast<double>(used) -
                                                                 centroid * centroid.transpose());
      Eigen::Vector3d normal = eigen.eigenvectors().col(0);
      if (normal.z() < 0.0) normal = -normal;
      const double height_m = -normal.dot(centroid);
      if (!(height_m > 0.0) || !normal.allFinite()) return plane;
      plane = plane_from_normal(normal, height_m);
    }
  }
  return plane;
}

// The margin of the returns a seeded fit visits: the foot's shift and the curved surface's bend.
constexpr double kVehicleReturnsMarginM = 1.0;

/// The returns a fit seeded by `prior` can take for the ground under the vehicle or its lowest
/// level: within the vehicle's radius of the sensor's foot and level_search_m of the prior's
/// plane, each widened by the margin and for a plane turned by max_prior_change_deg (a fit
/// turned farther is refused), at most max_vehicle_returns of them. The seeded fits visit these
/// instead of every return.
void gather_vehicle_returns(const std::vector<Eigen::Vector3d>& points, const GroundPlane& prior,
                            const GroundModelConfig& config, std::vector<Eigen::Vector3d>& out) {
  const double radius_m = config.vehicle_radius_m + kVehicleReturnsMarginM;
  const double radius2 = radius_m * radius_m;
  const double reach_m = std::max(config.level_search_m, config.prior_band_m) +
                         kVehicleReturnsMarginM +
                         radius_m * std::sin(config.max_prior_change_deg * kRadiansPerDegree);
  out.clear();
  for (const Eigen::Vector3d& p : points) {
    const double up = prior.normal_sensor.dot(p);
    if (std::abs(up + prior.height_m) > reach_m) continue;
    if (p.squaredNorm() - up * up > radius2) continue;  // horizontal distance from the foot
    out.push_back(p);
  }
  // At most max_vehicle_returns of them, evenly strided (in firing order: spread over the area).
  const std::size_t limit = static_cast<std::size_t>(config.max_vehicle_returns);
  if (out.size() > limit) {
    const std::size_t stride = (out.size() + limit - 1) / limit;
    std::size_t kept = 0;
    for (std::size_t k = 0; k < out.size(); k += stride) out[kept++] = out[k];
    out.resize(kept);
  }
}

/// The near returns' robust plane, then their lowest level: the seed without a prior.
GroundPlane bootstrap_plane(const sensor::Revolution& revolution, const GroundModelConfig& config,
                            const PlaneLimits& limits, ModelScratch& scratch) {
  // Horizontal in the sensor frame; a tilted head's ground frame differs by the tilt, covered
  // by the margin (the fit then takes the returns by their distance in the ground frame).
  const double radius2 = 1.5 * 1.5 * config.vehicle_radius_m * config.vehicle_radius_m;
  sensor::Revolution near;
  near.points.swap(scratch.near);
  near.points.clear();
  for (const sensor::Point& p : revolution.points)
    if (p.x_m * p.x_m + p.y_m * p.y_m <= radius2) near.points.push_back(p);
  const GroundPlane plane = estimate_ground_plane_robust(near, config.bootstrap, limits, nullptr);
  near.points.swap(scratch.near);
  return plane.valid ? lowest_level(scratch.points, plane, config) : plane;
}

/// The layout of the regions: ring k covers radii [edges[k], edges[k + 1]) in ring_sectors[k]
/// sectors; fills the model's ring fields.
void lay_out_regions(const GroundModelConfig& config, GroundModel& model) {
  model.ring_edges_m = config.ring_edges_m;
  model.ring_sectors = config.ring_sectors;
  model.ring_first_region.clear();
  int regions = 0;
  for (const int sectors : config.ring_sectors) {
    model.ring_first_region.push_back(regions);
    regions += sectors;
  }
  model.regions.assign(static_cast<std::size_t>(regions), RegionPlane{});

  GroundModel::RegionLookup& lookup = model.lookup;
  lookup.edges2_m2.clear();
  for (const double edge_m : config.ring_edges_m) lookup.edges2_m2.push_back(edge_m * edge_m);
  lookup.sectors_per_rad.clear();
  for (const int sectors : config.ring_sectors)
    lookup.sectors_per_rad.push_back(sectors / (2.0 * std::numbers::pi));
  // Bins no wider than the narrowest ring (in squared radius): a return's ring is its bin's or
  // the next; at most kMaxBins.
  constexpr double kMaxBins = 1024.0;
  double narrowest_m2 = lookup.edges2_m2.back();
  for (std::size_t k = 0; k + 1 < lookup.edges2_m2.size(); ++k)
    narrowest_m2 = std::min(narrowest_m2, lookup.edges2_m2[k + 1] - lookup.edges2_m2[k]);
  const double bins = std::min(kMaxBins, std::ceil(lookup.edges2_m2.back() / narrowest_m2));
  lookup.bins_per_m2 = bins / lookup.edges2_m2.back();
  lookup.ring_of_bin.assign(static_cast<std::size_t>(bins) + 1, 0);  // + 1: rounding at the end
  int ring = 0;
  for (std::size_t bin = 0; bin < lookup.ring_of_bin.size(); ++bin) {
    const double start_m2 = static_cast<double>(bin) / lookup.bins_per_m2;
    while (ring + 2 < static_cast<int>(lookup.edges2_m2.size()) &&
           start_m2 >= lookup.edges2_m2[static_cast<std::size_t>(ring) + 1])
      ++ring;
    lookup.ring_of_bin[bin] = ring;
  }
}

/// Fits region `r` (ring `ring`, sector centre angle `angle_rad`) on its ground-frame points,
/// continuing `inner` (the region towards the car, or the vehicle's plane).
RegionPlane fit_region(const Eigen::Vector3d* points, int count, int ring, double angle_rad,
                       const RegionPlane& inner, const GroundModelConfig& config,
                       const PlaneLimits& limits, std::vector<double>& residuals,
                       std::vector<double>& above_inner) {
  RegionPlane continued = inner;
  continued.fitted = false;
  continued.points = 0;
  if (count < config.min_region_points) return continued;
  const double inner_edge = config.ring_edges_m[ring];
  const double outer_edge = config.ring_edges_m[ring + 1];
  const double tan_slope = std::tan(config.max_slope_change_deg * kRadiansPerDegree);
  const double search_m = config.max_step_m + tan_slope * (outer_edge - inner_edge);

  // The region's returns near the inner plane, by their height above it; the seed level is the
  // mean of the lowest (the ground under cars, kerbs' feet and walls' feet).
  above_inner.resize(static_cast<std::size_t>(count));
  residuals.clear();
  for (int k = 0; k < count; ++k) {
    const double above = points[k].z() - inner.height_at(points[k].x(), points[k].y());
    above_inner[static_cast<std::size_t>(k)] = above;
    if (std::abs(above) <= search_m) residuals.push_back(above);
  }
  if (static_cast<int>(residuals.size()) < config.min_region_points) return continued;
  const int lowest = std::min<int>(config.lowest_points, static_cast<int>(residuals.size()));
  std::nth_element(residuals.begin(), residuals.begin() + (lowest - 1), residuals.end());
  double seed_level = 0.0;
  for (int k = 0; k < lowest; ++k) seed_level += residuals[k];
  seed_level /= lowest;

  // z = a x + b y + c by least squares, the slopes drawn towards the inner plane's with the
  // weight of a spread of slope_prior_m: a region seen by one laser ring (a thin arc, far out)
  // fixes only its height.
  constexpr double kSlopePriorM = 0.3;
  RegionPlane plane = inner;
  const auto in_band = [&](int k, int round) {
    if (round == 0) {
      const double above = above_inner[static_cast<std::size_t>(k)];
      return std::abs(above) <= search_m && above <= seed_level + config.seed_band_m;
    }
    const Eigen::Vector3d& p = points[k];
    return std::abs(p.z() - plane.height_at(p.x(), p.y())) <= config.region_inlier_m;
  };
  std::array<double, 8> last_sums{};
  for (int round = 0; round <= config.region_iterations; ++round) {
    // The sums of the rows (x, y, 1) and z: the normal equations' six distinct terms.
    double xx = 0.0, xy = 0.0, x = 0.0, yy = 0.0, y = 0.0, xz = 0.0, yz = 0.0, z = 0.0;
    int used = 0;
    for (int k = 0; k < count; ++k) {
      if (!in_band(k, round)) continue;
      const Eigen::Vector3d& p = points[k];
      xx += p.x() * p.x();
      xy += p.x() * p.y();
      x += p.x();
      yy += p.y() * p.y();
      y += p.y();
      xz += p.x() * p.z();
      yz += p.y() * p.z();
      z += p.z();
      ++used;
    }
    if (used < config.min_region_points) return continued;
    // The last round's sums again: its plane is this round's, and so every later round's.
    const std::array<double, 8> sums{xx, xy, x, yy, y, xz, yz, z};
    if (round > 0 && used == plane.points && sums == last_sums) break;
    last_sums = sums;
    Eigen::Matrix3d normal;
    normal << xx, xy, x, xy, yy, y, x, y, used;
    Eigen::Vector3d rhs(xz, yz, z);
    const double weight = used * kSlopePriorM * kSlopePriorM;
    normal(0, 0) += weight;
    normal(1, 1) += weight;
    rhs(0) += weight * inner.slope_x;
    rhs(1) += weight * inner.slope_y;
    const Eigen::Vector3d abc = normal.ldlt().solve(rhs);
    if (!abc.allFinite()) return continued;
    plane = {abc(0), abc(1), abc(2), used, true};
  }

  // Continuity with the inner region: the slope, and the step at their common edge.
  const Eigen::Vector3d n_plane(-plane.slope_x, -plane.slope_y, 1.0);
  const Eigen::Vector3d n_inner(-inner.slope_x, -inner.slope_y, 1.0);
  const double edge_x = inner_edge * std::cos(angle_rad), edge_y = inner_edge * std::sin(angle_rad);
  const bool continues =
      angle_between(n_plane, n_inner) <= config.max_slope_change_deg * kRadiansPerDegree &&
      angle_between(n_plane, Eigen::Vector3d::UnitZ()) <= limits.max_tilt_deg * kRadiansPerDegree &&
      std::abs(plane.height_at(edge_x, edge_y) - inner.height_at(edge_x, edge_y)) <=
          config.max_step_m;
  return continues ? plane : continued;
}

/// The tangent plane of the surface about the car at ground-frame (x', y').
RegionPlane tangent_of(const GroundSurface& surface, double x_m, double y_m, int points) {
  const auto& q = surface.coefficients;
  const double slope_x = q(1) + 2.0 * q(3) * x_m + q(4) * y_m + 3.0 * q(6) * x_m * x_m;
  const double slope_y = q(2) + q(4) * x_m + 2.0 * q(5) * y_m;
  return {slope_x, slope_y, surface.height_at(x_m, y_m) - slope_x * x_m - slope_y * y_m, points,
          true};
}

/// Every region's plane, ring by ring from the car out. Within the vehicle's radius a region
/// continues the surface about the car (its tangent at the region's middle), beyond it the
/// region inside it: on a crest the car hides the road within ~16 m ahead, and the road beyond
/// continues the surface, not the plane under the car.
void fit_regions(const GroundModelConfig& config, const PlaneLimits& limits, ModelScratch& scratch,
                 GroundModel& model) {
  for (std::size_t ring = 0; ring < model.ring_sectors.size(); ++ring) {
    const int sectors = model.ring_sectors[ring];
    const int first = model.ring_first_region[ring];
    const bool on_the_surface = model.ring_edges_m[ring + 1] <= config.vehicle_radius_m;
    const double middle_m = 0.5 * (model.ring_edges_m[ring] + model.ring_edges_m[ring + 1]);
    for (int sector = 0; sector < sectors; ++sector) {
      const double angle = (sector + 0.5) * 2.0 * std::numbers::pi / sectors;
      const RegionPlane surface_plane =
          tangent_of(model.surface, middle_m * std::cos(angle), middle_m * std::sin(angle),
                     model.under_vehicle.support);
      const RegionPlane* inner = &surface_plane;
      if (!on_the_surface && ring > 0) {
        const int inner_sectors = model.ring_sectors[ring - 1];
        const int inner_sector = std::min(
            inner_sectors - 1, static_cast<int>(angle / (2.0 * std::numbers::pi / inner_sectors)));
        inner = &model.regions[model.ring_first_region[ring - 1] + inner_sector];
      }
      const int r = first + sector;
      const int begin = scratch.region_start[r];
      model.regions[r] =
          fit_region(scratch.ground.data() + begin, scratch.region_start[r + 1] - begin,
                     static_cast<int>(ring), angle, *inner, config, limits, scratch.residuals,
                     scratch.above_inner);
    }
  }
}

/// Appends to model.vehicle_returns the returns of the fitted regions beyond the vehicle's radius
/// and within memory.remember_radius_m that lie within min_band_m of their region's plane.
void remember_region_returns(const GroundModelConfig& config, const ModelScratch& scratch,
                             GroundModel& model) {
  if (!config.memory.enabled) return;
  const Eigen::Isometry3d T_sensor_ground = model.T_ground_sensor.inverse();
  for (std::size_t ring = 0; ring < model.ring_sectors.size(); ++ring) {
    if (model.ring_edges_m[ring + 1] <= config.vehicle_radius_m) continue;
    if (model.ring_edges_m[ring] >= config.memory.remember_radius_m) break;
    const double inner2 = config.vehicle_radius_m * config.vehicle_radius_m;
    const double outer2 = config.memory.remember_radius_m * config.memory.remember_radius_m;
    for (int sector = 0; sector < model.ring_sectors[ring]; ++sector) {
      const int r = model.ring_first_region[ring] + sector;
      const RegionPlane& plane = model.regions[static_cast<std::size_t>(r)];
      if (!plane.fitted) continue;
      for (int k = scratch.region_start[r]; k < scratch.region_start[r + 1]; ++k) {
        const Eigen::Vector3d& p = scratch.ground[static_cast<std::size_t>(k)];
        const double radius2 = p.x() * p.x() + p.y() * p.y();
        if (radius2 <= inner2 || radius2 > outer2) continue;
        if (std::abs(p.z() - plane.height_at(p.x(), p.y())) <= config.min_band_m)
          model.vehicle_returns.push_back((T_sensor_ground * p).cast<float>());
      }
    }
  }
}

}  // namespace

void GroundModelConfig::validate() const {
  require_field("GroundModelConfig", vehicle_radius_m > 0.0, "vehicle_radius_m", vehicle_radius_m,
                "> 0");
  require_field("GroundModelConfig", prior_band_m > 0.0, "prior_band_m", prior_band_m, "> 0");
  require_field("GroundModelConfig", min_band_m > 0.0 && min_band_m <= prior_band_m, "min_band_m",
                min_band_m, "in (0, prior_band_m]");
  require_field("GroundModelConfig", band_sigmas > 0.0, "band_sigmas", band_sigmas, "> 0");
  require_field("GroundModelConfig", fit_iterations >= 1 && fit_iterations <= 100, "fit_iterations",
                fit_iterations, "in [1, 100]");
  require_field("GroundModelConfig", min_inliers >= 3, "min_inliers", min_inliers, ">= 3");
  require_field("GroundModelConfig", min_extent_m >= 0.0, "min_extent_m", min_extent_m, ">= 0");
  require_field("GroundModelConfig", level_search_m > 0.0 && level_search_m <= 5.0,
                "level_search_m", level_search_m, "in (0, 5]");
  require_field("GroundModelConfig",
                level_half_width_m > 0.0 && level_half_width_m < level_search_m,
                "level_half_width_m", level_half_width_m, "in (0, level_search_m)");
  require_field("GroundModelConfig", level_min_fraction > 0.0 && level_min_fraction <= 1.0,
                "level_min_fraction", level_min_fraction, "in (0, 1]");
  require_field("GroundModelConfig", max_prior_change_deg > 0.0 && max_prior_change_deg <= 90.0,
                "max_prior_change_deg", max_prior_change_deg, "in (0, 90]");
  bootstrap.validate();
  require_field("GroundModelConfig", ring_edges_m.size() >= 2, "ring_edges_m",
                static_cast<double>(ring_edges_m.size()), "at least 2 edges");
  require_field("GroundModelConfig", ring_sectors.size() + 1 == ring_edges_m.size(), "ring_sectors",
                static_cast<double>(ring_sectors.size()),
                "one entry per ring (ring_edges_m.size() - 1)");
  for (std::size_t k = 0; k < ring_edges_m.size(); ++k) {
    require_field("GroundModelConfig",
                  ring_edges_m[k] > 0.0 && (k == 0 || ring_edges_m[k] > ring_edges_m[k - 1]),
                  "ring_edges_m", ring_edges_m[k], "positive and increasing");
  }
  for (const int sectors : ring_sectors)
    require_field("GroundModelConfig", sectors >= 1 && sectors <= 720, "ring_sectors", sectors,
                  "in [1, 720]");
  require_field("GroundModelConfig", lowest_points >= 1, "lowest_points", lowest_points, ">= 1");
  require_field("GroundModelConfig", seed_band_m > 0.0, "seed_band_m", seed_band_m, "> 0");
  require_field("GroundModelConfig", region_inlier_m > 0.0, "region_inlier_m", region_inlier_m,
                "> 0");
  require_field("GroundModelConfig", region_iterations >= 0 && region_iterations <= 100,
                "region_iterations", region_iterations, "in [0, 100]");
  require_field("GroundModelConfig", min_region_points >= 3, "min_region_points", min_region_points,
                ">= 3");
  require_field("GroundModelConfig", max_step_m > 0.0, "max_step_m", max_step_m, "> 0");
  require_field("GroundModelConfig", max_slope_change_deg > 0.0 && max_slope_change_deg < 90.0,
                "max_slope_change_deg", max_slope_change_deg, "in (0, 90)");
  require_field("GroundModelConfig", max_vehicle_returns >= min_inliers, "max_vehicle_returns",
                max_vehicle_returns, ">= min_inliers");
  require_field("GroundModelConfig", max_remembered_step_m > 0.0, "max_remembered_step_m",
                max_remembered_step_m, "> 0");
  wheels.validate();
  memory.validate();
}

void WheelFootprint::validate() const {
  require_field("WheelFootprint", std::abs(center_x_m) <= 10.0, "center_x_m", center_x_m,
                "in [-10, 10]");
  require_field("WheelFootprint", std::abs(center_y_m) <= 10.0, "center_y_m", center_y_m,
                "in [-10, 10]");
  require_field("WheelFootprint", wheelbase_m >= 0.0 && wheelbase_m <= 20.0, "wheelbase_m",
                wheelbase_m, "in [0, 20]");
  require_field("WheelFootprint", track_m >= 0.0 && track_m <= 10.0, "track_m", track_m,
                "in [0, 10]");
}

void GroundMemoryConfig::validate() const {
  require_field("GroundMemoryConfig", cell_m > 0.0 && cell_m <= 10.0, "cell_m", cell_m,
                "in (0, 10]");
  require_field("GroundMemoryConfig", footprint_radius_m >= cell_m, "footprint_radius_m",
                footprint_radius_m, ">= cell_m");
  require_field("GroundMemoryConfig", min_cells >= 3, "min_cells", min_cells, ">= 3");
  require_field("GroundMemoryConfig", min_extent_m >= 0.0, "min_extent_m", min_extent_m, ">= 0");
  require_field("GroundMemoryConfig", remember_radius_m >= 0.0, "remember_radius_m",
                remember_radius_m, ">= 0");
  require_field("GroundMemoryConfig", forget_radius_m >= footprint_radius_m, "forget_radius_m",
                forget_radius_m, ">= footprint_radius_m");
  require_field("GroundMemoryConfig", max_age_s > 0.0, "max_age_s", max_age_s, "> 0");
}

int GroundModel::region_of(double x_m, double y_m) const {
  // Called for every return of a revolution: squared radii, the ring from a table and the
  // polynomial atan2 (libm's atan2 and hypot were most of the model's time).
  const std::vector<double>& edges2 = lookup.edges2_m2;
  if (edges2.size() < 2) return -1;
  const double radius2 = x_m * x_m + y_m * y_m;
  if (radius2 < edges2.front() || !(radius2 < edges2.back())) return -1;
  std::size_t ring = static_cast<std::size_t>(
      lookup.ring_of_bin[static_cast<std::size_t>(radius2 * lookup.bins_per_m2)]);
  while (ring > 0 && radius2 < edges2[ring]) --ring;  // the bin's ring, whatever the rounding
  while (radius2 >= edges2[ring + 1]) ++ring;
  double angle = fast_atan2(y_m, x_m);
  if (angle < 0.0) angle += 2.0 * std::numbers::pi;
  const int sectors = ring_sectors[ring];
  const int sector = std::min(sectors - 1, static_cast<int>(angle * lookup.sectors_per_rad[ring]));
  return ring_first_region[ring] + sector;
}

double GroundModel::height_above_ground(const Eigen::Vector3d& p_ground) const {
  return height_above_ground(p_ground, region_of(p_ground.x(), p_ground.y()));
}

double GroundModel::height_above_ground(const Eigen::Vector3d& p_ground, int region) const {
  if (region < 0) return p_ground.z();
  return p_ground.z() -
         regions[static_cast<std::size_t>(region)].height_at(p_ground.x(), p_ground.y());
}

double GroundSurface::height_at(double x_m, double y_m) const {
  const auto& q = coefficients;
  return q(0) + q(1) * x_m + q(2) * y_m + q(3) * x_m * x_m + q(4) * x_m * y_m + q(5) * y_m * y_m +
         q(6) * x_m * x_m * x_m;
}

GroundSurface moved(const GroundSurface& surface, const Eigen::Isometry3d& T_old_new) {
  const GroundPlane& old_plane = surface.plane;
  if (!old_plane.valid) return surface;
  GroundSurface out;
  out.plane = plane_from_normal(T_old_new.linear().transpose() * old_plane.normal_sensor,
                                old_plane.signed_distance(T_old_new.translation()));
  // New ground-frame v = (x', y') -> old ground-frame u = t + M v; the surface s(u) =
  // c + g.u + u'Qu + k u_x^3 is then s(t) + (M'(g + 2Qt) + 3 k t_x^2 m).v + v'(M'QM +
  // 3 k t_x m m')v + k (m.v)^3, m = M's first row; of (m.v)^3 the x'^3 term is kept (the others
  // are the yaw's sine since the last revolution times the cubic term, a few mm at 12 m).
  const auto [x_old, y_old] = ground_axes(old_plane.normal_sensor);
  const auto [x_new, y_new] = ground_axes(out.plane.normal_sensor);
  const Eigen::Vector3d foot_old = -old_plane.height_m * old_plane.normal_sensor;
  const Eigen::Vector3d foot_new = T_old_new * (-out.plane.height_m * out.plane.normal_sensor);
  const Eigen::Vector3d x_new_old = T_old_new.linear() * x_new;
  const Eigen::Vector3d y_new_old = T_old_new.linear() * y_new;
  Eigen::Matrix2d M;
  M << x_old.dot(x_new_old), x_old.dot(y_new_old), y_old.dot(x_new_old), y_old.dot(y_new_old);
  const Eigen::Vector2d t(x_old.dot(foot_new - foot_old), y_old.dot(foot_new - foot_old));
  const auto& q = surface.coefficients;
  const Eigen::Vector2d g(q(1), q(2));
  Eigen::Matrix2d Q;
  Q << q(3), 0.5 * q(4), 0.5 * q(4), q(5);
  const double k = q(6);
  const Eigen::Vector2d m = M.row(0).transpose();
  const Eigen::Vector2d g_new = M.transpose() * (g + 2.0 * Q * t) + 3.0 * k * t.x() * t.x() * m;
  const Eigen::Matrix2d Q_new = M.transpose() * Q * M + 3.0 * k * t.x() * m * m.transpose();
  out.coefficients << surface.height_at(t.x(), t.y()), g_new.x(), g_new.y(), Q_new(0, 0),
      2.0 * Q_new(0, 1), Q_new(1, 1), k * m.x() * m.x() * m.x();
  return out;
}

GroundModel estimate_ground_model(const sensor::Revolution& revolution,
                                  const GroundModelConfig& config, const PlaneLimits& limits,
                                  const GroundPlane* prior, const GroundPlane* remembered,
                                  const GroundSurface* prior_surface) {
  config.validate();
  limits.validate();
  ModelScratch& scratch = model_scratch();
  scratch.points.clear();
  const double min_range2 = limits.min_range_m * limits.min_range_m;
  const double max_range2 = limits.max_range_m * limits.max_range_m;
  const auto in_range = [&](const Eigen::Vector3d& q) {
    const double r2 = q.squaredNorm();
    return r2 >= min_range2 && r2 <= max_range2;
  };
  for (const sensor::Point& p : revolution.points) {
    const Eigen::Vector3d q(p.x_m, p.y_m, p.z_m);
    if (in_range(q)) scratch.points.push_back(q);
  }

  GroundModel model;
  VehicleSurface surface;
  const std::vector<Eigen::Vector3d>* fitted_on = &scratch.points;
  if (prior_surface != nullptr && prior_surface->plane.valid) prior = &prior_surface->plane;
  if (prior != nullptr && prior->valid) {
    gather_vehicle_returns(scratch.points, *prior, config, scratch.vehicle);
    fitted_on = &scratch.vehicle;
    if (prior_surface != nullptr && prior == &prior_surface->plane) {
      // The fit starts on the prior's surface: its tangent at the foot and its bend.
      const Bend bend = prior_surface->coefficients.tail<4>();
      GroundPlane start = tangent_at_foot(*prior_surface, 0.0);
      if (!start.valid) start = *prior;
      model.under_vehicle =
          fit_vehicle_plane(scratch.vehicle, start, config, &surface, &bend, prior);
    } else {
      model.under_vehicle = fit_vehicle_plane(scratch.vehicle, *prior, config, &surface);
    }
    // A level below the prior's (the road, the prior having started on a pavement) replaces it
    // when it is as flat as the prior's fit (not terrain falling away beside a crest). With a
    // prior surface, the level is searched about the surface and the fit starts on it, lowered.
    VehicleSurface lower_surface;
    GroundPlane lower;
    if (prior_surface != nullptr && prior == &prior_surface->plane) {
      const double level_m = lowest_surface_level_m(scratch.vehicle, *prior_surface, config,
                                                    scratch.histogram, scratch.window);
      if (level_m < -config.min_band_m) {
        const Bend bend = prior_surface->coefficients.tail<4>();
        const GroundPlane start = tangent_at_foot(*prior_surface, level_m);
        if (start.valid)
          lower = fit_vehicle_plane(scratch.vehicle, start, config, &lower_surface, &bend);
      }
    } else {
      lower = fit_vehicle_plane(scratch.vehicle, lowest_level(scratch.vehicle, *prior, config),
                                config, &lower_surface);
    }
    if (lower.valid && model.under_vehicle.valid &&
        lower.height_m > model.under_vehicle.height_m + config.min_band_m &&
        lower.residual <= model.under_vehicle.residual) {
      model.under_vehicle = lower;
      surface = lower_surface;
    }
    model.from_prior = model.under_vehicle.valid &&
                       angle_between(model.under_vehicle.normal_sensor, prior->normal_sensor) <=
                           config.max_prior_change_deg * kRadiansPerDegree;
  }
  if (!model.from_prior) {
    const GroundPlane seed = bootstrap_plane(revolution, config, limits, scratch);
    if (!seed.valid) {
      model.failure = "ground model: no plane under the vehicle (" + seed.failure + ")";
      return model;
    }
    fitted_on = &scratch.points;
    model.under_vehicle = fit_vehicle_plane(scratch.points, seed, config, &surface);
  }
  if (!model.under_vehicle.valid) {
    model.failure = model.under_vehicle.failure;
    return model;
  }
  if (model.under_vehicle.phi_rad > limits.max_tilt_deg * kRadiansPerDegree) {
    model.failure = "ground model: the plane under the vehicle is tilted more than " +
                    std::to_string(limits.max_tilt_deg) + " deg";
    model.under_vehicle.valid = false;
    model.under_vehicle.failure = model.failure;
    return model;
  }
  const std::size_t on_the_plane =
      collect_vehicle_returns(*fitted_on, surface, config, model.vehicle_returns);
  // The bend is the surface's only where the plane does not hold its returns (a crest, a
  // trough) and the surface holds them within its band (a compromise through a road and its
  // raised pavements does not): a bend fitted on a road between pavements is noise, and carried
  // to the next revolution its band would take the pavements in.
  const bool bent = static_cast<double>(model.vehicle_returns.size()) >=
                        config.min_bend_gain * static_cast<double>(on_the_plane) &&
                    config.band_sigmas * model.under_vehicle.residual <= config.prior_band_m;
  if (remembered != nullptr && remembered->valid &&
      angle_between(remembered->normal_sensor, model.under_vehicle.normal_sensor) <=
          config.max_prior_change_deg * kRadiansPerDegree &&
      std::abs(remembered->height_m - model.under_vehicle.height_m) <=
          config.max_remembered_step_m) {
    GroundPlane plane = *remembered;
    plane.residual = model.under_vehicle.residual;
    plane.support = model.under_vehicle.support;
    model.under_vehicle = plane;
    model.remembered = true;
  }
  model.valid = true;
  model.surface = surface_about(model.under_vehicle, surface);
  if (!bent) model.surface.coefficients.setZero();
  model.T_ground_sensor = plane_from_sensor(model.under_vehicle);

  // The region of every return (the segmentation's too), and the returns in range of every
  // region in the ground frame, grouped by region (counting sort).
  lay_out_regions(config, model);
  const std::size_t regions = model.regions.size();
  // The fits are done with scratch.points: it takes the returns in range in the ground frame.
  model.return_regions.resize(revolution.points.size());
  scratch.region_of_point.resize(scratch.points.size());
  scratch.region_start.assign(regions + 1, 0);
  std::size_t in_range_index = 0;
  for (std::size_t k = 0; k < revolution.points.size(); ++k) {
    const sensor::Point& p = revolution.points[k];
    const Eigen::Vector3d q(p.x_m, p.y_m, p.z_m);
    const Eigen::Vector3d p_ground = model.T_ground_sensor * q;
    const int region = model.region_of(p_ground.x(), p_ground.y());
    model.return_regions[k] = region;
    if (!in_range(q)) continue;
    scratch.points[in_range_index] = p_ground;
    scratch.region_of_point[in_range_index++] = region;
    if (region >= 0) ++scratch.region_start[region + 1];
  }
  for (std::size_t r = 0; r < regions; ++r) scratch.region_start[r + 1] += scratch.region_start[r];
  scratch.ground.resize(static_cast<std::size_t>(scratch.region_start[regions]));
  std::vector<int> next(scratch.region_start.begin(), scratch.region_start.end() - 1);
  for (std::size_t k = 0; k < scratch.points.size(); ++k) {
    const int region = scratch.region_of_point[k];
    if (region >= 0) scratch.ground[next[region]++] = scratch.points[k];
  }
  fit_regions(config, limits, scratch, model);
  remember_region_returns(config, scratch, model);
  return model;
}

GroundMemory::GroundMemory(const GroundModelConfig& config)
    : config_(config.memory), wheels_(config.wheels) {
  config.validate();
}

std::int64_t GroundMemory::key_of(std::int64_t ix, std::int64_t iy) {
  return (ix << 32) ^ (iy & 0xffffffff);
}

std::int64_t GroundMemory::key(const Eigen::Vector3d& p_frame) const {
  return key_of(static_cast<std::int64_t>(std::floor(p_frame.x() / config_.cell_m)),
                static_cast<std::int64_t>(std::floor(p_frame.y() / config_.cell_m)));
}

GroundPlane GroundMemory::plane_under(const Eigen::Isometry3d& T_frame_sensor,
                                      const GroundPlane& estimate, double stamp_s) const {
  // The wheels' centre and the car's heading (X') and left (Y') in the frame, horizontal.
  const auto [x_sensor, y_sensor] = ground_axes(estimate.normal_sensor);
  const Eigen::Vector3d foot_sensor = -estimate.height_m * estimate.normal_sensor;
  const Eigen::Vector3d center = T_frame_sensor * (foot_sensor + wheels_.center_x_m * x_sensor +
                                                   wheels_.center_y_m * y_sensor);
  const Eigen::Vector2d heading = (T_frame_sensor.linear() * x_sensor).head<2>().normalized();
  const Eigen::Vector2d left(-heading.y(), heading.x());
  // The footprint: an ellipse about the centre, footprint_radius_m across and sqrt(6) l along
  // the heading (l half the wheelbase). Where the road's bend changes (a cubic g u^3 along it:
  // the hills' climbs into a crest) the wheels' mean slope is the slope at their centre plus
  // 3 g l^2; a quadratic fitted on cells spread evenly to +-A along the heading takes g E[u^4] /
  // E[u^2] = g A^2 / 2 of it, so with A = sqrt(6) l all of it (a 2 m disc took 2 g of 5.5 g:
  // 0.04 deg on the hills' 20 % grades).
  const double l = 0.5 * wheels_.wheelbase_m, w = 0.5 * wheels_.track_m;
  const double across_m = config_.footprint_radius_m;
  const double along_m = std::max(across_m, std::sqrt(6.0) * l);
  const auto first = [&](double v) {
    return static_cast<std::int64_t>(std::floor((v - along_m) / config_.cell_m));
  };
  const auto last = [&](double v) {
    return static_cast<std::int64_t>(std::floor((v + along_m) / config_.cell_m));
  };
  // z = c + a x + b y + d x^2 + e x y + f y^2 about the centre, by least squares on the cells'
  // mean points, in the grid's order (the same sums at every run).
  Eigen::Matrix<double, 6, 6> normal = Eigen::Matrix<double, 6, 6>::Zero();
  Surface rhs = Surface::Zero();
  Eigen::Vector2d mean_xy = Eigen::Vector2d::Zero();
  Eigen::Matrix2d spread = Eigen::Matrix2d::Zero();
  int cells = 0;
  for (std::int64_t ix = first(center.x()); ix <= last(center.x()); ++ix) {
    for (std::int64_t iy = first(center.y()); iy <= last(center.y()); ++iy) {
      const auto found = cells_.find(key_of(ix, iy));
      if (found == cells_.end() || stamp_s - found->second.stamp_s > config_.max_age_s) continue;
      const Eigen::Vector3d mean = found->second.sum / found->second.count;
      const double x = mean.x() - center.x(), y = mean.y() - center.y();
      const double along = (heading.x() * x + heading.y() * y) / along_m;
      const double across = (left.x() * x + left.y() * y) / across_m;
      if (along * along + across * across > 1.0) continue;
      Surface row;
      row << 1.0, x, y, x * x, x * y, y * y;
      normal.noalias() += row * row.transpose();
      rhs += (mean.z() - center.z()) * row;
      mean_xy += Eigen::Vector2d(x, y);
      spread += Eigen::Vector2d(x, y) * Eigen::Vector2d(x, y).transpose();
      ++cells;
    }
  }
  if (cells < config_.min_cells) {
    return invalid_plane("ground memory: " + std::to_string(cells) +
                         " cells remembered under the car (need " +
                         std::to_string(config_.min_cells) + ")");
  }
  const double count = static_cast<double>(cells);
  mean_xy /= count;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> extent(spread / count -
                                                              mean_xy * mean_xy.transpose());
  if (!(std::sqrt(std::max(0.0, extent.eigenvalues()(0))) >= config_.min_extent_m))
    return invalid_plane("ground memory: the cells under the car lie on a line");
  const Surface q = normal.ldlt().solve(rhs);
  if (!q.allFinite()) return invalid_plane("ground memory: no surface through the cells");
  // The plane of the wheels' contact points: the surface's mean at the four wheels (its value
  // at the centre plus l^2 q(heading) + w^2 q(left)) with its gradient at the centre.
  const auto quadratic = [&](const Eigen::Vector2d& u) {
    return q(3) * u.x() * u.x() + q(4) * u.x() * u.y() + q(5) * u.y() * u.y();
  };
  const double at_wheels = q(0) + l * l * quadratic(heading) + w * w * quadratic(left);
  const Eigen::Vector3d normal_frame = Eigen::Vector3d(-q(1), -q(2), 1.0).normalized();
  const Eigen::Vector3d normal_sensor = T_frame_sensor.linear().transpose() * normal_frame;
  const Eigen::Vector3d on_plane_sensor =
      T_frame_sensor.inverse() * Eigen::Vector3d(center.x(), center.y(), center.z() + at_wheels);
  const double height_m = -normal_sensor.dot(on_plane_sensor);
  if (!(height_m > 0.0) || !normal_sensor.allFinite())
    return invalid_plane("ground memory: the remembered plane is not below the sensor");
  GroundPlane plane = plane_from_normal(normal_sensor, height_m);
  plane.support = cells;
  return plane;
}

void GroundMemory::add(const std::vector<Eigen::Vector3f>& ground_sensor,
                       const Eigen::Isometry3d& T_frame_sensor, double stamp_s) {
  for (const Eigen::Vector3f& p : ground_sensor) {
    const Eigen::Vector3d q = T_frame_sensor * p.cast<double>();
    Cell& cell = cells_[key(q)];
    if (stamp_s - cell.stamp_s > config_.max_age_s) cell = Cell{};  // new, or seen long ago
    cell.sum += q;
    ++cell.count;
    cell.stamp_s = stamp_s;
  }
  const Eigen::Vector2d sensor_xy = T_frame_sensor.translation().head<2>();
  const double forget2 = config_.forget_radius_m * config_.forget_radius_m;
  std::erase_if(cells_, [&](const auto& entry) {
    const Cell& cell = entry.second;
    return stamp_s - cell.stamp_s > config_.max_age_s ||
           ((cell.sum.head<2>() / cell.count) - sensor_xy).squaredNorm() > forget2;
  });
}

}  // namespace zenea::mapping
