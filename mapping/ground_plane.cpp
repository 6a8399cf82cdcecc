#include "mapping/ground_plane.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <sstream>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

template <typename T>
void require(bool ok, const char* field, T value, const char* range) {
  if (ok) return;
  std::ostringstream message;
  message << "GroundPlaneConfig." << field << " = " << value << ": must be " << range;
  throw ConfigError(message.str());
}

double wrap_two_pi(double angle_rad) {
  angle_rad = std::fmod(angle_rad, kTwoPi);
  return angle_rad < 0.0 ? angle_rad + kTwoPi : angle_rad;
}

/// One candidate row of eq. (1): a return in the vertical plane of its azimuth bin.
struct Row {
  double r_m;          // range
  double phi_rad;      // angle from the sensor's -z axis, 90 deg + elevation
  double offset_rad;   // |azimuth - bin centre|, to keep one return per ring
  std::uint16_t ring;  // sensor::kUnknownLaser for KITTI-like input
};

/// Perpendicular distance of a row's return from the line (h, phi_0) of its vertical plane:
/// r cos(phi_i - phi_0) - h, eq. (1)'s residual in metres.
double row_distance(const Row& row, double h_m, double phi0_rad) {
  return row.r_m * std::cos(row.phi_rad - phi0_rad) - h_m;
}

struct BinFit {
  bool solved = false;
  double sigma1 = 0.0;
  double h_m = 0.0;
  double phi0_rad = 0.0;
};

/// Eq. (1): A x = 0 with rows [-1, r_i cos phi_i, r_i sin phi_i]; x is the right singular
/// vector of the smallest singular value, scaled so that (x_2, x_3) = (cos phi_0, sin phi_0)
/// and h >= 0.
BinFit solve_equation_1(const std::vector<Row>& rows, const std::vector<int>& selected) {
  BinFit fit;
  if (selected.size() < 3) return fit;
  Eigen::MatrixX3d A(static_cast<Eigen::Index>(selected.size()), 3);
  for (Eigen::Index k = 0; k < A.rows(); ++k) {
    const Row& row = rows[selected[k]];
    A.row(k) << -1.0, row.r_m * std::cos(row.phi_rad), row.r_m * std::sin(row.phi_rad);
  }
  const Eigen::JacobiSVD<Eigen::MatrixX3d> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector3d v = svd.matrixV().col(2);  // singular values are sorted decreasing
  const double scale = std::hypot(v(1), v(2));
  if (!(scale > 1e-9)) return fit;
  Eigen::Vector3d x = v / scale;
  if (x(0) < 0.0) x = -x;
  fit.solved = std::isfinite(x(0));
  fit.sigma1 = svd.singularValues()(2);
  fit.h_m = x(0);
  fit.phi0_rad = std::atan2(x(2), x(1));
  return fit;
}

/// Rows of one bin, sorted by phi (lowest beam first), one return per laser: the paper's one
/// firing per theta. Known rings keep the return nearest the bin centre; without ring ids
/// (KITTI) returns closer than merge_rad in phi are taken as one laser's (HDL-64E beams are
/// >= 0.33 deg apart).
void prepare_rows(std::vector<Row>& rows, double merge_rad) {
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) {
    if (a.ring != b.ring) return a.ring < b.ring;
    return a.ring == sensor::kUnknownLaser ? a.phi_rad < b.phi_rad : a.offset_rad < b.offset_rad;
  });
  std::vector<Row> kept;
  for (const Row& row : rows) {
    if (!kept.empty() && kept.back().ring == row.ring) {
      if (row.ring != sensor::kUnknownLaser) continue;  // same laser, farther from the centre
      if (row.phi_rad - kept.back().phi_rad < merge_rad) {
        if (row.offset_rad < kept.back().offset_rad) kept.back() = row;
        continue;
      }
    }
    kept.push_back(row);
  }
  std::sort(kept.begin(), kept.end(),
            [](const Row& a, const Row& b) { return a.phi_rad < b.phi_rad; });
  rows = std::move(kept);
}

