#include "mapping/registration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <random>

#include "sensor_model/errors.hpp"
#include "tests/mapping/mapping_test_support.hpp"

namespace zenea::mapping {
namespace {

constexpr double kCellM = 0.2;
constexpr int kSide = 300;  // 60 m x 60 m, the LIDAR at the centre

Eigen::Affine2d metres_from_cell() {
  Eigen::Affine2d A = Eigen::Affine2d::Identity();
  A.linear() = Eigen::Matrix2d::Identity() * kCellM;
  A.translation() = Eigen::Vector2d(-kSide / 2 * kCellM, -kSide / 2 * kCellM);
  return A;
}

/// A synthetic world of bright rotated rectangles (kerbs, poles, signs of various reflectivity).
struct World {
  struct Box {
    Eigen::Vector2d centre;
    double half_x, half_y, yaw, intensity;
  };
  std::vector<Box> boxes;

  explicit World(unsigned seed, int count = 120, double min_half_m = 0.3, double max_half_m = 1.8) {
    std::mt19937 random(seed);
    std::uniform_real_distribution<double> position(-28.0, 28.0), size(min_half_m, max_half_m),
        angle(0.0, std::numbers::pi), level(60.0, 255.0);
    for (int k = 0; k < count; ++k) {
      boxes.push_back({{position(random), position(random)},
                       size(random),
                       size(random),
                       angle(random),
                       level(random)});
    }
  }

