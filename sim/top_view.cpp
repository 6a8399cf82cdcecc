#include "sim/top_view.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::sim {
namespace {

cv::Scalar class_colour(scenes::SemanticClass semantic, double reflectivity) {
  using scenes::SemanticClass;
  const double shade = 0.5 + 0.5 * std::clamp(reflectivity, 0.0, 1.0);
  cv::Scalar bgr;
  switch (semantic) {
    case SemanticClass::kGround:
      bgr = {200, 200, 200};
      break;
    case SemanticClass::kBuilding:
      bgr = {90, 120, 170};
      break;
    case SemanticClass::kVegetation:
      bgr = {60, 160, 60};
      break;
    case SemanticClass::kVehicle:
      bgr = {200, 110, 40};
      break;
    case SemanticClass::kPedestrian:
      bgr = {200, 60, 200};
      break;
    case SemanticClass::kStreetFurniture:
      bgr = {40, 40, 40};
      break;
    default:
      bgr = {120, 120, 120};
      break;
  }
  return bgr * shade;
}

struct Flat {
  std::array<cv::Point, 3> corners;
  double top_z = 0.0;
  cv::Scalar colour;
};

}  // namespace

void TopViewConfig::validate() const {
  if (!(resolution_m >= 0.02 && resolution_m <= 5))
    throw ConfigError("top_view.resolution_m: must be in [0.02, 5] m");
  if (!(margin_m >= 0 && margin_m <= 100))
    throw ConfigError("top_view.margin_m: must be in [0, 100] m");
}

TopViewFrame top_view_frame(const scenes::Scene& scene, const DrivePath& route,
                            const TopViewConfig& config) {
  config.validate();
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  std::size_t triangles = 0;
  for (const auto& instance : scene.instances) {
    const auto& mesh = scene.meshes.at(instance.mesh);
    for (const auto& t : mesh.triangles) {
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d v = instance.T_world_mesh * mesh.vertices_m.at(t[k]).cast<double>();
        lo = lo.cwiseMin(v.head<2>());
        hi = hi.cwiseMax(v.head<2>());
      }
      ++triangles;
    }
  }
  for (const auto& p : route.points_m) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (triangles == 0) throw InputError("top view: the scene has no triangles");
  TopViewFrame frame;
  frame.lo_m = lo.array() - config.margin_m;
  frame.hi_m = hi.array() + config.margin_m;
  const double res = config.resolution_m;
  frame.width_px = static_cast<int>(std::ceil((frame.hi_m.x() - frame.lo_m.x()) / res));
  frame.height_px = static_cast<int>(std::ceil((frame.hi_m.y() - frame.lo_m.y()) / res));
  return frame;
}

std::string top_view_size_problem(const TopViewFrame& frame, const TopViewConfig& config) {
  char text[400];
  const double needed_m =
      config.resolution_m * std::sqrt(frame.megapixels() / kTopViewMaxMegapixels);
  std::snprintf(text, sizeof text,
                "the top view of %.0f m x %.0f m at %g m per pixel would be %.0f Mpixel, more "
                "than %.0f: make it at least %.2f m",
                frame.hi_m.x() - frame.lo_m.x(), frame.hi_m.y() - frame.lo_m.y(),
                config.resolution_m, frame.megapixels(), kTopViewMaxMegapixels,
                std::ceil(needed_m * 100) / 100);
  return text;
}

void write_top_view(const scenes::Scene& scene, const DrivePath& route, const DriveResult& drive,
                    const TopViewConfig& config, const std::filesystem::path& png_path) {
  const TopViewFrame frame = top_view_frame(scene, route, config);
  if (frame.megapixels() > kTopViewMaxMegapixels)
    throw ConfigError("top_view.resolution_m: " + top_view_size_problem(frame, config));
  const Eigen::Vector2d lo = frame.lo_m, hi = frame.hi_m;
  const double res = config.resolution_m;
  const int width = frame.width_px, height = frame.height_px;
  std::vector<std::array<Eigen::Vector3d, 3>> world;
  std::vector<cv::Scalar> colours;
  for (const auto& instance : scene.instances) {
    const auto& mesh = scene.meshes.at(instance.mesh);
    const auto semantic = instance.object < scene.objects.size()
                              ? scene.objects[instance.object].semantic
                              : scenes::SemanticClass::kOther;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      std::array<Eigen::Vector3d, 3> v;
      for (int k = 0; k < 3; ++k)
        v[k] = instance.T_world_mesh * mesh.vertices_m.at(mesh.triangles[t][k]).cast<double>();
      world.push_back(v);
      const auto material = t < mesh.material_of_triangle.size() ? mesh.material_of_triangle[t] : 0;
      const double reflectivity =
          material < scene.materials.size() ? scene.materials[material].reflectivity_905nm : 0.3;
      colours.push_back(class_colour(semantic, reflectivity));
    }
  }
  auto pixel = [&](const Eigen::Vector2d& p) {
    return cv::Point(static_cast<int>(std::floor((p.x() - lo.x()) / res)),
                     static_cast<int>(std::floor((hi.y() - p.y()) / res)));
  };
  std::vector<Flat> flats;
  flats.reserve(world.size());
  for (std::size_t i = 0; i < world.size(); ++i) {
    const auto& v = world[i];
    flats.push_back({{pixel(v[0].head<2>()), pixel(v[1].head<2>()), pixel(v[2].head<2>())},
                     std::max({v[0].z(), v[1].z(), v[2].z()}),
                     colours[i]});
  }
  std::stable_sort(flats.begin(), flats.end(),
                   [](const Flat& a, const Flat& b) { return a.top_z < b.top_z; });
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  for (const auto& f : flats) cv::fillConvexPoly(image, f.corners.data(), 3, f.colour, cv::LINE_8);

  const int thickness = std::max(1, static_cast<int>(0.25 / res));
  std::vector<cv::Point> line;
  for (const auto& p : route.points_m) line.push_back(pixel(p));
  cv::polylines(image, line, route.closed, cv::Scalar(0, 220, 255), thickness, cv::LINE_AA);
  line.clear();
  for (const auto& pose : drive.vehicle.poses())
    line.push_back(pixel(pose.T_world_vehicle.translation().head<2>()));
  cv::polylines(image, line, false, cv::Scalar(0, 0, 230), std::max(1, thickness / 2), cv::LINE_AA);
  for (const auto& stop : drive.stops)
    cv::circle(image, pixel(stop.T_world_vehicle.translation().head<2>()), 2 * thickness,
               cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);

  std::vector<unsigned char> bytes;
  if (!cv::imencode(".png", image, bytes))
    throw InputError(png_path.string() + ": PNG encoding failed");
  sensor::write_file_atomically(png_path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  });
}

}  // namespace zenea::sim
