#include "mapping/odometry.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

constexpr double kDegToRad = std::numbers::pi / 180.0;
// The prior's weight along a translation no surface faces: the prediction, as good as exact.
constexpr double kHeldPoints = 1e6;

/// The normal equations of one iteration, summed over the correspondences.
struct System {
  Matrix6d H = Matrix6d::Zero();
  Vector6d g = Vector6d::Zero();
  double residual2 = 0.0;  // sum of squared residuals
  double weight = 0.0;     // sum of robust weights
  double range2 = 0.0;     // sum of squared distances from the sensor
  int correspondences = 0;

  System& operator+=(const System& other) {
    H += other.H;
    g += other.g;
    residual2 += other.residual2;
    weight += other.weight;
    range2 += other.range2;
    correspondences += other.correspondences;
    return *this;
  }
};

/// Inserts `key` into the open-addressing set `keys` (a power of two, kEmptyCell for empty):
/// false if it was there already.
constexpr std::uint64_t kEmptyCell = ~std::uint64_t(0);  // voxel keys use 63 bits
bool insert_cell(std::vector<std::uint64_t>& keys, std::uint64_t key) {
  const std::size_t mask = keys.size() - 1;
  std::size_t slot = voxel_hash(key) & mask;
  while (keys[slot] != kEmptyCell && keys[slot] != key) slot = (slot + 1) & mask;
  if (keys[slot] == key) return false;
  keys[slot] = key;
  return true;
}

/// The first point of each cell of one size, offered the points in order. The cells' set is
/// sized by the cells found, at most half full, not by the points: a revolution holds a few
/// thousand 1 m cells, whose set then stays in cache (one sized for every point is 2 MB,
/// cleared at each call).
class FirstPointPerCell {
 public:
  FirstPointPerCell(double cell_m, std::vector<std::uint64_t>& keys)
      : inverse_(1.0 / cell_m), keys_(keys) {
    keys_.assign(4096, kEmptyCell);
  }
  /// Whether `p` is the first of its cell.
  bool offer(const Eigen::Vector3d& p) {
    const std::uint64_t key = voxel_key(p, inverse_);
    if (key == last_key_) return false;  // consecutive returns of a laser often share a cell
    last_key_ = key;
    if (!insert_cell(keys_, key)) return false;
    kept.push_back(p);
    if (2 * kept.size() > keys_.size()) {
      std::vector<std::uint64_t> grown(2 * keys_.size(), kEmptyCell);
      for (const std::uint64_t held : keys_)
        if (held != kEmptyCell) insert_cell(grown, held);
      keys_.swap(grown);
    }
    return true;
  }
  /// Whether each cell of `coarser` holds whole cells of this one: the inverse sizes differ by
  /// a power of two, so a point's scaled coordinates differ by it exactly, and so their floors.
  bool nests_in(const FirstPointPerCell& coarser) const {
    int exponent = 0;
    const double ratio = inverse_ / coarser.inverse_;
    return ratio >= 1.0 && coarser.inverse_ * ratio == inverse_ &&
           std::frexp(ratio, &exponent) == 0.5;
  }
  std::vector<Eigen::Vector3d> kept;

 private:
  double inverse_;
  std::vector<std::uint64_t>& keys_;
  std::uint64_t last_key_ = kEmptyCell;
};

/// The first point of each map cell and of each registration cell, among the points with
/// min <= range <= max, in one pass over the revolution. `keys` are the sets' storage, kept
/// between calls.
struct CellSamples {
  std::vector<Eigen::Vector3d> map, registration;
};
CellSamples first_point_per_cell(const sensor::Revolution& revolution, double map_cell_m,
                                 double registration_cell_m, double min_range_m, double max_range_m,
                                 std::array<std::vector<std::uint64_t>, 2>& keys) {
  const double min2 = min_range_m * min_range_m, max2 = max_range_m * max_range_m;
  FirstPointPerCell map(map_cell_m, keys[0]), registration(registration_cell_m, keys[1]);
  // A point in a map cell seen before is in a registration cell seen before when those hold
  // whole map cells (the default 0.25 m in 1 m): only a map cell's first point is offered.
  const bool nested = map.nests_in(registration);
  for (const auto& point : revolution.points) {
    const Eigen::Vector3d p(point.x_m, point.y_m, point.z_m);
    const double r2 = p.squaredNorm();
    if (r2 < min2 || r2 > max2) continue;
    if (map.offer(p) || !nested) registration.offer(p);
  }
  return {std::move(map.kept), std::move(registration.kept)};
}

Eigen::Matrix3d rotation_of(const Eigen::Vector3d& phi) {
  const double angle = phi.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, phi / angle).toRotationMatrix();
}

/// The perturbation's coordinates scaled so that a rotation counts by the displacement it
/// causes at lever_m: perturbation = lever_scale .* scaled coordinates.
Eigen::Matrix<double, 6, 1> lever_scale(double lever_m) {
  Eigen::Matrix<double, 6, 1> scale;
  scale << 1.0, 1.0, 1.0, 1.0 / lever_m, 1.0 / lever_m, 1.0 / lever_m;
  return scale;
}

