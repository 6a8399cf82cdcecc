#include "scenes/texture_reflectivity.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <queue>

namespace zenea::scenes {
namespace {

/// sRGB 8-bit code -> linear intensity (IEC 61966-2-1).
const std::array<double, 256>& srgb_to_linear() {
  static const std::array<double, 256> table = [] {
    std::array<double, 256> t{};
    for (int i = 0; i < 256; ++i) {
      const double c = i / 255.0;
      t[static_cast<std::size_t>(i)] =
          c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
    }
    return t;
  }();
  return table;
}

/// BGR(A) 8-bit image -> linear luminance (Rec. 709 weights), CV_32F.
cv::Mat luminance_of(const cv::Mat& bgr) {
  const auto& linear = srgb_to_linear();
  cv::Mat out(bgr.rows, bgr.cols, CV_32F);
  const int channels = bgr.channels();
  for (int r = 0; r < bgr.rows; ++r) {
    const std::uint8_t* in = bgr.ptr<std::uint8_t>(r);
    float* row = out.ptr<float>(r);
    for (int c = 0; c < bgr.cols; ++c, in += channels)
      row[c] = static_cast<float>(0.0722 * linear[in[0]] + 0.7152 * linear[in[1]] +
                                  0.2126 * linear[in[2]]);
  }
  return out;
}

using Position = std::array<float, 3>;
using EdgeKey = std::pair<Position, Position>;

Position position_of(const Eigen::Vector3f& v) { return {v.x(), v.y(), v.z()}; }

EdgeKey edge_key(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const Position pa = position_of(a), pb = position_of(b);
  return pa < pb ? EdgeKey{pa, pb} : EdgeKey{pb, pa};
}

double edge_length(const EdgeKey& key) {
  return std::sqrt(std::pow(double(key.first[0]) - key.second[0], 2) +
                   std::pow(double(key.first[1]) - key.second[1], 2) +
                   std::pow(double(key.first[2]) - key.second[2], 2));
}

}  // namespace

struct LuminanceTexture::Pyramid {
  std::vector<cv::Mat> levels;  // CV_32F, level 0 the full image, each half the previous
};

LuminanceTexture::LuminanceTexture(std::unique_ptr<Pyramid> pyramid)
    : pyramid_(std::move(pyramid)) {
  mean_ = cv::mean(pyramid_->levels.front())[0];
}
LuminanceTexture::LuminanceTexture(LuminanceTexture&&) noexcept = default;
LuminanceTexture& LuminanceTexture::operator=(LuminanceTexture&&) noexcept = default;
LuminanceTexture::~LuminanceTexture() = default;

namespace {
std::unique_ptr<LuminanceTexture::Pyramid> pyramid_of(const cv::Mat& bgr);
}

std::optional<LuminanceTexture> LuminanceTexture::from_file(const std::filesystem::path& path) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) return std::nullopt;
  const cv::Mat image = cv::imread(path.string(), cv::IMREAD_COLOR);
  if (image.empty()) return std::nullopt;
  return LuminanceTexture(pyramid_of(image));
}

std::optional<LuminanceTexture> LuminanceTexture::from_encoded(
    std::span<const std::uint8_t> bytes) {
  const cv::Mat encoded(1, static_cast<int>(bytes.size()), CV_8U,
                        const_cast<std::uint8_t*>(bytes.data()));
  const cv::Mat image = cv::imdecode(encoded, cv::IMREAD_COLOR);
  if (image.empty()) return std::nullopt;
  return LuminanceTexture(pyramid_of(image));
}

LuminanceTexture LuminanceTexture::from_bgra(int width, int height, const std::uint8_t* texels) {
  const cv::Mat image(height, width, CV_8UC4, const_cast<std::uint8_t*>(texels));
  return LuminanceTexture(pyramid_of(image));
}

namespace {
std::unique_ptr<LuminanceTexture::Pyramid> pyramid_of(const cv::Mat& bgr) {
  auto pyramid = std::make_unique<LuminanceTexture::Pyramid>();
  pyramid->levels.push_back(luminance_of(bgr));
  while (pyramid->levels.back().cols > 1 && pyramid->levels.back().rows > 1) {
    cv::Mat next;
    cv::resize(pyramid->levels.back(), next,
               cv::Size(std::max(1, pyramid->levels.back().cols / 2),
                        std::max(1, pyramid->levels.back().rows / 2)),
               0, 0, cv::INTER_AREA);  // the mean of each 2x2 block
    pyramid->levels.push_back(next);
  }
  return pyramid;
}
}  // namespace

