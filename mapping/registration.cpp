#include "mapping/registration.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {
namespace {

void require(bool ok, const std::string& field, const std::string& range) {
  if (!ok) throw ConfigError("registration." + field + ": must be " + range);
}

/// A corner with its neighbourhood, normalised to zero mean and unit norm for NCC.
struct Corner {
  Eigen::Vector2d cell;    // column, row
  Eigen::Vector2d metres;  // plane frame
  std::vector<float> patch;
};

cv::Mat prepare(const cv::Mat& intensity, const RegistrationConfig& config) {
  if (intensity.empty() || intensity.channels() != 1) {
    throw ConfigError("registration: intensity map must be a non-empty single-channel image");
  }
  cv::Mat image;
  intensity.convertTo(image, CV_32F);
  if (config.smoothing_sigma_cells > 0.0) {
    cv::GaussianBlur(image, image, cv::Size(0, 0), config.smoothing_sigma_cells);
  }
  return image;
}

std::vector<Corner> detect_corners(const cv::Mat& image, const Eigen::Affine2d& metres_from_cell,
                                   double cell_size_m, const RegistrationConfig& config) {
  std::vector<cv::Point2f> points;
  double max_value = 0.0;
  cv::minMaxLoc(image, nullptr, &max_value);
  if (max_value <= 0.0) return {};  // an empty map has no corners (and Harris would divide by 0)
  // Harris & Stephens (1988), as the paper (section 2) uses on M_INT.
  cv::goodFeaturesToTrack(image, points, config.max_corners, config.harris_quality,
                          config.min_corner_distance_m / cell_size_m, cv::noArray(),
                          config.harris_block_size, true, config.harris_k);
  if (points.empty()) return {};
  cv::cornerSubPix(image, points, cv::Size(2, 2), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 10, 0.01));

  const int side = 2 * config.correlation_half_window + 1;
  std::vector<Corner> corners;
  corners.reserve(points.size());
  cv::Mat patch;
  for (const auto& point : points) {
    if (!std::isfinite(point.x) || !std::isfinite(point.y)) continue;
    cv::getRectSubPix(image, cv::Size(side, side), point, patch, CV_32F);
    const cv::Scalar mean = cv::mean(patch);
    patch -= mean[0];
    const double norm = cv::norm(patch);
    if (!(norm > 1e-6)) continue;  // a flat neighbourhood correlates with nothing
    patch /= norm;
    Corner corner;
    corner.cell = {point.x, point.y};
    corner.metres = metres_from_cell * corner.cell;
    corner.patch.assign(patch.begin<float>(), patch.end<float>());
    corners.push_back(std::move(corner));
  }
  return corners;
}

double correlation(const Corner& a, const Corner& b) {
  double sum = 0.0;
  for (std::size_t i = 0; i < a.patch.size(); ++i) sum += double(a.patch[i]) * b.patch[i];
  return sum;
}

struct Match {
  Eigen::Vector2d previous_m;
  Eigen::Vector2d current_m;
};

/// Mutual best NCC matches: each current corner is compared with the previous corners within
/// the search radius of where the guess predicts it.
std::vector<Match> match_corners(const std::vector<Corner>& previous,
                                 const std::vector<Corner>& current, const Transform2d& guess,
                                 const RegistrationConfig& config) {
  const double radius2 = config.search_radius_m * config.search_radius_m;
  std::vector<int> best_for_current(current.size(), -1);
  std::vector<double> score_for_current(current.size(), config.min_correlation);
  std::vector<int> best_for_previous(previous.size(), -1);
  std::vector<double> score_for_previous(previous.size(), config.min_correlation);
  for (std::size_t j = 0; j < current.size(); ++j) {
    const Eigen::Vector2d predicted = guess.apply(current[j].metres);
    for (std::size_t i = 0; i < previous.size(); ++i) {
      if ((previous[i].metres - predicted).squaredNorm() > radius2) continue;
      const double score = correlation(previous[i], current[j]);
      if (score > score_for_current[j]) {
        score_for_current[j] = score;
        best_for_current[j] = int(i);
      }
      if (score > score_for_previous[i]) {
        score_for_previous[i] = score;
        best_for_previous[i] = int(j);
      }
    }
  }
  std::vector<Match> matches;
  for (std::size_t j = 0; j < current.size(); ++j) {
    const int i = best_for_current[j];
    if (i >= 0 && best_for_previous[i] == int(j)) {
      matches.push_back({previous[i].metres, current[j].metres});
    }
  }
  return matches;
}

