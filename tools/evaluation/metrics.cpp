#include "tools/evaluation/metrics.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

#include "mapping/occupancy_raster.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::evaluation {

Summary summarize(std::vector<double> values) {
  Summary summary;
  summary.count = values.size();
  if (values.empty()) return summary;
  std::sort(values.begin(), values.end());
  const double n = static_cast<double>(values.size());
  summary.mean = std::accumulate(values.begin(), values.end(), 0.0) / n;
  summary.rmse = std::sqrt(std::accumulate(values.begin(), values.end(), 0.0,
                                           [](double s, double v) { return s + v * v; }) /
                           n);
  const std::size_t mid = values.size() / 2;
  summary.median = values.size() % 2 == 1 ? values[mid] : 0.5 * (values[mid - 1] + values[mid]);
  const auto rank = static_cast<std::size_t>(std::ceil(0.95 * n));  // nearest-rank percentile
  summary.p95 = values[std::clamp<std::size_t>(rank, 1, values.size()) - 1];
  summary.max = values.back();
  return summary;
}

PlaneError plane_error(const Eigen::Vector3d& normal_estimated, double height_estimated_m,
                       const Eigen::Vector3d& normal_true, double height_true_m) {
  const double cosine = std::abs(normal_estimated.normalized().dot(normal_true.normalized()));
  PlaneError error;
  error.normal_angle_deg = std::acos(std::min(1.0, cosine)) * 180.0 / std::numbers::pi;
  error.height_error_m = height_estimated_m - height_true_m;
  return error;
}

double BinaryScores::precision() const {
  const auto predicted = true_positives + false_positives;
  return predicted == 0 ? 0.0
                        : static_cast<double>(true_positives) / static_cast<double>(predicted);
}

double BinaryScores::recall() const {
  const auto actual = true_positives + false_negatives;
  return actual == 0 ? 0.0 : static_cast<double>(true_positives) / static_cast<double>(actual);
}

double BinaryScores::f1() const {
  const double p = precision();
  const double r = recall();
  return p + r == 0.0 ? 0.0 : 2.0 * p * r / (p + r);
}

double BinaryScores::iou() const {
  const auto united = true_positives + false_positives + false_negatives;
  return united == 0 ? 0.0 : static_cast<double>(true_positives) / static_cast<double>(united);
}

BinaryScores& BinaryScores::operator+=(const BinaryScores& other) {
  true_positives += other.true_positives;
  false_positives += other.false_positives;
  false_negatives += other.false_negatives;
  true_negatives += other.true_negatives;
  return *this;
}

BinaryScores compare_labels(const std::vector<std::uint8_t>& estimated,
                            const std::vector<std::uint8_t>& truth) {
  if (estimated.size() != truth.size()) {
    throw InputError("labels: " + std::to_string(estimated.size()) + " estimated against " +
                     std::to_string(truth.size()) + " true labels");
  }
  BinaryScores scores;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const bool e = estimated[i] != 0;
    const bool t = truth[i] != 0;
    if (e && t) ++scores.true_positives;
    if (e && !t) ++scores.false_positives;
    if (!e && t) ++scores.false_negatives;
    if (!e && !t) ++scores.true_negatives;
  }
  return scores;
}

namespace {

double share(std::uint64_t part, std::uint64_t whole) {
  return whole == 0 ? 0.0 : static_cast<double>(part) / static_cast<double>(whole);
}

std::uint64_t count(const cv::Mat& mask) {
  return static_cast<std::uint64_t>(cv::countNonZero(mask));
}

}  // namespace

double GridScores::tolerant_precision() const {
  return share(estimated_matched, estimated_occupied);
}
double GridScores::tolerant_recall() const { return share(true_matched, true_occupied); }
double GridScores::tolerant_f1() const {
  const double p = tolerant_precision();
  const double r = tolerant_recall();
  return p + r == 0.0 ? 0.0 : 2.0 * p * r / (p + r);
}
double GridScores::tolerant_iou() const {
  const double f1 = tolerant_f1();
  return f1 / (2.0 - f1);
}

GridScores& GridScores::operator+=(const GridScores& other) {
  exact += other.exact;
  estimated_occupied += other.estimated_occupied;
  estimated_matched += other.estimated_matched;
  true_occupied += other.true_occupied;
  true_matched += other.true_matched;
  return *this;
}