/// Translation plus the rotation's displacement at `range_m` (KISS-ICP's model error).
double pose_error_m(const Eigen::Isometry3d& delta, double range_m) {
  const double angle = Eigen::AngleAxisd(delta.rotation()).angle();
  return delta.translation().norm() + 2.0 * range_m * std::sin(0.5 * angle);
}

}  // namespace

void OdometryConfig::validate() const {
  map.validate();
  require_config(coarse_voxel_size_m >= map.voxel_size_m && coarse_voxel_size_m <= 10.0,
                 "odometry.coarse_voxel_size_m", "in [map.voxel_size_m, 10]");
  require_config(min_range_m >= 0.0 && min_range_m < max_range_m, "odometry.min_range_m",
                 "in [0, max_range_m)");
  require_config(registration_cell_m > 0.0 && map_cell_m > 0.0,
                 "odometry.registration_cell_m and map_cell_m", "> 0");
  require_config(max_iterations >= 1 && max_iterations <= 1000, "odometry.max_iterations",
                 "in [1, 1000]");
  require_config(damping >= 0.0 && damping < 1.0, "odometry.damping", "in [0, 1)");
  require_config(motion_prior_points > 0.0, "odometry.motion_prior_points", "> 0");
  require_config(min_facing_points >= 0.0, "odometry.min_facing_points", ">= 0");
  require_config(convergence_m > 0.0 && convergence_rad > 0.0,
                 "odometry.convergence_m and convergence_rad", "> 0");
  require_config(initial_threshold_m > 0.0 && min_threshold_m > 0.0 && min_kernel_m > 0.0 &&
                     gap_threshold_m > 0.0,
                 "odometry thresholds (initial, min, kernel, gap)", "> 0");
  require_config(min_motion_m >= 0.0, "odometry.min_motion_m", ">= 0");
  require_config(threshold_window >= 1, "odometry.threshold_window", ">= 1");
  require_config(min_correspondences >= 6, "odometry.min_correspondences", ">= 6");
  require_config(degenerate_lever_m > 0.0, "odometry.degenerate_lever_m", "> 0");
  require_config(degenerate_points >= 0.0 && degenerate_ratio >= 0.0 && degenerate_ratio < 1.0,
                 "odometry.degenerate_points and degenerate_ratio", ">= 0 (ratio < 1)");
  require_config(held_velocity_window >= 1, "odometry.held_velocity_window", ">= 1");
  require_config(held_displacement_steps >= 1, "odometry.held_displacement_steps", ">= 1");
  require_config(gap_periods > 1.0, "odometry.gap_periods", "> 1");
  require_config(gap_yaw_search_deg >= 0.0 && gap_yaw_search_deg <= 90.0,
                 "odometry.gap_yaw_search_deg", "in [0, 90]");
  require_config(gap_yaw_step_deg > 0.0, "odometry.gap_yaw_step_deg", "> 0");
  require_config(gap_search_m >= 0.0 && gap_search_m <= 100.0, "odometry.gap_search_m",
                 "in [0, 100]");
  require_config(gap_sample_stride >= 1 && gap_sample_stride <= 16, "odometry.gap_sample_stride",
                 "in [1, 16]");
  require_config(gap_search_step_m > 0.0, "odometry.gap_search_step_m", "> 0");
  require_config(gap_max_speed_mps > 0.0, "odometry.gap_max_speed_mps", "> 0");
  require_config(gap_screen_iterations >= 1 && gap_screen_iterations <= max_iterations,
                 "odometry.gap_screen_iterations", "in [1, max_iterations]");
}

std::string DegenerateDirection::name() const {
  int axis = 0;
  direction_world.cwiseAbs().maxCoeff(&axis);
  static const char* const kTranslations[] = {"x", "y", "z"};
  static const char* const kRotations[] = {"roll", "pitch", "yaw"};
  return rotation ? kRotations[axis] : kTranslations[axis];
}

struct LidarOdometry::Registration {
  bool ok = false;
  std::string failure;
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  int correspondences = 0;
  int iterations = 0;
  bool converged = false;  // the last step was below the convergence thresholds
  double rms_m = 0.0;
  double weight = 0.0;  // sum of robust weights: the support of the fit
  double threshold_m = 0.0;
  std::array<double, 6> constraint_points{};
  std::vector<DegenerateDirection> degenerate;
};

LidarOdometry::LidarOdometry(const OdometryConfig& config)
    : config_(config), map_((config.validate(), config.map)), coarse_map_([&] {
        VoxelPlaneMapConfig coarse = config.map;
        coarse.voxel_size_m = config.coarse_voxel_size_m;
        coarse.vertical_lines = false;  // a post is no line of a 3 m voxel
        coarse.max_thickness_m = 2.0 * config.map.max_thickness_m;
        coarse.min_patch_m =
            config.map.min_patch_m * config.coarse_voxel_size_m / config.map.voxel_size_m;
        return coarse;
      }()) {}

