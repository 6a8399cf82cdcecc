#include "mapping/robust_plane.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {
namespace {

struct PlaneFit {
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();  // upward unit normal
  double d = 0.0;                                // n . p + d = 0 on the plane
  std::size_t inliers = 0;
  double extent_m = 0.0;  // RMS spread of the inliers along the plane's second axis
  double rms_m = 0.0;     // RMS distance of the inliers to the plane
};

/// RANSAC over 3-point planes, hypotheses scored on an evenly strided subset (<= 5000 points)
/// for speed; planes steeper than max_tilt or not below the sensor are skipped. inliers = 0
/// if no hypothesis qualifies.
PlaneFit ransac_plane(const std::vector<Eigen::Vector3d>& points, const RobustPlaneConfig& config,
                      double cos_max_tilt) {
  PlaneFit best;
  if (points.size() < 3) return best;
  const std::size_t stride = std::max<std::size_t>(1, points.size() / 5000);
  std::mt19937 rng(config.ransac_seed);
  std::uniform_int_distribution<std::size_t> pick(0, points.size() - 1);
  for (int iteration = 0; iteration < config.ransac_iterations; ++iteration) {
    const Eigen::Vector3d& a = points[pick(rng)];
    const Eigen::Vector3d& b = points[pick(rng)];
    const Eigen::Vector3d& c = points[pick(rng)];
    Eigen::Vector3d n = (b - a).cross(c - a);
    const double length = n.norm();
    if (!(length > 1e-6)) continue;
    n /= length;
    if (n.z() < 0.0) n = -n;
    const double d = -n.dot(a);
    if (n.z() < cos_max_tilt || d <= 0.0) continue;  // too steep, or the sensor is below it
    std::size_t score = 0;
    for (std::size_t k = 0; k < points.size(); k += stride)
      score += std::abs(n.dot(points[k]) + d) <= config.ransac_inlier_m;
    if (score > best.inliers) best = {n, d, score};
  }
  return best;
}

/// Least squares from `fit`: refine_iterations refits (the inliers' centroid and the smallest
/// eigenvector of their covariance), reporting the last refit's inliers, spread and RMS.
PlaneFit least_squares(const std::vector<Eigen::Vector3d>& points, PlaneFit fit,
                       const RobustPlaneConfig& config) {
  for (int iteration = 0; iteration <= config.refine_iterations; ++iteration) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    std::size_t inliers = 0;
    for (const Eigen::Vector3d& q : points) {
      if (std::abs(fit.n.dot(q) + fit.d) > config.ransac_inlier_m) continue;
      sum += q;
      outer += q * q.transpose();
      ++inliers;
    }
    fit.inliers = inliers;
    if (inliers < 3) break;
    const Eigen::Vector3d centroid = sum / static_cast<double>(inliers);
    const Eigen::Matrix3d covariance =
        outer / static_cast<double>(inliers) - centroid * centroid.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
    fit.extent_m = std::sqrt(std::max(0.0, eigen.eigenvalues()(1)));
    fit.rms_m = std::sqrt(std::max(0.0, eigen.eigenvalues()(0)));
    if (iteration == config.refine_iterations) break;  // report the last refit's inliers
    Eigen::Vector3d refined = eigen.eigenvectors().col(0);
    if (refined.z() < 0.0) refined = -refined;
    fit.n = refined;
    fit.d = -refined.dot(centroid);
  }
  return fit;
}

/// The robust method's point sets (~3 MB each for an HDL-64E revolution), kept per thread
/// between calls for the reason given at PaperScratch.
struct RobustScratch {
  std::vector<Eigen::Vector3d> points, candidates, below;
};

RobustScratch& robust_scratch() {
  thread_local RobustScratch scratch;
  return scratch;
}

