#include "mapping/registration.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {
namespace {

void require_intensity_map(const cv::Mat& intensity) {
  if (intensity.empty() || intensity.channels() != 1) {
    throw ConfigError("registration: intensity map must be a non-empty single-channel image");
  }
}

/// The images of one detection, kept per thread between calls: fresh map-sized images are
/// mmap'ed and page-faulted by glibc on every call (unless its heap happens to have adapted),
/// which cost ten times the arithmetic (15 ms instead of 1.5 ms per 400 x 400 map, measured).
struct Scratch {
  cv::Mat raw, blurred, dx, dy, xx, xy, yy, response;
};

Scratch& scratch() {
  thread_local Scratch images;
  return images;
}

const cv::Mat& prepare(const cv::Mat& intensity, const RegistrationConfig& config, Scratch& s) {
  intensity.convertTo(s.raw, CV_32F);
  if (!(config.smoothing_sigma_cells > 0.0)) return s.raw;
  cv::GaussianBlur(s.raw, s.blurred, cv::Size(0, 0), config.smoothing_sigma_cells);
  return s.blurred;
}

/// The largest value of a continuous CV_32F image (universal intrinsics: 4 lanes at a time).
float strongest(const cv::Mat& image) {
  CV_Assert(image.type() == CV_32F && image.isContinuous());
  const float* values = image.ptr<float>();
  const int n = int(image.total());
  int i = 0;
  cv::v_float32x4 lanes = cv::v_setall_f32(-std::numeric_limits<float>::infinity());
  for (; i + 4 <= n; i += 4) lanes = cv::v_max(lanes, cv::v_load(values + i));
  float result = cv::v_reduce_max(lanes);
  for (; i < n; ++i) result = std::max(result, values[i]);
  return result;
}

/// The Harris & Stephens response det(M) - k trace(M)^2 of the structure tensor M summed over
/// harris_block_size^2 cells: cv::cornerHarris's arithmetic (3x3 Sobel scaled by 1 / (4 block),
/// reflected borders), with the block sums as separable float filters (vectorised) instead of
/// cv::boxFilter's double-precision sums, which cost most of cv::cornerHarris's time.
const cv::Mat& harris_response(const cv::Mat& image, const RegistrationConfig& config, Scratch& s) {
  const int block = config.harris_block_size;
  const double scale = 1.0 / (4.0 * block);
  cv::Sobel(image, s.dx, CV_32F, 1, 0, 3, scale);
  cv::Sobel(image, s.dy, CV_32F, 0, 1, 3, scale);
  cv::multiply(s.dx, s.dx, s.xx);
  cv::multiply(s.dx, s.dy, s.xy);
  cv::multiply(s.dy, s.dy, s.yy);
  const cv::Mat ones = cv::Mat::ones(block, 1, CV_32F);
  for (cv::Mat* product : {&s.xx, &s.xy, &s.yy}) {
    cv::sepFilter2D(*product, *product, CV_32F, ones, ones);
  }
  const cv::Mat &xx = s.xx, &xy = s.xy, &yy = s.yy;
  s.response.create(image.size(), CV_32F);
  cv::Mat& response = s.response;
  const auto k = float(config.harris_k);
  const cv::v_float32x4 k4 = cv::v_setall_f32(k);
  for (int r = 0; r < image.rows; ++r) {
    const float* a = xx.ptr<float>(r);
    const float* b = xy.ptr<float>(r);
    const float* c = yy.ptr<float>(r);
    float* out = response.ptr<float>(r);
    int col = 0;
    for (; col + 4 <= image.cols; col += 4) {  // the same operations, 4 cells at a time
      const cv::v_float32x4 a4 = cv::v_load(a + col), b4 = cv::v_load(b + col),
                            c4 = cv::v_load(c + col), trace = a4 + c4;
      cv::v_store(out + col, a4 * c4 - b4 * b4 - k4 * trace * trace);
    }
    for (; col < image.cols; ++col) {
      const float trace = a[col] + c[col];
      out[col] = a[col] * c[col] - b[col] * b[col] - k * trace * trace;
    }
  }
  return response;
}

/// Harris & Stephens (1988) corners, as the paper (section 2) uses on M_INT, selected exactly as
/// cv::goodFeaturesToTrack selects them (responses above harris_quality times the strongest,
/// 3x3 local maxima, strongest first, at least min_distance_cells apart, at most max_corners),
/// but with the local-maximum test only at the few cells above the threshold instead of a
/// dilation and a sort of the whole map.
std::vector<cv::Point2f> harris_corners(const cv::Mat& image, double min_distance_cells,
                                        const RegistrationConfig& config) {
  const cv::Mat& response = harris_response(image, config, scratch());
  const float max_response = strongest(response);
  if (!(max_response > 0.0f)) return {};
  const float threshold = float(max_response * config.harris_quality);

  struct Candidate {
    float response;
    int index;  // row * cols + col
  };
  std::vector<Candidate> candidates;
  candidates.reserve(std::size_t(4) * config.max_corners);
  const int rows = response.rows;
  const int cols = response.cols;
  for (int r = 1; r + 1 < rows; ++r) {
    const float* above = response.ptr<float>(r - 1);
    const float* row = response.ptr<float>(r);
    const float* below = response.ptr<float>(r + 1);
    for (int c = 1; c + 1 < cols; ++c) {
      const float v = row[c];
      if (!(v > threshold)) continue;
      if (v < row[c - 1] || v < row[c + 1] || v < above[c - 1] || v < above[c] ||
          v < above[c + 1] || v < below[c - 1] || v < below[c] || v < below[c + 1]) {
        continue;
      }
      candidates.push_back({v, r * cols + c});
    }
  }
  // Strongest first; equal responses in goodFeaturesToTrack's order (later cell first).
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return a.response != b.response ? a.response > b.response : a.index > b.index;
  });

  std::vector<cv::Point2f> corners;
  const auto take = [&](int index) {
    corners.emplace_back(float(index % cols), float(index / cols));
  };
  if (min_distance_cells < 1.0) {
    for (const auto& candidate : candidates) {
      if (int(corners.size()) == config.max_corners) break;
      take(candidate.index);
    }
    return corners;
  }
  // Greedy minimum distance through a grid of min_distance cells (neighbouring grid cells only).
  const int grid_cell = cvRound(min_distance_cells);
  const int grid_cols = (cols + grid_cell - 1) / grid_cell;
  const int grid_rows = (rows + grid_cell - 1) / grid_cell;
  std::vector<std::vector<cv::Point2f>> grid(std::size_t(grid_cols) * grid_rows);
  const double min_distance2 = min_distance_cells * min_distance_cells;
  for (const auto& candidate : candidates) {
    const int x = candidate.index % cols;
    const int y = candidate.index / cols;
    const int gx = x / grid_cell;
    const int gy = y / grid_cell;
    bool isolated = true;
    for (int yy = std::max(gy - 1, 0); isolated && yy <= std::min(gy + 1, grid_rows - 1); ++yy) {
      for (int xx = std::max(gx - 1, 0); isolated && xx <= std::min(gx + 1, grid_cols - 1); ++xx) {
        for (const auto& other : grid[std::size_t(yy) * grid_cols + xx]) {
          const float dx = float(x) - other.x;
          const float dy = float(y) - other.y;
          if (dx * dx + dy * dy < min_distance2) {
            isolated = false;
            break;
          }
        }
      }
    }
    if (!isolated) continue;
    grid[std::size_t(gy) * grid_cols + gx].emplace_back(float(x), float(y));
    take(candidate.index);
    if (int(corners.size()) == config.max_corners) break;
  }
  return corners;
}