void LidarOdometry::set_world_up(const Eigen::Vector3d& up_world) {
  require_config(up_world.allFinite() && up_world.norm() > 0.5, "odometry world up",
                 "a finite direction");
  up_world_ = up_world.normalized();
}

double LidarOdometry::adaptive_sigma_m() const {
  if (model_errors2_.empty()) return config_.initial_threshold_m / 3.0;
  double sum = 0.0;
  for (const double e2 : model_errors2_) sum += e2;
  return std::sqrt(sum / double(model_errors2_.size()));
}

namespace {

/// The normal equations at pose T: point-to-plane residuals within threshold_m, Geman-McClure
/// weights of scale kernel_m, Jacobians of the perturbation about the sensor's position.
/// One sample's correspondence, kept for the facing count (facing_points): its plane's normal
/// or its line's direction, and its robust weight (0: no correspondence).
struct SampleMatch {
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  double weight = 0.0;
  bool line = false;
};

/// The system of the samples at pose T; `matches` gets each sample's correspondence,
/// `neighbourhoods` (one per sample, kept between calls on the same map) what its match found.
System accumulate(const VoxelPlaneMap& map, const std::vector<Eigen::Vector3d>& samples,
                  const Eigen::Isometry3d& T, double threshold_m, double kernel_m,
                  std::vector<SampleMatch>& matches,
                  std::vector<VoxelPlaneMap::Neighbourhood>& neighbourhoods) {
  const double kernel2 = kernel_m * kernel_m;
  matches.assign(samples.size(), SampleMatch{});
  const Eigen::Vector3d sensor_world = T.translation();
  // A deterministic reduction: the same sums in the same order at any thread count.
  return tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, samples.size(), 512), System{},
      [&](const tbb::blocked_range<std::size_t>& range, System sum) {
        for (std::size_t k = range.begin(); k != range.end(); ++k) {
          const Eigen::Vector3d p = T * samples[k];
          double r = 0.0;
          const Eigen::Vector3d arm = p - sensor_world;
          const auto add_residual = [&](const Eigen::Vector3d& direction, double residual,
                                        double weight) {
            Vector6d J;
            J << direction, arm.cross(direction);
            sum.H.noalias() += weight * J * J.transpose();
            sum.g.noalias() += weight * residual * J;
          };
          double weight = 0.0;
          const VoxelMatch match = map.match(p, threshold_m, neighbourhoods[k]);
          if (match.plane != nullptr) {
            r = match.distance_m;
            const double w = kernel2 / (kernel2 + r * r);
            weight = w * w;  // Geman-McClure
            add_residual(match.plane->normal, r, weight);
            matches[k] = {match.plane->normal, weight, false};
          } else {
            // Point-to-line: the offset from the line in two directions across it.
            if (match.line == nullptr) continue;
            const Eigen::Vector3d& offset = match.offset_m;
            r = offset.norm();
            const double w = kernel2 / (kernel2 + r * r);
            weight = w * w;
            const Eigen::Vector3d across =
                match.line->direction.cross(Eigen::Vector3d::UnitX()).normalized();
            const Eigen::Vector3d across2 = match.line->direction.cross(across);
            add_residual(across, across.dot(offset), weight);
            add_residual(across2, across2.dot(offset), weight);
            matches[k] = {match.line->direction, weight, true};
          }
          sum.residual2 += r * r;
          sum.weight += weight;
          sum.range2 += arm.squaredNorm();
          ++sum.correspondences;
        }
        return sum;
      },
      [](System a, const System& b) { return a += b; });
}

/// T moved by `step` (translation, rotation vector about the sensor's position, world axes).
Eigen::Isometry3d perturbed(const Eigen::Isometry3d& T, const Vector6d& step) {
  Eigen::Isometry3d moved = T;
  moved.linear() = rotation_of(step.tail<3>()) * T.linear();
  moved.translation() = T.translation() + step.head<3>();
  return moved;
}

/// The step from `from` to `to` in the perturbation's coordinates.
Vector6d difference(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to) {
  const Eigen::AngleAxisd rotation(to.linear() * from.linear().transpose());
  Vector6d step;
  step << to.translation() - from.translation(), rotation.angle() * rotation.axis();
  return step;
}

/// For each translation of `directions`, the robust weights of the correspondences whose plane
/// faces it (|n . u| >= 0.5), or whose vertical line lies across it (a line holds every
/// translation across it).
std::vector<double> facing_points(const std::vector<SampleMatch>& matches,
                                  const std::vector<Eigen::Vector3d>& directions) {
  std::vector<double> sums(directions.size(), 0.0);
  if (directions.empty()) return sums;
  for (const SampleMatch& match : matches) {
    if (match.weight == 0.0) continue;
    for (std::size_t d = 0; d < directions.size(); ++d) {
      const double facing =
          match.line ? std::sqrt(std::max(0.0, 1.0 - std::pow(match.axis.dot(directions[d]), 2)))
                     : std::abs(match.axis.dot(directions[d]));
      if (facing >= 0.5) sums[d] += match.weight;
    }
  }
  return sums;
}