/// RANSAC + least squares on the candidates of one revolution, then the lowest large plane
/// (see GroundPlaneConfig::level_min_fraction).
GroundPlane fit_robust(const sensor::Revolution& revolution, const RobustPlaneConfig& config,
                       const PlaneLimits& limits, const GroundPlane* seed) {
  const bool seeded = seed != nullptr;
  // RANSAC draws and scores its hypotheses on the candidates (with a seed, the points in its
  // band); the least-squares refits take their inliers from every point in range, so that a
  // seed a little off does not truncate the plane.
  RobustScratch& scratch = robust_scratch();
  std::vector<Eigen::Vector3d>& points = scratch.points;
  std::vector<Eigen::Vector3d>& candidates = scratch.candidates;
  points.clear();
  candidates.clear();
  for (const sensor::Point& p : revolution.points) {
    const Eigen::Vector3d q(p.x_m, p.y_m, p.z_m);
    const double r = q.norm();
    if (!(r >= limits.min_range_m && r <= limits.max_range_m)) continue;
    points.push_back(q);
    if (seeded && std::abs(seed->signed_distance(q)) <= config.seed_band_m) candidates.push_back(q);
  }
  if (!seeded) candidates = points;
  const std::string name = seeded ? "robust plane (seeded): " : "robust plane: ";
  if (candidates.size() < static_cast<std::size_t>(config.min_inliers)) {
    return invalid_plane(
        name + std::to_string(candidates.size()) +
        " candidate points, need min_inliers = " + std::to_string(config.min_inliers));
  }
  const double cos_max_tilt = std::cos(limits.max_tilt_deg * kRadiansPerDegree);
  PlaneFit fit = ransac_plane(candidates, config, cos_max_tilt);
  if (fit.inliers == 0) {
    return invalid_plane(name + "no RANSAC hypothesis with tilt <= " +
                         std::to_string(limits.max_tilt_deg) + " deg below the sensor");
  }
  fit = least_squares(points, fit, config);

  // A large plane below this one is the road beside a pavement: take it, and look again.
  std::vector<Eigen::Vector3d>& below = scratch.below;
  for (int level = 0; level < 4 && fit.inliers >= 3; ++level) {
    below.clear();
    for (const Eigen::Vector3d& q : points)
      if (fit.n.dot(q) + fit.d < -config.level_separation_m) below.push_back(q);
    const auto needed = static_cast<std::size_t>(std::max<double>(
        config.min_inliers, config.level_min_fraction * static_cast<double>(fit.inliers)));
    if (below.size() < needed) break;
    PlaneFit lower = ransac_plane(below, config, cos_max_tilt);
    if (lower.inliers == 0) break;
    lower = least_squares(below, lower, config);
    if (lower.inliers < needed || lower.extent_m < config.min_extent_m) break;
    lower = least_squares(points, lower, config);  // the whole level, from all points
    if (lower.inliers < needed || lower.n.z() < cos_max_tilt) break;
    fit = lower;
  }

  if (fit.inliers < static_cast<std::size_t>(config.min_inliers)) {
    return invalid_plane(name + std::to_string(fit.inliers) +
                         " inliers, need min_inliers = " + std::to_string(config.min_inliers));
  }
  const double fraction = static_cast<double>(fit.inliers) / static_cast<double>(candidates.size());
  if (fraction < config.min_inlier_fraction) {
    return invalid_plane(name + "only " + std::to_string(fit.inliers) + " of " +
                         std::to_string(candidates.size()) +
                         " candidate points on the best plane (< min_inlier_fraction): no "
                         "dominant plane");
  }
  if (fit.extent_m < config.min_extent_m) {
    return invalid_plane(name + "inliers are nearly collinear (spread " +
                         std::to_string(fit.extent_m) + " m < min_extent_m)");
  }
  if (fit.n.z() < cos_max_tilt || !(fit.d > 0.0) || !fit.n.allFinite()) {
    return invalid_plane(name + "refined plane too steep or not below the sensor");
  }
  GroundPlane plane = plane_from_normal(fit.n, fit.d);
  plane.residual = fit.rms_m;
  plane.support = static_cast<int>(fit.inliers);
  return plane;
}

}  // namespace

void RobustPlaneConfig::validate() const {
  require_field("GroundPlaneConfig.robust", ransac_iterations >= 1, "ransac_iterations",
                ransac_iterations, ">= 1");
  require_field("GroundPlaneConfig.robust", ransac_inlier_m > 0.0, "ransac_inlier_m",
                ransac_inlier_m, "> 0");
  require_field("GroundPlaneConfig.robust", seed_band_m > 0.0, "seed_band_m", seed_band_m, "> 0");
  require_field("GroundPlaneConfig.robust", min_extent_m >= 0.0, "min_extent_m", min_extent_m,
                ">= 0");
  require_field("GroundPlaneConfig.robust", refine_iterations >= 0 && refine_iterations <= 100,
                "refine_iterations", refine_iterations, "in [0, 100]");
  require_field("GroundPlaneConfig.robust", min_inliers >= 3, "min_inliers", min_inliers, ">= 3");
  require_field("GroundPlaneConfig.robust",
                min_inlier_fraction >= 0.0 && min_inlier_fraction <= 1.0, "min_inlier_fraction",
                min_inlier_fraction, "in [0, 1]");
  require_field("GroundPlaneConfig.robust", level_separation_m > 0.0, "level_separation_m",
                level_separation_m, "> 0");
  require_field("GroundPlaneConfig.robust", level_min_fraction > 0.0 && level_min_fraction <= 1.0,
                "level_min_fraction", level_min_fraction, "in (0, 1]");
}

GroundPlane estimate_ground_plane_robust(const sensor::Revolution& revolution,
                                         const RobustPlaneConfig& config, const PlaneLimits& limits,
                                         const GroundPlane* seed) {
  config.validate();
  limits.validate();
  if (seed != nullptr && seed->valid) {
    GroundPlane plane = fit_robust(revolution, config, limits, seed);
    if (plane.valid) return plane;
    // A wrong seed (the paper's minimum on a ramp or a kerb) leaves too few points in its
    // band: fall back to the unseeded search rather than fail.
  }
  return fit_robust(revolution, config, limits, nullptr);
}

}  // namespace zenea::mapping
