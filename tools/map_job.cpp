#include "tools/map_job.hpp"

#include <algorithm>
#include <optional>

#include "mapping/exporters.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/run_directory.hpp"
#include "tools/rosbag/run_bag.hpp"

namespace zenea::cli {

namespace fs = std::filesystem;

namespace {

/// An output folder inside the scan folder would be read back as scans (its map.ply, map.pcd).
void require_not_inside(const fs::path& output, const fs::path& folder) {
  const fs::path out = fs::weakly_canonical(fs::absolute(output));
  const fs::path in = fs::weakly_canonical(fs::absolute(folder));
  if (std::mismatch(in.begin(), in.end(), out.begin(), out.end()).first == in.end())
    throw InputError(out.string() + ": the output folder lies inside the scan folder " +
                     in.string() +
                     ", whose map.ply and map.pcd would be read as scans next "
                     "time; write elsewhere");
}

}  // namespace

mapping::MapperConfig named_mapper_config(const std::string& plane, const std::string& registration,
                                          const std::string& refine, mapping::MapperConfig base) {
  if (plane == "robust") {
    base.plane.method = mapping::PlaneMethod::kRobust;
  } else if (plane == "regional") {
    base.plane.method = mapping::PlaneMethod::kRegional;
  } else if (plane != "paper") {
    throw ConfigError("plane: '" + plane + "', expected paper, robust or regional");
  }
  if (registration == "odometry") {
    base.method = mapping::RegistrationMethod::kOdometry;
  } else if (registration != "harris") {
    throw ConfigError("registration: '" + registration + "', expected harris or odometry");
  }
  if (refine == "icp") {
    base.refine = mapping::RefineMethod::kIcp;
  } else if (refine != "none") {
    throw ConfigError("refine: '" + refine + "', expected none or icp");
  }
  return base;
}

void map_revolutions(RevolutionSource& source, mapping::Mapper& mapper, std::size_t max_revolutions,
                     const MapProgress& progress,
                     const std::function<void(const mapping::RevolutionResult&)>& mapped) {
  sensor::Revolution revolution;
  std::size_t count = 0;
  while ((max_revolutions == 0 || count < max_revolutions) && source.next(revolution)) {
    const auto& result = mapper.add(revolution);
    ++count;
    if (mapped) mapped(result);
    if (progress) progress(source.fraction(), count, source.unit());
  }
}

MapJobReport run_map_job(const MapJob& job, mapping::Mapper& mapper,
                         const MapJobCallbacks& callbacks) {
  const fs::path& input = job.input;
  const bool folder = fs::is_directory(input);
  if (!folder && !fs::is_regular_file(input))
    throw InputError(input.string() + ": no such capture, bag or scan folder");
  // The output folder is one transaction (docs/run-directories.md): staged beside it, renamed
  // into place once everything is written; never inside the input, nor holding it.
  sensor::require_outside(job.output, input, "the input");
  if (folder) require_not_inside(job.output, input);
  // An input of a zenea run directory: held against a simulate replacing it meanwhile, and
  // checked against its manifest (a folder of someone else's data is neither).
  const fs::path input_dir = folder ? input : fs::absolute(input).parent_path();
  std::optional<sensor::DirectoryReadLock> input_lock;
  if (fs::is_regular_file(input_dir / sensor::kManifestName)) input_lock.emplace(input_dir);
  if (!folder) sensor::verify_listed_file(input);
  RevolutionSource source(input, job.source);
  sensor::OutputDirectory output(job.output, job.force);
  if (callbacks.notice)
    for (const auto& notice : output.notices()) callbacks.notice(notice);
  // Memory that does not grow with the drive (docs/performance.md): the 2D and 3D maps' tiles
  // away from the vehicle spill into the staging directory (unnamed files, never in the
  // manifest), and each revolution's outputs are written as it is mapped.
  mapper.spill_global_map_into(output.staging());
  mapping::MapExport exports(output.staging(), mapper.config(), job.local_maps);
  MapJobReport report;
  map_revolutions(source, mapper, job.max_revolutions, callbacks.progress,
                  [&](const mapping::RevolutionResult& result) {
                    exports.add(result, mapper.last_local_maps());
                    if (result.failure.empty()) return;
                    if (report.flagged_lines.size() < MapJobReport::kReportedFlagged)
                      report.flagged_lines.push_back("revolution " + std::to_string(result.index) +
                                                     ": " + result.failure);
                  });
  if (callbacks.notice)
    for (const auto& warning : source.warnings()) callbacks.notice("warning: " + warning);
  if (exports.revolutions() == 0)
    throw InputError(input.string() + ": no complete revolution to map (empty capture?)");
  if (mapper.global_map().revolutions() == 0) {
    const std::string& first_failure = exports.first_failure();
    throw InputError(input.string() + ": nothing mapped: none of its " +
                     std::to_string(exports.revolutions()) +
                     " revolutions could be placed in the map" +
                     (first_failure.empty() ? "" : " (the first: " + first_failure + ")"));
  }

  exports.finish(mapper.global_map());
  rosbag::BagWriter bag(output.staging() / "trajectory.bag");
  rosbag::write_mapped_trajectory(exports.trajectory(), bag);
  bag.close();
  output.commit({{"command", "zenea map"}, {"input", fs::absolute(input).string()}});
  report.revolutions = exports.revolutions();
  report.flagged = exports.flagged();
  report.last_T_map_plane = exports.last_T_map_plane();
  report.stage_totals = mapping::stage_totals(exports.stage_sums());
  return report;
}

}  // namespace zenea::cli