/// What the correspondences constrain, in matched points of full weight, from the eigenvalues
/// of the whole 6 x 6 system with rotations counted by the displacement they cause at lever_m:
/// a translation direction u scores the points whose plane faces u, a rotation axis the points
/// that rotation moves as a lever_m arm would. The whole system, not its translation and
/// rotation blocks apart: a single object far away holds a sideways shift and a yaw each, but
/// not the shift combined with the yaw that keeps the object in view in place. A direction
/// below `floor` is free.
struct Constraints {
  Eigen::SelfAdjointEigenSolver<Matrix6d> eigen;  // of the scaled system, ascending
  std::vector<int> free_indices;
  // Translations that fewer than min_facing points face: what holds them is no surface facing
  // them but the small tilts of surfaces along them (and whatever is fixed to the sensor).
  std::vector<int> unfaced_indices;
  // Translations below kFacingCheck x floor are checked for planes facing them.
  static constexpr double kFacingCheck = 10.0;

  /// `facing(directions)`: for each translation, the matched points whose plane faces it (see
  /// facing_points).
  template <typename Facing>
  Constraints(const System& system, double lever_m, double floor, double min_facing,
              Facing&& facing) {
    const Vector6d scale = lever_scale(lever_m);
    eigen.compute(scale.asDiagonal() * system.H * scale.asDiagonal());
    // A weak translation: many planes tilted slightly along it (the walls of a corridor, each
    // normal a degree or two off) add up to an eigenvalue that no plane facing it supports.
    std::vector<int> weak;
    std::vector<Eigen::Vector3d> weak_directions;
    for (int i = 0; i < 6; ++i) {
      const Vector6d v = eigen.eigenvectors().col(i);
      if (eigen.eigenvalues()[i] >= kFacingCheck * floor || is_rotation(v)) continue;
      weak.push_back(i);
      weak_directions.push_back(v.head<3>().normalized());
    }
    const std::vector<double> facing_sums = facing(weak_directions);
    for (int i = 0; i < 6; ++i) {
      bool held = eigen.eigenvalues()[i] >= floor;
      const auto w = std::find(weak.begin(), weak.end(), i);
      if (w != weak.end()) {
        const double facing_points = facing_sums[std::size_t(w - weak.begin())];
        held = held && facing_points >= floor;
        if (facing_points < min_facing) unfaced_indices.push_back(i);
      }
      if (!held) free_indices.push_back(i);
    }
  }
  /// The prior's information in the scaled coordinates: prior_points along every direction,
  /// held_points along the unfaced translations.
  Matrix6d prior_information(double prior_points, double held_points) const {
    Vector6d weights = Vector6d::Constant(prior_points);
    for (const int i : unfaced_indices) weights[i] = held_points;
    return eigen.eigenvectors() * weights.asDiagonal() * eigen.eigenvectors().transpose();
  }
  static bool is_rotation(const Vector6d& v) { return v.tail<3>().norm() > v.head<3>().norm(); }
  /// The free directions: each a translation or a rotation axis, whichever part of its
  /// eigenvector (in displacement at the lever) is the larger.
  std::vector<DegenerateDirection> free_directions() const {
    std::vector<DegenerateDirection> free;
    for (const int i : free_indices) {
      const Vector6d v = eigen.eigenvectors().col(i);
      const bool rotation = is_rotation(v);
      Eigen::Vector3d direction = (rotation ? v.tail<3>() : v.head<3>()).normalized();
      int axis = 0;
      direction.cwiseAbs().maxCoeff(&axis);
      if (direction[axis] < 0.0) direction = -direction;
      free.push_back({rotation, direction, eigen.eigenvalues()[i]});
    }
    return free;
  }
};

/// Gauss-Newton's step from pose T with the motion model's prediction `prior` as a prior term
/// (Tikhonov regularisation towards it) of information `prior_information` in the coordinates
/// scaled by lever_scale(lever_m) (Constraints::prior_information), plus Levenberg-Marquardt's
/// damping (`damping` x the largest diagonal element).
Vector6d prior_step(const System& system, const Eigen::Isometry3d& T,
                    const Eigen::Isometry3d& prior, const Matrix6d& prior_information,
                    double lever_m, double damping) {
  const Vector6d scale = lever_scale(lever_m);
  Matrix6d H = scale.asDiagonal() * system.H * scale.asDiagonal() + prior_information;
  const Vector6d g =
      scale.cwiseProduct(system.g) + prior_information * difference(prior, T).cwiseQuotient(scale);
  H.diagonal().array() += damping * H.diagonal().maxCoeff();
  return scale.cwiseProduct(H.ldlt().solve(-g));
}

/// `fitted` moved from `start` only along the directions its fit holds (Registration::degenerate
/// lists the free ones): along a free direction nothing held the fit, and its move there is
/// what a few wrong matches pulled it by.
Eigen::Isometry3d moved_along_held(const Eigen::Isometry3d& start, const Eigen::Isometry3d& fitted,
                                   const std::vector<DegenerateDirection>& free) {
  Vector6d step = difference(start, fitted);
  for (const DegenerateDirection& direction : free) {
    auto part = direction.rotation ? step.tail<3>() : step.head<3>();
    part -= part.dot(direction.direction_world) * direction.direction_world;
  }
  return perturbed(start, step);
}

