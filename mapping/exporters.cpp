#include "mapping/exporters.hpp"

#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/point_cloud_io.hpp"

namespace zenea::mapping {
namespace {

double degrees(double radians) { return radians * 180.0 / std::numbers::pi; }

nlohmann::json to_json(const Transform2d& T) {
  return {{"x_m", T.x_m}, {"y_m", T.y_m}, {"yaw_deg", degrees(T.yaw_rad)}};
}

nlohmann::json to_json(const StageTimes& t) {
  return {{"deskew_s", t.deskew_s},
          {"plane_s", t.plane_s},
          {"segmentation_s", t.segmentation_s},
          {"grids_s", t.grids_s},
          {"registration_s", t.registration_s},
          {"refinement_s", t.refinement_s},
          {"global_map_s", t.global_map_s},
          {"total_s", t.total_s}};
}

const char* plane_method_name(PlaneMethod method) {
  switch (method) {
    case PlaneMethod::kPaper:
      return "paper";
    case PlaneMethod::kRobust:
      return "robust";
    case PlaneMethod::kRegional:
      return "regional";
  }
  return "?";
}

/// Registration health (docs/mapping.md, "summary.json"): "failed" when the revolution was not
/// placed by registration (no plane, or registration and refinement failed: its pose is the
/// motion model's guess); "degenerate" when the odometry's geometry left directions free (they
/// kept the prediction); else "ok".
const char* health(const RevolutionResult& r) {
  if (!r.registered) return "failed";
  return r.odometry.degenerate.empty() ? "ok" : "degenerate";
}

nlohmann::json degenerate_directions(const OdometryResult& odometry) {
  nlohmann::json directions = nlohmann::json::array();
  for (const auto& d : odometry.degenerate) {
    directions.push_back(
        {{"name", d.name()},
         {"kind", d.rotation ? "rotation" : "translation"},
         {"direction_world", {d.direction_world.x(), d.direction_world.y(), d.direction_world.z()}},
         {"constraint_points", d.points}});
  }
  return directions;
}

nlohmann::json to_json(const OdometryResult& o) {
  return {{"registered", o.registered},
          {"across_gap", o.across_gap},
          {"new_segment", o.new_segment},
          {"samples", o.samples},
          {"correspondences", o.correspondences},
          {"iterations", o.iterations},
          {"rms_m", o.rms_m},
          {"threshold_m", o.threshold_m},
          {"model_error_m", o.model_error_m},
          {"constraint_points", o.constraint_points},
          {"failure", o.failure}};
}

const char* method_name(RegistrationMethod method) {
  return method == RegistrationMethod::kHarris ? "harris" : "odometry";
}

}  // namespace

void write_png(const cv::Mat& image, const std::filesystem::path& path) {
  std::vector<unsigned char> bytes;
  if (image.empty() || !cv::imencode(".png", image, bytes)) {
    throw InputError(path.string() + ": cannot encode an empty or unsupported image as PNG");
  }
  sensor::write_file_atomically(path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  });
}

cv::Mat binary_map_image(const LocalMaps& maps) {
  cv::Mat image(maps.binary.size(), CV_8U, cv::Scalar(255));
  image.setTo(0, maps.binary > 0);
  return image;
}

// Images of the whole canvas are made from its cells tile by tile, one byte (or three) a cell:
// never a layer of 32-bit counts or probabilities of the whole drive's extent.
cv::Mat occupancy_image(const GlobalMap& map) {
  cv::Mat image(map.rows(), map.cols(), CV_8U, cv::Scalar(205));
  map.for_each_cell([&](int row, int col, const CanvasCell& cell) {
    if (cell.seen <= 0) return;
    const float v = float(cell.hits) / float(cell.seen);
    image.at<std::uint8_t>(row, col) = cv::saturate_cast<std::uint8_t>(254.0 * (1.0 - v));
  });
  return image;
}