std::vector<int> inliers_of(const std::vector<Match>& matches, const Transform2d& T,
                            double tolerance_m) {
  std::vector<int> inliers;
  const double tolerance2 = tolerance_m * tolerance_m;
  const Eigen::Matrix2d R = T.matrix().topLeftCorner<2, 2>();  // once, not per match
  const Eigen::Vector2d t(T.x_m, T.y_m);
  for (std::size_t k = 0; k < matches.size(); ++k) {
    if ((matches[k].previous_m - (R * matches[k].current_m + t)).squaredNorm() <= tolerance2) {
      inliers.push_back(int(k));
    }
  }
  return inliers;
}

/// Geometric consensus: the rigid transform of two matches that most matches agree with.
std::vector<int> ransac(const std::vector<Match>& matches, const RegistrationConfig& config) {
  std::mt19937 random(config.ransac_seed);
  std::uniform_int_distribution<std::size_t> pick(0, matches.size() - 1);
  std::vector<int> best;
  for (int iteration = 0; iteration < config.ransac_iterations; ++iteration) {
    const Match& a = matches[pick(random)];
    const Match& b = matches[pick(random)];
    const Eigen::Vector2d d_current = b.current_m - a.current_m;
    const Eigen::Vector2d d_previous = b.previous_m - a.previous_m;
    // A rigid motion keeps distances: reject samples too short or stretched to define one.
    if (d_current.norm() < 2.0 * config.inlier_tolerance_m) continue;
    if (std::abs(d_current.norm() - d_previous.norm()) > config.inlier_tolerance_m) continue;
    Transform2d T;
    T.yaw_rad = std::atan2(d_current.x() * d_previous.y() - d_current.y() * d_previous.x(),
                           d_current.dot(d_previous));
    const Eigen::Vector2d t = a.previous_m - Transform2d{0, 0, T.yaw_rad}.apply(a.current_m);
    T.x_m = t.x();
    T.y_m = t.y();
    auto inliers = inliers_of(matches, T, config.inlier_tolerance_m);
    if (inliers.size() > best.size()) best = std::move(inliers);
  }
  return best;
}

RegistrationResult failed(RegistrationResult result, const Transform2d& fallback, std::string why) {
  result.ok = false;
  result.failure = std::move(why);
  result.T_previous_current = fallback;
  return result;
}

}  // namespace

void RegistrationConfig::validate() const {
  require(harris_block_size >= 2 && harris_block_size <= 31, "harris_block_size", "in [2, 31]");
  require(harris_k > 0.0 && harris_k < 0.25, "harris_k", "in (0, 0.25)");
  require(harris_quality > 0.0 && harris_quality < 1.0, "harris_quality", "in (0, 1)");
  require(max_corners >= 2, "max_corners", ">= 2");
  require(min_corner_distance_m >= 0.0, "min_corner_distance_m", ">= 0");
  require(smoothing_sigma_cells >= 0.0 && smoothing_sigma_cells <= 10.0, "smoothing_sigma_cells",
          "in [0, 10]");
  require(correlation_half_window >= 1 && correlation_half_window <= 32, "correlation_half_window",
          "in [1, 32]");
  require(min_correlation >= -1.0 && min_correlation < 1.0, "min_correlation", "in [-1, 1)");
  require(search_radius_m > 0.0, "search_radius_m", "> 0");
  require(ransac_iterations >= 1, "ransac_iterations", ">= 1");
  require(inlier_tolerance_m > 0.0, "inlier_tolerance_m", "> 0");
  require(min_inliers >= 2, "min_inliers", ">= 2");
}

bool fit_rigid_transform(const std::vector<Eigen::Vector2d>& source,
                         const std::vector<Eigen::Vector2d>& target, Transform2d& T) {
  if (source.size() < 2 || source.size() != target.size()) return false;
  // Closed-form least squares in 2D (Umeyama 1991 without scale): centre both sets; the
  // rotation maximising sum(target_c . R source_c) has tan(yaw) = sum(cross) / sum(dot).
  Eigen::Vector2d source_mean = Eigen::Vector2d::Zero();
  Eigen::Vector2d target_mean = Eigen::Vector2d::Zero();
  for (std::size_t k = 0; k < source.size(); ++k) {
    source_mean += source[k];
    target_mean += target[k];
  }
  source_mean /= double(source.size());
  target_mean /= double(source.size());
  double dot = 0.0;
  double cross = 0.0;
  for (std::size_t k = 0; k < source.size(); ++k) {
    const Eigen::Vector2d s = source[k] - source_mean;
    const Eigen::Vector2d t = target[k] - target_mean;
    dot += s.dot(t);
    cross += s.x() * t.y() - s.y() * t.x();
  }
  if (!(std::abs(dot) + std::abs(cross) > 1e-12)) return false;  // all points coincide
  Transform2d fitted{0.0, 0.0, std::atan2(cross, dot)};
  const Eigen::Vector2d t = target_mean - fitted.apply(source_mean);
  fitted.x_m = t.x();
  fitted.y_m = t.y();
  if (!fitted.is_finite()) return false;
  T = fitted;
  return true;
}