/// Each component's median over the window (not empty).
Eigen::Vector3d component_median(const std::deque<Eigen::Vector3d>& window) {
  Eigen::Vector3d median;
  std::vector<double> values(window.size());
  for (int axis = 0; axis < 3; ++axis) {
    for (std::size_t k = 0; k < values.size(); ++k) values[k] = window[k][axis];
    const auto middle = values.begin() + std::ptrdiff_t(values.size() / 2);
    std::nth_element(values.begin(), middle, values.end());
    median[axis] = *middle;
  }
  return median;
}

}  // namespace

LidarOdometry::Registration LidarOdometry::register_to(const VoxelPlaneMap& map,
                                                       const std::vector<Eigen::Vector3d>& samples,
                                                       const Eigen::Isometry3d& guess,
                                                       const Eigen::Isometry3d& hold,
                                                       double threshold_m, double kernel_m,
                                                       int max_iterations) const {
  Registration result;
  result.T_world_sensor = guess;
  const auto converged = [&](const Vector6d& step) {
    return step.head<3>().norm() < config_.convergence_m &&
           step.tail<3>().norm() < config_.convergence_rad;
  };
  const auto enough = [&](const System& system) {
    if (system.correspondences >= config_.min_correspondences) return true;
    result.ok = false;
    result.failure = std::to_string(system.correspondences) + " correspondences (need " +
                     std::to_string(config_.min_correspondences) + ")";
    return false;
  };
  std::vector<SampleMatch> matches;  // of the last accumulate, at result.T_world_sensor
  std::vector<VoxelPlaneMap::Neighbourhood> neighbourhoods(samples.size());
  const auto constraints = [&](const System& system) {
    return Constraints(
        system, config_.degenerate_lever_m,
        std::max(config_.degenerate_points, config_.degenerate_ratio * system.weight),
        config_.min_facing_points, [&](const std::vector<Eigen::Vector3d>& directions) {
          return facing_points(matches, directions);
        });
  };
  // Gauss-Newton with the prediction as a prior (prior_step): a direction the geometry holds
  // with many more points than motion_prior_points follows the geometry; where it is weak but
  // not empty (a few posts on an open field) the geometry corrects the prediction as far as it
  // outweighs the prior; a translation no surface faces (a tunnel's axis) keeps the
  // prediction (the "solution remapping" of Zhang, Kaess and Singh, ICRA 2016).
  System system;
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    system = accumulate(map, samples, result.T_world_sensor, threshold_m, kernel_m, matches,
                        neighbourhoods);
    ++result.iterations;
    if (!enough(system)) return result;
    const Matrix6d prior =
        constraints(system).prior_information(config_.motion_prior_points, kHeldPoints);
    const Vector6d step = prior_step(system, result.T_world_sensor, hold, prior,
                                     config_.degenerate_lever_m, config_.damping);
    result.T_world_sensor = perturbed(result.T_world_sensor, step);
    result.converged = converged(step);
    if (result.converged) break;
  }
  // The directions the geometry alone holds with fewer than the floor's points are flagged:
  // along them the pose is the prediction's more than the geometry's.
  system = accumulate(map, samples, result.T_world_sensor, threshold_m, kernel_m, matches,
                      neighbourhoods);
  if (!enough(system)) return result;
  const Constraints constrained = constraints(system);
  result.ok = true;
  result.correspondences = system.correspondences;
  result.rms_m = std::sqrt(system.residual2 / system.correspondences);
  result.weight = system.weight;
  for (int i = 0; i < 6; ++i) result.constraint_points[i] = constrained.eigen.eigenvalues()[i];
  result.degenerate = constrained.free_directions();
  return result;
}

std::vector<Eigen::Isometry3d> LidarOdometry::gap_guesses(
    const Eigen::Isometry3d& predicted) const {
  std::vector<Eigen::Isometry3d> guesses{predicted};
  if (!last_) return guesses;
  if (!predicted.isApprox(last_->T_world_sensor, 1e-9)) guesses.push_back(last_->T_world_sensor);
  const double step = config_.gap_yaw_step_deg * kDegToRad;
  const double search = config_.gap_yaw_search_deg * kDegToRad;
  const Eigen::Isometry3d origin = last_->T_world_sensor;
  for (double offset = step; offset <= search + 1e-9; offset += step) {
    for (const double sign : {-1.0, 1.0}) {
      // The predicted step (from the last pose) turned about the world's up direction.
      Eigen::Isometry3d turned = predicted;
      turned.linear() = Eigen::AngleAxisd(sign * offset, up_world_) * predicted.linear();
      turned.translation() =
          origin.translation() + Eigen::AngleAxisd(sign * offset, up_world_) *
                                     (predicted.translation() - origin.translation());
      guesses.push_back(turned);
    }
  }
  return guesses;
}