/// Which lasers see the plane: start from the seed_rows lowest beams (the nearest ground),
/// then alternately solve eq. (1) and keep every row within row_inlier_m of the fitted line.
PlaneProfileSample fit_bin(const std::vector<Row>& rows, double theta_rad,
                           const GroundPlaneConfig& config) {
  PlaneProfileSample sample;
  sample.theta_rad = theta_rad;
  std::vector<int> selected;
  for (int k = 0; k < std::min<int>(config.seed_rows, static_cast<int>(rows.size())); ++k)
    selected.push_back(k);
  BinFit fit;
  for (int iteration = 0; iteration < config.row_iterations; ++iteration) {
    fit = solve_equation_1(rows, selected);
    if (!fit.solved) return sample;
    std::vector<int> inliers;
    for (int k = 0; k < static_cast<int>(rows.size()); ++k) {
      if (std::abs(row_distance(rows[k], fit.h_m, fit.phi0_rad)) <= config.row_inlier_m)
        inliers.push_back(k);
    }
    if (inliers == selected) break;
    selected = std::move(inliers);
  }
  fit = solve_equation_1(rows, selected);
  if (!fit.solved) return sample;
  sample.rows = static_cast<int>(selected.size());
  sample.sigma1 = fit.sigma1;
  sample.score = config.residual_per_row ? fit.sigma1 / std::sqrt(sample.rows) : fit.sigma1;
  sample.phi_rad = fit.phi0_rad;
  sample.h_m = fit.h_m;
  sample.valid = sample.rows >= config.min_rows &&
                 std::abs(fit.phi0_rad) <= config.max_tilt_deg * kDeg && fit.h_m > 0.0;
  return sample;
}

/// Least-squares polynomial of `degree` through (u, y); false if underdetermined.
bool fit_polynomial(const std::vector<double>& u, const std::vector<double>& y, int degree,
                    Eigen::VectorXd& coefficients) {
  const auto n = static_cast<Eigen::Index>(u.size());
  if (n < degree + 1) return false;
  Eigen::MatrixXd V(n, degree + 1);
  Eigen::VectorXd b(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    for (int d = 0; d <= degree; ++d) V(k, d) = std::pow(u[k], d);
    b(k) = y[k];
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(V);
  if (qr.rank() < degree + 1) return false;
  coefficients = qr.solve(b);
  return coefficients.allFinite();
}

GroundPlane invalid_plane(std::string failure) {
  GroundPlane plane;
  plane.failure = std::move(failure);
  return plane;
}

/// Sets theta, phi >= 0 and the upward normal from a signed phi_0 at azimuth theta.
void set_orientation(GroundPlane& plane, double theta_rad, double phi0_rad) {
  if (phi0_rad < 0.0) {  // the same plane, seen in the opposite half of the vertical plane
    theta_rad += kPi;
    phi0_rad = -phi0_rad;
  }
  plane.theta_rad = wrap_two_pi(theta_rad);
  plane.phi_rad = phi0_rad;
  plane.normal_sensor = normal_from_spherical(plane.theta_rad, plane.phi_rad);
}

/// The paper's refinement around the minimum bin: a parabola sigma1(theta) for theta; phi
/// against sigma1 as a quadratic and h against sigma1 as a line, both extrapolated to
/// sigma1 = 0. Falls back to the minimum bin's values where a fit is underdetermined.
void refine(const std::vector<PlaneProfileSample>& profile, int best,
            const GroundPlaneConfig& config, GroundPlane& plane) {
  const int bins = static_cast<int>(profile.size());
  const int half_window =
      static_cast<int>(std::floor(config.refine_window_deg * kDeg / (kTwoPi / bins)));
  std::vector<double> u, sigma, phi, h;
  for (int offset = -half_window; offset <= half_window; ++offset) {
    const PlaneProfileSample& s = profile[((best + offset) % bins + bins) % bins];
    if (!s.valid) continue;
    u.push_back(offset * (kTwoPi / bins));
    sigma.push_back(s.score);
    phi.push_back(s.phi_rad);
    h.push_back(s.h_m);
  }
  double theta_rad = profile[best].theta_rad;
  double phi0_rad = profile[best].phi_rad;
  Eigen::VectorXd c;
  if (fit_polynomial(u, sigma, 2, c) && c(2) > 0.0) {
    const double limit = half_window * (kTwoPi / bins);
    theta_rad += std::clamp(-c(1) / (2.0 * c(2)), -limit, limit);
  }
  if (fit_polynomial(sigma, phi, 2, c)) phi0_rad = c(0);
  if (fit_polynomial(sigma, h, 1, c) && c(0) > 0.0) plane.height_m = c(0);
  set_orientation(plane, theta_rad, phi0_rad);
}

}  // namespace