cv::Mat trajectory_image(const GlobalMap& map, const std::vector<Transform2d>& T_map_plane) {
  cv::Mat image = cv::Mat::zeros(map.rows(), map.cols(), CV_8UC3);
  map.for_each_cell([&](int row, int col, const CanvasCell& cell) {
    auto& pixel = image.at<cv::Vec3b>(row, col);
    if (cell.seen > 0 && float(cell.hits) / float(cell.seen) > 0.65f) {
      pixel = {255, 128, 0};  // obstacles in blue
    } else if (cell.intensity_seen > 0) {
      const auto mean =
          cv::saturate_cast<std::uint8_t>(cell.intensity_sum / float(cell.intensity_seen));
      pixel = {mean, mean, mean};
    }
  });
  const Eigen::Affine2d cell_from_metres = map.metres_from_cell().inverse();
  std::vector<cv::Point> positions;
  for (const auto& T : T_map_plane) {
    const Eigen::Vector2d cell = cell_from_metres * Eigen::Vector2d(T.x_m, T.y_m);
    positions.emplace_back(int(std::lround(cell.x())), int(std::lround(cell.y())));
  }
  if (positions.size() >= 2) {
    cv::polylines(image, positions, false, cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
  }
  for (const auto& position : positions) {
    cv::circle(image, position, 3, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  return image;
}

OccupancyRaster to_occupancy_raster(const GlobalMap& map, double occupied_thresh,
                                    double free_thresh) {
  // The canvas is a top view with X' up and Y' left; map_server's image has x to the right
  // and y up (row 0 = largest y), so the canvas turns 90 degrees clockwise:
  // raster(r, c) = canvas(rows - 1 - c, r), i.e. canvas (row, col) -> raster (col, rows - 1 - row).
  OccupancyRaster raster;
  if (map.rows() > 0 && map.cols() > 0) {
    raster.cells = cv::Mat(map.cols(), map.rows(), CV_8U, cv::Scalar(kUnknown));
    map.for_each_cell([&](int row, int col, const CanvasCell& cell) {
      if (cell.seen <= 0) return;
      const float v = float(cell.hits) / float(cell.seen);
      raster.cells.at<std::uint8_t>(col, map.rows() - 1 - row) = v > occupied_thresh ? kOccupied
                                                                 : v < free_thresh   ? kFree
                                                                                     : kUnknown;
    });
  }
  raster.resolution_m = map.cell_size_m();
  raster.origin_m = {map.top_x_m() - map.rows() * map.cell_size_m(),
                     map.left_y_m() - map.cols() * map.cell_size_m()};
  return raster;
}

void write_global_cloud(const GlobalMap& map, const std::filesystem::path& path) {
  // Point by point from the map (whose tiles may be spilled), never a copy of it.
  const sensor::PointSource source = [&](const std::function<void(const sensor::Point&)>& emit) {
    map.for_each_point([&](const MapPoint& p) {
      sensor::Point point;
      point.x_m = p.p_world.x();
      point.y_m = p.p_world.y();
      point.z_m = p.p_world.z();
      point.intensity = p.intensity;
      emit(point);
    });
  };
  // Voxel centroids: no one return's ring or stamp.
  const sensor::CloudContent content{.frame = "world frame (the first revolution's sensor frame)",
                                     .ring_and_stamp = false};
  auto ply = path;
  auto pcd = path;
  sensor::write_ply(map.point_count(), source, ply.replace_extension(".ply"), content);
  sensor::write_pcd(map.point_count(), source, pcd.replace_extension(".pcd"), 0.0, content);
}

std::vector<std::pair<std::string, double>> stage_totals(const StageTimes& sum) {
  return {{"motion compensation", sum.deskew_s}, {"ground plane", sum.plane_s},
          {"segmentation", sum.segmentation_s},  {"local maps", sum.grids_s},
          {"registration", sum.registration_s},  {"refinement", sum.refinement_s},
          {"global map", sum.global_map_s},      {"total", sum.total_s}};
}

namespace {

void add_times(StageTimes& sum, const StageTimes& t) {
  sum.deskew_s += t.deskew_s;
  sum.plane_s += t.plane_s;
  sum.segmentation_s += t.segmentation_s;
  sum.grids_s += t.grids_s;
  sum.registration_s += t.registration_s;
  sum.refinement_s += t.refinement_s;
  sum.global_map_s += t.global_map_s;
  sum.total_s += t.total_s;
}

}  // namespace

std::vector<std::pair<std::string, double>> stage_totals(
    const std::vector<RevolutionResult>& results) {
  StageTimes sum;
  for (const auto& r : results) add_times(sum, r.times);
  return stage_totals(sum);
}

namespace {

nlohmann::json revolution_json(const RevolutionResult& r, const MapperConfig& config) {
  const Eigen::Vector3d t = r.T_world_sensor.translation();
  return {
      {"index", r.index},
      {"stamp_s", r.stamp_s},
      {"points", r.points},
      {"plane",
       {{"valid", r.plane.valid},
        {"method", plane_method_name(config.plane.method)},
        {"theta_deg", degrees(r.plane.theta_rad)},
        {"phi_deg", degrees(r.plane.phi_rad)},
        {"h_m", r.plane.height_m},
        {"residual", r.plane.residual},
        {"support", r.plane.support},
        {"normal_sensor",
         {r.plane.normal_sensor.x(), r.plane.normal_sensor.y(), r.plane.normal_sensor.z()}},
        {"failure", r.plane.failure}}},
      {"ground_points", r.ground_points},
      {"registration",
       {{"ok", r.registration.ok},
        {"corners_previous", r.registration.corners_previous},
        {"corners_current", r.registration.corners_current},
        {"matches", r.registration.matches},
        {"inliers", r.registration.inliers},
        {"rms_m", r.registration.rms_m},
        {"failure", r.registration.failure},
        {"T_previous_current", to_json(r.registration.T_previous_current)}}},
      {"icp",
       {{"ok", r.icp.ok},
        {"iterations", r.icp.iterations},
        {"correspondences", r.icp.correspondences},
        {"rms_m", r.icp.rms_m},
        {"failure", r.icp.failure}}},
      {"odometry", to_json(r.odometry)},
      {"first", r.first},
      {"registered", r.registered},
      {"in_global_map", r.in_global_map},
      {"failure", r.failure},
      {"health", health(r)},
      {"degenerate_directions", degenerate_directions(r.odometry)},
      {"T_reference_current", to_json(r.T_reference_current)},
      {"T_reference_predicted", to_json(r.T_reference_predicted)},
      {"T_map_plane", to_json(r.T_map_plane)},
      {"position_world_m", {t.x(), t.y(), t.z()}},
      {"times", to_json(r.times)},
  };
}

// `value` as nlohmann's dump(2) writes it `depth` levels down: every line after the first
// indented by two spaces more per level (JSON strings hold no raw newline).
std::string nested_dump(const nlohmann::json& value, int depth) {
  std::string text = value.dump(2);
  const std::string indent(std::size_t(2 * depth), ' ');
  for (std::size_t at = text.find('\n'); at != std::string::npos; at = text.find('\n', at + 1))
    text.insert(at + 1, indent);
  return text;
}

}  // namespace

void write_summary_json(const Mapper& mapper, const std::filesystem::path& path) {
  const auto folder = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  MapExport summary(folder, mapper.config(), false);
  for (const auto& result : mapper.results()) summary.add(result, {});
  summary.write_summary(mapper.global_map(), path);
}

void write_local_maps(const LocalMaps& maps, std::uint64_t index,
                      const std::filesystem::path& folder) {
  std::filesystem::create_directories(folder / "local");
  std::ostringstream stem;
  stem << std::setw(6) << std::setfill('0') << index;
  write_png(binary_map_image(maps), folder / "local" / (stem.str() + "_bi.png"));
  write_png(maps.intensity, folder / "local" / (stem.str() + "_int.png"));
}

void export_all(const Mapper& mapper, const std::filesystem::path& folder) {
  std::filesystem::create_directories(folder);
  const auto& local = mapper.local_maps();
  MapExport out(folder, mapper.config(), !local.empty());
  const auto& results = mapper.results();
  for (std::size_t k = 0; k < results.size(); ++k)
    out.add(results[k], k < local.size() ? local[k] : LocalMaps{});
  out.finish(mapper.global_map());
}

MapExport::MapExport(const std::filesystem::path& folder, const MapperConfig& config,
                     bool local_maps)
    : folder_(folder),
      config_(config),
      local_maps_(local_maps),
      revolutions_json_(folder, "summary.json's revolutions as they are mapped") {}

void MapExport::add(const RevolutionResult& result, const LocalMaps& local) {
  if (local_maps_) write_local_maps(local, result.index, folder_);
  // The "revolutions" array of dump(2), one revolution's JSON at a time: the same bytes as
  // dump(2) of the whole, without holding the whole drive's tree.
  const std::string entry = (revolutions_ == 0 ? "[\n    " : ",\n    ") +
                            nested_dump(revolution_json(result, config_), 2);
  revolutions_json_.append(entry.data(), entry.size());
  if (revolutions_ == 0) first_failure_ = result.failure;
  ++revolutions_;
  registered_steps_ += result.registered && !result.first ? 1 : 0;
  flagged_ += result.failure.empty() ? 0 : 1;
  add_times(stage_sums_, result.times);
  trajectory_.append({result.stamp_s, result.T_world_sensor});
  T_map_plane_.push_back(result.T_map_plane);
}

void MapExport::finish(const GlobalMap& map) const {
  if (!map.empty()) {
    write_png(occupancy_image(map), folder_ / "global_occupancy.png");
    write_png(map.intensity(), folder_ / "global_intensity.png");
    write_png(trajectory_image(map, T_map_plane_), folder_ / "trajectory.png");
    write_map_server(to_occupancy_raster(map), folder_ / "map.yaml");
    write_global_cloud(map, folder_ / "map.ply");
  }
  sensor::write_kitti_poses(trajectory_, folder_ / "trajectory_kitti.txt");
  sensor::write_tum_poses(trajectory_, folder_ / "trajectory_tum.txt");
  write_summary(map, folder_ / "summary.json");
}

void MapExport::write_summary(const GlobalMap& map, const std::filesystem::path& path) const {
  nlohmann::json config_json = {
      {"plane_method", plane_method_name(config_.plane.method)},
      {"registration", method_name(config_.method)},
      {"refine", config_.refine == RefineMethod::kIcp ? "icp" : "none"},
      {"motion_compensation", config_.motion_compensation},
      {"cell_size_m", config_.grids.half_extent_m * 2.0 / config_.grids.cells_x},
      {"half_extent_m", config_.grids.half_extent_m},
      {"tau", config_.grids.tau},
  };
  // What a variant of the paper's method changes (docs/mapping.md, "Named variants"), only where
  // something is changed: the paper's own summary stays as it was.
  const RegistrationConfig paper_registration;
  const auto& registration = config_.registration;
  nlohmann::json variant = nlohmann::json::object();
  if (config_.method == RegistrationMethod::kHarris) {
    if (registration.rotation_search_deg > 0.0) {
      variant["rotation_search_deg"] = registration.rotation_search_deg;
      variant["rotation_step_deg"] = registration.rotation_step_deg;
    }
    if (registration.inlier_tolerance_m != paper_registration.inlier_tolerance_m)
      variant["inlier_tolerance_m"] = registration.inlier_tolerance_m;
    if (config_.reference_revolutions != MapperConfig{}.reference_revolutions)
      variant["reference_revolutions"] = config_.reference_revolutions;
  }
  if (config_.grids.intensity_uses_ground_points != LocalMapConfig{}.intensity_uses_ground_points)
    variant["intensity_points"] = config_.grids.intensity_uses_ground_points ? "all" : "obstacles";
  if (!variant.empty()) config_json["variant"] = variant;
  const nlohmann::json totals = {{"revolutions", revolutions_},
                                 {"registered_steps", registered_steps_},
                                 {"flagged", int(flagged_)},
                                 {"global_map_revolutions", map.revolutions()},
                                 {"global_cloud_points", map.point_count()}};
  nlohmann::json stages;
  for (const auto& [name, seconds] : stage_totals(stage_sums_)) stages[name] = seconds;
  // The object's keys in nlohmann's (sorted) order: the same bytes as dump(2) of the whole.
  sensor::write_file_atomically(path, [&](std::ostream& out) {
    out << "{\n  \"config\": " << nested_dump(config_json, 1) << ",\n  \"revolutions\": ";
    if (revolutions_ == 0) out << "[]";
    std::vector<char> block(1 << 16);
    for (std::uint64_t done = 0; done < revolutions_json_.size();) {
      const std::size_t n =
          std::size_t(std::min<std::uint64_t>(block.size(), revolutions_json_.size() - done));
      revolutions_json_.read_at(done, block.data(), n);
      out.write(block.data(), std::streamsize(n));
      done += n;
    }
    if (revolutions_ > 0) out << "\n  ]";
    out << ",\n  \"stage_totals_s\": " << nested_dump(stages, 1)
        << ",\n  \"totals\": " << nested_dump(totals, 1) << "\n}\n";
  });
}

}  // namespace zenea::mapping
