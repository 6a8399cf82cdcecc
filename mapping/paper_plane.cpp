#include "mapping/paper_plane.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

double wrap_two_pi(double angle_rad) {
  angle_rad = std::fmod(angle_rad, kTwoPi);
  return angle_rad < 0.0 ? angle_rad + kTwoPi : angle_rad;
}

/// One candidate row of eq. (1): a return in the vertical plane of its azimuth bin.
struct Row {
  float rho_m;         // horizontal distance: r sin phi_i
  float down_m;        // -z: r cos phi_i
  float phi_rad;       // angle from the sensor's -z axis, 90 deg + elevation
  float offset_rad;    // |azimuth - bin centre|, to keep one return per ring
  std::uint16_t ring;  // sensor::kUnknownLaser for KITTI-like input
};

/// Perpendicular distance of a row's return from the line (h, phi_0) of its vertical plane:
/// r cos(phi_i - phi_0) - h, eq. (1)'s residual in metres.
double row_distance(const Row& row, double h_m, double cos_phi0, double sin_phi0) {
  return row.down_m * cos_phi0 + row.rho_m * sin_phi0 - h_m;
}

struct BinFit {
  bool solved = false;
  double sigma1 = 0.0;
  double h_m = 0.0;
  double phi0_rad = 0.0;
};

/// Eq. (1): A x = 0 with rows [-1, r_i cos phi_i, r_i sin phi_i] = [-1, -z_i, rho_i]; x is the
/// right singular vector of the smallest singular value, scaled so that (x_2, x_3) =
/// (cos phi_0, sin phi_0) and h >= 0. The right singular vectors of A are the eigenvectors of
/// the 3x3 matrix A^T A and its eigenvalues the squared singular values, so the SVD is taken
/// through A^T A (same x and sigma1, without forming A).
BinFit solve_equation_1(const std::vector<Row>& rows, const std::vector<int>& selected) {
  BinFit fit;
  if (selected.size() < 3) return fit;
  double s_dd = 0, s_dr = 0, s_rr = 0, s_d = 0, s_r = 0;
  for (const int k : selected) {
    const double d = rows[k].down_m, r = rows[k].rho_m;
    s_dd += d * d;
    s_dr += d * r;
    s_rr += r * r;
    s_d += d;
    s_r += r;
  }
  Eigen::Matrix3d AtA;
  AtA << static_cast<double>(selected.size()), -s_d, -s_r,  //
      -s_d, s_dd, s_dr,                                     //
      -s_r, s_dr, s_rr;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(AtA);  // eigenvalues increasing
  const Eigen::Vector3d v = eigen.eigenvectors().col(0);
  const double scale = std::hypot(v(1), v(2));
  if (!(scale > 1e-9)) return fit;
  Eigen::Vector3d x = v / scale;
  if (x(0) < 0.0) x = -x;
  fit.solved = x.allFinite();
  fit.sigma1 = std::sqrt(std::max(0.0, eigen.eigenvalues()(0)));
  fit.h_m = x(0);
  fit.phi0_rad = std::atan2(x(2), x(1));
  return fit;
}

bool by_phi(const Row& a, const Row& b) { return a.phi_rad < b.phi_rad; }

/// Sorts by phi. Scans without ring ids (KITTI) arrive ring by ring from the top beam down, so
/// reversed they are nearly in phi order and an insertion sort takes ~1.4 moves per row; it
/// hands over to std::sort if the order is far from that.
void sort_by_phi(std::vector<Row>& rows) {
  if (rows.size() < 2) return;
  if (rows.front().phi_rad > rows.back().phi_rad) std::reverse(rows.begin(), rows.end());
  std::size_t budget = 8 * rows.size();
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const Row row = rows[i];
    std::size_t j = i;
    for (; j > 0 && by_phi(row, rows[j - 1]) && budget > 0; --j, --budget) rows[j] = rows[j - 1];
    rows[j] = row;
    if (budget == 0) {
      std::sort(rows.begin(), rows.end(), by_phi);
      return;
    }
  }
}

/// Each row merged into the last kept one when their phi differ by less than merge_rad (one
/// laser's returns), keeping the return nearest the bin centre. In place.
void merge_same_laser(std::vector<Row>& rows, double merge_rad) {
  std::size_t kept = 0;  // rows[0, kept) are kept
  for (const Row& row : rows) {
    if (kept > 0 && std::abs(row.phi_rad - rows[kept - 1].phi_rad) < merge_rad) {
      if (row.offset_rad < rows[kept - 1].offset_rad) rows[kept - 1] = row;
      continue;
    }
    rows[kept++] = row;
  }
  rows.resize(kept);
}