/// The side x side neighbourhood of `centre`, bilinearly interpolated as cv::getRectSubPix does;
/// inline for neighbourhoods inside the map (all but a few), cv::getRectSubPix at the border.
void neighbourhood(const cv::Mat& image, const cv::Point2f& centre, int side, float* out) {
  const float x0 = centre.x - float(side - 1) * 0.5f;
  const float y0 = centre.y - float(side - 1) * 0.5f;
  const int ix = cvFloor(x0);
  const int iy = cvFloor(y0);
  if (ix < 0 || iy < 0 || ix >= image.cols - side || iy >= image.rows - side) {
    cv::Mat patch(side, side, CV_32F, out);
    cv::getRectSubPix(image, cv::Size(side, side), centre, patch, CV_32F);
    return;
  }
  const float a = x0 - float(ix);
  const float b = y0 - float(iy);
  const float a11 = (1.f - a) * (1.f - b), a12 = a * (1.f - b), a21 = (1.f - a) * b, a22 = a * b;
  for (int r = 0; r < side; ++r) {
    const float* top = image.ptr<float>(iy + r) + ix;
    const float* bottom = image.ptr<float>(iy + r + 1) + ix;
    for (int c = 0; c < side; ++c) {
      *out++ = top[c] * a11 + top[c + 1] * a12 + bottom[c] * a21 + bottom[c + 1] * a22;
    }
  }
}