void GroundPlaneConfig::validate() const {
  require(min_range_m >= 0.0, "min_range_m", min_range_m, ">= 0");
  require(max_range_m > min_range_m, "max_range_m", max_range_m, "> min_range_m");
  require(azimuth_bins >= 8 && azimuth_bins <= 36000, "azimuth_bins", azimuth_bins,
          "in [8, 36000]");
  require(max_row_angle_deg > 0.0 && max_row_angle_deg <= 180.0, "max_row_angle_deg",
          max_row_angle_deg, "in (0, 180]");
  require(seed_rows >= 3 && seed_rows <= 64, "seed_rows", seed_rows, "in [3, 64]");
  require(same_laser_deg >= 0.0 && same_laser_deg <= 5.0, "same_laser_deg", same_laser_deg,
          "in [0, 5]");
  require(row_inlier_m > 0.0, "row_inlier_m", row_inlier_m, "> 0");
  require(row_iterations >= 1 && row_iterations <= 100, "row_iterations", row_iterations,
          "in [1, 100]");
  require(min_rows >= 3, "min_rows", min_rows, ">= 3");
  require(min_valid_bins >= 1 && min_valid_bins <= azimuth_bins, "min_valid_bins", min_valid_bins,
          "in [1, azimuth_bins]");
  require(max_tilt_deg > 0.0 && max_tilt_deg < 90.0, "max_tilt_deg", max_tilt_deg, "in (0, 90)");
  require(refine_window_deg >= 0.0 && refine_window_deg <= 90.0, "refine_window_deg",
          refine_window_deg, "in [0, 90]");
  require(ransac_iterations >= 1, "ransac_iterations", ransac_iterations, ">= 1");
  require(ransac_inlier_m > 0.0, "ransac_inlier_m", ransac_inlier_m, "> 0");
  require(seed_band_m > 0.0, "seed_band_m", seed_band_m, "> 0");
  require(min_extent_m >= 0.0, "min_extent_m", min_extent_m, ">= 0");
  require(refine_iterations >= 0 && refine_iterations <= 100, "refine_iterations",
          refine_iterations, "in [0, 100]");
  require(min_inliers >= 3, "min_inliers", min_inliers, ">= 3");
  require(min_inlier_fraction >= 0.0 && min_inlier_fraction <= 1.0, "min_inlier_fraction",
          min_inlier_fraction, "in [0, 1]");
}

Eigen::Vector3d normal_from_spherical(double theta_rad, double phi_rad) {
  return {-std::sin(phi_rad) * std::cos(theta_rad), -std::sin(phi_rad) * std::sin(theta_rad),
          std::cos(phi_rad)};
}