double LuminanceTexture::mean_over(const std::array<Eigen::Vector2d, 3>& uv) const {
  const cv::Mat& full = pyramid_->levels.front();
  // The footprint's size in texels picks the level whose texels are about half of it.
  Eigen::Vector2d lo = uv[0], hi = uv[0];
  for (const auto& p : uv) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double extent = std::max((hi.x() - lo.x()) * full.cols, (hi.y() - lo.y()) * full.rows);
  const int level = std::clamp(static_cast<int>(std::floor(std::log2(std::max(1.0, extent / 2)))),
                               0, static_cast<int>(pyramid_->levels.size()) - 1);
  const cv::Mat& image = pyramid_->levels[static_cast<std::size_t>(level)];
  const auto texel = [&](int x, int y) {
    x = ((x % image.cols) + image.cols) % image.cols;
    y = ((y % image.rows) + image.rows) % image.rows;
    return static_cast<double>(image.at<float>(y, x));
  };
  const auto sample = [&](const Eigen::Vector2d& p) {  // bilinear, repeating
    const double x = p.x() * image.cols - 0.5, y = (1.0 - p.y()) * image.rows - 0.5;
    const double fx = std::floor(x), fy = std::floor(y);
    const double ax = x - fx, ay = y - fy;
    const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
    return (1 - ay) * ((1 - ax) * texel(ix, iy) + ax * texel(ix + 1, iy)) +
           ay * ((1 - ax) * texel(ix, iy + 1) + ax * texel(ix + 1, iy + 1));
  };
  // The centroid and three points halfway to the corners.
  const Eigen::Vector2d centre = (uv[0] + uv[1] + uv[2]) / 3;
  double sum = sample(centre);
  for (const auto& corner : uv) sum += sample((centre + corner) / 2);
  return sum / 4;
}

double srgb_luminance(double red, double green, double blue) {
  const auto& linear = srgb_to_linear();
  const auto code = [&](double v) {
    return linear[static_cast<std::size_t>(std::clamp(std::lround(v * 255), 0L, 255L))];
  };
  return 0.2126 * code(red) + 0.7152 * code(green) + 0.0722 * code(blue);
}

bool refine_longest_edges(TexturedMesh& mesh, double max_edge_m, std::size_t max_triangles) {
  std::map<EdgeKey, std::vector<std::size_t>> triangles_of;
  std::priority_queue<std::pair<double, EdgeKey>> longest;
  const auto add_edges = [&](std::size_t t) {
    const auto& tri = mesh.triangles[t];
    for (int e = 0; e < 3; ++e) {
      const EdgeKey key = edge_key(mesh.vertices_m[static_cast<std::size_t>(tri[e])],
                                   mesh.vertices_m[static_cast<std::size_t>(tri[(e + 1) % 3])]);
      auto& list = triangles_of[key];
      if (list.empty()) longest.emplace(edge_length(key), key);
      list.push_back(t);
    }
  };
  const auto remove_edges = [&](std::size_t t) {
    const auto& tri = mesh.triangles[t];
    for (int e = 0; e < 3; ++e) {
      const EdgeKey key = edge_key(mesh.vertices_m[static_cast<std::size_t>(tri[e])],
                                   mesh.vertices_m[static_cast<std::size_t>(tri[(e + 1) % 3])]);
      auto& list = triangles_of[key];
      list.erase(std::remove(list.begin(), list.end(), t), list.end());
    }
  };
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) add_edges(t);
  while (!longest.empty() && longest.top().first > max_edge_m) {
    if (mesh.triangles.size() >= max_triangles) return false;
    const EdgeKey key = longest.top().second;
    longest.pop();
    const auto found = triangles_of.find(key);
    if (found == triangles_of.end() || found->second.empty()) continue;  // already split
    const std::vector<std::size_t> sharing = found->second;
    // The midpoint from the canonical order of the ends: the same bits on both sides.
    const Eigen::Vector3f mid =
        0.5f * (Eigen::Vector3f(key.first[0], key.first[1], key.first[2]) +
                Eigen::Vector3f(key.second[0], key.second[1], key.second[2]));
    std::map<std::pair<int, int>, int> midpoint_of;  // per (end, end) vertex pair: its own uv
    for (const std::size_t t : sharing) {
      remove_edges(t);
      Eigen::Vector3i tri = mesh.triangles[t];
      while (edge_key(mesh.vertices_m[static_cast<std::size_t>(tri[0])],
                      mesh.vertices_m[static_cast<std::size_t>(tri[1])]) != key)
        tri = Eigen::Vector3i(tri[1], tri[2], tri[0]);  // the split edge first, winding kept
      const auto ends = std::minmax(tri[0], tri[1]);
      auto [it, inserted] = midpoint_of.emplace(ends, static_cast<int>(mesh.vertices_m.size()));
      if (inserted) {
        mesh.vertices_m.push_back(mid);
        mesh.uv.push_back(0.5 * (mesh.uv[static_cast<std::size_t>(tri[0])] +
                                 mesh.uv[static_cast<std::size_t>(tri[1])]));
      }
      const int m = it->second;
      mesh.triangles[t] = Eigen::Vector3i(tri[0], m, tri[2]);
      mesh.triangles.emplace_back(m, tri[1], tri[2]);
      add_edges(t);
      add_edges(mesh.triangles.size() - 1);
    }
    triangles_of.erase(key);
  }
  return true;
}

}  // namespace zenea::scenes
