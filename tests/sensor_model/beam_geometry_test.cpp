#include "sensor_model/beam_geometry.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "sensor_model/errors.hpp"
#include "sensor_model/point_conversion.hpp"
#include "tests/test_support.hpp"

namespace zenea::sensor {
namespace {

std::vector<Calibration> shipped_calibrations() {
  std::vector<Calibration> calibrations{default_hdl64e_calibration()};
  for (const auto& entry :
       std::filesystem::directory_iterator(test::shared_data("hdl64e_calibration"))) {
    const auto ext = entry.path().extension();
    if (ext == ".yaml" || ext == ".xml") calibrations.push_back(load_calibration(entry.path()));
  }
  return calibrations;
}

Eigen::Vector3d as_vector(const Point& p) { return {p.x_m, p.y_m, p.z_m}; }

// The locus is the decoder's: straight pieces that join, through the decoded points.
TEST(BeamGeometry, LocusPiecesAreStraightContiguousAndOnTheDecoder) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  std::size_t pieces_seen[4] = {0, 0, 0, 0};
  for (const Calibration& calibration : shipped_calibrations()) {
    for (const LaserCalibration& laser : calibration.lasers) {
      for (std::uint16_t rot = 0; rot < 36000; rot += 997) {
        for (const std::uint16_t near_axis : {rot, static_cast<std::uint16_t>(rot % 4 * 9000)}) {
          const BeamLocus locus = beam_locus(calibration, laser.laser_id, near_axis, 0.0, 131.0);
          ASSERT_GE(locus.count, 1u);
          ASSERT_LE(locus.count, 3u);
          ++pieces_seen[locus.count];
          EXPECT_EQ(locus.segments[0].start_distance_m, 0.0);
          EXPECT_EQ(locus.segments[locus.count - 1].end_distance_m, 131.0);
          for (std::size_t i = 0; i < locus.count; ++i) {
            const BeamSegment& s = locus.segments[i];
            if (i > 0) {
              EXPECT_EQ(s.start_distance_m, locus.segments[i - 1].end_distance_m);
              EXPECT_LT((s.start_m - locus.segments[i - 1].end_m).norm(), 1e-12);
            }
            for (const double f : {0.25, 0.5, 0.9}) {
              const double d = s.start_distance_m + f * (s.end_distance_m - s.start_distance_m);
              const Eigen::Vector3d on_line = s.start_m + f * (s.end_m - s.start_m);
              EXPECT_LT((decoded_point(calibration, laser.laser_id, near_axis, d) - on_line).norm(),
                        1e-9);
            }
          }
        }
      }
    }
  }
  // The two-point kinks do occur (near the axes, where |xx| or |yy| crosses zero in range).
  EXPECT_GT(pieces_seen[2] + pieces_seen[3], 0u);
}

// decode(encode(range)) lies within half a 2 mm quantum (times |dP/dd| of the piece) of the
// true point at that range, for every laser of every shipped calibration and many angles.
TEST(BeamGeometry, InverseRoundTripsThroughTheDecoderForEveryShippedLaser) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  const ConversionConfig wide{.min_range_m = 0.0, .max_range_m = 200.0};
  std::size_t checked = 0;
  for (const Calibration& calibration : shipped_calibrations()) {
    const PointConverter converter(calibration, SensorModel::kHdl64e, wide);
    const double quantum = calibration.distance_resolution_m;
    for (const LaserCalibration& laser : calibration.lasers) {
      for (std::uint16_t rot = 13; rot < 36000; rot += 1237) {
        const Eigen::Vector3d origin = beam_origin(calibration, laser.laser_id, rot);
        const BeamLocus locus =
            beam_locus(calibration, laser.laser_id, rot, laser.dist_correction_m + quantum,
                       laser.dist_correction_m + 65535 * quantum);
        for (const double range_m : {2.5, 4.0, 7.3, 15.0, 24.9, 40.0, 80.0, 125.0}) {
          const std::optional<double> d =
              decoded_distance_for_range(calibration, laser.laser_id, rot, range_m);
          ASSERT_TRUE(d) << calibration.source << " laser " << laser.laser_id << " rot " << rot
                         << " range " << range_m;
          const Eigen::Vector3d truth = decoded_point(calibration, laser.laser_id, rot, *d);
          ASSERT_NEAR((truth - origin).norm(), range_m, 1e-9);  // solved, not approximated
          const std::optional<std::uint16_t> raw =
              raw_distance_for_range(calibration, laser.laser_id, rot, range_m);
          ASSERT_TRUE(raw);
          Point decoded;
          ASSERT_TRUE(converter.convert_return(laser.laser_id, rot, *raw, 0, decoded));
          double slope = 0;  // |dP/dd| of the piece holding d
          for (std::size_t i = 0; i < locus.count; ++i) {
            const BeamSegment& s = locus.segments[i];
            if (*d >= s.start_distance_m && *d <= s.end_distance_m) {
              slope = (s.end_m - s.start_m).norm() / (s.end_distance_m - s.start_distance_m);
            }
          }
          ASSERT_GT(slope, 0.99);
          // Half a quantum, plus the decoder's float rounding (a few ulp of 128 m = 1.5e-5).
          const double tolerance = 0.5 * quantum * slope + 4e-7 * range_m + 1e-6;
          EXPECT_LE((as_vector(decoded) - truth).norm(), tolerance)
              << calibration.source << " laser " << laser.laser_id << " rot " << rot << " range "
              << range_m;
          ++checked;
        }
      }
    }
  }
  EXPECT_GT(checked, 5u * 64 * 29 * 8 - 1);
}