GroundPlane estimate_ground_plane_paper(const sensor::Revolution& revolution,
                                        const GroundPlaneConfig& config) {
  config.validate();
  const int bins = config.azimuth_bins;
  const double bin_width = kTwoPi / bins;
  std::vector<std::vector<Row>> rows(bins);
  std::size_t in_range = 0;
  for (const sensor::Point& p : revolution.points) {
    const double x = p.x_m, y = p.y_m, z = p.z_m;
    const double rho = std::hypot(x, y);
    const double r = std::hypot(rho, z);
    if (!(r >= config.min_range_m && r <= config.max_range_m)) continue;
    ++in_range;
    const double phi = std::atan2(rho, -z);  // from -z: 90 deg + elevation
    if (phi > config.max_row_angle_deg * kDeg) continue;
    const double theta = wrap_two_pi(std::atan2(y, x));
    const int bin = std::min(static_cast<int>(theta / bin_width), bins - 1);
    const double offset = std::abs(theta - (bin + 0.5) * bin_width);
    rows[bin].push_back({r, phi, offset, p.ring});
  }
  if (in_range == 0) {
    return invalid_plane("paper plane: no return between " + std::to_string(config.min_range_m) +
                         " and " + std::to_string(config.max_range_m) + " m");
  }

  GroundPlane plane;
  plane.profile.resize(bins);
  int best = -1;
  int valid_bins = 0;
  for (int bin = 0; bin < bins; ++bin) {
    prepare_rows(rows[bin], config.same_laser_deg * kDeg);
    plane.profile[bin] = fit_bin(rows[bin], (bin + 0.5) * bin_width, config);
    const PlaneProfileSample& s = plane.profile[bin];
    if (!s.valid) continue;
    ++valid_bins;
    if (best < 0 || s.score < plane.profile[best].score) best = bin;
  }
  if (valid_bins < config.min_valid_bins) {
    plane.failure = "paper plane: " + std::to_string(valid_bins) + " azimuth bins of " +
                    std::to_string(bins) + " have >= " + std::to_string(config.min_rows) +
                    " rows on a line of tilt <= " + std::to_string(config.max_tilt_deg) +
                    " deg (need " + std::to_string(config.min_valid_bins) + "): no main plane";
    return plane;
  }
  const PlaneProfileSample& minimum = plane.profile[best];
  plane.residual = minimum.sigma1;
  plane.support = minimum.rows;
  plane.height_m = minimum.h_m;
  set_orientation(plane, minimum.theta_rad, minimum.phi_rad);
  if (config.refine) refine(plane.profile, best, config, plane);
  plane.valid = plane.normal_sensor.allFinite() && std::isfinite(plane.height_m);
  if (!plane.valid) plane.failure = "paper plane: non-finite solution";
  return plane;
}

