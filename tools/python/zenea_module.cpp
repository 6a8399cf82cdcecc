// The Python package `zenea` (docs/python.md): numpy arrays in and out of the
// library calls the command line makes: RevolutionSource (what `zenea map`
// reads), sim::run_scenario (`zenea simulate`), run_map_job and map_revolutions
// (`zenea map`), evaluate_and_report (`zenea eval`).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <optional>
#include <string>

#include "mapping/mapper.hpp"
#include "sensor_model/errors.hpp"
#include "sim/scenario.hpp"
#include "tools/evaluation/report.hpp"
#include "tools/map_job.hpp"
#include "tools/revolution_source.hpp"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace zenea::python {
namespace {

template <typename T>
py::array_t<T> column(const std::vector<sensor::Point>& points, auto value) {
  py::array_t<T> array(static_cast<py::ssize_t>(points.size()));
  auto out = array.template mutable_unchecked<1>();
  for (std::size_t k = 0; k < points.size(); ++k) out(py::ssize_t(k)) = value(points[k]);
  return array;
}

/// One revolution as a dict of numpy arrays: x y z intensity (float32, metres
/// and 0..255), ring (uint16, 65535 = unknown), time (float64, seconds after
/// start_stamp_s), and its stamps.
py::dict to_python(const sensor::Revolution& revolution) {
  const auto& p = revolution.points;
  py::dict out;
  out["index"] = revolution.index;
  out["start_stamp_s"] = revolution.start_stamp_s;
  out["end_stamp_s"] = revolution.end_stamp_s;
  out["x"] = column<float>(p, [](const sensor::Point& q) { return q.x_m; });
  out["y"] = column<float>(p, [](const sensor::Point& q) { return q.y_m; });
  out["z"] = column<float>(p, [](const sensor::Point& q) { return q.z_m; });
  out["intensity"] = column<float>(p, [](const sensor::Point& q) { return q.intensity; });
  out["ring"] = column<std::uint16_t>(p, [](const sensor::Point& q) { return q.ring; });
  const double start_s = revolution.start_stamp_s;
  out["time"] =
      column<double>(p, [start_s](const sensor::Point& q) { return q.stamp_s - start_s; });
  return out;
}

/// The inverse of to_python for a revolution given in Python: x y z required,
/// the rest optional (intensity 0, ring unknown, time 0).
sensor::Revolution from_python(const py::dict& revolution, std::uint64_t index) {
  const auto get = [&](const char* name) -> std::optional<py::array_t<double>> {
    if (!revolution.contains(name)) return std::nullopt;
    const py::object value = revolution[name];
    if (value.is_none()) return std::nullopt;
    return py::array_t<double, py::array::c_style | py::array::forcecast>(value);
  };
  const auto x = get("x"), y = get("y"), z = get("z");
  if (!x || !y || !z) throw py::value_error("revolution " + std::to_string(index) + ": no x, y, z");
  const auto intensity = get("intensity"), ring = get("ring"), time = get("time");
  const py::ssize_t n = x->size();
  for (const auto* array : {&*y, &*z}) {
    if (array->size() != n)
      throw py::value_error("revolution " + std::to_string(index) + ": x, y, z differ in length");
  }
  for (const auto& array : {intensity, ring, time}) {
    if (array && array->size() != n)
      throw py::value_error("revolution " + std::to_string(index) +
                            ": intensity, ring or time not as long as x");
  }
  sensor::Revolution out;
  out.index = index;
  out.start_stamp_s =
      revolution.contains("start_stamp_s") ? revolution["start_stamp_s"].cast<double>() : 0.0;
  out.points.resize(std::size_t(n));
  for (py::ssize_t k = 0; k < n; ++k) {
    sensor::Point& p = out.points[std::size_t(k)];
    p.x_m = float(x->at(k));
    p.y_m = float(y->at(k));
    p.z_m = float(z->at(k));
    if (intensity) p.intensity = float(intensity->at(k));
    if (ring) p.ring = std::uint16_t(ring->at(k));
    p.stamp_s = out.start_stamp_s + (time ? time->at(k) : 0.0);
  }
  out.end_stamp_s = out.start_stamp_s;
  for (const auto& p : out.points) out.end_stamp_s = std::max(out.end_stamp_s, p.stamp_s);
  return out;
}

py::list read_revolutions(const fs::path& input, const fs::path& calibration,
                          const std::string& topic, std::size_t max_revolutions) {
  cli::RevolutionSource source(input,
                               {.calibration = calibration, .strict = false, .topic = topic});
  py::list out;
  sensor::Revolution revolution;
  while ((max_revolutions == 0 || out.size() < max_revolutions) && source.next(revolution))
    out.append(to_python(revolution));
  return out;
}

/// The mapped trajectory as an (N, 8) array of TUM rows: stamp_s x y z qx qy qz
/// qw.
py::array_t<double> tum_rows(const sensor::Trajectory& trajectory) {
  py::array_t<double> rows({py::ssize_t(trajectory.size()), py::ssize_t(8)});
  auto out = rows.mutable_unchecked<2>();
  for (std::size_t k = 0; k < trajectory.size(); ++k) {
    const auto& pose = trajectory.poses()[k];
    const Eigen::Quaterniond q(pose.T_world_sensor.linear());
    const Eigen::Vector3d t = pose.T_world_sensor.translation();
    const double row[8] = {pose.stamp_s, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()};
    for (py::ssize_t c = 0; c < 8; ++c) out(py::ssize_t(k), c) = row[c];
  }
  return rows;
}

py::dict map_input(const py::object& input, const std::optional<fs::path>& output,
                   const std::string& plane, const std::string& registration,
                   const std::string& refine, bool motion_compensation, const fs::path& calibration,
                   const std::string& topic, std::size_t max_revolutions, bool force) {
  mapping::MapperConfig config = cli::named_mapper_config(plane, registration, refine);
  config.motion_compensation = motion_compensation;
  mapping::Mapper mapper(config);
  const cli::RevolutionSourceConfig source{
      .calibration = calibration, .strict = false, .topic = topic};
  if (py::isinstance<py::str>(input) || py::hasattr(input, "__fspath__")) {
    const auto path = input.cast<fs::path>();
    const py::gil_scoped_release release;
    if (output) {
      cli::run_map_job({.input = path,
                        .output = *output,
                        .source = source,
                        .max_revolutions = max_revolutions,
                        .force = force},
                       mapper);
    } else {
      cli::RevolutionSource revolutions(path, source);
      cli::map_revolutions(revolutions, mapper, max_revolutions);
    }
  } else {
    if (output) throw py::value_error("map: output is for a capture, bag or scan folder path");
    std::uint64_t index = 0;
    for (const py::handle item : input) {
      if (max_revolutions != 0 && index == max_revolutions) break;
      mapper.add(from_python(item.cast<py::dict>(), index++));
    }
  }
  if (mapper.results().empty()) throw InputError("map: no revolution to map");
  py::list failures;
  for (const auto& result : mapper.results())
    failures.append(result.failure.empty() ? "ok" : result.failure);
  py::dict out;
  out["trajectory"] = tum_rows(mapper.trajectory());
  out["failures"] = failures;
  out["revolutions_in_global_map"] = mapper.global_map().revolutions();
  return out;
}

py::dict simulate(const fs::path& scenario_file, const fs::path& output,
                  const sim::ScenarioOverrides& overrides, bool force) {
  sim::Scenario scenario = sim::load_scenario(scenario_file);
  overrides.apply(scenario);
  scenario.validate();
  sim::ScenarioResult result;
  {
    py::gil_scoped_release release;
    result = sim::run_scenario(scenario, output, {}, force);
  }
  py::dict out;
  out["written"] = result.written;
  out["simulated_s"] = result.simulated_s;
  out["acquisitions"] = result.acquisitions;
  out["distance_m"] = result.drive.distance_m;
  out["packets"] = result.lidar.packets;
  return out;
}

fs::path evaluate(const fs::path& run_dir, const std::optional<fs::path>& output) {
  const fs::path out = output ? *output : run_dir;
  {
    py::gil_scoped_release release;
    evaluation::evaluate_and_report(run_dir, out, evaluation::EvaluationConfig{});
  }
  return out / "report" / "report.json";
}

}  // namespace
}  // namespace zenea::python

