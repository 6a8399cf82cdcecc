#include "mapping/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace zenea::mapping {

namespace {

constexpr int kMarginLeft = 80;
constexpr int kMarginRight = 20;
constexpr int kMarginTop = 40;
constexpr int kMarginBottom = 60;
const cv::Scalar kInk{40, 40, 40};
const cv::Scalar kGrid{225, 225, 225};

struct Range {
  double min = std::numeric_limits<double>::infinity();
  double max = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    min = std::min(min, v);
    max = std::max(max, v);
  }
  bool empty() const { return !(min <= max); }
  void pad() {
    if (empty()) min = 0.0, max = 1.0;
    if (max - min < 1e-12) min -= 0.5, max += 0.5;
    const double margin = 0.04 * (max - min);
    min -= margin;
    max += margin;
  }
};

double nice_step(double span, int target_ticks) {
  const double raw = span / target_ticks;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  for (double factor : {1.0, 2.0, 5.0, 10.0}) {
    if (factor * magnitude >= raw) return factor * magnitude;
  }
  return 10.0 * magnitude;
}

std::string format_tick(double value, double step) {
  char text[32];
  const int decimals = step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step)));
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

void put_text(cv::Mat& image, const std::string& text, cv::Point origin, double scale = 0.45) {
  cv::putText(image, text, origin, cv::FONT_HERSHEY_SIMPLEX, scale, kInk, 1, cv::LINE_AA);
}

class Canvas {
 public:
  Canvas(const PlotConfig& config, Range x, Range y) : config_(config), x_(x), y_(y) {
    image_ = cv::Mat(config.height_px, config.width_px, CV_8UC3, cv::Scalar(255, 255, 255));
    x_.pad();
    y_.pad();
    if (config.equal_axes) equalize();
    draw_axes();
  }

  cv::Point to_pixel(double x, double y) const {
    const double u = (x - x_.min) / (x_.max - x_.min);
    const double v = (y - y_.min) / (y_.max - y_.min);
    return {kMarginLeft + static_cast<int>(std::lround(u * plot_width())),
            kMarginTop + static_cast<int>(std::lround((1.0 - v) * plot_height()))};
  }
  cv::Mat& image() { return image_; }
  int plot_width() const { return config_.width_px - kMarginLeft - kMarginRight; }
  int plot_height() const { return config_.height_px - kMarginTop - kMarginBottom; }

 private:
  void equalize() {
    const double per_px =
        std::max((x_.max - x_.min) / plot_width(), (y_.max - y_.min) / plot_height());
    const double cx = 0.5 * (x_.min + x_.max);
    const double cy = 0.5 * (y_.min + y_.max);
    x_ = {cx - 0.5 * per_px * plot_width(), cx + 0.5 * per_px * plot_width()};
    y_ = {cy - 0.5 * per_px * plot_height(), cy + 0.5 * per_px * plot_height()};
  }

  void draw_axes() {
    const double x_step = nice_step(x_.max - x_.min, 8);
    const double y_step = nice_step(y_.max - y_.min, 6);
    for (double x = std::ceil(x_.min / x_step) * x_step; x <= x_.max; x += x_step) {
      const cv::Point p = to_pixel(x, y_.min);
      cv::line(image_, {p.x, kMarginTop}, {p.x, kMarginTop + plot_height()}, kGrid, 1);
      put_text(image_, format_tick(x, x_step), {p.x - 12, kMarginTop + plot_height() + 18});
    }
    for (double y = std::ceil(y_.min / y_step) * y_step; y <= y_.max; y += y_step) {
      const cv::Point p = to_pixel(x_.min, y);
      cv::line(image_, {kMarginLeft, p.y}, {kMarginLeft + plot_width(), p.y}, kGrid, 1);
      put_text(image_, format_tick(y, y_step), {8, p.y + 5});
    }
    cv::rectangle(image_, {kMarginLeft, kMarginTop},
                  {kMarginLeft + plot_width(), kMarginTop + plot_height()}, kInk, 1);
    put_text(image_, config_.title, {kMarginLeft, 25}, 0.6);
    put_text(image_, config_.x_label,
             {kMarginLeft + plot_width() / 2 - 40, config_.height_px - 15});
    put_text(image_, config_.y_label, {8, kMarginTop - 8});
  }

  PlotConfig config_;
  Range x_;
  Range y_;
  cv::Mat image_;
};

}  // namespace

cv::Mat plot_series(const std::vector<PlotSeries>& series, const PlotConfig& config) {
  Range x;
  Range y;
  for (const auto& s : series) {
    for (double v : s.x) x.add(v);
    for (double v : s.y) y.add(v);
  }
  Canvas canvas(config, x, y);
  if (x.empty()) put_text(canvas.image(), "no data", canvas.to_pixel(0.5, 0.5), 0.8);
  int legend_y = kMarginTop + 20;
  for (const auto& s : series) {
    std::vector<cv::Point> pixels;
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
        pixels.push_back(canvas.to_pixel(s.x[i], s.y[i]));
    }
    if (s.markers) {
      for (const auto& p : pixels)
        cv::circle(canvas.image(), p, s.marker_radius_px, s.color_bgr, cv::FILLED, cv::LINE_AA);
    } else if (pixels.size() > 1) {
      cv::polylines(canvas.image(), pixels, false, s.color_bgr, 2, cv::LINE_AA);
    }
    if (!s.label.empty()) {
      const int right = config.width_px - kMarginRight - 200;
      cv::line(canvas.image(), {right, legend_y - 4}, {right + 25, legend_y - 4}, s.color_bgr, 3);
      put_text(canvas.image(), s.label, {right + 32, legend_y});
      legend_y += 20;
    }
  }
  return canvas.image();
}

cv::Mat plot_histogram(const std::vector<double>& values, int bins, const PlotConfig& config) {
  Range range;
  for (double v : values) range.add(v);
  if (range.empty() || bins <= 0) return plot_series({}, config);
  if (range.max - range.min < 1e-12) range.max = range.min + 1.0;
  std::vector<double> counts(static_cast<std::size_t>(bins), 0.0);
  const double width = (range.max - range.min) / bins;
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    const auto bin = std::min(bins - 1, static_cast<int>((v - range.min) / width));
    counts[static_cast<std::size_t>(bin)] += 1.0;
  }
  Range x{range.min, range.max};
  Range y{0.0, *std::max_element(counts.begin(), counts.end())};
  Canvas canvas(config, x, y);
  for (int b = 0; b < bins; ++b) {
    const cv::Point low = canvas.to_pixel(range.min + b * width, 0.0);
    const cv::Point high =
        canvas.to_pixel(range.min + (b + 1) * width, counts[static_cast<std::size_t>(b)]);
    cv::rectangle(canvas.image(), low, high, cv::Scalar(180, 120, 40), cv::FILLED);
    cv::rectangle(canvas.image(), low, high, kInk, 1);
  }
  return canvas.image();
}

}  // namespace zenea::mapping
