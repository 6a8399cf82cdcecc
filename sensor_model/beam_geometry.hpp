#pragma once
// The exact inverse of the decoder, for the simulator. For laser L at encoder angle rot, the ROS
// decoder (point_conversion.hpp) maps the decoded distance d = raw*resolution + dist_correction
// to a point P(d) that is piecewise linear in d: the two-point correction is linear in |xx| and
// |yy|, each the absolute value of a linear function of d, so P(d) has at most two kinks and
// three straight pieces. The simulator casts rays along exactly these pieces, and converts a hit
// back to the raw distance whose decoding lands on it. Frame: ROS sensor frame (x forward,
// y left, z up), metres. Computed in double from the float corrections and tables the decoder
// uses, so the locus is the decoder's (up to the decoder's own float rounding).

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "sensor_model/calibration.hpp"
#include "sensor_model/point_conversion.hpp"

namespace zenea::sensor {

struct BeamSegment {
  Eigen::Vector3d start_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d end_m = Eigen::Vector3d::Zero();
  double start_distance_m = 0.0;  // decoded distance d at start_m
  double end_distance_m = 0.0;    // decoded distance d at end_m
};

struct BeamLocus {
  std::array<BeamSegment, 3> segments{};
  std::size_t count = 0;                               // pieces in use, ordered by distance
  Eigen::Vector3d origin_m = Eigen::Vector3d::Zero();  // P without correction at d = 0
};

/// Up to 16 values of one laser, one per encoder angle (structure of arrays in Eigen's packets).
inline constexpr std::size_t kBeamLanes = 16;
using BeamLanes = Eigen::Array<double, kBeamLanes, 1>;

using BeamLanes3 = Eigen::Array<double, kBeamLanes, 3>;  // columns x, y, z
using BeamLanesF = Eigen::Array<float, kBeamLanes, 1>;
using BeamLaneInts = Eigen::Array<int, kBeamLanes, 1>;
using BeamLaneMask = Eigen::Array<bool, kBeamLanes, 1>;

/// The first pieces of one laser's loci (BeamLocus::segments[0] and origin_m) at 16 encoder
/// angles, one per lane.
struct BeamFirstPieces {
  BeamLanes3 start_m, end_m, origin_m;
  BeamLanes end_distance_m;  // the start distance is the window's
};

/// One laser's decoder quantities that do not depend on the encoder angle, promoted from the
/// decoder's floats to double once (BeamGeometry), not on every locus.
struct BeamLaser {
  float cos_rot = 1, sin_rot = 0;  // of rot_correction, the decoder's floats
  double cv = 1, sv = 0;           // cos/sin of vert_correction
  double vo = 0, ho = 0;           // vertical / horizontal offsets
  double d0 = 0, dx = 0, dy = 0;   // dist_correction, _x, _y
  bool two_pt = false;
};

/// The decoder's locus for decoded distances in [min_distance_m, max_distance_m] (ordered,
/// min < max). Throws ConfigError for a laser not in the calibration or bad distances.
BeamLocus beam_locus(const Calibration& calibration, int laser, std::uint16_t rotation_raw,
                     double min_distance_m, double max_distance_m);

/// The decoder's point for a (real-valued) decoded distance d (double precision).
Eigen::Vector3d decoded_point(const Calibration& calibration, int laser, std::uint16_t rotation_raw,
                              double decoded_distance_m);

/// The beam origin P_nocorrection(0) for laser/rotation (ranges are measured from it).
Eigen::Vector3d beam_origin(const Calibration& calibration, int laser, std::uint16_t rotation_raw);

/// Nearest raw distance whose decoded distance is `decoded_distance_m`; nullopt outside
/// raw 1..65535.
std::optional<std::uint16_t> raw_distance_for_distance(const Calibration& calibration, int laser,
                                                       double decoded_distance_m);

/// Exact decoded distance d at which |P(d) - origin| == range_m (solved per linear piece);
/// nullopt if no d in the encodable window (raw 1..65535) reaches that range.
std::optional<double> decoded_distance_for_range(const Calibration& calibration, int laser,
                                                 std::uint16_t rotation_raw, double range_m);

/// The raw distance whose decoding lies at `range_m` from the beam origin (nearest quantum).
std::optional<std::uint16_t> raw_distance_for_range(const Calibration& calibration, int laser,
                                                    std::uint16_t rotation_raw, double range_m);

/// The same loci for a whole unit with the per-laser corrections prepared once (the functions
/// above look the laser up and redo its trigonometry on every call): the simulator's hot path.
/// `laser_index` is the index into Calibration::lasers.
class BeamGeometry {
 public:
  explicit BeamGeometry(const Calibration& calibration);
  BeamLocus locus(std::size_t laser_index, std::uint16_t rotation_raw, double min_distance_m,
                  double max_distance_m) const;
  /// locus()'s first segment and origin_m at 16 encoder angles at once, the later pieces left
  /// out (the simulator casts them only for the few rays that miss the first): every lane
  /// bit-identical to the locus() of its angle.
  void first_pieces(std::size_t laser_index,
                    const std::array<std::uint16_t, kBeamLanes>& rotation_raw,
                    double min_distance_m, double max_distance_m, BeamFirstPieces& out) const;
  /// As raw_distance_for_distance() (inline: once per simulated return).
  std::optional<std::uint16_t> raw_distance(std::size_t laser_index,
                                            double decoded_distance_m) const {
    const double offset = corrections_[laser_index].dist_correction;
    const double quanta = (decoded_distance_m - offset) / resolution_m_;
    if (!(quanta >= 0.5 && quanta < 65535.5)) return std::nullopt;
    // Rounds half away from zero like std::round, without its libm call.
    return static_cast<std::uint16_t>(quanta + 0.5);
  }
  /// raw_distance() of 16 decoded distances, 0 where it has none (the raw values are 1..65535).
  BeamLaneInts raw_distance(std::size_t laser_index, const BeamLanes& decoded_distance_m) const {
    const double offset = corrections_[laser_index].dist_correction;
    const BeamLanes quanta = (decoded_distance_m - offset) / resolution_m_;
    BeamLaneInts raw;  // a plain loop: Eigen's comparisons and select() run one lane at a time
    for (Eigen::Index j = 0; j < raw.size(); ++j)
      raw[j] = quanta[j] >= 0.5 && quanta[j] < 65535.5 ? static_cast<int>(quanta[j] + 0.5) : 0;
    return raw;
  }
  /// Decoded distances a raw value 1..65535 can express for this laser.
  double min_encodable_m(std::size_t laser_index) const {
    return 1 * resolution_m_ + corrections_[laser_index].dist_correction;
  }
  double max_encodable_m(std::size_t laser_index) const {
    return 65535 * resolution_m_ + corrections_[laser_index].dist_correction;
  }
  std::size_t laser_count() const { return corrections_.size(); }
  const LaserCorrectionF& correction(std::size_t laser_index) const {
    return corrections_[laser_index];
  }

 private:
  // The decoder's tables, looked up once (their first use computes them: not on the hot path).
  const RotationTables* tables_ = &RotationTables::instance();
  std::vector<LaserCorrectionF> corrections_;
  std::vector<BeamLaser> lasers_;  // corrections_ in double
  double resolution_m_ = 0.002;    // float(resolution), as the decoder
};

}  // namespace zenea::sensor