  /// M_INT seen from a sensor at pose T_world_sensor (each box only visits its bounding cells).
  cv::Mat render(const Transform2d& T_world_sensor) const {
    cv::Mat image = cv::Mat::zeros(kSide, kSide, CV_8U);
    const Eigen::Affine2d A = metres_from_cell();
    const Eigen::Affine2d cell_from_metres = A.inverse();
    for (const auto& box : boxes) {
      const Eigen::Vector2d centre = cell_from_metres * T_world_sensor.inverse().apply(box.centre);
      const double radius = std::hypot(box.half_x, box.half_y) / kCellM + 1.0;
      for (int row = std::max(0, int(centre.y() - radius));
           row <= std::min(kSide - 1, int(centre.y() + radius)); ++row) {
        for (int col = std::max(0, int(centre.x() - radius));
             col <= std::min(kSide - 1, int(centre.x() + radius)); ++col) {
          const Eigen::Vector2d world = T_world_sensor.apply(A * Eigen::Vector2d(col, row));
          const Eigen::Vector2d d = Transform2d{0, 0, -box.yaw}.apply(world - box.centre);
          if (std::abs(d.x()) <= box.half_x && std::abs(d.y()) <= box.half_y) {
            auto& value = image.at<std::uint8_t>(row, col);
            value = std::max(value, cv::saturate_cast<std::uint8_t>(box.intensity));
          }
        }
      }
    }
    return image;
  }
};

using test::degrees;

// Tolerances: corners are located to a fraction of a cell (0.2 m) and the least-squares fit
// averages dozens of inliers, so the transform should be good to a quarter of a cell (5 cm)
// and, over a 50 m wide map, a few tenths of a degree.
constexpr double kTranslationToleranceM = 0.05;
constexpr double kYawToleranceDeg = 0.3;

void expect_near(const Transform2d& estimate, const Transform2d& truth) {
  EXPECT_NEAR(estimate.x_m, truth.x_m, kTranslationToleranceM);
  EXPECT_NEAR(estimate.y_m, truth.y_m, kTranslationToleranceM);
  EXPECT_NEAR(degrees(wrap_angle_rad(estimate.yaw_rad - truth.yaw_rad)), 0.0, kYawToleranceDeg);
}

TEST(Registration, RecoversAKnownShiftAndRotation) {
  const World world(7);
  const Transform2d T_previous_current{1.3, -0.45, 3.0 * std::numbers::pi / 180.0};
  const cv::Mat previous = world.render({});
  const cv::Mat current = world.render(T_previous_current);
  const auto result =
      register_intensity_images(previous, current, metres_from_cell(), RegistrationConfig{});
  ASSERT_TRUE(result.ok) << result.failure;
  EXPECT_TRUE(result.failure.empty());
  expect_near(result.T_previous_current, T_previous_current);
  EXPECT_GE(result.inliers, 20);
  EXPECT_LE(result.inliers, result.matches);
  EXPECT_LT(result.rms_m, RegistrationConfig{}.inlier_tolerance_m);
}

TEST(Registration, CornersAreTheOnesGoodFeaturesToTrackSelects) {
  // detect_intensity_corners replaces cv::goodFeaturesToTrack's whole-map dilation and sort by
  // its own selection from the Harris response: it must pick the same corners.
  const cv::Mat map = World(7).render({});
  const RegistrationConfig config;
  cv::Mat image;
  map.convertTo(image, CV_32F);
  cv::GaussianBlur(image, image, cv::Size(0, 0), config.smoothing_sigma_cells);
  std::vector<cv::Point2f> expected;
  cv::goodFeaturesToTrack(image, expected, config.max_corners, config.harris_quality,
                          config.min_corner_distance_m / kCellM, cv::noArray(),
                          config.harris_block_size, true, config.harris_k);
  cv::cornerSubPix(image, expected, cv::Size(2, 2), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 10, 0.01));
  const auto corners = detect_intensity_corners(map, metres_from_cell(), config);
  ASSERT_GT(expected.size(), 100u);
  ASSERT_EQ(corners.size(), int(expected.size()));
  for (int k = 0; k < corners.size(); ++k) {
    EXPECT_NEAR(corners.cells[k].x(), expected[k].x, 1e-3) << k;
    EXPECT_NEAR(corners.cells[k].y(), expected[k].y, 1e-3) << k;
    EXPECT_LT((corners.metres[k] - metres_from_cell() * corners.cells[k]).norm(), 1e-12);
  }
  EXPECT_EQ(corners.patches.size(), corners.cells.size() * 13 * 13);
}

TEST(Registration, RecoversNoMotion) {
  const World world(11);
  const cv::Mat image = world.render({});
  const auto result =
      register_intensity_images(image, image, metres_from_cell(), RegistrationConfig{});
  ASSERT_TRUE(result.ok) << result.failure;
  expect_near(result.T_previous_current, {});
}

TEST(Registration, AnInitialGuessExtendsTheSearchBeyondItsRadius) {
  const World world(3);
  const Transform2d T_previous_current{5.0, 1.0, -2.0 * std::numbers::pi / 180.0};
  const cv::Mat previous = world.render({});
  const cv::Mat current = world.render(T_previous_current);
  RegistrationConfig config;
  config.search_radius_m = 1.5;
  const Transform2d guess{4.5, 0.5, 0.0};
  const auto guided =
      register_intensity_images(previous, current, metres_from_cell(), config, &guess);
  ASSERT_TRUE(guided.ok) << guided.failure;
  expect_near(guided.T_previous_current, T_previous_current);
  // Without the guess the true partners lie 5 m away, outside the 1.5 m search radius.
  const auto blind = register_intensity_images(previous, current, metres_from_cell(), config);
  if (blind.ok) {
    EXPECT_GT((Eigen::Vector2d(blind.T_previous_current.x_m, blind.T_previous_current.y_m) -
               Eigen::Vector2d(5.0, 1.0))
                  .norm(),
              1.0);
  }
}

TEST(Registration, ARotationSearchMatchesTurnedCornersThatThePapersUnrotatedCorrelationMisses) {
  // A corner between two stop-and-go acquisitions: the car turned 22 deg and drove on. The
  // texture is dense and fine, as M_INT's is (rectangles 0.3-1.2 m across, most neighbourhoods
  // hold several), so an unrotated neighbourhood rarely correlates best with its turned self.
  const World world(7, 1500, 0.15, 0.6);
  const Transform2d T_previous_current{2.4, -0.6, -22.0 * std::numbers::pi / 180.0};
  const cv::Mat previous = world.render({});
  const cv::Mat current = world.render(T_previous_current);
  const Transform2d guess{2.6, 0.0, 0.0};  // the last step's motion: straight on
  const auto paper = register_intensity_images(previous, current, metres_from_cell(),
                                               RegistrationConfig{}, &guess);
  RegistrationConfig searching;
  searching.rotation_search_deg = 30.0;
  const auto turned =
      register_intensity_images(previous, current, metres_from_cell(), searching, &guess);
  ASSERT_TRUE(turned.ok) << turned.failure;
  expect_near(turned.T_previous_current, T_previous_current);
  // measured: the paper's 11 consistent of 110 matches, the search's 206 of 252.
  EXPECT_LT(paper.inliers, paper.matches / 4);
  EXPECT_GT(turned.inliers, turned.matches / 2);
  EXPECT_GT(turned.inliers, 5 * paper.inliers);
}

TEST(Registration, ARotationSearchKeepsAnUnturnedStep) {
  const World world(11);
  const Transform2d T_previous_current{1.3, -0.45, 2.0 * std::numbers::pi / 180.0};
  RegistrationConfig searching;
  searching.rotation_search_deg = 30.0;
  const auto result = register_intensity_images(world.render({}), world.render(T_previous_current),
                                                metres_from_cell(), searching);
  ASSERT_TRUE(result.ok) << result.failure;
  expect_near(result.T_previous_current, T_previous_current);
}

TEST(Registration, AnEmptyMapIsFlaggedWithAFinitePose) {
  const World world(5);
  const cv::Mat previous = world.render({});
  const cv::Mat empty = cv::Mat::zeros(kSide, kSide, CV_8U);
  const auto result =
      register_intensity_images(previous, empty, metres_from_cell(), RegistrationConfig{});
  EXPECT_FALSE(result.ok);
  EXPECT_NE(result.failure.find("too few Harris corners"), std::string::npos) << result.failure;
  EXPECT_EQ(result.corners_current, 0);
  EXPECT_TRUE(result.T_previous_current.is_finite());
  EXPECT_EQ(result.T_previous_current.x_m, 0.0);
}

TEST(Registration, TooFewCornersAreFlagged) {
  cv::Mat sparse = cv::Mat::zeros(kSide, kSide, CV_8U);
  cv::rectangle(sparse, cv::Rect(100, 100, 8, 8), cv::Scalar(200), cv::FILLED);  // 4 corners
  const auto result =
      register_intensity_images(sparse, sparse, metres_from_cell(), RegistrationConfig{});
  EXPECT_FALSE(result.ok);
  EXPECT_LT(result.corners_previous, RegistrationConfig{}.min_inliers);
  EXPECT_NE(result.failure.find("corners"), std::string::npos) << result.failure;
  EXPECT_TRUE(result.T_previous_current.is_finite());
}

TEST(Registration, UnrelatedMapsAreFlaggedNotRegistered) {
  const cv::Mat previous = World(21).render({});
  const cv::Mat current = World(22).render({});
  RegistrationConfig config;
  config.min_inliers = 12;
  const auto result = register_intensity_images(previous, current, metres_from_cell(), config);
  EXPECT_FALSE(result.ok) << "registered two different worlds with " << result.inliers
                          << " inliers";
  EXPECT_TRUE(result.T_previous_current.is_finite());
}

TEST(Registration, FitRigidTransformIsExactOnNoiseFreePoints) {
  const Transform2d truth{-2.0, 0.7, 0.4};
  std::vector<Eigen::Vector2d> source{{0, 0}, {3, 1}, {-2, 5}, {4, -4}};
  std::vector<Eigen::Vector2d> target;
  for (const auto& p : source) target.push_back(truth.apply(p));
  Transform2d fitted;
  ASSERT_TRUE(fit_rigid_transform(source, target, fitted));
  EXPECT_NEAR(fitted.x_m, truth.x_m, 1e-12);
  EXPECT_NEAR(fitted.y_m, truth.y_m, 1e-12);
  EXPECT_NEAR(fitted.yaw_rad, truth.yaw_rad, 1e-12);
  EXPECT_FALSE(fit_rigid_transform({{1, 1}}, {{2, 2}}, fitted));
  EXPECT_FALSE(fit_rigid_transform({{1, 1}, {1, 1}}, {{2, 2}, {2, 2}}, fitted));
}

TEST(Registration, ConfigValidationNamesTheField) {
  RegistrationConfig config;
  config.min_inliers = 1;
  try {
    config.validate();
    FAIL() << "min_inliers = 1 accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("min_inliers"), std::string::npos);
  }
  config = {};
  config.inlier_tolerance_m = 0.0;
  EXPECT_THROW(config.validate(), ConfigError);
  config = {};
  config.rotation_search_deg = -5.0;
  EXPECT_THROW(config.validate(), ConfigError);
  config = {};
  config.rotation_step_deg = 0.0;
  EXPECT_THROW(config.validate(), ConfigError);
}

}  // namespace
}  // namespace zenea::mapping
