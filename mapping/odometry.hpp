#pragma once
// 6-DoF lidar odometry by scan-to-map registration (beyond the paper; the refined method's
// backbone). Per revolution:
//  1. predict the pose with a constant velocity from the previous estimates (never across a
//     gap in the capture or a new trajectory segment: there the motion is unknown);
//  2. deskew the revolution point by point with that velocity (mapping/deskew.hpp);
//  3. register a subsample of it to a local map of the recent revolutions (a voxel hash map of
//     planes in the world frame, mapping/voxel_plane_map.hpp): Gauss-Newton on the full pose,
//     point-to-plane residuals (point-to-line on vertical lines: posts, poles), a Geman-McClure
//     robust kernel, a correspondence threshold that adapts to the motion model's recent error
//     (the adaptive threshold of KISS-ICP, Vizzo et al., RA-L 2023: 3 sigma of the recent
//     prediction errors), and the prediction as a weak prior on the pose (motion_prior_points):
//     where the geometry is weak but not empty (a few posts and bales on an open field) it still
//     corrects the prediction; along a translation no surface faces (a tunnel's axis) the pose
//     keeps the prediction (the "solution remapping" of Zhang, Kaess and Singh, ICRA 2016), made
//     with the median translation of the last steps that held every translation and the turn
//     of the last step that held every rotation;
//  4. flag the directions the geometry alone holds weakly, from the eigenvalues of the whole
//     system (a corridor leaves the translation along it, an open field also the other
//     horizontal translation and the yaw): never silently trusted;
//  5. add the revolution to the local map at its pose, and drop what lies far behind.
//
// Frames: world = the first revolution's sensor frame; T_world_sensor maps sensor-frame points
// of a revolution (deskewed to its stamp) into it. The pose is updated by a perturbation about
// the sensor's position in world axes, T <- (R(phi), t + rho) with R(phi) applied about t.

#include <Eigen/Geometry>
#include <array>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "mapping/deskew.hpp"
#include "mapping/voxel_plane_map.hpp"
#include "sensor_model/point.hpp"