/// NCC of two normalised neighbourhoods: their dot product (OpenCV's universal intrinsics).
double correlation(const float* a, const float* b, int n) {
  int i = 0;
  cv::v_float32x4 sum = cv::v_setzero_f32();
  for (; i + 4 <= n; i += 4) sum = cv::v_muladd(cv::v_load(a + i), cv::v_load(b + i), sum);
  float total = cv::v_reduce_sum(sum);
  for (; i < n; ++i) total += a[i] * b[i];
  return total;
}

/// Zero mean and unit norm, for the correlation; false for a flat neighbourhood (it correlates
/// with nothing).
bool normalise(std::vector<float>& patch) {
  const int n = int(patch.size());
  double sum = 0.0;
  for (const float v : patch) sum += v;
  const float mean = float(sum / n);
  double sum2 = 0.0;
  for (float& v : patch) {
    v -= mean;
    sum2 += double(v) * v;
  }
  const double norm = std::sqrt(sum2);
  if (!(norm > 1e-6)) return false;
  const float scale = float(1.0 / norm);
  for (float& v : patch) v *= scale;
  return true;
}

/// The current corners' neighbourhoods turned as a current map turned by yaw_rad would show
/// them in the previous map's grid: sample (2w+1)^2 cells at centre + M u, M = A^-1 R(-yaw) A
/// with A the cell -> metres map's linear part (a reflection: the turn in cells is mirrored),
/// bilinear, borders replicated. A flat neighbourhood is all zeros (it matches nothing).
std::vector<float> turned_patches(const IntensityCorners& current, double yaw_rad) {
  const int side = current.patch_side;
  const int w = side / 2;
  const int n = side * side;
  const Eigen::Matrix2d A = current.metres_from_cell.linear();
  const Eigen::Matrix2d M = A.inverse() * Eigen::Rotation2Dd(-yaw_rad).toRotationMatrix() * A;
  const cv::Mat& image = current.image;
  const auto at = [&](int row, int col) {
    return image.at<float>(std::clamp(row, 0, image.rows - 1), std::clamp(col, 0, image.cols - 1));
  };
  std::vector<float> patches(std::size_t(current.size()) * n, 0.0f);
  std::vector<float> patch(n);
  for (int k = 0; k < current.size(); ++k) {
    const Eigen::Vector2d& centre = current.cells[k];
    int index = 0;
    for (int r = -w; r <= w; ++r) {
      for (int c = -w; c <= w; ++c) {
        const Eigen::Vector2d p = centre + M * Eigen::Vector2d(c, r);  // (column, row)
        const int col = int(std::floor(p.x()));
        const int row = int(std::floor(p.y()));
        const auto a = float(p.x() - col);
        const auto b = float(p.y() - row);
        patch[index++] = (at(row, col) * (1.f - a) + at(row, col + 1) * a) * (1.f - b) +
                         (at(row + 1, col) * (1.f - a) + at(row + 1, col + 1) * a) * b;
      }
    }
    if (normalise(patch)) std::copy(patch.begin(), patch.end(), &patches[std::size_t(k) * n]);
  }
  return patches;
}

/// Mutual best NCC matches: each current corner is compared with the previous corners within
/// the search radius of where the guess predicts it.
/// `current_patches`: the current corners' neighbourhoods as correlated (current.patches, or
/// those turned by a rotation search).
std::vector<CornerMatch> match_corners(const IntensityCorners& previous,
                                       const IntensityCorners& current,
                                       const float* current_patches, const Transform2d& guess,
                                       const RegistrationConfig& config) {
  const double radius2 = config.search_radius_m * config.search_radius_m;
  const int n = current.patch_side * current.patch_side;
  std::vector<int> best_for_current(current.size(), -1);
  std::vector<double> score_for_current(current.size(), config.min_correlation);
  std::vector<int> best_for_previous(previous.size(), -1);
  std::vector<double> score_for_previous(previous.size(), config.min_correlation);
  for (int j = 0; j < current.size(); ++j) {
    const Eigen::Vector2d predicted = guess.apply(current.metres[j]);
    const float* patch_j = current_patches + std::size_t(j) * n;
    for (int i = 0; i < previous.size(); ++i) {
      if ((previous.metres[i] - predicted).squaredNorm() > radius2) continue;
      const double score = correlation(&previous.patches[std::size_t(i) * n], patch_j, n);
      if (score > score_for_current[j]) {
        score_for_current[j] = score;
        best_for_current[j] = i;
      }
      if (score > score_for_previous[i]) {
        score_for_previous[i] = score;
        best_for_previous[i] = j;
      }
    }
  }
  std::vector<CornerMatch> matches;
  for (int j = 0; j < current.size(); ++j) {
    const int i = best_for_current[j];
    if (i >= 0 && best_for_previous[i] == j) {
      matches.push_back({previous.metres[i], current.metres[j]});
    }
  }
  return matches;
}