Eigen::Isometry3d LidarOdometry::predict(double stamp_s, double dt_s, bool across_gap,
                                         bool new_segment) const {
  if (!last_) return Eigen::Isometry3d::Identity();
  // Across a gap: the last gap's step if recent (the car drives from stop to stop), else no
  // motion; at a new segment no motion; else the constant velocity.
  if (across_gap) {
    if (gap_step_ && stamp_s - gap_step_->stamp_s < 3.0 * dt_s) {
      const Vector6d twist = se3_log(gap_step_->T_world_sensor) * (dt_s / gap_step_dt_s_);
      return last_->T_world_sensor * se3_exp(twist);
    }
    return last_->T_world_sensor;
  }
  if (new_segment || !velocity_) return last_->T_world_sensor;
  return last_->T_world_sensor * velocity_->motion_over(dt_s);
}

Eigen::Isometry3d LidarOdometry::held_prediction(const Eigen::Isometry3d& predicted,
                                                 double dt_s) const {
  if (!velocity_) return predicted;
  // The translation from the steps that held every translation, the turn from the last step
  // that held every rotation: an open field's posts may hold the turn and leave the
  // translations free for a minute, from one corner to the next, and a turn taken with the
  // translation from the last steps that held it turns the straights after it.
  SensorVelocity held = *velocity_;
  if (held_run_.steps >= std::max(config_.held_velocity_window, config_.held_displacement_steps)) {
    const Pose &from = held_run_.poses.front(), &to = held_run_.poses.back();
    held.linear_mps =
        SensorVelocity::between(from.T_world_sensor, to.T_world_sensor, to.stamp_s - from.stamp_s)
            .linear_mps;
  } else if (!held_linear_mps_.empty()) {
    held.linear_mps = component_median(held_linear_mps_);
  }
  if (held_angular_radps_) held.angular_radps = *held_angular_radps_;
  return last_->T_world_sensor * held.motion_over(dt_s);
}

void LidarOdometry::HeldRun::extend(const Pose& from, const Pose& to, int kept_steps) {
  if (!open) *this = {{from}, 0, true};
  poses.push_back(to);
  ++steps;
  while (int(poses.size()) > kept_steps + 1) poses.pop_front();
}

LidarOdometry::Registration LidarOdometry::register_samples(
    const std::vector<Eigen::Vector3d>& samples, const Eigen::Isometry3d& predicted,
    const Eigen::Isometry3d& held, bool unknown_motion, bool search_heading, double dt_s) const {
  // Along the directions the geometry leaves free the pose keeps the prediction, or where the
  // motion is unknown the coarse map's best fit.
  Eigen::Isometry3d guess = predicted;
  if (unknown_motion) {
    // First on the coarse map, from several guesses across a gap, keeping the best supported.
    // A start still on its way after gap_screen_iterations goes on only if it is already
    // better supported than the best so far (one in another basin runs to max_iterations
    // without converging: most of the work across a gap).
    const auto starts =
        search_heading ? gap_guesses(predicted) : std::vector<Eigen::Isometry3d>{predicted};
    // The starts across a gap screen every gap_sample_stride-th sample (the coarse map holds a
    // plane per 3 m voxel; the fine stages then take every sample): most of the work of a gap.
    const std::size_t stride = search_heading ? std::size_t(config_.gap_sample_stride) : 1;
    std::vector<Eigen::Vector3d> coarse_samples;
    coarse_samples.reserve(samples.size() / stride + 1);
    for (std::size_t k = 0; k < samples.size(); k += stride) coarse_samples.push_back(samples[k]);
    const auto coarse_from = [&](const Eigen::Isometry3d& from, const Eigen::Isometry3d& start,
                                 int iterations) {
      return register_to(coarse_map_, coarse_samples, from, start, config_.gap_threshold_m,
                         config_.gap_threshold_m / 3.0, iterations);
    };
    const int screen = std::min(config_.gap_screen_iterations, config_.max_iterations);
    std::optional<Registration> best;
    Eigen::Isometry3d best_start = predicted;
    for (const Eigen::Isometry3d& start : starts) {
      Registration coarse = coarse_from(start, start, screen);
      if (!coarse.ok) continue;
      if (!coarse.converged && screen < config_.max_iterations) {
        if (best && coarse.weight <= best->weight) continue;
        // The rest of its iterations (the prior stays centred on its start).
        coarse = coarse_from(coarse.T_world_sensor, start, config_.max_iterations - screen);
      }
      if (coarse.ok && (!best || coarse.weight > best->weight)) {
        best = std::move(coarse);
        best_start = start;
      }
    }
    // Along what the coarse fit leaves free the guess stays at its start: on an open field the
    // coarse fit of a car standing still moved 1.6 m along the two free translations (the
    // open field of seed 108), and the next revolutions drove on at that velocity.
    if (best) guess = moved_along_held(best_start, best->T_world_sensor, best->degenerate);
  }
  if (!unknown_motion) {
    return register_fine(samples, guess, held,
                         std::max(3.0 * adaptive_sigma_m(), config_.min_threshold_m));
  }
  Registration fine = register_fine(samples, guess, guess, config_.gap_threshold_m / 2.0);
  const auto free_translation = [](const DegenerateDirection& free) { return !free.rotation; };
  if (!search_heading || !fine.ok ||
      std::none_of(fine.degenerate.begin(), fine.degenerate.end(), free_translation))
    return fine;
  // Across a gap a translation the geometry leaves nearly free (along a street canyon) is
  // searched: the coarse map's 3 m voxels keep the facades along it, not the few surfaces that
  // face it, so from a guess farther off than the fine map's threshold nothing pulls the pose
  // along it. Starts every gap_search_step_m along it, as far as the car can have driven
  // (gap_max_speed_mps x the gap, at most gap_search_m), each screened by the fine schedule's
  // first stage (gap_screen_iterations); the fit whose weakest direction is held by the most
  // points wins (off along the street, the surfaces facing along it match nothing; the facades
  // match anywhere), and the screen's best goes down the rest of the schedule.
  const double reach_m = std::min(config_.gap_search_m, config_.gap_max_speed_mps * dt_s);
  const double first_threshold_m = config_.gap_threshold_m / 2.0;
  const auto screen = [&](const Eigen::Isometry3d& start) {
    return register_to(map_, samples, start, start, first_threshold_m,
                       std::max(first_threshold_m / 6.0, config_.min_kernel_m),
                       std::min(config_.gap_screen_iterations, config_.max_iterations));
  };
  const Eigen::Isometry3d centre = fine.T_world_sensor;
  double best_points = screen(centre).constraint_points[0];
  std::optional<Eigen::Isometry3d> best_start;
  for (const DegenerateDirection& free : fine.degenerate) {
    if (free.rotation) continue;
    for (double offset = config_.gap_search_step_m; offset <= reach_m + 1e-9;
         offset += config_.gap_search_step_m) {
      for (const double sign : {-1.0, 1.0}) {
        Eigen::Isometry3d start = centre;
        start.translation() += sign * offset * free.direction_world;
        const Registration screened = screen(start);
        if (screened.ok && screened.constraint_points[0] > best_points) {
          best_points = screened.constraint_points[0];
          best_start = start;
        }
      }
    }
  }
  if (!best_start) return fine;
  Registration shifted = register_fine(samples, *best_start, *best_start, first_threshold_m);
  if (shifted.ok && shifted.constraint_points[0] > fine.constraint_points[0])
    fine = std::move(shifted);
  return fine;
}

