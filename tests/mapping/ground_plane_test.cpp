#include "mapping/ground_plane.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <thread>

#include "mapping/kitti_scan.hpp"
#include "sensor_model/errors.hpp"
#include "tests/mapping/mapping_test_support.hpp"
#include "tests/mapping/synthetic_revolution.hpp"
#include "tests/test_support.hpp"

namespace zenea::mapping {
namespace {

using test::kDeg;
using test::kitti_scans;

using test::angle_between;
using test::kPaperHeight;
using test::kPaperPhi;
using test::kPaperTheta;
constexpr double kKittiSensorHeight = 1.73;  // KITTI setup: Velodyne 1.73 m above the road

sensor::Point point_at(double x, double y, double z) {
  sensor::Point p;
  p.x_m = static_cast<float>(x);
  p.y_m = static_cast<float>(y);
  p.z_m = static_cast<float>(z);
  return p;
}

sensor::Revolution tilted_revolution(const test::SyntheticScene& scene, double noise_m,
                                     bool with_rings = true) {
  test::SyntheticSensor sensor;
  sensor.T_world_sensor =
      test::sensor_pose_over_ground(normal_from_spherical(kPaperTheta, kPaperPhi), kPaperHeight);
  sensor.noise_m = noise_m;
  sensor.with_rings = with_rings;
  return test::make_revolution(scene, sensor);
}

TEST(GroundPlane, NormalFromSphericalFollowsThePapersConvention) {
  // The paper's normal points from the sensor to the plane at azimuth theta, phi from -z; the
  // upward unit normal is its opposite.
  const Eigen::Vector3d n = normal_from_spherical(kPaperTheta, kPaperPhi);
  EXPECT_NEAR(n.norm(), 1.0, 1e-12);
  EXPECT_NEAR(std::acos(n.z()), kPaperPhi, 1e-12);
  EXPECT_NEAR(std::atan2(-n.y(), -n.x()), kPaperTheta, 1e-12);
}

// Eq. (1) holds in EVERY vertical plane of a perfect ground plane, not only in the normal's:
// the intersection line at azimuth theta is r cos(phi_i - phi(theta)) = h(theta) with
// tan phi(theta) = tan phi_0 cos(theta - theta_0) and h(theta) = h / sqrt(cos^2 phi_0 +
// sin^2 phi_0 cos^2(theta - theta_0)). The per-bin solutions must reproduce this exactly.
TEST(GroundPlanePaper, PerAzimuthSolutionOfEquation1MatchesTheGeometryExactly) {
  test::SyntheticScene ground_only;
  const sensor::Revolution revolution = tilted_revolution(ground_only, 0.0);
  GroundPlaneConfig config;
  const GroundPlane plane = estimate_ground_plane_paper(revolution, config.paper, config.limits);
  ASSERT_TRUE(plane.valid) << plane.failure;
  int checked = 0;
  for (const PlaneProfileSample& s : plane.profile) {
    if (!s.valid) continue;
    // Bin centre vs the returns' own azimuths (up to half a bin away) limits the agreement.
    const double delta = s.theta_rad - kPaperTheta;
    const double expected_phi =
        std::atan2(std::sin(kPaperPhi) * std::cos(delta), std::cos(kPaperPhi));
    const double expected_h =
        kPaperHeight / std::hypot(std::cos(kPaperPhi), std::sin(kPaperPhi) * std::cos(delta));
    EXPECT_NEAR(s.phi_rad, expected_phi, 0.1 * kDeg) << "theta " << s.theta_rad / kDeg;
    EXPECT_NEAR(s.h_m, expected_h, 0.01) << "theta " << s.theta_rad / kDeg;
    EXPECT_LT(s.sigma1, 0.05);
    ++checked;
  }
  EXPECT_GT(checked, 600);  // of 720 bins: the downhill side's upper beams miss the plane
}

TEST(GroundPlanePaper, LevelSensorWithObstaclesAndNoise) {
  // Nearly level head (1.5 deg tilt) over a plaza with cars, walls and poles, +-5 cm noise.
  test::SyntheticSensor sensor;
  const Eigen::Vector3d n_true = normal_from_spherical(40.0 * kDeg, 1.5 * kDeg);
  sensor.T_world_sensor = test::sensor_pose_over_ground(n_true, kPaperHeight);
  for (const bool rings : {true, false}) {
    sensor.with_rings = rings;
    const GroundPlane plane =
        estimate_ground_plane_paper(test::make_revolution(test::plaza_scene(), sensor), {});
    ASSERT_TRUE(plane.valid) << plane.failure;
    // One bin's fit on >= 8 rows with uniform +-5 cm noise (sd 2.9 cm): h to ~1-2 cm, so 3 cm;
    // a wrong azimuth biases h by at most h (1 / cos 1.5 deg - 1) = 0.6 mm.
    EXPECT_NEAR(plane.height_m, kPaperHeight, 0.03) << "rings " << rings;
    // The tilt is only 1.5 deg, any bin's phi(theta) lies in [-1.5, 1.5] deg: the normal is
    // within 1.5 deg plus the fit's noise (1 deg) of the truth.
    EXPECT_LT(angle_between(plane.normal_sensor, n_true), 2.5 * kDeg) << "rings " << rings;
    EXPECT_NEAR(plane.normal_sensor.norm(), 1.0, 1e-9);
  }
}

// Without ring ids, one laser's returns in a bin are one row (the one nearest the bin centre),
// whether they arrive one after the other (KITTI: ring by ring, merged on arrival) or between
// the other lasers' returns (firing by firing, merged after sorting): the same plane.
TEST(GroundPlanePaper, RowsWithoutRingIdsMergeTheSameInEitherOrder) {
  sensor::Revolution by_firing = tilted_revolution(test::plaza_scene(), 0.02, true);
  sensor::Revolution by_ring = by_firing;
  std::stable_sort(by_ring.points.begin(), by_ring.points.end(),
                   [](const sensor::Point& a, const sensor::Point& b) { return a.ring < b.ring; });
  for (sensor::Revolution* revolution : {&by_firing, &by_ring})
    for (sensor::Point& p : revolution->points) p.ring = p.laser = sensor::kUnknownLaser;
  const GroundPlane a = estimate_ground_plane_paper(by_firing, {});
  const GroundPlane b = estimate_ground_plane_paper(by_ring, {});
  ASSERT_TRUE(a.valid) << a.failure;
  EXPECT_EQ(a.height_m, b.height_m);
  EXPECT_EQ(a.normal_sensor, b.normal_sensor);
  for (std::size_t bin = 0; bin < a.profile.size(); ++bin)
    EXPECT_EQ(a.profile[bin].rows, b.profile[bin].rows) << bin;
}

// The profile fit reads the normal off every bin's line: on a noise-free tilted plane it is
// exact up to the bins' own rounding (float rows, bin centres).
TEST(GroundPlanePaper, ProfileFitIsExactOnANoiseFreeTiltedPlane) {
  test::SyntheticScene ground_only;
  const GroundPlane plane = estimate_ground_plane_paper(tilted_revolution(ground_only, 0.0), {});
  ASSERT_TRUE(plane.valid) << plane.failure;
  EXPECT_NEAR(plane.height_m, kPaperHeight, 0.002);
  EXPECT_LT(angle_between(plane.normal_sensor, normal_from_spherical(kPaperTheta, kPaperPhi)),
            0.02 * kDeg);
  EXPECT_NEAR(plane.theta_rad, kPaperTheta, 0.1 * kDeg);
  EXPECT_NEAR(plane.phi_rad, kPaperPhi, 0.02 * kDeg);
}

TEST(GroundPlanePaper, TiltedLikeThePapersRevolution) {
  const Eigen::Vector3d n_true = normal_from_spherical(kPaperTheta, kPaperPhi);
  for (const bool rings : {true, false}) {
    const GroundPlane plane =
        estimate_ground_plane_paper(tilted_revolution(test::plaza_scene(), 0.05, rings), {});
    ASSERT_TRUE(plane.valid) << plane.failure;
    // Some 500 bins' lines, each from >= 8 rows with +-5 cm uniform noise (H to ~2 cm, slope
    // to ~0.2 deg): their means are good to a few mm and a few hundredths of a degree; 1 cm
    // and 0.3 deg leave room for bins that see a car's side or a wall's foot.
    EXPECT_NEAR(plane.height_m, kPaperHeight, 0.01) << "rings " << rings;
    EXPECT_LT(angle_between(plane.normal_sensor, n_true), 0.3 * kDeg) << "rings " << rings;
    EXPECT_NEAR(plane.theta_rad, kPaperTheta, 1.0 * kDeg) << "rings " << rings;
    EXPECT_NEAR(plane.phi_rad, kPaperPhi, 0.3 * kDeg) << "rings " << rings;
    std::cout << "paper method (profile fit) on the paper's tilt, rings " << rings << ": theta "
              << plane.theta_rad / kDeg << " deg, phi " << plane.phi_rad / kDeg << " deg, h "
              << plane.height_m << " m, normal error "
              << angle_between(plane.normal_sensor, n_true) / kDeg << " deg\n";
  }
}

TEST(GroundPlanePaper, MinimumSigmaAsWrittenIsOnlyBoundedOnATiltedHead) {
  const Eigen::Vector3d n_true = normal_from_spherical(kPaperTheta, kPaperPhi);
  GroundPlaneConfig config;
  config.paper.selection = PaperSelection::kMinimumSigma;
  const GroundPlane plane = estimate_ground_plane_paper(
      tilted_revolution(test::plaza_scene(), 0.05), config.paper, config.limits);
  ASSERT_TRUE(plane.valid) << plane.failure;
  // Since eq. (1) holds at every azimuth (test above), sigma1's minimum does not pin theta
  // on a clean plane: the estimate is some bin's (phi(theta), h(theta)), which bounds it:
  // h <= h(theta) <= h / cos(phi_0) (9.8 cm more), |phi| <= phi_0, plus 3 cm / 1 deg of noise.
  EXPECT_GE(plane.height_m, kPaperHeight - 0.03);
  EXPECT_LE(plane.height_m, kPaperHeight / std::cos(kPaperPhi) + 0.03);
  EXPECT_LE(plane.phi_rad, kPaperPhi + 1.0 * kDeg);
  EXPECT_LT(angle_between(plane.normal_sensor, n_true), kPaperPhi);
  std::cout << "paper method (minimum sigma1) on the paper's tilt: theta " << plane.theta_rad / kDeg
            << " deg, phi " << plane.phi_rad / kDeg << " deg, h " << plane.height_m
            << " m, normal error " << angle_between(plane.normal_sensor, n_true) / kDeg << " deg\n";
}

// A road 6 m wide between two raised pavements (15 cm kerbs) that hold most of the returns:
// the robust method must give the plane the car stands on, not the larger pavement.
TEST(GroundPlane, PrefersTheRoadTheCarStandsOnToALargerRaisedPavement) {
  test::SyntheticScene scene;
  scene.boxes = {
      {{-60.0, 3.0, -1.0}, {60.0, 60.0, 0.15}, 60.0f},    // pavement on the left
      {{-60.0, -60.0, -1.0}, {60.0, -3.0, 0.15}, 60.0f},  // and on the right
      {{8.0, 5.0, 0.15}, {30.0, 6.0, 3.0}, 100.0f},       // a wall on the left pavement
  };
  for (const double tilt_deg : {1.0, 18.82}) {
    test::SyntheticSensor sensor;
    const Eigen::Vector3d n_true = normal_from_spherical(kPaperTheta, tilt_deg * kDeg);
    sensor.T_world_sensor = test::sensor_pose_over_ground(n_true, kPaperHeight);
    const sensor::Revolution revolution = test::make_revolution(scene, sensor);
    const GroundPlaneConfig config;
    const GroundPlane paper = estimate_ground_plane_paper(revolution, config.paper, config.limits);
    ASSERT_TRUE(paper.valid) << paper.failure;
    const GroundPlane robust =
        estimate_ground_plane_robust(revolution, config.robust, config.limits, &paper);
    const GroundPlane unseeded =
        estimate_ground_plane_robust(revolution, config.robust, config.limits, nullptr);
    // The paper's profile fit is not asserted here: its row-weighted median H follows the
    // level most rows see, the pavement (measured: h 1.597 m at 1 deg tilt), a known limit
    // (docs/mapping-plane-and-grids.md). The robust method's lowest-large-plane rule must hold.
    const std::pair<const char*, const GroundPlane*> planes[] = {{"robust seeded", &robust},
                                                                 {"robust unseeded", &unseeded}};
    for (const auto& [name, plane] : planes) {
      ASSERT_TRUE(plane->valid) << name << ": " << plane->failure;
      EXPECT_NEAR(plane->height_m, kPaperHeight, 0.02) << name << ", tilt " << tilt_deg;
      // The pavement would be 15 cm off: 2 cm says which level was chosen. The normal: fore and
      // aft bins / points alone see the road, and on the tilted head the kerb tops on the
      // uphill side pull the fit (measured 2026-12-13: level head 0.13 / 0.01 / 0.01 deg, tilted
      // 1.0 / 1.2 / 0.3 deg for paper / seeded / unseeded).
      EXPECT_LT(angle_between(plane->normal_sensor, n_true), (tilt_deg < 5 ? 0.5 : 1.5) * kDeg)
          << name << ", tilt " << tilt_deg;
    }
  }
}

TEST(GroundPlaneRobust, TiltedLikeThePapersRevolutionSeededAndNot) {
  const Eigen::Vector3d n_true = normal_from_spherical(kPaperTheta, kPaperPhi);
  const sensor::Revolution revolution = tilted_revolution(test::plaza_scene(), 0.05);
  const GroundPlaneConfig config;
  const GroundPlane paper = estimate_ground_plane_paper(revolution, config.paper, config.limits);
  for (const GroundPlane* seed : {&paper, static_cast<const GroundPlane*>(nullptr)}) {
    const GroundPlane plane =
        estimate_ground_plane_robust(revolution, config.robust, config.limits, seed);
    ASSERT_TRUE(plane.valid) << plane.failure;
    // Tens of thousands of inliers with 2.9 cm noise: sub-millimetre standard error; 1 cm and
    // 0.3 deg leave room for the few obstacle points at the boxes' feet inside the band.
    EXPECT_NEAR(plane.height_m, kPaperHeight, 0.01);
    EXPECT_LT(angle_between(plane.normal_sensor, n_true), 0.3 * kDeg);
    EXPECT_NEAR(plane.theta_rad, kPaperTheta, 1.0 * kDeg);
    EXPECT_NEAR(plane.phi_rad, kPaperPhi, 0.3 * kDeg);
    EXPECT_GT(plane.support, 10000);
  }
}

// A VLP-16-like head (16 beams, -15..+15 deg, 2 deg apart: 8 below the horizon) level at
// 1.7 m over flat ground with a wall, +-3 cm noise: both methods must still find the plane
// (the paper's bins then hold 5-8 rows, min_rows adapts to the ring count).
TEST(GroundPlane, SixteenLaserHeadFindsThePlane) {
  test::SyntheticSensor sensor;
  const Eigen::Vector3d n_true = normal_from_spherical(40.0 * kDeg, 2.0 * kDeg);
  sensor.T_world_sensor = test::sensor_pose_over_ground(n_true, 1.7);
  const test::SyntheticBox wall{{12.0, -30.0, 0.0}, {13.0, 30.0, 4.0}, 100.0f};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> noise(-0.03, 0.03);
  const Eigen::Vector3d o = sensor.T_world_sensor.translation();
  sensor::Revolution revolution;
  for (int f = 0; f < 1800; ++f) {
    const double azimuth = f * 0.2 * kDeg;
    for (int ring = 0; ring < 16; ++ring) {
      const double e = (-15.0 + 2.0 * ring) * kDeg;
      const Eigen::Vector3d d_sensor(std::cos(e) * std::cos(azimuth),
                                     std::cos(e) * std::sin(azimuth), std::sin(e));
      const Eigen::Vector3d d = sensor.T_world_sensor.linear() * d_sensor;
      double t = d.z() < 0.0 ? -o.z() / d.z() : 1e9;
      const double t_wall = test::detail::ray_box(o, d, wall);
      if (t_wall > 0.0 && t_wall < t) t = t_wall;
      if (t > 100.0) continue;
      const Eigen::Vector3d p = (t + noise(rng)) * d_sensor;
      sensor::Point point = point_at(p.x(), p.y(), p.z());
      point.ring = point.laser = static_cast<std::uint16_t>(ring);
      revolution.points.push_back(point);
    }
  }
  const GroundPlaneConfig config;
  const GroundPlane paper = estimate_ground_plane_paper(revolution, config.paper, config.limits);
  ASSERT_TRUE(paper.valid) << paper.failure;
  const GroundPlane robust =
      estimate_ground_plane_robust(revolution, config.robust, config.limits, &paper);
  ASSERT_TRUE(robust.valid) << robust.failure;
  for (const GroundPlane* plane : {&paper, &robust}) {
    // Hundreds of bins with 5-8 rows (paper) or ~10,000 points (robust), sd 1.7 cm.
    EXPECT_NEAR(plane->height_m, 1.7, 0.02);
    EXPECT_LT(angle_between(plane->normal_sensor, n_true), 0.5 * kDeg);
  }
}

TEST(GroundPlane, SelectableMethod) {
  const sensor::Revolution revolution = tilted_revolution(test::plaza_scene(), 0.05);
  GroundPlaneConfig config;
  config.method = PlaneMethod::kRobust;
  const GroundPlane robust = estimate_ground_plane(revolution, config);
  EXPECT_TRUE(robust.profile.empty());  // the robust result, not the paper's
  EXPECT_NEAR(robust.height_m, kPaperHeight, 0.01);
  config.method = PlaneMethod::kPaper;
  EXPECT_EQ(estimate_ground_plane(revolution, config).profile.size(),
            static_cast<std::size_t>(config.paper.azimuth_bins));
}

TEST(GroundPlane, DeterministicForTheSameInput) {
  const sensor::Revolution revolution = tilted_revolution(test::plaza_scene(), 0.05, false);
  const GroundPlane a = estimate_ground_plane_robust(revolution, {}, {}, nullptr);
  const GroundPlane b = estimate_ground_plane_robust(revolution, {}, {}, nullptr);
  EXPECT_EQ(a.height_m, b.height_m);
  EXPECT_EQ(a.normal_sensor, b.normal_sensor);
}

// Both methods keep their buffers per thread between calls: nothing of one call may reach the
// next. The plane of a scan, computed after the other scans on this thread, equals the plane
// computed on a fresh thread (the paper's bin by bin).
TEST(GroundPlane, CallsOnOneThreadDoNotAffectEachOther) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const auto& scans = kitti_scans();
  ASSERT_GE(scans.size(), 2u);
  for (const PlaneMethod method : {PlaneMethod::kPaper, PlaneMethod::kRobust}) {
    GroundPlaneConfig config;
    config.method = method;
    GroundPlane fresh;
    std::thread([&] { fresh = estimate_ground_plane(scans.front(), config); }).join();
    for (const sensor::Revolution& scan : scans) estimate_ground_plane(scan, config);
    const GroundPlane after_others = estimate_ground_plane(scans.front(), config);
    ASSERT_TRUE(fresh.valid) << fresh.failure;
    EXPECT_EQ(after_others.height_m, fresh.height_m);
    EXPECT_EQ(after_others.normal_sensor, fresh.normal_sensor);
    EXPECT_EQ(after_others.support, fresh.support);
    ASSERT_EQ(after_others.profile.size(), fresh.profile.size());
    for (std::size_t bin = 0; bin < fresh.profile.size(); ++bin) {
      EXPECT_EQ(after_others.profile[bin].rows, fresh.profile[bin].rows) << bin;
      EXPECT_EQ(after_others.profile[bin].sigma1, fresh.profile[bin].sigma1) << bin;
    }
  }
}

// --- Degenerate input: valid = false with a message, never NaN ---

void expect_invalid(const sensor::Revolution& revolution, const std::string& what) {
  const GroundPlaneConfig config;
  const GroundPlane paper = estimate_ground_plane_paper(revolution, config.paper, config.limits);
  const GroundPlane robust =
      estimate_ground_plane_robust(revolution, config.robust, config.limits, nullptr);
  for (const GroundPlane* plane : {&paper, &robust}) {
    EXPECT_FALSE(plane->valid) << what << ": h " << plane->height_m;
    EXPECT_FALSE(plane->failure.empty()) << what;
    EXPECT_TRUE(plane->normal_sensor.allFinite()) << what;
    EXPECT_TRUE(std::isfinite(plane->height_m)) << what;
  }
}

TEST(GroundPlaneDegenerate, EmptyRevolution) {
  expect_invalid(sensor::Revolution{}, "empty");
  const GroundPlane plane = estimate_ground_plane_paper(sensor::Revolution{}, {});
  EXPECT_NE(plane.failure.find("no return"), std::string::npos) << plane.failure;
}

TEST(GroundPlaneDegenerate, RandomCloudHasNoPlane) {
  sensor::Revolution revolution;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> xy(-30.0, 30.0), z(-10.0, 10.0);
  for (int k = 0; k < 60000; ++k) revolution.points.push_back(point_at(xy(rng), xy(rng), z(rng)));
  expect_invalid(revolution, "random cloud");
}

TEST(GroundPlaneDegenerate, OnlyWallsAroundTheSensor) {
  // A round room of radius 10 m without floor returns: every beam hits the wall.
  sensor::Revolution revolution;
  for (int f = 0; f < 2000; ++f) {
    const double azimuth = f * 0.18 * kDeg;
    for (const double elevation_deg : test::hdl64e_elevations_deg()) {
      revolution.points.push_back(point_at(10.0 * std::cos(azimuth), 10.0 * std::sin(azimuth),
                                           10.0 * std::tan(elevation_deg * kDeg)));
    }
  }
  expect_invalid(revolution, "walls only");
}

TEST(GroundPlaneDegenerate, AllPointsOnOneLine) {
  // One azimuth's column of ground returns: a line, which fixes no plane.
  sensor::Revolution revolution;
  for (int k = 0; k < 2000; ++k) revolution.points.push_back(point_at(3.0 + 0.01 * k, 0.0, -1.7));
  expect_invalid(revolution, "one line");
}

TEST(GroundPlaneConfig, ValidateNamesTheField) {
  GroundPlaneConfig config;
  config.paper.azimuth_bins = 2;
  try {
    config.validate();
    FAIL() << "no ConfigError";
  } catch (const ConfigError& error) {
    EXPECT_NE(std::string(error.what()).find("azimuth_bins"), std::string::npos);
  }
  config = {};
  config.limits.max_tilt_deg = 90.0;
  EXPECT_THROW(config.validate(), ConfigError);
  config = {};
  config.limits.max_range_m = 1.0;  // below min_range_m
  EXPECT_THROW(config.validate(), ConfigError);
  EXPECT_NO_THROW(GroundPlaneConfig{}.validate());
}

// --- The acceptance figure on real data: KITTI's sensor height 1.73 m within 5 cm ---

TEST(GroundPlaneKitti, RobustHeightIsKittisSensorHeightWithin5cm) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  const GroundPlaneConfig config;
  for (const sensor::Revolution& scan : kitti_scans()) {
    const GroundPlane paper = estimate_ground_plane_paper(scan, config.paper, config.limits);
    for (const GroundPlane* seed : {&paper, static_cast<const GroundPlane*>(nullptr)}) {
      const GroundPlane plane =
          estimate_ground_plane_robust(scan, config.robust, config.limits, seed);
      ASSERT_TRUE(plane.valid) << plane.failure;
      EXPECT_NEAR(plane.height_m, kKittiSensorHeight, 0.05) << (seed ? "seeded" : "unseeded");
      EXPECT_LT(plane.phi_rad, 5.0 * kDeg);  // KITTI's head is mounted level
      std::cout << "KITTI robust " << (seed ? "seeded  " : "unseeded") << " h " << plane.height_m
                << " m, phi " << plane.phi_rad / kDeg << " deg\n";
    }
  }
}