/// The rotation and translation of T, evaluated once for many points.
struct RigidMotion {
  explicit RigidMotion(const Transform2d& T)
      : R(Eigen::Rotation2Dd(T.yaw_rad).toRotationMatrix()), t(T.x_m, T.y_m) {}
  Eigen::Matrix2d R;
  Eigen::Vector2d t;
  bool agrees(const CornerMatch& match, double tolerance2) const {
    return (match.previous_m - (R * match.current_m + t)).squaredNorm() <= tolerance2;
  }
};

std::vector<int> inliers_of(const std::vector<CornerMatch>& matches, const Transform2d& T,
                            double tolerance_m) {
  std::vector<int> inliers;
  const double tolerance2 = tolerance_m * tolerance_m;
  const RigidMotion motion(T);
  for (std::size_t k = 0; k < matches.size(); ++k) {
    if (motion.agrees(matches[k], tolerance2)) inliers.push_back(int(k));
  }
  return inliers;
}

/// Geometric consensus: the rigid transform of two matches that most matches agree with.
std::vector<int> ransac(const std::vector<CornerMatch>& matches, const RegistrationConfig& config) {
  std::mt19937 random(config.ransac_seed);
  std::uniform_int_distribution<std::size_t> pick(0, matches.size() - 1);
  const double tolerance2 = config.inlier_tolerance_m * config.inlier_tolerance_m;
  Transform2d best_T;
  std::size_t best_count = 0;
  for (int iteration = 0; iteration < config.ransac_iterations; ++iteration) {
    const CornerMatch& a = matches[pick(random)];
    const CornerMatch& b = matches[pick(random)];
    const Eigen::Vector2d d_current = b.current_m - a.current_m;
    const Eigen::Vector2d d_previous = b.previous_m - a.previous_m;
    // A rigid motion keeps distances: reject samples too short or stretched to define one.
    if (d_current.norm() < 2.0 * config.inlier_tolerance_m) continue;
    if (std::abs(d_current.norm() - d_previous.norm()) > config.inlier_tolerance_m) continue;
    Transform2d T;
    T.yaw_rad = std::atan2(d_current.x() * d_previous.y() - d_current.y() * d_previous.x(),
                           d_current.dot(d_previous));
    RigidMotion motion(T);  // sin and cos once per hypothesis
    motion.t = a.previous_m - motion.R * a.current_m;
    std::size_t count = 0;
    for (const auto& match : matches) count += motion.agrees(match, tolerance2) ? 1 : 0;
    if (count > best_count) {
      best_count = count;
      best_T = {motion.t.x(), motion.t.y(), T.yaw_rad};
    }
  }
  if (best_count == 0) return {};
  return inliers_of(matches, best_T, config.inlier_tolerance_m);
}

RegistrationResult failed(RegistrationResult result, const Transform2d& fallback, std::string why) {
  result.ok = false;
  result.failure = std::move(why);
  result.T_previous_current = fallback;
  return result;
}

}  // namespace