// The simulator's 16-lane first pieces are the scalar locus's, bit for bit (capture bytes
// depend on every bit of the rays), near the axes and kinks too.
TEST(BeamGeometry, FirstPiecesInLanesAreTheLocusFirstPiecesBitForBit) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("hdl64e_calibration");
  for (const Calibration& calibration : shipped_calibrations()) {
    const BeamGeometry geometry(calibration);
    for (std::size_t l = 0; l < geometry.laser_count(); ++l) {
      for (const double min_d : {0.0, 0.3}) {
        const double max_d = geometry.max_encodable_m(l);
        for (std::uint16_t first = 0; first < 36000; first += 1499) {
          std::array<std::uint16_t, kBeamLanes> rotations{};
          for (std::size_t j = 0; j < kBeamLanes; ++j)  // some lanes on the axes
            rotations[j] =
                static_cast<std::uint16_t>(j % 5 == 4 ? j / 5 * 9000 : (first + 17 * j) % 36000);
          BeamFirstPieces pieces;
          geometry.first_pieces(l, rotations, min_d, max_d, pieces);
          for (std::size_t j = 0; j < kBeamLanes; ++j) {
            const BeamLocus locus = geometry.locus(l, rotations[j], min_d, max_d);
            const auto lane = static_cast<Eigen::Index>(j);
            const BeamSegment& seg = locus.segments[0];
            ASSERT_EQ(pieces.end_distance_m[lane], seg.end_distance_m) << l << " " << rotations[j];
            for (Eigen::Index a = 0; a < 3; ++a) {
              ASSERT_EQ(pieces.start_m(lane, a), seg.start_m[a]);
              ASSERT_EQ(pieces.end_m(lane, a), seg.end_m[a]);
              ASSERT_EQ(pieces.origin_m(lane, a), locus.origin_m[a]);
            }
          }
        }
      }
    }
  }
}

// The simulator's 16-lane raw distances are the scalar ones, 0 where there is none: around
// the encodable window's ends and the rounding half-way points.
TEST(BeamGeometry, RawDistancesInLanesAreTheScalarOnes) {
  const BeamGeometry geometry(default_hdl64e_calibration());
  for (std::size_t l = 0; l < geometry.laser_count(); ++l) {
    const double lo = geometry.min_encodable_m(l), hi = geometry.max_encodable_m(l);
    const std::array<double, kBeamLanes> distances{
        lo - 0.001, lo - 1e-9,  lo,        lo + 0.001, lo + 0.002,  1.0,         12.3456,  50.001,
        99.999,     hi - 0.001, hi - 1e-9, hi,         hi + 0.0009, hi + 0.0011, hi + 5.0, -3.0};
    const BeamLaneInts raw =
        geometry.raw_distance(l, Eigen::Map<const BeamLanes>(distances.data()));
    for (std::size_t j = 0; j < kBeamLanes; ++j) {
      const std::optional<std::uint16_t> expected = geometry.raw_distance(l, distances[j]);
      EXPECT_EQ(raw[static_cast<Eigen::Index>(j)], expected ? *expected : 0)
          << "laser " << l << ", " << distances[j] << " m";
    }
  }
}

TEST(BeamGeometry, OutOfTheEncodableWindowGivesNothing) {
  const Calibration& calibration = default_hdl64e_calibration();
  const LaserCalibration& laser = calibration.lasers[10];
  EXPECT_FALSE(raw_distance_for_range(calibration, 10, 100, 200.0));
  EXPECT_FALSE(raw_distance_for_range(calibration, 10, 100, 0.1));
  EXPECT_FALSE(raw_distance_for_range(calibration, 10, 100, -1.0));
  EXPECT_FALSE(raw_distance_for_distance(calibration, 10, laser.dist_correction_m));
  EXPECT_FALSE(raw_distance_for_distance(calibration, 10, laser.dist_correction_m + 131.1));
  EXPECT_EQ(raw_distance_for_distance(calibration, 10, laser.dist_correction_m + 0.0021), 1);
  EXPECT_EQ(raw_distance_for_distance(calibration, 10, laser.dist_correction_m + 131.07), 65535);
  EXPECT_THROW(beam_locus(calibration, 64, 0, 0.0, 1.0), ConfigError);
  EXPECT_THROW(beam_locus(calibration, 0, 36000, 0.0, 1.0), ConfigError);
  EXPECT_THROW(beam_locus(calibration, 0, 0, 2.0, 1.0), ConfigError);
}

}  // namespace
}  // namespace zenea::sensor
