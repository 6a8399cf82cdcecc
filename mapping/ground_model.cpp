#include "mapping/ground_model.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numbers>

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

/// The model's point buffers, kept per thread between calls (an HDL-64E revolution is ~3 MB of
/// points: freeing them every call let glibc trim its heap and the next call fault them back).
struct ModelScratch {
  std::vector<Eigen::Vector3d> points;  // in range, sensor frame
  std::vector<sensor::Point> near;      // the bootstrap's input
  std::vector<Eigen::Vector3d> ground;  // ground frame, grouped by region
  std::vector<int> region_start;        // region r holds ground[region_start[r], [r + 1])
  std::vector<int> region_of_point;
  std::vector<double> residuals;
};

ModelScratch& model_scratch() {
  thread_local ModelScratch scratch;
  return scratch;
}

/// The plane under the vehicle from the returns within `band_m` of the ground surface about
/// `plane` and within `radius_m` of the sensor's foot on it, repeated with the band shrunk to a
/// few times the residual spread. The surface is, in the plane's ground frame (x', y', z'),
/// z' = c + a x' + b y' (+ d x'^2 + e x'y' + f y'^2 with config.curved_vehicle_ground): the car
/// stands at x' = y' = 0 and its own body hides the ground there, so on a hill's crest or in a
/// trough the plane it stands on is the surface's tangent at its foot, not the best plane
/// through the returns around it. Invalid when too few returns remain or they lie on a line.
GroundPlane fit_vehicle_plane(const std::vector<Eigen::Vector3d>& points, GroundPlane plane,
                              const GroundModelConfig& config) {
  double band_m = config.prior_band_m;
  const double radius2 = config.vehicle_radius_m * config.vehicle_radius_m;
  int terms = 3;  // the plane first; then, converged, the curved surface in its band
  Eigen::Vector3d curvature = Eigen::Vector3d::Zero();  // d, e, f in the current plane's frame
  std::size_t last_inliers = 0;
  for (int iteration = 0; iteration < config.fit_iterations; ++iteration) {
    const Eigen::Vector3d n = plane.normal_sensor;
    const Eigen::Vector3d x_axis = (Eigen::Vector3d::UnitX() - n.x() * n).normalized();
    const Eigen::Vector3d y_axis = n.cross(x_axis);
    Eigen::Matrix<double, 6, 6> normal_matrix = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
    Eigen::Matrix2d spread = Eigen::Matrix2d::Zero();
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    // Visits the returns within the radius and the band: (x', y'), z' and the fit's row.
    const auto for_each_inlier = [&](const auto& visit) {
      for (const Eigen::Vector3d& p : points) {
        const double x = x_axis.dot(p), y = y_axis.dot(p);
        if (x * x + y * y > radius2) continue;
        const double z = n.dot(p) + plane.height_m;
        const double bend = curvature(0) * x * x + curvature(1) * x * y + curvature(2) * y * y;
        if (std::abs(z - bend) > band_m) continue;
        Eigen::Matrix<double, 6, 1> row;
        row << 1.0, x, y, x * x, x * y, y * y;
        visit(x, y, z, row);
      }
    };
    std::size_t inliers = 0;
    for_each_inlier([&](double x, double y, double z, const Eigen::Matrix<double, 6, 1>& row) {
      normal_matrix.topLeftCorner(terms, terms) += row.head(terms) * row.head(terms).transpose();
      rhs.head(terms) += z * row.head(terms);
      mean += Eigen::Vector2d(x, y);
      spread += Eigen::Vector2d(x, y) * Eigen::Vector2d(x, y).transpose();
      ++inliers;
    });
    if (inliers < static_cast<std::size_t>(config.min_inliers)) {
      return invalid_plane("ground model: " + std::to_string(inliers) + " returns within " +
                           std::to_string(band_m) + " m of the plane under the vehicle (need " +
                           std::to_string(config.min_inliers) + ")");
    }
    const double count = static_cast<double>(inliers);
    mean /= count;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> extent(spread / count -
                                                                mean * mean.transpose());
    if (!(std::sqrt(std::max(0.0, extent.eigenvalues()(0))) >= config.min_extent_m)) {
      return invalid_plane("ground model: the returns under the vehicle lie on a line");
    }
    const Eigen::VectorXd coefficients =
        normal_matrix.topLeftCorner(terms, terms).ldlt().solve(rhs.head(terms));
    // The residual spread about the fitted surface: sum (z - row.c)^2 from the sums above.
    double sum_z2 = 0.0;
    for_each_inlier([&](double, double, double z, const Eigen::Matrix<double, 6, 1>& row) {
      const double residual = z - row.head(terms).dot(coefficients);
      sum_z2 += residual * residual;
    });
    const double rms_m = std::sqrt(sum_z2 / count);
    // The tangent at the foot: z' = c + a x' + b y' -> normal n - a X' - b Y', and the sensor,
    // at z' = h over the foot, (h - c) / |(-a, -b, 1)| above it.
    const double c = coefficients(0), a = coefficients(1), b = coefficients(2);
    const double norm = std::sqrt(1.0 + a * a + b * b);
    const Eigen::Vector3d normal = (n - a * x_axis - b * y_axis) / norm;
    const double height_m = (plane.height_m - c) / norm;
    if (!(height_m > 0.0) || !normal.allFinite()) {
      return invalid_plane("ground model: the plane under the vehicle is not below the sensor");
    }
    if (terms == 6) curvature = coefficients.tail<3>();
    plane = plane_from_normal(normal, height_m);
    plane.residual = rms_m;
    plane.support = static_cast<int>(inliers);
    const double next_band_m =
        std::clamp(config.band_sigmas * rms_m, config.min_band_m, config.prior_band_m);
    const bool converged = inliers == last_inliers && next_band_m == band_m;
    last_inliers = inliers;
    if (terms == 3) band_m = next_band_m;
    if (converged || iteration + 2 == config.fit_iterations) {
      if (terms == 6 || !config.curved_vehicle_ground) break;
      terms = 6;
    }
  }
  return plane;
}