void RegistrationConfig::validate() const {
  const auto require = [](bool ok, const char* field, const char* range) {
    require_config(ok, std::string("registration.") + field, range);
  };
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
  require(rotation_search_deg >= 0.0 && rotation_search_deg <= 90.0, "rotation_search_deg",
          "in [0, 90]");
  require(rotation_step_deg > 0.0 && rotation_step_deg <= 45.0, "rotation_step_deg", "in (0, 45]");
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

IntensityCorners detect_intensity_corners(const cv::Mat& intensity,
                                          const Eigen::Affine2d& metres_from_cell,
                                          const RegistrationConfig& config) {
  config.validate();
  IntensityCorners corners;
  corners.patch_side = 2 * config.correlation_half_window + 1;
  require_intensity_map(intensity);
  double max_value = 0.0;
  cv::minMaxLoc(intensity, nullptr, &max_value);
  if (max_value <= 0.0) return corners;  // an empty map has no corners (Harris would divide by 0)
  const cv::Mat& image = prepare(intensity, config, scratch());
  const double cell_size_m = std::sqrt(std::abs(metres_from_cell.linear().determinant()));
  auto points = harris_corners(image, config.min_corner_distance_m / cell_size_m, config);
  if (points.empty()) return corners;
  cv::cornerSubPix(image, points, cv::Size(2, 2), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 10, 0.01));

  const int side = corners.patch_side;
  const int n = side * side;
  std::vector<float> patch(n);
  corners.patches.reserve(points.size() * n);
  corners.cells.reserve(points.size());
  corners.metres.reserve(points.size());
  for (const auto& point : points) {
    if (!std::isfinite(point.x) || !std::isfinite(point.y)) continue;
    neighbourhood(image, point, side, patch.data());
    if (!normalise(patch)) continue;
    corners.patches.insert(corners.patches.end(), patch.begin(), patch.end());
    corners.cells.emplace_back(point.x, point.y);
    corners.metres.push_back(metres_from_cell * corners.cells.back());
  }
  if (config.rotation_search_deg > 0.0) {
    corners.image = image.clone();  // the scratch image is overwritten by the next detection
    corners.metres_from_cell = metres_from_cell;
  }
  return corners;
}

IntensityCorners detect_intensity_corners(const LocalMaps& maps, const RegistrationConfig& config) {
  if (!maps.valid || maps.intensity.empty()) {
    config.validate();
    IntensityCorners none;
    none.patch_side = 2 * config.correlation_half_window + 1;
    return none;
  }
  return detect_intensity_corners(maps.intensity, maps.metres_from_cell(), config);
}

RegistrationResult register_corners(const IntensityCorners& previous,
                                    const IntensityCorners& current,
                                    const RegistrationConfig& config,
                                    const Transform2d* initial_guess,
                                    std::vector<CornerMatch>* inlier_matches) {
  config.validate();
  if (previous.patch_side != current.patch_side) {
    throw ConfigError("registration: the two maps' corners have different neighbourhood sizes");
  }
  const Transform2d guess =
      initial_guess != nullptr && initial_guess->is_finite() ? *initial_guess : Transform2d{};
  RegistrationResult result;
  result.T_previous_current = guess;
  result.corners_previous = previous.size();
  result.corners_current = current.size();
  const int fewest = std::min(result.corners_previous, result.corners_current);
  if (fewest < config.min_inliers) {
    return failed(result, guess,
                  "too few Harris corners (" + std::to_string(result.corners_previous) +
                      " previous, " + std::to_string(result.corners_current) + " current; need " +
                      std::to_string(config.min_inliers) + ")");
  }

  std::vector<CornerMatch> matches;
  std::vector<int> inliers;
  const bool search_rotation = config.rotation_search_deg > 0.0 && !current.image.empty();
  if (search_rotation) {
    // Each turn of the guess with the neighbourhoods turned as much; the most inliers win
    // (the smaller turn on a tie: the turns are tried from the guess outwards).
    const double step = config.rotation_step_deg * std::numbers::pi / 180.0;
    const int turns = int(std::floor(config.rotation_search_deg / config.rotation_step_deg + 1e-9));
    for (int k = 0; k <= 2 * turns; ++k) {
      Transform2d turned = guess;
      turned.yaw_rad += (k % 2 == 1 ? -1.0 : 1.0) * double((k + 1) / 2) * step;
      const auto patches = turned_patches(current, turned.yaw_rad);
      auto candidate = match_corners(previous, current, patches.data(), turned, config);
      if (int(candidate.size()) < config.min_inliers) continue;
      auto consensus = ransac(candidate, config);
      if (consensus.size() > inliers.size() || matches.empty()) {
        matches = std::move(candidate);
        inliers = std::move(consensus);
      }
    }
  } else {
    matches = match_corners(previous, current, current.patches.data(), guess, config);
  }
  result.matches = int(matches.size());
  if (result.matches < config.min_inliers) {
    return failed(result, guess,
                  "too few correlated corners (" + std::to_string(result.matches) + "; need " +
                      std::to_string(config.min_inliers) + ")");
  }

  if (!search_rotation) inliers = ransac(matches, config);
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
  if (inlier_matches != nullptr) {
    inlier_matches->clear();
    for (int k : inliers) inlier_matches->push_back(matches[k]);
  }
  result.ok = true;
  return result;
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
  return register_corners(detect_intensity_corners(previous_intensity, metres_from_cell, config),
                          detect_intensity_corners(current_intensity, metres_from_cell, config),
                          config, initial_guess);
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