PYBIND11_MODULE(_zenea, m) {
  using namespace zenea::python;
  using py::arg;
  m.attr("__version__") = ZENEA_VERSION;
  py::register_exception<zenea::InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<zenea::ConfigError>(m, "ConfigError", PyExc_ValueError);
  m.def("read_revolutions", &read_revolutions, arg("input"), arg("calibration") = fs::path(),
        arg("topic") = "/velodyne_points", arg("max_revolutions") = 0,
        "Revolutions of a capture (pcap/pcapng), a ROS bag's PointCloud2 topic "
        "or a scan folder "
        "as dicts of numpy arrays: x y z intensity ring time (seconds after "
        "start_stamp_s).");
  m.def("map", &map_input, arg("input"), arg("output") = py::none(), arg("plane") = "paper",
        arg("registration") = "harris", arg("refine") = "none", arg("motion_compensation") = false,
        arg("calibration") = fs::path(), arg("topic") = "/velodyne_points",
        arg("max_revolutions") = 0, arg("force") = false,
        "Map a capture, bag or scan folder (a path) or a sequence of "
        "revolution dicts as "
        "read_revolutions gives them; with `output` (a path input), the folder "
        "`zenea map` "
        "writes.");
  m.def(
      "simulate",
      [](const fs::path& scenario, const fs::path& output, std::optional<std::size_t> revolutions,
         std::optional<double> duration_s, std::optional<std::uint64_t> seed,
         std::optional<int> threads, std::optional<fs::path> scene, std::optional<fs::path> route,
         bool force) {
        return simulate(scenario, output,
                        {.duration_s = duration_s,
                         .revolutions = revolutions,
                         .acquisitions = std::nullopt,
                         .laps = std::nullopt,
                         .seed = seed,
                         .threads = threads,
                         .scene_file = scene,
                         .route_file = route},
                        force);
      },
      arg("scenario"), arg("output"), arg("revolutions") = py::none(),
      arg("duration_s") = py::none(), arg("seed") = py::none(), arg("threads") = py::none(),
      arg("scene") = py::none(), arg("route") = py::none(), arg("force") = false,
      "Run a scenario file as `zenea simulate` does.");
  m.def("evaluate", &evaluate, arg("run_dir"), arg("output") = py::none(),
        "Evaluate a simulated run as `zenea eval RUN_DIR -o OUTPUT` does "
        "(OUTPUT defaults to "
        "RUN_DIR); returns the path of OUTPUT/report/report.json.");
}