/// Rows of one bin, sorted by phi (lowest beam first), one return per laser: the paper's one
/// firing per theta. Known rings keep the return nearest the bin centre; without ring ids
/// (KITTI) returns closer than merge_rad in phi are taken as one laser's (HDL-64E beams are
/// >= 0.33 deg apart). `nearest_of_ring` and `nearest_rows` are scratch, reused from bin to bin.
void prepare_rows(std::vector<Row>& rows, double merge_rad, std::vector<int>& nearest_of_ring,
                  std::vector<Row>& nearest_rows) {
  if (rows.empty()) return;
  if (rows.front().ring != sensor::kUnknownLaser) {
    nearest_of_ring.clear();
    for (int k = 0; k < static_cast<int>(rows.size()); ++k) {
      const std::uint16_t ring = rows[k].ring;
      if (ring >= nearest_of_ring.size()) nearest_of_ring.resize(ring + 1u, -1);
      int& nearest = nearest_of_ring[ring];
      if (nearest < 0 || rows[k].offset_rad < rows[nearest].offset_rad) nearest = k;
    }
    nearest_rows.clear();
    for (const int k : nearest_of_ring)
      if (k >= 0) nearest_rows.push_back(rows[k]);
    std::sort(nearest_rows.begin(), nearest_rows.end(), by_phi);
    rows.swap(nearest_rows);
    return;
  }
  // bin_rows has merged the rows that arrived one after the other; this joins the rest.
  sort_by_phi(rows);
  merge_same_laser(rows, merge_rad);
}

/// A bin's profile sample from eq. (1)'s fit on `rows` of its rows.
PlaneProfileSample sample_of(const BinFit& fit, int rows, double theta_rad,
                             const PaperPlaneConfig& config, const PlaneLimits& limits) {
  PlaneProfileSample sample;
  sample.theta_rad = theta_rad;
  if (!fit.solved) return sample;
  sample.rows = rows;
  sample.sigma1 = fit.sigma1;
  sample.score =
      config.minimum_sigma.residual_per_row ? fit.sigma1 / std::sqrt(sample.rows) : fit.sigma1;
  sample.phi_rad = fit.phi0_rad;
  sample.h_m = fit.h_m;
  sample.valid = sample.rows >= config.min_rows &&
                 std::abs(fit.phi0_rad) <= limits.max_tilt_deg * kRadiansPerDegree && fit.h_m > 0.0;
  return sample;
}

/// The rows within `band_m` of the line (h_m, phi_0) of a bin's vertical plane.
void rows_near(const std::vector<Row>& rows, double h_m, double cos_phi0, double sin_phi0,
               double band_m, std::vector<int>& selected) {
  selected.resize(rows.size());
  std::size_t kept = 0;  // without a branch: which rows are near is unpredictable
  for (std::size_t k = 0; k < rows.size(); ++k) {
    selected[kept] = static_cast<int>(k);
    kept += std::abs(row_distance(rows[k], h_m, cos_phi0, sin_phi0)) <= band_m;
  }
  selected.resize(kept);
}

