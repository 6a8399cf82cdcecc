#pragma once
// Small, dependency-free (OpenCV only) charts for the reports: line/scatter plots with axes,
// ticks and a legend, and histograms. Deterministic pixels for the same data.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace zenea::mapping {

struct PlotSeries {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;
  cv::Scalar color_bgr{0, 0, 0};
  bool markers = false;  // draw points instead of a polyline
  int marker_radius_px = 3;
};

struct PlotConfig {
  int width_px = 900;
  int height_px = 600;
  std::string title;
  std::string x_label;
  std::string y_label;
  bool equal_axes = false;  // same metres per pixel on both axes (trajectories)
};

/// A chart of the series; an empty series list gives a chart that says "no data".
cv::Mat plot_series(const std::vector<PlotSeries>& series, const PlotConfig& config);

/// A histogram of `values` with `bins` bins between their minimum and maximum.
cv::Mat plot_histogram(const std::vector<double>& values, int bins, const PlotConfig& config);

}  // namespace zenea::mapping