GridScores score_grid(const cv::Mat& estimated, const cv::Mat& truth) {
  if (estimated.size() != truth.size() || estimated.type() != CV_8U || truth.type() != CV_8U) {
    throw std::invalid_argument("score_grid: the estimate and the truth need the same CV_8U cells");
  }
  const cv::Mat known = truth != mapping::kUnknown;
  const cv::Mat estimated_occupied = estimated == mapping::kOccupied;
  const cv::Mat true_occupied = truth == mapping::kOccupied;
  const cv::Mat scored_occupied = estimated_occupied & known;
  GridScores scores;
  scores.exact.true_positives = count(scored_occupied & true_occupied);
  scores.exact.false_positives = count(scored_occupied) - scores.exact.true_positives;
  scores.exact.false_negatives = count(true_occupied) - scores.exact.true_positives;
  scores.exact.true_negatives = count(known) - scores.exact.true_positives -
                                scores.exact.false_positives - scores.exact.false_negatives;
  // One cell of tolerance: each side's occupied cells grown by one cell (3 x 3).
  const cv::Mat neighbourhood = cv::Mat::ones(3, 3, CV_8U);
  cv::Mat near_true, near_estimated;
  cv::dilate(true_occupied, near_true, neighbourhood);
  cv::dilate(estimated_occupied, near_estimated, neighbourhood);
  scores.estimated_occupied = count(scored_occupied);
  scores.estimated_matched = count(scored_occupied & near_true);
  scores.true_occupied = count(true_occupied);
  scores.true_matched = count(true_occupied & near_estimated);
  return scores;
}

double Coverage::fraction() const { return share(covered_cells, footprint_cells); }

Coverage& Coverage::operator+=(const Coverage& other) {
  footprint_cells += other.footprint_cells;
  covered_cells += other.covered_cells;
  return *this;
}

Coverage coverage(const cv::Mat& estimated, const cv::Mat& footprint) {
  if (estimated.size() != footprint.size() || estimated.type() != CV_8U ||
      footprint.type() != CV_8U) {
    throw std::invalid_argument(
        "coverage: the estimate and the footprint need the same CV_8U cells");
  }
  const cv::Mat counted = (estimated != mapping::kUnknown) & (footprint == mapping::kOccupied);
  Coverage result;
  result.footprint_cells = count(counted);
  result.covered_cells = count(counted & (estimated == mapping::kOccupied));
  return result;
}

namespace {

double rotation_angle_deg(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(R).angle() * 180.0 / std::numbers::pi;
}

/// Translation errors after the rigid transform that best maps the estimated positions onto the
/// true ones in the least-squares sense (Umeyama 1991, without scale).
std::vector<double> best_fit_errors(const std::vector<Eigen::Isometry3d>& est,
                                    const std::vector<Eigen::Isometry3d>& gt) {
  Eigen::Matrix3Xd from(3, static_cast<Eigen::Index>(est.size()));
  Eigen::Matrix3Xd to(3, static_cast<Eigen::Index>(gt.size()));
  for (std::size_t i = 0; i < est.size(); ++i) {
    from.col(static_cast<Eigen::Index>(i)) = est[i].translation();
    to.col(static_cast<Eigen::Index>(i)) = gt[i].translation();
  }
  const Eigen::Matrix4d T = Eigen::umeyama(from, to, false);
  const Eigen::Matrix3Xd aligned =
      (T.topLeftCorner<3, 3>() * from).colwise() + T.topRightCorner<3, 1>();
  std::vector<double> errors(est.size());
  for (std::size_t i = 0; i < est.size(); ++i) {
    errors[i] =
        (aligned.col(static_cast<Eigen::Index>(i)) - to.col(static_cast<Eigen::Index>(i))).norm();
  }
  return errors;
}

std::vector<double> default_segment_lengths(double path_length_m) {
  std::vector<double> lengths;
  constexpr double kShortestPath_m = 10.0;  // below this a drift ratio is noise over nothing
  if (path_length_m < kShortestPath_m) return lengths;
  for (double length = 100.0; length <= 800.0; length += 100.0) {
    if (length <= path_length_m) lengths.push_back(length);
  }
  if (lengths.empty()) {
    for (int tenth = 1; tenth <= 5; ++tenth) lengths.push_back(path_length_m * 0.1 * tenth);
  }
  return lengths;
}

}  // namespace