/// Which lasers see the ground in a bin, before any plane is known: start from the seed_rows
/// lowest beams (the nearest ground), then alternately solve eq. (1) and keep every row within
/// row_inlier_m of the fitted line. `selected` ends as the rows the sample was fitted on.
PlaneProfileSample fit_bin(const std::vector<Row>& rows, double theta_rad,
                           const PaperPlaneConfig& config, const PlaneLimits& limits,
                           std::vector<int>& selected, std::vector<int>& inliers) {
  selected.clear();
  for (int k = 0; k < std::min<int>(config.seed_rows, static_cast<int>(rows.size())); ++k)
    selected.push_back(k);
  BinFit fit = solve_equation_1(rows, selected);
  for (int iteration = 0; iteration < config.row_iterations && fit.solved; ++iteration) {
    rows_near(rows, fit.h_m, std::cos(fit.phi0_rad), std::sin(fit.phi0_rad), config.row_inlier_m,
              inliers);
    if (inliers == selected) break;  // converged: `fit` is already the fit of these rows
    std::swap(selected, inliers);
    fit = solve_equation_1(rows, selected);
  }
  return sample_of(fit, static_cast<int>(selected.size()), theta_rad, config, limits);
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

/// Sets theta, phi >= 0 and the upward normal from a signed phi_0 at azimuth theta.
void set_orientation(GroundPlane& plane, double theta_rad, double phi0_rad) {
  if (phi0_rad < 0.0) {  // the same plane, seen in the opposite half of the vertical plane
    theta_rad += std::numbers::pi;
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
            const PaperPlaneConfig& config, GroundPlane& plane) {
  const int bins = static_cast<int>(profile.size());
  const int half_window = static_cast<int>(
      std::floor(config.minimum_sigma.refine_window_deg * kRadiansPerDegree / (kTwoPi / bins)));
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

struct BinLine {
  double c, s;    // cos, sin of the bin's azimuth
  double slope;   // tan phi(theta): the ground's rise per metre along the azimuth
  double axis_m;  // H = h(theta) / cos phi(theta): where the line crosses the z axis
  int rows;
};

struct ProfilePlane {
  double axis_m = 0.0, a = 0.0, b = 0.0;  // z = -axis_m + a x + b y
  std::vector<const BinLine*> inliers;
  std::string failure;
};

/// Iterates from a level at axis_m: bins within profile_band_m of it (and, once the tilt is
/// known, within profile_slope of its slope along their azimuth) give H (their mean) and a, b
/// (least squares of slope = a cos theta + b sin theta).
ProfilePlane fit_profile_level(const std::vector<BinLine>& lines, double axis_m,
                               const PaperPlaneConfig& config) {
  ProfilePlane plane;
  plane.axis_m = axis_m;
  for (int iteration = 0; iteration <= config.profile.iterations; ++iteration) {
    plane.inliers.clear();
    for (const BinLine& l : lines) {
      const bool on_level = std::abs(l.axis_m - plane.axis_m) <= config.profile.band_m;
      const bool on_slope =
          iteration == 0 ||  // the first round knows the level, not the tilt
          std::abs(l.slope - (plane.a * l.c + plane.b * l.s)) <= config.profile.slope;
      if (on_level && on_slope) plane.inliers.push_back(&l);
    }
    if (static_cast<int>(plane.inliers.size()) < config.min_valid_bins) {
      plane.failure = "paper plane: " + std::to_string(plane.inliers.size()) +
                      " azimuth bins agree on one plane (need min_valid_bins = " +
                      std::to_string(config.min_valid_bins) + ")";
      return plane;
    }
    // Weighted by rows: a bin that sees the ground over a long stretch counts for more.
    double sum_axis = 0.0, sum_weight = 0.0;
    Eigen::Matrix2d normal = Eigen::Matrix2d::Zero();
    Eigen::Vector2d rhs = Eigen::Vector2d::Zero();
    for (const BinLine* l : plane.inliers) {
      const double w = l->rows;
      sum_axis += w * l->axis_m;
      sum_weight += w;
      const Eigen::Vector2d u(l->c, l->s);
      normal += w * u * u.transpose();
      rhs += w * u * l->slope;
    }
    // Bins confined to a narrow sector (< ~35 deg) leave the slope across it unknown.
    const double spread =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(normal, Eigen::EigenvaluesOnly)
            .eigenvalues()(0) /
        sum_weight;
    if (!(spread >= 0.02)) {
      plane.failure = "paper plane: the " + std::to_string(plane.inliers.size()) +
                      " bins on one plane span too narrow an azimuth sector to fix its tilt";
      return plane;
    }
    const Eigen::Vector2d ab = normal.ldlt().solve(rhs);
    plane.axis_m = sum_axis / sum_weight;
    plane.a = ab(0);
    plane.b = ab(1);
  }
  return plane;
}

/// cos and sin of every bin centre's azimuth, (bin + 0.5) 2 pi / bins, kept per thread.
struct BinAxes {
  std::vector<double> cos, sin;
};

const BinAxes& bin_axes(int bins) {
  thread_local BinAxes axes;
  if (static_cast<int>(axes.cos.size()) != bins) {
    axes.cos.resize(bins);
    axes.sin.resize(bins);
    for (int bin = 0; bin < bins; ++bin) {
      const double theta = (bin + 0.5) * (kTwoPi / bins);
      axes.cos[bin] = std::cos(theta);
      axes.sin[bin] = std::sin(theta);
    }
  }
  return axes;
}

/// kProfileFit (see PaperSelection): the plane z = -H + a x + b y that the bins' lines agree
/// on, dropping bins off it (a kerb, a car's roof, a wall's foot). Starts from the median H
/// of the bins weighted by their rows (the level most lasers see). Sets valid or failure.
void fit_profile(const PaperPlaneConfig& config, const PlaneLimits& limits, GroundPlane& plane) {
  const BinAxes& axes = bin_axes(static_cast<int>(plane.profile.size()));
  std::vector<BinLine> lines;
  for (std::size_t bin = 0; bin < plane.profile.size(); ++bin) {
    const PlaneProfileSample& p = plane.profile[bin];
    if (!p.valid) continue;
    lines.push_back(
        {axes.cos[bin], axes.sin[bin], std::tan(p.phi_rad), p.h_m / std::cos(p.phi_rad), p.rows});
  }
  // The row-weighted median of the bins' H.
  const auto median_axis = [](std::vector<std::pair<double, int>> axis) {
    std::sort(axis.begin(), axis.end());
    long total = 0;
    for (const auto& [h, rows] : axis) total += rows;
    long below = 0;
    for (const auto& [h, rows] : axis)
      if (2 * (below += rows) >= total) return h;
    return axis.back().first;
  };
  std::vector<std::pair<double, int>> axis;
  axis.reserve(lines.size());
  for (const BinLine& l : lines) axis.emplace_back(l.axis_m, l.rows);
  ProfilePlane fit = fit_profile_level(lines, median_axis(axis), config);
  if (!fit.failure.empty()) {
    plane.failure = fit.failure;
    return;
  }
  const double norm = std::sqrt(1.0 + fit.a * fit.a + fit.b * fit.b);
  plane.normal_sensor = Eigen::Vector3d(-fit.a, -fit.b, 1.0) / norm;
  plane.height_m = fit.axis_m / norm;
  plane.phi_rad = std::acos(std::clamp(plane.normal_sensor.z(), -1.0, 1.0));
  plane.theta_rad = wrap_two_pi(std::atan2(-plane.normal_sensor.y(), -plane.normal_sensor.x()));
  double squares = 0.0;
  plane.support = 0;
  for (const BinLine* l : fit.inliers) {
    squares += (l->axis_m - fit.axis_m) * (l->axis_m - fit.axis_m);
    plane.support += l->rows;
  }
  plane.residual = std::sqrt(squares / static_cast<double>(fit.inliers.size()));
  plane.valid = plane.phi_rad <= limits.max_tilt_deg * kRadiansPerDegree && plane.height_m > 0.0;
  if (!plane.valid) plane.failure = "paper plane: fitted plane too steep or not below the sensor";
}

/// The paper method's buffers, kept per thread between calls: ~5 MB of bin rows freed at the
/// end of every call let glibc trim its heap, and the next call page-faulted them back
/// (~1400 faults, 3x the arithmetic on the KITTI scans, measured).
struct PaperScratch {
  std::vector<std::vector<Row>> rows;         // per azimuth bin, see prepare_rows
  std::vector<std::vector<int>> fitted_rows;  // per bin: the rows its sample was fitted on
  std::vector<int> selected, inliers, nearest_of_ring;
  std::vector<Row> nearest_rows;
};

PaperScratch& paper_scratch() {
  thread_local PaperScratch scratch;
  return scratch;
}

struct BinnedRows {
  std::size_t in_range = 0;
  int rings = 0;  // 0: ring ids unknown
};

/// The candidate rows of eq. (1), by azimuth bin (cleared first).
BinnedRows bin_rows(const sensor::Revolution& revolution, const PaperPlaneConfig& config,
                    const PlaneLimits& limits, std::vector<std::vector<Row>>& rows) {
  const int bins = config.azimuth_bins;
  const double bin_width = kTwoPi / bins;
  rows.resize(bins);
  for (std::vector<Row>& bin : rows) bin.clear();
  BinnedRows binned;
  const double max_row_angle_rad = config.max_row_angle_deg * kRadiansPerDegree;
  const double merge_rad = config.same_laser_deg * kRadiansPerDegree;
  const double min_range2 = limits.min_range_m * limits.min_range_m;
  const double max_range2 = limits.max_range_m * limits.max_range_m;
  for (const sensor::Point& p : revolution.points) {
    const double x = p.x_m, y = p.y_m, z = p.z_m;
    const double rho = std::sqrt(x * x + y * y);
    const double r2 = rho * rho + z * z;
    if (!(r2 >= min_range2 && r2 <= max_range2)) continue;
    ++binned.in_range;
    if (p.ring != sensor::kUnknownLaser) binned.rings = std::max(binned.rings, p.ring + 1);
    const double phi = fast_atan2(rho, -z);  // from -z: 90 deg + elevation
    if (phi > max_row_angle_rad) continue;
    double theta = fast_atan2(y, x);  // in [-pi, pi]
    if (theta < 0.0) theta += kTwoPi;
    const int bin = std::min(static_cast<int>(theta / bin_width), bins - 1);
    const double offset = std::abs(theta - (bin + 0.5) * bin_width);
    const Row row{static_cast<float>(rho), static_cast<float>(-z), static_cast<float>(phi),
                  static_cast<float>(offset), p.ring};
    std::vector<Row>& bin_rows = rows[bin];
    // Without ring ids (KITTI: ring by ring), one laser's returns in a bin arrive one after the
    // other: merged on arrival (see merge_same_laser), a bin holds ~64 rows instead of ~250.
    if (p.ring == sensor::kUnknownLaser && !bin_rows.empty() &&
        std::abs(row.phi_rad - bin_rows.back().phi_rad) < merge_rad) {
      if (row.offset_rad < bin_rows.back().offset_rad) bin_rows.back() = row;
      continue;
    }
    bin_rows.push_back(row);
  }
  return binned;
}

/// One round of kProfileFit: each bin's rows = the returns within plane_rows_band_m of the
/// plane's section in its vertical plane, eq. (1) on them. A bin whose rows did not change
/// keeps its sample (about a sixth of the bins per round on the KITTI scans).
void refit_bins_on_plane(const PaperPlaneConfig& config, const PlaneLimits& limits,
                         PaperScratch& scratch, GroundPlane& plane) {
  const int bins = config.azimuth_bins;
  const double bin_width = kTwoPi / bins;
  const double a = -plane.normal_sensor.x() / plane.normal_sensor.z();
  const double b = -plane.normal_sensor.y() / plane.normal_sensor.z();
  const double axis_m = plane.height_m / plane.normal_sensor.z();
  const BinAxes& axes = bin_axes(bins);
  for (int bin = 0; bin < bins; ++bin) {
    const double theta = (bin + 0.5) * bin_width;
    const double phi0 = std::atan(a * axes.cos[bin] + b * axes.sin[bin]);
    const double cos_phi0 = std::cos(phi0);
    const std::vector<Row>& rows = scratch.rows[bin];
    rows_near(rows, axis_m * cos_phi0, cos_phi0, std::sin(phi0), config.profile.plane_rows_band_m,
              scratch.selected);
    if (scratch.selected == scratch.fitted_rows[bin]) continue;
    plane.profile[bin] =
        sample_of(solve_equation_1(rows, scratch.selected),
                  static_cast<int>(scratch.selected.size()), theta, config, limits);
    std::swap(scratch.fitted_rows[bin], scratch.selected);
  }
}

}  // namespace

void PaperPlaneConfig::validate() const {
  require_field("GroundPlaneConfig.paper", azimuth_bins >= 8 && azimuth_bins <= 36000,
                "azimuth_bins", azimuth_bins, "in [8, 36000]");
  require_field("GroundPlaneConfig.paper", max_row_angle_deg > 0.0 && max_row_angle_deg <= 180.0,
                "max_row_angle_deg", max_row_angle_deg, "in (0, 180]");
  require_field("GroundPlaneConfig.paper", seed_rows >= 3 && seed_rows <= 64, "seed_rows",
                seed_rows, "in [3, 64]");
  require_field("GroundPlaneConfig.paper", same_laser_deg >= 0.0 && same_laser_deg <= 5.0,
                "same_laser_deg", same_laser_deg, "in [0, 5]");
  require_field("GroundPlaneConfig.paper", row_inlier_m > 0.0, "row_inlier_m", row_inlier_m, "> 0");
  require_field("GroundPlaneConfig.paper", row_iterations >= 1 && row_iterations <= 100,
                "row_iterations", row_iterations, "in [1, 100]");
  require_field("GroundPlaneConfig.paper", min_rows >= 3, "min_rows", min_rows, ">= 3");
  require_field("GroundPlaneConfig.paper", min_valid_bins >= 1 && min_valid_bins <= azimuth_bins,
                "min_valid_bins", min_valid_bins, "in [1, azimuth_bins]");
  require_field("GroundPlaneConfig.paper", profile.band_m > 0.0, "profile.band_m", profile.band_m,
                "> 0");
  require_field("GroundPlaneConfig.paper", profile.slope > 0.0, "profile.slope", profile.slope,
                "> 0");
  require_field("GroundPlaneConfig.paper",
                profile.plane_rows_rounds >= 0 && profile.plane_rows_rounds <= 10,
                "profile.plane_rows_rounds", profile.plane_rows_rounds, "in [0, 10]");
  require_field("GroundPlaneConfig.paper", profile.plane_rows_band_m > 0.0,
                "profile.plane_rows_band_m", profile.plane_rows_band_m, "> 0");
  require_field("GroundPlaneConfig.paper", profile.iterations >= 0 && profile.iterations <= 100,
                "profile.iterations", profile.iterations, "in [0, 100]");
  require_field("GroundPlaneConfig.paper",
                minimum_sigma.refine_window_deg >= 0.0 && minimum_sigma.refine_window_deg <= 90.0,
                "minimum_sigma.refine_window_deg", minimum_sigma.refine_window_deg, "in [0, 90]");
}

GroundPlane estimate_ground_plane_paper(const sensor::Revolution& revolution,
                                        const PaperPlaneConfig& user_config,
                                        const PlaneLimits& limits) {
  user_config.validate();
  limits.validate();
  PaperPlaneConfig config = user_config;
  const int bins = config.azimuth_bins;
  const double bin_width = kTwoPi / bins;
  PaperScratch& scratch = paper_scratch();
  const BinnedRows binned = bin_rows(revolution, config, limits, scratch.rows);
  if (binned.in_range == 0) {
    return invalid_plane("paper plane: no return between " + std::to_string(limits.min_range_m) +
                         " and " + std::to_string(limits.max_range_m) + " m");
  }

  // A 16- or 32-laser head has half its beams or fewer below the horizon (VLP-16: 8, 2 deg
  // apart): a bin needs a third of the rings, at least 3 (eq. (1) has 3 unknowns).
  if (binned.rings > 0) config.min_rows = std::clamp(binned.rings / 3, 3, user_config.min_rows);
  GroundPlane plane;
  plane.profile.resize(bins);
  scratch.fitted_rows.resize(bins);
  int best = -1;
  int valid_bins = 0;
  for (int bin = 0; bin < bins; ++bin) {
    std::vector<Row>& rows = scratch.rows[bin];
    prepare_rows(rows, config.same_laser_deg * kRadiansPerDegree, scratch.nearest_of_ring,
                 scratch.nearest_rows);
    plane.profile[bin] = fit_bin(rows, (bin + 0.5) * bin_width, config, limits,
                                 scratch.fitted_rows[bin], scratch.inliers);
    const PlaneProfileSample& s = plane.profile[bin];
    if (!s.valid) continue;
    ++valid_bins;
    if (best < 0 || s.score < plane.profile[best].score) best = bin;
  }
  if (valid_bins < config.min_valid_bins) {
    plane.failure = "paper plane: " + std::to_string(valid_bins) + " azimuth bins of " +
                    std::to_string(bins) + " have >= " + std::to_string(config.min_rows) +
                    " rows on a line of tilt <= " + std::to_string(limits.max_tilt_deg) +
                    " deg (need " + std::to_string(config.min_valid_bins) + "): no main plane";
    return plane;
  }
  if (config.selection == PaperSelection::kProfileFit) {
    fit_profile(config, limits, plane);
    // The rows of the lasers that see this plane, eq. (1) again, and the profile again.
    for (int round = 0; round < config.profile.plane_rows_rounds && plane.valid; ++round) {
      refit_bins_on_plane(config, limits, scratch, plane);
      plane.valid = false;
      fit_profile(config, limits, plane);
    }
  } else {
    const PlaneProfileSample& minimum = plane.profile[best];
    plane.residual = minimum.sigma1;
    plane.support = minimum.rows;
    plane.height_m = minimum.h_m;
    set_orientation(plane, minimum.theta_rad, minimum.phi_rad);
    if (config.minimum_sigma.refine) refine(plane.profile, best, config, plane);
    plane.valid = true;
  }
  if (plane.valid && !(plane.normal_sensor.allFinite() && std::isfinite(plane.height_m))) {
    plane.valid = false;
    plane.failure = "paper plane: non-finite solution";
  }
  return plane;
}

}  // namespace zenea::mapping
