#pragma once
// `zenea map INPUT -o DIR` as a library call, for the command line and the Python package
// alike: the input read by RevolutionSource, the map folder written as one transaction
// (docs/run-directories.md) with the mapper's exports and trajectory.bag (docs/rosbag.md).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "mapping/mapper.hpp"
#include "tools/revolution_source.hpp"

namespace zenea::cli {

struct MapJob {
  std::filesystem::path input, output;
  RevolutionSourceConfig source;
  std::size_t max_revolutions = 0;  // 0 = all
  bool force = false;               // replace an existing map folder (one zenea wrote)
  bool local_maps = false;          // write every revolution's local/<index>_bi.png, _int.png
};

/// What a map job did, for the command line (the rest is in the folder's summary.json).
struct MapJobReport {
  std::size_t revolutions = 0;
  std::size_t flagged = 0;
  /// "revolution N: reason" of the first kReportedFlagged flagged revolutions.
  std::vector<std::string> flagged_lines;
  static constexpr std::size_t kReportedFlagged = 100;
  mapping::Transform2d last_T_map_plane;
  std::vector<std::pair<std::string, double>> stage_totals;
};

/// After each revolution: the fraction of the input read, the revolutions mapped, and what one
/// is called in this input (RevolutionSource::unit).
using MapProgress =
    std::function<void(double fraction, std::uint64_t revolutions, const char* unit)>;

struct MapJobCallbacks {
  MapProgress progress;
  /// A line for the user: what an interrupted run left and was removed, what was salvaged.
  std::function<void(const std::string& line)> notice;
};

/// The mapper configuration `zenea map --plane P --registration R --refine F` names:
/// plane paper|robust|regional, registration harris|odometry, refine none|icp; throws
/// ConfigError naming an unknown one. The rest stays at `base`'s values.
mapping::MapperConfig named_mapper_config(const std::string& plane, const std::string& registration,
                                          const std::string& refine,
                                          mapping::MapperConfig base = {});

/// Maps `job.input` with `mapper` into the folder `job.output`. Nothing is written when
/// anything fails: throws InputError naming the input when it holds no revolution or none could
/// be placed (the first one's reason), when the output lies inside the input folder (its map.ply
/// would be read back as a scan) or holds the input, or when the input's run directory does not
/// match its manifest. Each revolution's outputs are written as it is mapped
/// (mapping::MapExport): with config.keep_results = false the memory does not grow with them.
MapJobReport run_map_job(const MapJob& job, mapping::Mapper& mapper,
                         const MapJobCallbacks& callbacks = {});

/// Every revolution of `source` (up to `max_revolutions`, 0 = all) added to `mapper`, each
/// result then given to `mapped`.
void map_revolutions(RevolutionSource& source, mapping::Mapper& mapper,
                     std::size_t max_revolutions = 0, const MapProgress& progress = {},
                     const std::function<void(const mapping::RevolutionResult&)>& mapped = {});

}  // namespace zenea::cli