// The paper's method with the profile fit (the default). The minimum of sigma1 as written does
// not reach it (docs/mapping-plane-and-grids.md has its figures): it picks whichever azimuth
// has the cleanest line, and KITTI's street is not one plane.
TEST(GroundPlaneKitti, PaperHeightIsKittisSensorHeightWithin5cm) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  for (const sensor::Revolution& scan : kitti_scans()) {
    const GroundPlane plane = estimate_ground_plane_paper(scan, {});
    ASSERT_TRUE(plane.valid) << plane.failure;
    EXPECT_NEAR(plane.height_m, kKittiSensorHeight, 0.05);
    EXPECT_LT(plane.phi_rad, 5.0 * kDeg);  // KITTI's head is mounted level
    std::cout << "KITTI paper h " << plane.height_m << " m, theta " << plane.theta_rad / kDeg
              << " deg, phi " << plane.phi_rad / kDeg << " deg, rows " << plane.support << "\n";
  }
}

TEST(GroundPlaneKitti, MinimumSigmaAsWrittenGivesAFiniteValidPlaneOnEveryScan) {
  ZENEA_SKIP_WITHOUT_SHARED_DATA("kitti_hdl64e_scans");
  // What the paper's minimum of sigma1 does deliver on real data: a valid plane below the head,
  // level within 20 deg, its height within 1 m of the truth (it is a real ground patch).
  GroundPlaneConfig config;
  config.paper.selection = PaperSelection::kMinimumSigma;
  for (const sensor::Revolution& scan : kitti_scans()) {
    const GroundPlane plane = estimate_ground_plane_paper(scan, config.paper, config.limits);
    ASSERT_TRUE(plane.valid) << plane.failure;
    EXPECT_NEAR(plane.height_m, kKittiSensorHeight, 1.0);
    EXPECT_LT(plane.phi_rad, 20.0 * kDeg);
    std::cout << "KITTI paper (minimum sigma1) h " << plane.height_m << " m, theta "
              << plane.theta_rad / kDeg << " deg, phi " << plane.phi_rad / kDeg << " deg\n";
  }
}

}  // namespace
}  // namespace zenea::mapping