TrajectoryErrors trajectory_errors(const sensor::Trajectory& estimated,
                                   const sensor::Trajectory& truth,
                                   std::vector<double> segment_lengths_m) {
  if (estimated.size() < 2 || truth.size() < 2) {
    throw InputError("trajectory evaluation needs at least 2 poses in each trajectory (estimated " +
                     std::to_string(estimated.size()) + ", truth " + std::to_string(truth.size()) +
                     ")");
  }
  const double begin_s = truth.poses().front().stamp_s;
  const double end_s = truth.poses().back().stamp_s;
  constexpr double kStampTolerance_s = 1e-6;
  std::vector<Eigen::Isometry3d> est;
  std::vector<Eigen::Isometry3d> gt;
  for (const auto& pose : estimated.poses()) {
    if (pose.stamp_s < begin_s - kStampTolerance_s || pose.stamp_s > end_s + kStampTolerance_s) {
      throw InputError("estimated pose at " + std::to_string(pose.stamp_s) +
                       " s lies outside the ground truth's span [" + std::to_string(begin_s) +
                       ", " + std::to_string(end_s) +
                       "] s: the trajectories' timestamps do not overlap");
    }
    est.push_back(pose.T_world_sensor);
    gt.push_back(truth.interpolate(pose.stamp_s));
  }

  TrajectoryErrors errors;
  const Eigen::Isometry3d T_truth_estimate = gt.front() * est.front().inverse();
  std::vector<double> unaligned;
  std::vector<double> rpe_t;
  std::vector<double> rpe_r;
  std::vector<double> step_scale;
  double travelled = 0.0;
  for (std::size_t i = 0; i < est.size(); ++i) {
    if (i > 0) travelled += (gt[i].translation() - gt[i - 1].translation()).norm();
    errors.distance_travelled_m.push_back(travelled);
    unaligned.push_back((est[i].translation() - gt[i].translation()).norm());
    errors.error_first_pose_m.push_back(
        ((T_truth_estimate * est[i]).translation() - gt[i].translation()).norm());
    if (i > 0) {
      const Eigen::Isometry3d step_error =
          (est[i - 1].inverse() * est[i]).inverse() * (gt[i - 1].inverse() * gt[i]);
      rpe_t.push_back(step_error.translation().norm());
      rpe_r.push_back(rotation_angle_deg(step_error.rotation()));
      const double true_step_m = (gt[i].translation() - gt[i - 1].translation()).norm();
      if (true_step_m > TrajectoryErrors::kScaleMinStep_m)
        step_scale.push_back((est[i].translation() - est[i - 1].translation()).norm() /
                             true_step_m);
    }
  }
  errors.path_length_m = travelled;
  errors.ate_unaligned_m = summarize(unaligned);
  errors.ate_first_pose_m = summarize(errors.error_first_pose_m);
  errors.ate_best_fit_m = summarize(best_fit_errors(est, gt));
  errors.rpe_translation_m = summarize(rpe_t);
  errors.rpe_rotation_deg = summarize(rpe_r);
  errors.step_scale = summarize(step_scale);

  // KITTI devkit drift: for every start pose and segment length, the relative pose error over the
  // first pose at least that far along the true path, per metre of the segment.
  if (segment_lengths_m.empty()) segment_lengths_m = default_segment_lengths(travelled);
  errors.segment_lengths_m = segment_lengths_m;
  double sum_t = 0.0;
  double sum_r = 0.0;
  std::size_t segments = 0;
  const auto& distance = errors.distance_travelled_m;
  for (std::size_t first = 0; first < est.size(); ++first) {
    for (double length : segment_lengths_m) {
      if (length <= 0.0) continue;
      const auto last_it = std::lower_bound(distance.begin() + static_cast<std::ptrdiff_t>(first),
                                            distance.end(), distance[first] + length);
      if (last_it == distance.end()) continue;
      const auto last = static_cast<std::size_t>(last_it - distance.begin());
      const Eigen::Isometry3d error =
          (est[first].inverse() * est[last]).inverse() * (gt[first].inverse() * gt[last]);
      sum_t += error.translation().norm() / length;
      sum_r += rotation_angle_deg(error.rotation()) / length;
      ++segments;
    }
  }
  if (segments > 0) {
    errors.drift_translation_percent = 100.0 * sum_t / static_cast<double>(segments);
    errors.drift_rotation_deg_per_100m = 100.0 * sum_r / static_cast<double>(segments);
  }
  return errors;
}

void StepErrorLimit::validate() const {
  if (!(max_displacement_m > 0.0))
    throw ConfigError("evaluation.step_error.max_displacement_m: must be > 0");
  if (!(lever_m > 0.0)) throw ConfigError("evaluation.step_error.lever_m: must be > 0");
}

std::vector<double> step_displacement_errors_m(const sensor::Trajectory& estimated,
                                               const sensor::Trajectory& truth, double lever_m) {
  std::vector<double> errors(estimated.size(), 0.0);
  if (truth.empty()) return errors;
  const auto& poses = estimated.poses();
  for (std::size_t i = 1; i < poses.size(); ++i) {
    const Eigen::Isometry3d true_step =
        truth.interpolate(poses[i - 1].stamp_s).inverse() * truth.interpolate(poses[i].stamp_s);
    const Eigen::Isometry3d error =
        (poses[i - 1].T_world_sensor.inverse() * poses[i].T_world_sensor).inverse() * true_step;
    errors[i] = error.translation().norm() + lever_m * Eigen::AngleAxisd(error.rotation()).angle();
  }
  return errors;
}

BinaryScores score_failure_flags(const std::vector<bool>& flagged,
                                 const std::vector<double>& step_error_m,
                                 const StepErrorLimit& limit) {
  limit.validate();
  if (flagged.size() != step_error_m.size()) {
    throw InputError("failure flags: " + std::to_string(flagged.size()) + " flags against " +
                     std::to_string(step_error_m.size()) + " step errors");
  }
  BinaryScores scores;
  for (std::size_t i = 1; i < flagged.size(); ++i) {
    const bool e = flagged[i];
    const bool t = step_error_m[i] > limit.max_displacement_m;
    scores.true_positives += e && t;
    scores.false_positives += e && !t;
    scores.false_negatives += !e && t;
    scores.true_negatives += !e && !t;
  }
  return scores;
}

}  // namespace zenea::evaluation
