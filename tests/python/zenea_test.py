"""The Python package against the command line: the same library calls, the same results
(docs/python.md). Run by ctest with PYTHONPATH at the build's package (tests/CMakeLists.txt)."""

import os
import pathlib
import subprocess

import numpy as np
import pytest

import zenea

ZENEA = os.environ["ZENEA_CLI"]
SOURCE = pathlib.Path(os.environ["ZENEA_SOURCE_DIR"])
REVOLUTIONS = 3


def tum_poses(path):
    rows = [line.split() for line in open(path) if line.strip() and not line.startswith("#")]
    return np.array(rows, dtype=float)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("python") / "run"
    summary = zenea.simulate(SOURCE / "scenarios/plaza_loop.yaml", out, revolutions=REVOLUTIONS)
    assert summary["packets"] > 0 and out / "capture.pcap" in summary["written"]
    return out


def test_python3_imports_the_package_of_the_build():
    build_package = pathlib.Path(os.environ["PYTHONPATH"]) / "zenea"
    imported = subprocess.run(["/usr/bin/python3", "-c", "import zenea; print(zenea.__file__)"],
                              capture_output=True, text=True, check=True)
    assert pathlib.Path(imported.stdout.strip()).parent == build_package


def test_version_is_the_command_lines():
    cli = subprocess.run([ZENEA, "--version"], capture_output=True, text=True, check=True)
    assert zenea.__version__ in cli.stdout


def test_simulate_writes_what_the_command_line_writes(run, tmp_path):
    subprocess.run([ZENEA, "simulate", SOURCE / "scenarios/plaza_loop.yaml", "-o", tmp_path / "cli",
                    "--revolutions", str(REVOLUTIONS)], check=True, capture_output=True)
    for name in ["capture.pcap", "trajectory_sensor.txt"]:
        assert (run / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name


def test_read_revolutions_gives_numpy_arrays_per_revolution(run):
    revolutions = zenea.read_revolutions(run / "capture.pcap", calibration=run / "calibration.yaml")
    assert len(revolutions) >= REVOLUTIONS - 1
    first = revolutions[0]
    n = len(first["x"])
    assert n > 10000
    for name, dtype in [("x", np.float32), ("y", np.float32), ("z", np.float32),
                        ("intensity", np.float32), ("ring", np.uint16), ("time", np.float64)]:
        assert first[name].dtype == dtype and first[name].shape == (n,), name
    assert first["ring"].max() == 63 and 0 <= first["time"].min() < first["time"].max() < 0.11
    assert first["end_stamp_s"] > first["start_stamp_s"]
    ranges = np.sqrt(first["x"] ** 2 + first["y"] ** 2 + first["z"] ** 2)
    assert 1.0 < np.median(ranges) < 100.0
    assert len(zenea.read_revolutions(run / "capture.pcap", calibration=run / "calibration.yaml",
                                      max_revolutions=1)) == 1


def test_read_revolutions_of_a_scan_folder_gives_the_captures_points(run, tmp_path):
    subprocess.run([ZENEA, "export", run / "capture.pcap", "--calib", run / "calibration.yaml",
                    "--format", "ply", "-o", tmp_path / "scans"], check=True, capture_output=True)
    from_capture = zenea.read_revolutions(run / "capture.pcap", calibration=run / "calibration.yaml")
    from_scans = zenea.read_revolutions(tmp_path / "scans")
    assert len(from_scans) == len(from_capture)
    for scan, revolution in zip(from_scans, from_capture):
        for name in ["x", "y", "z", "intensity", "ring"]:
            np.testing.assert_array_equal(scan[name], revolution[name], name)
        np.testing.assert_allclose(scan["start_stamp_s"] + scan["time"],
                                   revolution["start_stamp_s"] + revolution["time"], atol=1e-6)


def test_map_of_a_capture_is_zenea_maps(run, tmp_path):
    subprocess.run([ZENEA, "map", run / "capture.pcap", "--calib", run / "calibration.yaml",
                    "-o", tmp_path / "cli"], check=True, capture_output=True)
    result = zenea.map(run / "capture.pcap", output=tmp_path / "python",
                       calibration=run / "calibration.yaml")
    expected = tum_poses(tmp_path / "cli/trajectory_tum.txt")
    np.testing.assert_allclose(result["trajectory"], expected, atol=1e-6)
    assert (tmp_path / "python/trajectory_tum.txt").read_text() == \
        (tmp_path / "cli/trajectory_tum.txt").read_text()
    assert len(result["failures"]) == len(expected)


def test_map_of_arrays_is_the_map_of_the_capture(run):
    revolutions = zenea.read_revolutions(run / "capture.pcap", calibration=run / "calibration.yaml")
    from_capture = zenea.map(run / "capture.pcap", calibration=run / "calibration.yaml")
    from_arrays = zenea.map(revolutions)
    np.testing.assert_allclose(from_arrays["trajectory"], from_capture["trajectory"], atol=1e-6)
    # Only x y z: still maps (intensity 0, no ring, no time).
    bare = zenea.map([{"x": r["x"], "y": r["y"], "z": r["z"]} for r in revolutions])
    assert bare["trajectory"].shape == from_capture["trajectory"].shape


def test_bad_inputs_raise_clear_errors(run, tmp_path):
    with pytest.raises(ValueError, match="no such capture"):
        zenea.read_revolutions(tmp_path / "missing.pcap")
    with pytest.raises(ValueError, match="expected paper, robust or regional"):
        zenea.map(run / "capture.pcap", plane="flat")
    with pytest.raises(ValueError, match="x, y, z differ in length"):
        zenea.map([{"x": np.zeros(3), "y": np.zeros(2), "z": np.zeros(3)}])


def test_evaluate_writes_the_report_of_zenea_eval(run, tmp_path):
    import json
    written = zenea.evaluate(run, tmp_path / "python")
    assert written == tmp_path / "python/report/report.json"
    report = json.loads(written.read_text())
    subprocess.run([ZENEA, "eval", run, "-o", tmp_path / "cli"], check=True, capture_output=True)
    expected = json.loads((tmp_path / "cli/report/report.json").read_text())
    assert report.keys() == expected.keys()
    assert [m["name"] for m in report["methods"]] == [m["name"] for m in expected["methods"]]
    for ours, theirs in zip(report["methods"], expected["methods"]):
        for timing in ["mapping_s", "revolutions_per_s"]:  # wall times, all else the same
            del ours[timing], theirs[timing]
        assert ours == theirs