/// The lowest level near the car: from `plane` (a rough ground plane), the returns within
/// level_search_m of it and radius_m of the sensor's foot, by their height in 1 cm bins; the
/// lowest height whose +-level_half_width_m window is a local maximum holding at least
/// level_min_fraction of the fullest window's returns (the road beside raised pavements, not a
/// few returns of noise below it) gives the returns the plane is refitted on. Repeated, the
/// radius growing, so that a tilted seed's smear of the levels shrinks as the tilt is fixed.
GroundPlane lowest_level(const std::vector<Eigen::Vector3d>& points, GroundPlane plane,
                         const GroundModelConfig& config) {
  const double cm = 0.01;
  const int bins = static_cast<int>(std::ceil(2.0 * config.level_search_m / cm));
  const int half_window =
      std::max(1, static_cast<int>(std::lround(config.level_half_width_m / cm)));
  std::vector<int> histogram(static_cast<std::size_t>(bins));
  std::vector<int> window(static_cast<std::size_t>(bins));
  for (const double fraction : {0.5, 0.75, 1.0}) {
    const double radius2 = std::pow(fraction * config.vehicle_radius_m, 2);
    for (int round = 0; round < 2; ++round) {
      std::fill(histogram.begin(), histogram.end(), 0);
      for (const Eigen::Vector3d& p : points) {
        const double distance = plane.signed_distance(p);
        if (std::abs(distance) >= config.level_search_m) continue;
        if (foot_distance2(plane, p, distance) > radius2) continue;
        ++histogram[static_cast<std::size_t>((distance + config.level_search_m) / cm)];
      }
      int fullest = 0;
      for (int b = 0; b < bins; ++b) {
        int sum = 0;
        for (int k = std::max(0, b - half_window); k <= std::min(bins - 1, b + half_window); ++k)
          sum += histogram[static_cast<std::size_t>(k)];
        window[static_cast<std::size_t>(b)] = sum;
        fullest = std::max(fullest, sum);
      }
      if (fullest == 0) return plane;
      int level = 0;
      for (; level < bins; ++level) {
        const int here = window[static_cast<std::size_t>(level)];
        const bool peak =
            (level == 0 || here >= window[static_cast<std::size_t>(level - 1)]) &&
            (level == bins - 1 || here >= window[static_cast<std::size_t>(level + 1)]);
        if (peak && here >= config.level_min_fraction * fullest) break;
      }
      const double level_m = (level + 0.5) * cm - config.level_search_m;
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
}

/// Fits region `r` (ring `ring`, sector centre angle `angle_rad`) on its ground-frame points,
/// continuing `inner` (the region towards the car, or the vehicle's plane).
RegionPlane fit_region(const Eigen::Vector3d* points, int count, int ring, double angle_rad,
                       const RegionPlane& inner, const GroundModelConfig& config,
                       const PlaneLimits& limits, std::vector<double>& residuals) {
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
  residuals.clear();
  for (int k = 0; k < count; ++k) {
    const double above = points[k].z() - inner.height_at(points[k].x(), points[k].y());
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
  const auto in_band = [&](const Eigen::Vector3d& p, int round) {
    if (round == 0) {
      const double above = p.z() - inner.height_at(p.x(), p.y());
      return std::abs(above) <= search_m && above <= seed_level + config.seed_band_m;
    }
    return std::abs(p.z() - plane.height_at(p.x(), p.y())) <= config.region_inlier_m;
  };
  for (int round = 0; round <= config.region_iterations; ++round) {
    Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    int used = 0;
    for (int k = 0; k < count; ++k) {
      const Eigen::Vector3d& p = points[k];
      if (!in_band(p, round)) continue;
      const Eigen::Vector3d row(p.x(), p.y(), 1.0);
      normal += row * row.transpose();
      rhs += row * p.z();
      ++used;
    }
    if (used < config.min_region_points) return continued;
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

/// Every region's plane, ring by ring from the car out.
void fit_regions(const GroundModelConfig& config, const PlaneLimits& limits, ModelScratch& scratch,
                 GroundModel& model) {
  const RegionPlane vehicle_plane{0.0, 0.0, 0.0, model.under_vehicle.support, true};
  for (std::size_t ring = 0; ring < model.ring_sectors.size(); ++ring) {
    const int sectors = model.ring_sectors[ring];
    const int first = model.ring_first_region[ring];
    for (int sector = 0; sector < sectors; ++sector) {
      const double angle = (sector + 0.5) * 2.0 * std::numbers::pi / sectors;
      const RegionPlane* inner = &vehicle_plane;
      if (ring > 0) {
        const int inner_sectors = model.ring_sectors[ring - 1];
        const int inner_sector = std::min(
            inner_sectors - 1, static_cast<int>(angle / (2.0 * std::numbers::pi / inner_sectors)));
        inner = &model.regions[model.ring_first_region[ring - 1] + inner_sector];
      }
      const int r = first + sector;
      const int begin = scratch.region_start[r];
      model.regions[r] =
          fit_region(scratch.ground.data() + begin, scratch.region_start[r + 1] - begin,
                     static_cast<int>(ring), angle, *inner, config, limits, scratch.residuals);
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
}

int GroundModel::region_of(double x_m, double y_m) const {
  if (ring_edges_m.size() < 2) return -1;
  const double radius = std::hypot(x_m, y_m);
  if (radius < ring_edges_m.front() || !(radius < ring_edges_m.back())) return -1;
  const auto ring =
      static_cast<std::size_t>(std::upper_bound(ring_edges_m.begin(), ring_edges_m.end(), radius) -
                               ring_edges_m.begin() - 1);
  double angle = std::atan2(y_m, x_m);
  if (angle < 0.0) angle += 2.0 * std::numbers::pi;
  const int sectors = ring_sectors[ring];
  const int sector =
      std::min(sectors - 1, static_cast<int>(angle / (2.0 * std::numbers::pi / sectors)));
  return ring_first_region[ring] + sector;
}

double GroundModel::height_above_ground(const Eigen::Vector3d& p_ground) const {
  const int region = region_of(p_ground.x(), p_ground.y());
  if (region < 0) return p_ground.z();
  return p_ground.z() -
         regions[static_cast<std::size_t>(region)].height_at(p_ground.x(), p_ground.y());
}

GroundModel estimate_ground_model(const sensor::Revolution& revolution,
                                  const GroundModelConfig& config, const PlaneLimits& limits,
                                  const GroundPlane* prior) {
  config.validate();
  limits.validate();
  ModelScratch& scratch = model_scratch();
  scratch.points.clear();
  const double min_range2 = limits.min_range_m * limits.min_range_m;
  const double max_range2 = limits.max_range_m * limits.max_range_m;
  for (const sensor::Point& p : revolution.points) {
    const Eigen::Vector3d q(p.x_m, p.y_m, p.z_m);
    const double r2 = q.squaredNorm();
    if (r2 >= min_range2 && r2 <= max_range2) scratch.points.push_back(q);
  }

  GroundModel model;
  if (prior != nullptr && prior->valid) {
    model.under_vehicle = fit_vehicle_plane(scratch.points, *prior, config);
    // A level below the prior's (the road, the prior having started on a pavement) replaces it
    // when it is as flat as the prior's fit (not terrain falling away beside a crest).
    const GroundPlane lower =
        fit_vehicle_plane(scratch.points, lowest_level(scratch.points, *prior, config), config);
    if (lower.valid && model.under_vehicle.valid &&
        lower.height_m > model.under_vehicle.height_m + config.min_band_m &&
        lower.residual <= model.under_vehicle.residual)
      model.under_vehicle = lower;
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
    model.under_vehicle = fit_vehicle_plane(scratch.points, seed, config);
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
  model.valid = true;
  model.T_ground_sensor = plane_from_sensor(model.under_vehicle);

  // The returns of every region, in the ground frame, grouped by region (counting sort).
  lay_out_regions(config, model);
  const std::size_t regions = model.regions.size();
  scratch.region_of_point.resize(scratch.points.size());
  scratch.region_start.assign(regions + 1, 0);
  for (std::size_t k = 0; k < scratch.points.size(); ++k) {
    const Eigen::Vector3d p = model.T_ground_sensor * scratch.points[k];
    const int region = model.region_of(p.x(), p.y());
    scratch.region_of_point[k] = region;
    if (region >= 0) ++scratch.region_start[region + 1];
  }
  for (std::size_t r = 0; r < regions; ++r) scratch.region_start[r + 1] += scratch.region_start[r];
  scratch.ground.resize(static_cast<std::size_t>(scratch.region_start[regions]));
  std::vector<int> next(scratch.region_start.begin(), scratch.region_start.end() - 1);
  for (std::size_t k = 0; k < scratch.points.size(); ++k) {
    const int region = scratch.region_of_point[k];
    if (region >= 0) scratch.ground[next[region]++] = model.T_ground_sensor * scratch.points[k];
  }
  fit_regions(config, limits, scratch, model);
  return model;
}

}  // namespace zenea::mapping