RegistrationResult register_intensity_images(const cv::Mat& previous_intensity,
                                             const cv::Mat& current_intensity,
                                             const Eigen::Affine2d& metres_from_cell,
                                             const RegistrationConfig& config,
                                             const Transform2d* initial_guess) {
  config.validate();
  if (previous_intensity.size() != current_intensity.size()) {
    throw ConfigError("registration: the two intensity maps differ in size");
  }
  const Transform2d guess =
      initial_guess != nullptr && initial_guess->is_finite() ? *initial_guess : Transform2d{};
  const double cell_size_m = std::sqrt(std::abs(metres_from_cell.linear().determinant()));
  RegistrationResult result;
  result.T_previous_current = guess;

  const auto previous =
      detect_corners(prepare(previous_intensity, config), metres_from_cell, cell_size_m, config);
  const auto current =
      detect_corners(prepare(current_intensity, config), metres_from_cell, cell_size_m, config);
  result.corners_previous = int(previous.size());
  result.corners_current = int(current.size());
  const int fewest = std::min(result.corners_previous, result.corners_current);
  if (fewest < config.min_inliers) {
    return failed(result, guess,
                  "too few Harris corners (" + std::to_string(result.corners_previous) +
                      " previous, " + std::to_string(result.corners_current) + " current; need " +
                      std::to_string(config.min_inliers) + ")");
  }

  const auto matches = match_corners(previous, current, guess, config);
  result.matches = int(matches.size());
  if (result.matches < config.min_inliers) {
    return failed(result, guess,
                  "too few correlated corners (" + std::to_string(result.matches) + "; need " +
                      std::to_string(config.min_inliers) + ")");
  }

  auto inliers = ransac(matches, config);
  Transform2d T = guess;
  // Least squares on the consensus set, then once more on the inliers of the refined transform.
  for (int round = 0; round < 2 && int(inliers.size()) >= config.min_inliers; ++round) {
    std::vector<Eigen::Vector2d> source, target;
    for (int k : inliers) {
      source.push_back(matches[k].current_m);
      target.push_back(matches[k].previous_m);
    }
    if (!fit_rigid_transform(source, target, T)) break;
    auto refined = inliers_of(matches, T, config.inlier_tolerance_m);
    if (refined.size() < inliers.size()) break;
    inliers = std::move(refined);
  }
  result.inliers = int(inliers.size());
  if (result.inliers < config.min_inliers || !T.is_finite()) {
    return failed(result, guess,
                  "too few geometrically consistent matches (" + std::to_string(result.inliers) +
                      " of " + std::to_string(result.matches) + "; need " +
                      std::to_string(config.min_inliers) + ")");
  }
  double sum2 = 0.0;
  for (int k : inliers) {
    sum2 += (matches[k].previous_m - T.apply(matches[k].current_m)).squaredNorm();
  }
  result.rms_m = std::sqrt(sum2 / double(inliers.size()));
  result.T_previous_current = T;
  result.ok = true;
  return result;
}

RegistrationResult register_intensity_maps(const LocalMaps& previous, const LocalMaps& current,
                                           const RegistrationConfig& config,
                                           const Transform2d* initial_guess) {
  if (previous.rows() != current.rows() || previous.cols() != current.cols() ||
      previous.cell_size_x_m != current.cell_size_x_m ||
      previous.cell_size_y_m != current.cell_size_y_m) {
    throw ConfigError("registration: consecutive local maps have different grids");
  }
  if (!previous.valid || !current.valid) {
    config.validate();
    RegistrationResult result;
    return failed(
        result,
        initial_guess != nullptr && initial_guess->is_finite() ? *initial_guess : Transform2d{},
        std::string("no ground plane in the ") + (previous.valid ? "current" : "previous") +
            " revolution");
  }
  return register_intensity_images(previous.intensity, current.intensity,
                                   current.metres_from_cell(), config, initial_guess);
}

}  // namespace zenea::mapping