namespace zenea::mapping {

struct OdometryConfig {
  VoxelPlaneMapConfig map;  // the local map the revolutions register to
  // A coarser map of the same revolutions, registered to first where the guess may be far off
  // (across a gap in the capture or at a new segment: the motion is unknown there).
  double coarse_voxel_size_m = 3.0;
  double min_range_m = 3.0;          // nearer: the car's own body and the head's blind zone
  double max_range_m = 100.0;        // farther returns are left out
  double registration_cell_m = 1.0;  // registration samples: the first point per cell
  double map_cell_m = 0.25;          // points added to the map: the first point per cell
  int max_iterations = 30;
  double damping = 1e-4;  // Levenberg-Marquardt, relative to the system's largest diagonal
  // The motion model's prediction as a prior of the registration: its weight in every
  // direction, in matched points of full weight (rotations at degenerate_lever_m; 0.05 points
  // at the 4 cm kernel: a prior of sigma ~18 cm). A direction the geometry holds with many
  // more points follows the geometry; one it leaves free keeps the prediction, corrected as
  // far as the little geometry there is outweighs it (tuned on open_field: 1 point holds the
  // pose back there, the map smears with it and the drive drifts by half its length).
  double motion_prior_points = 0.05;
  // ... except along a translation that fewer than min_facing_points matched points face
  // (planes facing it, vertical lines across it): there the pose keeps the prediction.
  double min_facing_points = 1.0;
  double convergence_m = 1e-4;  // an update smaller than this (and convergence_rad) ends it
  double convergence_rad = 1e-5;
  // The adaptive threshold: sigma = RMS of the motion model's error over the last
  // threshold_window steps of at least min_motion_m; correspondences within 3 sigma (at least
  // min_threshold_m), robust kernel sigma / 3 (at least min_kernel_m, the residuals' noise).
  double initial_threshold_m = 1.0;  // before any error was measured
  double min_threshold_m = 0.15;
  double min_kernel_m = 0.04;
  double min_motion_m = 0.1;
  int threshold_window = 100;
  double gap_threshold_m = 2.0;  // across a gap, on the coarse map
  int min_correspondences = 100;
  // Degeneracy, from the eigenvalues of the whole 6 x 6 system counted in matched points of
  // full weight: along a translation direction, the points whose plane faces it (or whose
  // vertical line lies across it); about a rotation axis, the rotation's displacement at
  // degenerate_lever_m; a shift and a turn combined, both. A direction is free when it has
  // fewer than degenerate_points, or fewer than degenerate_ratio x all the matched points, or
  // (a translation) when fewer than that many points have a plane facing it.
  double degenerate_lever_m = 5.0;
  double degenerate_points = 10.0;
  double degenerate_ratio = 1e-2;
  // The prior's centre is the prediction made with the held translation velocity, turning as
  // the last step that held every rotation. Held: at the end of an unbroken run of at least
  // held_velocity_window steps that held every translation (a tunnel's approach), the
  // displacement over the run's last held_displacement_steps steps divided by their time (the
  // errors of consecutive poses cancel in it but for its two ends', and a few steps follow a car
  // still speeding up: 3 steps lag it by 0.15 s); else the median velocity of the last
  // held_velocity_window steps that held every translation (on an open field they come one or
  // two at a time, each with its own registration's error).
  int held_velocity_window = 10;
  int held_displacement_steps = 3;
  // Gaps: the previous revolution lies more than gap_periods revolution periods back.
  double gap_periods = 1.5;
  // Across a gap the registration also starts from the guess turned by +- multiples of
  // gap_yaw_step_deg up to gap_yaw_search_deg about the world's up direction (stop-and-go
  // acquisitions 2-3 m apart turn up to ~26 deg in a corner).
  double gap_yaw_search_deg = 24.0;
  double gap_yaw_step_deg = 6.0;
  // A start still on its way after gap_screen_iterations on the coarse map goes on only if it
  // is already better supported than the best start so far.
  int gap_screen_iterations = 10;
  // ... and the starts on the coarse map take every gap_sample_stride-th registration sample
  // (the fine map's stages all of them).
  int gap_sample_stride = 2;
  // Across a gap, a translation the fit leaves free (along a street canyon) is searched from
  // starts every gap_search_step_m along it, as far as the car can have driven in the gap at
  // gap_max_speed_mps, at most gap_search_m either way.
  double gap_search_m = 8.0;
  double gap_search_step_m = 1.0;
  double gap_max_speed_mps = 10.0;
  void validate() const;  // throws ConfigError naming the field and the allowed range
};

/// A direction the registration's geometry leaves unconstrained (world frame).
struct DegenerateDirection {
  bool rotation = false;            // false: a translation; true: a rotation about this axis
  Eigen::Vector3d direction_world;  // unit
  double points = 0.0;              // what constrains it, in matched points (OdometryConfig)
  /// "x", "y", "z" (translation) or "roll", "pitch", "yaw" (rotation about x, y, z) of the
  /// world axis nearest the direction.
  std::string name() const;
};

struct OdometryResult {
  bool first = false;        // the world's origin
  bool registered = false;   // placed by registration (possibly degenerate)
  std::string failure;       // why not registered; empty otherwise
  bool across_gap = false;   // the previous revolution lies across a gap in the capture
  bool new_segment = false;  // the caller said a new trajectory segment starts here
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_world_predicted = Eigen::Isometry3d::Identity();
  int samples = 0;          // registration samples of the revolution
  int correspondences = 0;  // of the final iteration
  int iterations = 0;
  double rms_m = 0.0;          // of the final correspondences' point-to-plane residuals
  double threshold_m = 0.0;    // the correspondence threshold used
  double model_error_m = 0.0;  // |prediction - estimate| (translation + rotation x max range)
  // What the final system constrains, in matched points (see OdometryConfig): the eigenvalues
  // of the whole system, rotations counted at degenerate_lever_m, ascending.
  std::array<double, 6> constraint_points{};
  std::vector<DegenerateDirection> degenerate;  // empty: every direction constrained
};

class LidarOdometry {
 public:
  explicit LidarOdometry(const OdometryConfig& config = {});

