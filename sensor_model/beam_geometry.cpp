#include "sensor_model/beam_geometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "sensor_model/errors.hpp"
#include "sensor_model/point_conversion.hpp"

namespace zenea::sensor {
namespace {

double magnitude(double x) { return std::fabs(x); }
template <class Lanes>
auto magnitude(const Eigen::ArrayBase<Lanes>& x) {
  return x.abs();
}
double filled(double, double value) { return value; }
BeamLanes filled(const BeamLanes&, double value) { return BeamLanes::Constant(value); }

// The decoder's quantities for one laser and encoder angle (T = double), or for up to 16 angles
// of one laser (T = BeamLanes, an angle per lane: the same IEEE operations in Eigen's packets),
// promoted from the float values the decoder computes (rawdata.cc) to double.
template <class T>
struct BeamModelOf : BeamLaser {
  T s{}, c{};  // sin/cos of (encoder angle - rot_correction), as the decoder's floats
  double resolution = 0.002;

  // The decoded point at distance d (rawdata.cc, in double) in the ROS frame: X = native y,
  // Y = -native x, Z = native z. For lanes, xy and the corrected distances are evaluated into
  // lanes once, not again inside each coordinate's fused expression.
  std::array<T, 3> ros(const T& d) const {
    if (!two_pt) return ros_of(d + 0.0, d + 0.0);
    const T xy = d * cv - vo * sv;
    const auto xx = magnitude(xy * s - ho * c);
    const auto yy = magnitude(xy * c + ho * s);
    const T d_x = d + ((d0 - dx) * (xx - 2.4) / (25.04 - 2.4) + dx - d0);
    const T d_y = d + ((d0 - dy) * (yy - 1.93) / (25.04 - 1.93) + dy - d0);
    return ros_of(d_x, d_y);
  }
  // ros() from the two-point corrected distances d_x, d_y.
  template <class X, class Y>
  std::array<T, 3> ros_of(const X& d_x, const Y& d_y) const {
    return {(d_y * cv - vo * sv) * c + ho * s, -((d_x * cv - vo * sv) * s - ho * c),
            d_y * sv + vo * cv};
  }
  std::array<T, 3> origin() const {
    const T x = -vo * sv * s - ho * c;
    const T y = -vo * sv * c + ho * s;
    return {y, -x, filled(s, vo * cv)};
  }
  // Distances where |xx| or |yy| of the two-point correction changes sign: the kinks (not
  // finite where there is none).
  std::array<T, 2> kinks() const {
    if (!two_pt) return {filled(s, kNaN), filled(s, kNaN)};
    return {(vo * sv * s + ho * c) / (cv * s), (vo * sv * c - ho * s) / (cv * c)};
  }
  double min_encodable() const { return 1 * resolution + d0; }
  double max_encodable() const { return 65535 * resolution + d0; }

  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
};
using BeamModel = BeamModelOf<double>;

Eigen::Vector3d vector_of(const std::array<double, 3>& p) { return {p[0], p[1], p[2]}; }

const LaserCalibration& find_laser(const Calibration& calibration, int laser) {
  for (const LaserCalibration& l : calibration.lasers) {
    if (l.laser_id == laser) return l;
  }
  throw ConfigError("beam geometry: laser " + std::to_string(laser) + " not in calibration '" +
                    calibration.source + "'");
}

BeamLaser beam_laser(const LaserCorrectionF& f) {
  BeamLaser laser;
  laser.cos_rot = f.cos_rot_correction;
  laser.sin_rot = f.sin_rot_correction;
  laser.cv = f.cos_vert_correction;
  laser.sv = f.sin_vert_correction;
  laser.vo = f.vert_offset_correction;
  laser.ho = f.horiz_offset_correction;
  laser.d0 = f.dist_correction;
  laser.dx = f.dist_correction_x;
  laser.dy = f.dist_correction_y;
  laser.two_pt = f.two_pt_correction_available;
  return laser;
}

void check_rotation(std::uint16_t rotation_raw) {
  if (rotation_raw >= kRotationUnitsPerTurn) {
    throw ConfigError("beam geometry: rotation " + std::to_string(rotation_raw) +
                      " out of range 0..35999");
  }
}

// The decoder's sin/cos of (encoder angle - rot_correction), in its float arithmetic.
std::array<float, 2> sin_cos_of(const RotationTables& tables, const BeamLaser& laser,
                                std::uint16_t rotation_raw) {
  const float cos_rot =
      tables.cos_rot[rotation_raw] * laser.cos_rot + tables.sin_rot[rotation_raw] * laser.sin_rot;
  const float sin_rot =
      tables.sin_rot[rotation_raw] * laser.cos_rot - tables.cos_rot[rotation_raw] * laser.sin_rot;
  return {sin_rot, cos_rot};
}

BeamModel make_model(const RotationTables& tables, const BeamLaser& laser, double resolution_m,
                     std::uint16_t rotation_raw) {
  check_rotation(rotation_raw);
  const std::array<float, 2> sin_cos = sin_cos_of(tables, laser, rotation_raw);
  BeamModel m;
  static_cast<BeamLaser&>(m) = laser;
  m.s = sin_cos[0];
  m.c = sin_cos[1];
  m.resolution = static_cast<float>(resolution_m);
  return m;
}

BeamModelOf<BeamLanes> make_model(const RotationTables& tables, const BeamLaser& laser,
                                  double resolution_m,
                                  const std::array<std::uint16_t, kBeamLanes>& rotation_raw) {
  check_rotation(*std::max_element(rotation_raw.begin(), rotation_raw.end()));
  BeamModelOf<BeamLanes> m;
  static_cast<BeamLaser&>(m) = laser;
  for (std::size_t j = 0; j < kBeamLanes; ++j) {
    const std::array<float, 2> sin_cos = sin_cos_of(tables, laser, rotation_raw[j]);
    m.s[static_cast<Eigen::Index>(j)] = sin_cos[0];
    m.c[static_cast<Eigen::Index>(j)] = sin_cos[1];
  }
  m.resolution = static_cast<float>(resolution_m);
  return m;
}

BeamModel make_model(const Calibration& calibration, int laser, std::uint16_t rotation_raw) {
  return make_model(RotationTables::instance(),
                    beam_laser(make_laser_correction(find_laser(calibration, laser))),
                    calibration.distance_resolution_m, rotation_raw);
}

// The decoded distances where the locus's pieces meet: min_d, the kinks inside, max_d.
struct Cuts {
  std::array<double, 4> d{};
  std::size_t count = 0;
};

Cuts cuts_of(const BeamModel& m, double min_d, double max_d) {
  std::array<double, 2> kinks = m.kinks();
  if (kinks[1] < kinks[0]) std::swap(kinks[0], kinks[1]);  // NaN kinks are skipped below
  Cuts cuts;
  cuts.d[cuts.count++] = min_d;
  for (double k : kinks) {
    if (std::isfinite(k) && k > min_d && k < max_d && k > cuts.d[cuts.count - 1])
      cuts.d[cuts.count++] = k;
  }
  cuts.d[cuts.count++] = max_d;
  return cuts;
}

BeamLocus locus_of(const BeamModel& m, double min_d, double max_d) {
  BeamLocus locus;
  locus.origin_m = vector_of(m.origin());
  const Cuts cuts = cuts_of(m, min_d, max_d);
  // The pieces share their ends: the decoder's point is evaluated once per cut.
  Eigen::Vector3d start = vector_of(m.ros(cuts.d[0]));
  for (std::size_t i = 0; i + 1 < cuts.count; ++i) {
    BeamSegment& segment = locus.segments[locus.count++];
    segment.start_distance_m = cuts.d[i];
    segment.end_distance_m = cuts.d[i + 1];
    segment.start_m = start;
    segment.end_m = vector_of(m.ros(cuts.d[i + 1]));
    start = segment.end_m;
  }
  return locus;
}

}  // namespace

BeamLocus beam_locus(const Calibration& calibration, int laser, std::uint16_t rotation_raw,
                     double min_distance_m, double max_distance_m) {
  if (!(std::isfinite(min_distance_m) && std::isfinite(max_distance_m) &&
        min_distance_m < max_distance_m)) {
    throw ConfigError("beam geometry: distance window [" + std::to_string(min_distance_m) + ", " +
                      std::to_string(max_distance_m) + "] must be finite and ordered");
  }
  return locus_of(make_model(calibration, laser, rotation_raw), min_distance_m, max_distance_m);
}

Eigen::Vector3d decoded_point(const Calibration& calibration, int laser, std::uint16_t rotation_raw,
                              double decoded_distance_m) {
  return vector_of(make_model(calibration, laser, rotation_raw).ros(decoded_distance_m));
}

Eigen::Vector3d beam_origin(const Calibration& calibration, int laser, std::uint16_t rotation_raw) {
  return vector_of(make_model(calibration, laser, rotation_raw).origin());
}

std::optional<std::uint16_t> raw_distance_for_distance(const Calibration& calibration, int laser,
                                                       double decoded_distance_m) {
  const LaserCalibration& l = find_laser(calibration, laser);
  // The decoder's distance is float(raw) * float(resolution) + float(dist_correction).
  const double resolution = static_cast<float>(calibration.distance_resolution_m);
  const double offset = static_cast<float>(l.dist_correction_m);
  const double raw = std::round((decoded_distance_m - offset) / resolution);
  if (!(raw >= 1.0 && raw <= 65535.0)) return std::nullopt;
  return static_cast<std::uint16_t>(raw);
}

std::optional<double> decoded_distance_for_range(const Calibration& calibration, int laser,
                                                 std::uint16_t rotation_raw, double range_m) {
  if (!(range_m >= 0.0) || !std::isfinite(range_m)) return std::nullopt;
  const BeamModel m = make_model(calibration, laser, rotation_raw);
  const BeamLocus locus = locus_of(m, m.min_encodable(), m.max_encodable());
  // On a straight piece P(t) = A + t v (t = d - d_start): |A - O + t v|^2 = r^2 is a
  // quadratic in t; its smallest root inside the piece is the answer.
  for (std::size_t i = 0; i < locus.count; ++i) {
    const BeamSegment& seg = locus.segments[i];
    const double length = seg.end_distance_m - seg.start_distance_m;
    const Eigen::Vector3d v = (seg.end_m - seg.start_m) / length;
    const Eigen::Vector3d a = seg.start_m - locus.origin_m;
    const double qa = v.squaredNorm();
    const double qb = 2.0 * a.dot(v);
    const double qc = a.squaredNorm() - range_m * range_m;
    const double disc = qb * qb - 4.0 * qa * qc;
    if (disc < 0.0) continue;
    const double sq = std::sqrt(disc);
    // Numerically stable pair of roots.
    const double q = -0.5 * (qb + std::copysign(sq, qb));
    std::array<double, 2> roots{q / qa, q != 0.0 ? qc / q : -qb / (2.0 * qa)};
    std::sort(roots.begin(), roots.end());
    const double tolerance = 1e-12 * std::max(1.0, length);
    for (double t : roots) {
      if (t >= -tolerance && t <= length + tolerance) {
        return seg.start_distance_m + std::clamp(t, 0.0, length);
      }
    }
  }
  return std::nullopt;
}

std::optional<std::uint16_t> raw_distance_for_range(const Calibration& calibration, int laser,
                                                    std::uint16_t rotation_raw, double range_m) {
  const std::optional<double> d =
      decoded_distance_for_range(calibration, laser, rotation_raw, range_m);
  if (!d) return std::nullopt;
  return raw_distance_for_distance(calibration, laser, *d);
}

BeamGeometry::BeamGeometry(const Calibration& calibration)
    : resolution_m_(static_cast<float>(calibration.distance_resolution_m)) {
  for (const LaserCalibration& l : calibration.lasers) {
    corrections_.push_back(make_laser_correction(l));
    lasers_.push_back(beam_laser(corrections_.back()));
  }
}

BeamLocus BeamGeometry::locus(std::size_t laser_index, std::uint16_t rotation_raw,
                              double min_distance_m, double max_distance_m) const {
  return locus_of(make_model(*tables_, lasers_.at(laser_index), resolution_m_, rotation_raw),
                  min_distance_m, max_distance_m);
}

void BeamGeometry::first_pieces(std::size_t laser_index,
                                const std::array<std::uint16_t, kBeamLanes>& rotation_raw,
                                double min_distance_m, double max_distance_m,
                                BeamFirstPieces& out) const {
  const BeamModelOf<BeamLanes> m =
      make_model(*tables_, lasers_.at(laser_index), resolution_m_, rotation_raw);
  // cuts_of() per lane: the second cut is the nearest kink inside the window, else its end (a
  // plain loop: Eigen's comparisons and select() are not vectorised).
  const std::array<BeamLanes, 2> kinks = m.kinks();
  const auto cut_at = [&](double kink) {
    return std::isfinite(kink) && kink > min_distance_m && kink < max_distance_m ? kink
                                                                                 : max_distance_m;
  };
  for (Eigen::Index j = 0; j < kinks[0].size(); ++j)
    out.end_distance_m[j] = std::min(cut_at(kinks[0][j]), cut_at(kinks[1][j]));
  const std::array<BeamLanes, 3> start = m.ros(BeamLanes::Constant(min_distance_m));
  const std::array<BeamLanes, 3> end = m.ros(out.end_distance_m);
  const std::array<BeamLanes, 3> origin = m.origin();
  for (Eigen::Index a = 0; a < 3; ++a) {
    out.start_m.col(a) = start[a];
    out.end_m.col(a) = end[a];
    out.origin_m.col(a) = origin[a];
  }
}

}  // namespace zenea::sensor