LidarOdometry::Registration LidarOdometry::register_fine(
    const std::vector<Eigen::Vector3d>& samples, Eigen::Isometry3d guess,
    const Eigen::Isometry3d& hold, double threshold_m) const {
  // From the capture threshold (3 sigma of the motion model's recent error, as KISS-ICP sets
  // it, or the gap's) halved down to min_threshold_m: planes of other surfaces within a wide
  // threshold pull the fit, so the last iterations match only points within the noise of
  // their plane. A stage that fails leaves the previous stage's result.
  Registration fine;
  while (true) {
    Registration stage =
        register_to(map_, samples, guess, hold, threshold_m,
                    std::max(threshold_m / 6.0, config_.min_kernel_m), config_.max_iterations);
    stage.threshold_m = threshold_m;
    if (!stage.ok) {
      if (!fine.ok) fine = std::move(stage);
      break;
    }
    fine = std::move(stage);
    if (threshold_m <= config_.min_threshold_m) break;
    guess = fine.T_world_sensor;
    threshold_m = std::max(0.5 * threshold_m, config_.min_threshold_m);
  }
  return fine;
}

void LidarOdometry::insert(const std::vector<Eigen::Vector3d>& points_sensor,
                           const Eigen::Isometry3d& T_world_sensor) {
  std::vector<Eigen::Vector3d> world(points_sensor.size());
  for (std::size_t k = 0; k < world.size(); ++k) world[k] = T_world_sensor * points_sensor[k];
  map_.insert(world);
  coarse_map_.insert(world);
  map_.remove_far_from(T_world_sensor.translation());
  coarse_map_.remove_far_from(T_world_sensor.translation());
}