namespace {

/// RANSAC + least squares on the candidates of one revolution (see the header).
GroundPlane fit_robust(const sensor::Revolution& revolution, const GroundPlaneConfig& config,
                       const GroundPlane* seed) {
  const bool seeded = seed != nullptr;
  std::vector<Eigen::Vector3d> candidates;
  candidates.reserve(revolution.points.size());
  for (const sensor::Point& p : revolution.points) {
    const Eigen::Vector3d q(p.x_m, p.y_m, p.z_m);
    const double r = q.norm();
    if (!(r >= config.min_range_m && r <= config.max_range_m)) continue;
    if (seeded && std::abs(seed->signed_distance(q)) > config.seed_band_m) continue;
    candidates.push_back(q);
  }
  const std::string name = seeded ? "robust plane (seeded): " : "robust plane: ";
  if (candidates.size() < static_cast<std::size_t>(config.min_inliers)) {
    return invalid_plane(
        name + std::to_string(candidates.size()) +
        " candidate points, need min_inliers = " + std::to_string(config.min_inliers));
  }

  // RANSAC hypotheses scored on an evenly strided subset (at most 5000 points) for speed.
  const std::size_t stride = std::max<std::size_t>(1, candidates.size() / 5000);
  const double cos_max_tilt = std::cos(config.max_tilt_deg * kDeg);
  std::mt19937 rng(config.ransac_seed);
  std::uniform_int_distribution<std::size_t> pick(0, candidates.size() - 1);
  Eigen::Vector3d best_n = Eigen::Vector3d::UnitZ();
  double best_d = 0.0;
  std::size_t best_score = 0;
  for (int iteration = 0; iteration < config.ransac_iterations; ++iteration) {
    const Eigen::Vector3d& a = candidates[pick(rng)];
    const Eigen::Vector3d& b = candidates[pick(rng)];
    const Eigen::Vector3d& c = candidates[pick(rng)];
    Eigen::Vector3d n = (b - a).cross(c - a);
    const double length = n.norm();
    if (!(length > 1e-6)) continue;
    n /= length;
    if (n.z() < 0.0) n = -n;
    const double d = -n.dot(a);
    if (n.z() < cos_max_tilt || d <= 0.0) continue;  // too steep, or the sensor is below it
    std::size_t score = 0;
    for (std::size_t k = 0; k < candidates.size(); k += stride)
      score += std::abs(n.dot(candidates[k]) + d) <= config.ransac_inlier_m;
    if (score > best_score) {
      best_score = score;
      best_n = n;
      best_d = d;
    }
  }
  if (best_score == 0) {
    return invalid_plane(name + "no RANSAC hypothesis with tilt <= " +
                         std::to_string(config.max_tilt_deg) + " deg below the sensor");
  }

  // Least squares: the inliers' centroid and the covariance's smallest eigenvector.
  GroundPlane plane;
  Eigen::Vector3d n = best_n;
  double d = best_d;
  std::size_t inliers = 0;
  double extent_m = 0.0;
  double rms_m = 0.0;
  for (int iteration = 0; iteration <= config.refine_iterations; ++iteration) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    inliers = 0;
    for (const Eigen::Vector3d& q : candidates) {
      if (std::abs(n.dot(q) + d) > config.ransac_inlier_m) continue;
      sum += q;
      outer += q * q.transpose();
      ++inliers;
    }
    if (inliers < 3) break;
    const Eigen::Vector3d centroid = sum / static_cast<double>(inliers);
    const Eigen::Matrix3d covariance =
        outer / static_cast<double>(inliers) - centroid * centroid.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
    extent_m = std::sqrt(std::max(0.0, eigen.eigenvalues()(1)));
    rms_m = std::sqrt(std::max(0.0, eigen.eigenvalues()(0)));
    if (iteration == config.refine_iterations) break;  // report the last refit's inliers
    Eigen::Vector3d refined = eigen.eigenvectors().col(0);
    if (refined.z() < 0.0) refined = -refined;
    n = refined;
    d = -n.dot(centroid);
  }
  if (inliers < static_cast<std::size_t>(config.min_inliers)) {
    return invalid_plane(name + std::to_string(inliers) +
                         " inliers, need min_inliers = " + std::to_string(config.min_inliers));
  }
  const double fraction = static_cast<double>(inliers) / static_cast<double>(candidates.size());
  if (fraction < config.min_inlier_fraction) {
    return invalid_plane(name + "only " + std::to_string(inliers) + " of " +
                         std::to_string(candidates.size()) +
                         " candidate points on the best plane (< min_inlier_fraction): no "
                         "dominant plane");
  }
  if (extent_m < config.min_extent_m) {
    return invalid_plane(name + "inliers are nearly collinear (spread " + std::to_string(extent_m) +
                         " m < min_extent_m)");
  }
  if (n.z() < cos_max_tilt || !(d > 0.0) || !n.allFinite()) {
    return invalid_plane(name + "refined plane too steep or not below the sensor");
  }
  plane.valid = true;
  plane.normal_sensor = n;
  plane.height_m = d;
  plane.phi_rad = std::acos(std::clamp(n.z(), -1.0, 1.0));
  plane.theta_rad = wrap_two_pi(std::atan2(-n.y(), -n.x()));
  plane.residual = rms_m;
  plane.support = static_cast<int>(inliers);
  return plane;
}

}  // namespace

GroundPlane estimate_ground_plane_robust(const sensor::Revolution& revolution,
                                         const GroundPlaneConfig& config, const GroundPlane* seed) {
  config.validate();
  if (seed != nullptr && seed->valid) {
    GroundPlane plane = fit_robust(revolution, config, seed);
    if (plane.valid) return plane;
    // A wrong seed (the paper's minimum on a ramp or a kerb) leaves too few points in its
    // band: fall back to the unseeded search rather than fail.
  }
  return fit_robust(revolution, config, nullptr);
}

GroundPlane estimate_ground_plane(const sensor::Revolution& revolution,
                                  const GroundPlaneConfig& config) {
  GroundPlane paper = estimate_ground_plane_paper(revolution, config);
  if (config.method == PlaneMethod::kPaper) return paper;
  return estimate_ground_plane_robust(revolution, config, &paper);
}

}  // namespace zenea::mapping