  /// Registers one revolution stamped `stamp_s` and deskews it in place to that stamp.
  /// `period_s` is the revolution's duration; `new_segment` marks the first revolution after a
  /// sensor-clock jump (no prediction across it).
  OdometryResult add(sensor::Revolution& revolution, double stamp_s, double period_s,
                     bool new_segment = false);

  /// The world's up direction (unit), about which the gap search turns: the normal of the
  /// ground under the first revolution, in its sensor frame. Default +z.
  void set_world_up(const Eigen::Vector3d& up_world);

  const VoxelPlaneMap& local_map() const { return map_; }
  const OdometryConfig& config() const { return config_; }

 private:
  struct Registration;
  Eigen::Isometry3d predict(double stamp_s, double dt_s, bool across_gap, bool new_segment) const;
  /// From the prediction; where the motion is unknown first on the coarse map (from the turned
  /// guesses too with search_heading), then down the threshold schedule on the fine map.
  Registration register_samples(const std::vector<Eigen::Vector3d>& samples,
                                const Eigen::Isometry3d& predicted, const Eigen::Isometry3d& held,
                                bool unknown_motion, bool search_heading, double dt_s) const;
  /// Down the threshold schedule on the fine map, from threshold_m to min_threshold_m.
  Registration register_fine(const std::vector<Eigen::Vector3d>& samples, Eigen::Isometry3d guess,
                             const Eigen::Isometry3d& hold, double threshold_m) const;
  /// The pose the free directions keep (see held_velocity_window).
  Eigen::Isometry3d held_prediction(const Eigen::Isometry3d& predicted, double dt_s) const;
  void insert(const std::vector<Eigen::Vector3d>& points_sensor,
              const Eigen::Isometry3d& T_world_sensor);
  Registration register_to(const VoxelPlaneMap& map, const std::vector<Eigen::Vector3d>& samples,
                           const Eigen::Isometry3d& guess, const Eigen::Isometry3d& hold,
                           double threshold_m, double kernel_m, int max_iterations) const;
  std::vector<Eigen::Isometry3d> gap_guesses(const Eigen::Isometry3d& predicted) const;
  double adaptive_sigma_m() const;

  OdometryConfig config_;
  VoxelPlaneMap map_, coarse_map_;
  Eigen::Vector3d up_world_ = Eigen::Vector3d::UnitZ();
  struct Pose {
    double stamp_s = 0.0;
    Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  };
  std::optional<Pose> last_;
  std::optional<SensorVelocity> velocity_;  // from the last step without a gap
  // The last held_velocity_window velocities of the steps that held every translation, and the
  // turn of the last step that held every rotation.
  std::deque<Eigen::Vector3d> held_linear_mps_;
  // The last unbroken run of steps that held every translation: its last
  // held_displacement_steps + 1 poses, its length, and whether the last step extended it.
  struct HeldRun {
    std::deque<Pose> poses;
    int steps = 0;
    bool open = false;
    void extend(const Pose& from, const Pose& to, int kept_steps);
  };
  HeldRun held_run_;
  std::optional<Eigen::Vector3d> held_angular_radps_;
  // The last step across a gap, as T_previous_current, with its duration and stamp: in a
  // stop-and-go capture the car drives about the same step between stops.
  std::optional<Pose> gap_step_;
  double gap_step_dt_s_ = 0.0;
  std::deque<double> model_errors2_;  // squared, the last threshold_window steps
  // The first revolution as it came, kept until the first velocity deskews it.
  struct FirstRevolution {
    sensor::Revolution revolution;
    double stamp_s = 0.0, period_s = 0.0;
  };
  std::optional<FirstRevolution> first_;
  // The subsampling's hash sets (map cells, registration cells), kept between revolutions.
  std::array<std::vector<std::uint64_t>, 2> cell_keys_;
};

}  // namespace zenea::mapping
