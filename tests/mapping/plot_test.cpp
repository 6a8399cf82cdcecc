#include "mapping/plot.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mapping/exporters.hpp"
#include "tests/test_support.hpp"

namespace zenea::mapping {
namespace {

PlotConfig sized(int width_px, int height_px, bool equal_axes = false) {
  PlotConfig config;
  config.width_px = width_px;
  config.height_px = height_px;
  config.equal_axes = equal_axes;
  return config;
}

int count_pixels_of(const cv::Mat& image, const cv::Vec3b& color) {
  int n = 0;
  for (int r = 0; r < image.rows; ++r)
    for (int c = 0; c < image.cols; ++c) n += image.at<cv::Vec3b>(r, c) == color ? 1 : 0;
  return n;
}

TEST(Plot, DrawsEachSeriesInItsColour) {
  PlotSeries red{"red", {0, 1, 2}, {0, 1, 4}, cv::Scalar(0, 0, 255)};
  PlotSeries blue{"blue", {0, 1, 2}, {4, 1, 0}, cv::Scalar(255, 0, 0), true};
  const cv::Mat image = plot_series({red, blue}, sized(400, 300));
  ASSERT_EQ(image.cols, 400);
  ASSERT_EQ(image.rows, 300);
  EXPECT_GT(count_pixels_of(image, {0, 0, 255}), 50);
  EXPECT_GT(count_pixels_of(image, {255, 0, 0}), 20);
}

TEST(Plot, EqualAxesKeepTheAspectOfASquarePath) {
  PlotSeries square{"", {0, 10, 10, 0, 0}, {0, 0, 10, 10, 0}, cv::Scalar(0, 0, 255)};
  const cv::Mat image = plot_series({square}, sized(800, 400, true));
  cv::Mat mask;
  cv::inRange(image, cv::Scalar(0, 0, 250), cv::Scalar(10, 10, 255), mask);
  const cv::Rect box = cv::boundingRect(mask);
  EXPECT_NEAR(static_cast<double>(box.width) / box.height, 1.0, 0.05);
}

TEST(Plot, HistogramBarsAreProportionalToCounts) {
  const cv::Mat image = plot_histogram({0.0, 0.0, 0.0, 1.0}, 2, sized(400, 300));
  cv::Mat mask;
  cv::inRange(image, cv::Scalar(180, 120, 40), cv::Scalar(180, 120, 40), mask);
  // Bar heights in pixels along two columns, one through each bar (bins [0, 0.5) and [0.5, 1]).
  const int first_bar = cv::countNonZero(mask.col(150));
  const int second_bar = cv::countNonZero(mask.col(300));
  ASSERT_GT(second_bar, 0);
  EXPECT_NEAR(static_cast<double>(first_bar) / second_bar, 3.0, 0.1);
}

TEST(Plot, WritesAReadablePng) {
  const auto path = test::scratch_dir() / "plot.png";
  write_png(plot_series({}, {}), path);
  EXPECT_FALSE(cv::imread(path.string()).empty());
}

}  // namespace
}  // namespace zenea::mapping