OdometryResult LidarOdometry::add(sensor::Revolution& revolution, double stamp_s, double period_s,
                                  bool new_segment) {
  OdometryResult result;
  result.new_segment = new_segment && last_.has_value();
  const double dt_s = last_ ? stamp_s - last_->stamp_s : 0.0;
  result.across_gap = last_ && !result.new_segment && dt_s > config_.gap_periods * period_s;
  const bool steady = last_ && !result.across_gap && !result.new_segment && dt_s > 0.0;

  // 1. The prediction.
  const Eigen::Isometry3d predicted = predict(stamp_s, dt_s, result.across_gap, result.new_segment);
  result.T_world_predicted = predicted;
  result.T_world_sensor = predicted;

  // 2. Deskew with the velocity of the last step without a gap (within a revolution the
  // motion is continuous even where the capture has a gap before it).
  if (velocity_) deskew(revolution, *velocity_, stamp_s, period_s);
  const auto subsample = [&](const sensor::Revolution& r) {
    return first_point_per_cell(r, config_.map_cell_m, config_.registration_cell_m,
                                config_.min_range_m, config_.max_range_m, cell_keys_);
  };
  // The registration samples: the first point per registration cell, and every map point
  // that the prediction puts near a vertical line of the map (a post gives one or two samples
  // a revolution at the registration cell; as a line it gives one per map cell). Where the
  // motion is unknown the prediction may be metres off: no line samples.
  const bool unknown_motion = result.across_gap || result.new_segment || !velocity_;
  CellSamples cells = subsample(revolution);
  const auto registration_samples = [&](const Eigen::Isometry3d& T_world_guess, bool lines) {
    std::vector<Eigen::Vector3d> kept = cells.registration;
    if (!lines) return kept;
    for (const Eigen::Vector3d& p : cells.map)
      if (map_.near_line(T_world_guess * p)) kept.push_back(p);
    return kept;
  };
  auto samples = registration_samples(predicted, !unknown_motion);
  result.samples = int(samples.size());

  if (!last_) {
    result.first = true;
    result.registered = true;
    insert(cells.map, result.T_world_sensor);
    last_ = Pose{stamp_s, result.T_world_sensor};
    first_ = FirstRevolution{revolution, stamp_s, period_s};
    return result;
  }

  // 3. Registration.
  const Eigen::Isometry3d held = steady ? held_prediction(predicted, dt_s) : predicted;
  Registration fit = register_samples(samples, predicted, held, unknown_motion,
                                      result.across_gap || result.new_segment, dt_s);
  if (fit.ok && first_ && steady) {
    // The first revolution went into the map skewed (no velocity was known yet). With the
    // first velocity, the map is rebuilt from it deskewed, and this revolution deskewed too
    // is registered again.
    const auto velocity = SensorVelocity::between(last_->T_world_sensor, fit.T_world_sensor, dt_s);
    map_.clear();
    coarse_map_.clear();
    deskew(first_->revolution, velocity, first_->stamp_s, first_->period_s);
    insert(subsample(first_->revolution).map, last_->T_world_sensor);
    deskew(revolution, velocity, stamp_s, period_s);
    cells = subsample(revolution);
    samples = registration_samples(fit.T_world_sensor, true);
    fit = register_samples(samples, fit.T_world_sensor, fit.T_world_sensor, false, false, dt_s);
  }
  if (fit.ok) first_.reset();
  result.threshold_m = fit.threshold_m;
  result.iterations = fit.iterations;
  result.correspondences = fit.correspondences;
  result.rms_m = fit.rms_m;
  result.constraint_points = fit.constraint_points;
  if (!fit.ok) {
    result.failure = "registration failed: " + fit.failure;
    last_ = Pose{stamp_s, predicted};
    return result;
  }
  result.registered = true;
  result.T_world_sensor = fit.T_world_sensor;
  result.degenerate = fit.degenerate;

  // 4. The motion model's error, for the adaptive threshold: steps without a gap whose
  // prediction came from a measured velocity.
  const Eigen::Isometry3d step = last_->T_world_sensor.inverse() * result.T_world_sensor;
  result.model_error_m =
      pose_error_m(predicted.inverse() * result.T_world_sensor, config_.max_range_m);
  if (steady) {
    if (velocity_ && step.translation().norm() >= config_.min_motion_m) {
      model_errors2_.push_back(result.model_error_m * result.model_error_m);
      if (int(model_errors2_.size()) > config_.threshold_window) model_errors2_.pop_front();
    }
    velocity_ = SensorVelocity::between(last_->T_world_sensor, result.T_world_sensor, dt_s);
    const auto holds_every = [&](bool rotation) {
      return std::none_of(
          result.degenerate.begin(), result.degenerate.end(),
          [&](const DegenerateDirection& free) { return free.rotation == rotation; });
    };
    const auto keep = [&](std::deque<Eigen::Vector3d>& window, const Eigen::Vector3d& value) {
      window.push_back(value);
      if (int(window.size()) > config_.held_velocity_window) window.pop_front();
    };
    if (holds_every(false)) {
      keep(held_linear_mps_, velocity_->linear_mps);
      held_run_.extend(*last_, Pose{stamp_s, result.T_world_sensor},
                       config_.held_displacement_steps);
    } else {
      held_run_.open = false;
    }
    if (holds_every(true)) held_angular_radps_ = velocity_->angular_radps;
  } else {
    // The motion before a gap or a new segment is another.
    held_linear_mps_.clear();
    held_run_ = {};
    held_angular_radps_.reset();
  }
  if (result.across_gap && dt_s > 0.0) {
    gap_step_ = Pose{stamp_s, step};
    gap_step_dt_s_ = dt_s;
  }

  // 5. The map.
  insert(cells.map, result.T_world_sensor);
  last_ = Pose{stamp_s, result.T_world_sensor};
  return result;
}

}  // namespace zenea::mapping
