"""ROS bags written and read by zenea, checked with ROS's own tools: python3-rosbag reads them
back and `rosbag info` lists them (docs/rosbag.md). Run by ctest (tests/CMakeLists.txt), which
sets ZENEA_CLI and ZENEA_SOURCE_DIR."""

import json
import os
import pathlib
import re
import subprocess

import numpy as np
import pytest
import rosbag
import rospy
from sensor_msgs.msg import PointCloud2, PointField

ZENEA = os.environ["ZENEA_CLI"]
SOURCE = pathlib.Path(os.environ["ZENEA_SOURCE_DIR"])
SIMULATED_REVOLUTIONS = 20  # the car starts at 1 s: the last ones see it move


def zenea(*arguments):
    result = subprocess.run([ZENEA, *map(str, arguments)], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A short simulated drive, written with --bag."""
    out = tmp_path_factory.mktemp("simulate") / "run"
    zenea("simulate", SOURCE / "scenarios/plaza_loop.yaml", "-o", out,
          "--revolutions", SIMULATED_REVOLUTIONS, "--bag")
    return out


PLY_POINT = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4"),
                      ("ring", "<u2"), ("stamp", "<f8")])


@pytest.fixture(scope="module")
def exported_revolutions(run, tmp_path_factory):
    """The capture's revolutions as `zenea export --format ply` reads them (its first, partial
    turn left out): one structured array each (x y z intensity ring stamp)."""
    out = tmp_path_factory.mktemp("export") / "ply"
    zenea("export", run / "capture.pcap", "--calib", run / "calibration.yaml", "--format", "ply",
          "-o", out)
    revolutions = []
    for path in sorted(out.glob("*.ply")):
        data = path.read_bytes()
        header_end = data.index(b"end_header\n") + len(b"end_header\n")
        assert b"property uint16 ring\nproperty double stamp\n" in data[:header_end]
        revolutions.append(np.frombuffer(data[header_end:], dtype=PLY_POINT))
    return revolutions


def messages(bag_path, topic):
    with rosbag.Bag(str(bag_path)) as bag:
        return [(message, stamp) for _, message, stamp in bag.read_messages(topics=[topic])]


def tum_poses(path):
    rows = [line.split() for line in open(path) if line.strip() and not line.startswith("#")]
    return np.array(rows, dtype=float)


def manifest_files(directory):
    return {entry["name"] for entry in json.load(open(directory / "manifest.json"))["files"]}


def test_rosbag_info_lists_the_clouds_and_the_ground_truth(run, exported_revolutions):
    info = subprocess.run(["rosbag", "info", str(run / "capture.bag")], capture_output=True,
                          text=True)
    assert info.returncode == 0, info.stderr
    revolutions = str(len(exported_revolutions))
    for topic, count, type_ in [("/velodyne_points", revolutions, "sensor_msgs/PointCloud2"),
                                ("/ground_truth/odometry", r"\d+", "nav_msgs/Odometry"),
                                ("/tf", r"\d+", "tf2_msgs/TFMessage"),
                                ("/tf_static", "1", "tf2_msgs/TFMessage")]:
        assert re.search(rf"{topic}\s+{count} msgs?\s+: {type_}", info.stdout), info.stdout


def test_clouds_have_the_velodyne_drivers_layout_and_the_captures_points(run, exported_revolutions):
    clouds = messages(run / "capture.bag", "/velodyne_points")
    assert len(clouds) == len(exported_revolutions) >= SIMULATED_REVOLUTIONS - 2
    cloud, stamp = clouds[0]
    # velodyne_pointcloud's PointXYZIRT as its driver publishes it.
    assert [(f.name, f.offset, f.datatype, f.count) for f in cloud.fields] == [
        ("x", 0, PointField.FLOAT32, 1), ("y", 4, PointField.FLOAT32, 1),
        ("z", 8, PointField.FLOAT32, 1), ("intensity", 12, PointField.FLOAT32, 1),
        ("ring", 16, PointField.UINT16, 1), ("time", 18, PointField.FLOAT32, 1)]
    assert cloud.point_step == 22 and not cloud.is_bigendian and cloud.height == 1
    assert cloud.header.frame_id == "velodyne" and stamp == cloud.header.stamp
    points = np.frombuffer(bytes(cloud.data), dtype=np.dtype(
        [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4"), ("ring", "<u2"),
         ("time", "<f4")]))
    assert len(points) == cloud.width

    # The same revolution exported by zenea as PLY: the same points, in the same order.
    expected = exported_revolutions[0]
    assert len(expected) == len(points)
    for field in ["x", "y", "z", "intensity", "ring"]:
        np.testing.assert_array_equal(points[field], expected[field], field)
    assert points["ring"].max() == 63
    # header.stamp is the revolution's first point; time counts from it.
    start_s = expected["stamp"].min()
    assert abs(cloud.header.stamp.to_sec() - start_s) < 1e-6
    np.testing.assert_allclose(points["time"], expected["stamp"] - start_s, atol=1e-6)
    assert 0.09 < points["time"].max() < 0.11  # one revolution at 10 Hz


def test_ground_truth_is_the_runs_trajectory_on_the_captures_clock(run):
    vehicle = tum_poses(run / "trajectory_vehicle.txt")
    sensor = tum_poses(run / "trajectory_sensor.txt")
    odometry = messages(run / "capture.bag", "/ground_truth/odometry")
    assert len(odometry) == len(vehicle)
    for (message, stamp), row in zip(odometry, vehicle):
        assert message.header.frame_id == "world" and message.child_frame_id == "base_link"
        assert abs(stamp.to_sec() - row[0]) < 1e-6
        p, q = message.pose.pose.position, message.pose.pose.orientation
        np.testing.assert_allclose([p.x, p.y, p.z], row[1:4], atol=1e-6)
        assert abs(abs(np.dot([q.x, q.y, q.z, q.w], row[4:8])) - 1) < 1e-9
    # The twist: the velocity in base_link, by central differences of the file's poses.
    for k in [1, len(vehicle) // 2, len(vehicle) - 2]:
        w, x, y, z = vehicle[k, 7], vehicle[k, 4], vehicle[k, 5], vehicle[k, 6]
        R_world_vehicle = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        v_world = (vehicle[k + 1, 1:4] - vehicle[k - 1, 1:4]) / (vehicle[k + 1, 0] - vehicle[k - 1, 0])
        v = odometry[k][0].twist.twist.linear
        np.testing.assert_allclose([v.x, v.y, v.z], R_world_vehicle.T @ v_world, atol=1e-6)

    tf = messages(run / "capture.bag", "/tf")
    assert len(tf) == len(vehicle)
    transform = tf[-1][0].transforms[0]
    assert (transform.header.frame_id, transform.child_frame_id) == ("world", "base_link")
    (static, _), = messages(run / "capture.bag", "/tf_static")
    mount = static.transforms[0]
    assert (mount.header.frame_id, mount.child_frame_id) == ("base_link", "velodyne")
    # base_link -> velodyne composes world -> base_link into the sensor's own trajectory.
    t = mount.transform.translation
    assert 1.0 < t.z < 3.0  # the sensor on the roof
    # Every cloud lies inside the truth's time span.
    clouds = messages(run / "capture.bag", "/velodyne_points")
    assert sensor[0, 0] <= clouds[0][1].to_sec() and clouds[-1][1].to_sec() <= sensor[-1, 0]


def test_export_writes_the_same_bag_as_simulate(run, tmp_path):
    zenea("export", run / "capture.pcap", "--calib", run / "calibration.yaml", "--format", "bag",
          "-o", tmp_path)
    exported = messages(tmp_path / "capture.bag", "/velodyne_points")
    simulated = messages(run / "capture.bag", "/velodyne_points")
    assert len(exported) == len(simulated)
    assert all(a.data == b.data and sa == sb for (a, sa), (b, sb) in zip(exported, simulated))
    # The truth beside the capture goes into the bag too.
    assert len(messages(tmp_path / "capture.bag", "/ground_truth/odometry")) > 0
    # Both bags are part of their directory's transaction (docs/run-directories.md).
    assert "capture.bag" in manifest_files(run) and manifest_files(tmp_path) == {"capture.bag"}


def test_mapping_the_bag_gives_the_captures_trajectory_and_writes_its_own(run, tmp_path):
    first = ["--max-revolutions", "8"]  # enough to compare, and short in the sanitizer build
    zenea("map", run / "capture.pcap", "--calib", run / "calibration.yaml", *first, "-o",
          tmp_path / "pcap")
    zenea("map", run / "capture.bag", *first, "-o", tmp_path / "bag")
    from_pcap = tum_poses(tmp_path / "pcap/trajectory_tum.txt")
    from_bag = tum_poses(tmp_path / "bag/trajectory_tum.txt")
    assert len(from_bag) == 8
    np.testing.assert_allclose(from_bag, from_pcap, atol=1e-5)
    # The mapped trajectory as nav_msgs/Odometry per revolution and one nav_msgs/Path.
    odometry = messages(tmp_path / "bag/trajectory.bag", "/zenea/odometry")
    assert [round(stamp.to_sec(), 6) for _, stamp in odometry] == list(np.round(from_bag[:, 0], 6))
    (path, _), = messages(tmp_path / "bag/trajectory.bag", "/zenea/path")
    assert path.header.frame_id == "odom" and len(path.poses) == len(from_bag)
    last = path.poses[-1].pose.position
    np.testing.assert_allclose([last.x, last.y, last.z], from_bag[-1, 1:4], atol=1e-6)
    assert "trajectory.bag" in manifest_files(tmp_path / "bag")


def write_kitti_style_bag(path, scans, stamps_s):
    """x y z intensity (0..1) float32 only, as kitti2bag writes KITTI's velodyne scans; recorded
    0.1 s apart, whatever the header stamps."""
    fields = [PointField(name, 4 * k, PointField.FLOAT32, 1)
              for k, name in enumerate(["x", "y", "z", "intensity"])]
    with rosbag.Bag(str(path), "w") as bag:
        for k, (scan, stamp_s) in enumerate(zip(scans, stamps_s)):
            points = np.fromfile(scan, dtype="<f4").reshape(-1, 4)
            cloud = PointCloud2(height=1, width=len(points), fields=fields, is_bigendian=False,
                                point_step=16, row_step=16 * len(points), data=points.tobytes(),
                                is_dense=True)
            cloud.header.stamp = rospy.Time.from_sec(stamp_s)
            cloud.header.frame_id = "velo_link"
            bag.write("/kitti/velo/pointcloud", cloud, rospy.Time.from_sec(100.0 + 0.1 * k))


@pytest.fixture(scope="module")
def kitti_scans(run, tmp_path_factory):
    """The capture's last six revolutions (the car drives) as KITTI .bin scans in one folder."""
    exported = tmp_path_factory.mktemp("kitti") / "exported"
    zenea("export", run / "capture.pcap", "--calib", run / "calibration.yaml", "--format", "kitti",
          "-o", exported)
    scans = exported.parent / "scans"
    scans.mkdir()
    for scan in sorted(exported.glob("*.bin"))[-6:]:
        (scans / scan.name).write_bytes(scan.read_bytes())
    return scans


def test_a_kitti_style_bag_written_without_zenea_maps_as_its_scans(kitti_scans, tmp_path):
    stamps_s = 100.0 + 0.1 * np.arange(6)
    write_kitti_style_bag(tmp_path / "kitti.bag", sorted(kitti_scans.glob("*.bin")), stamps_s)
    zenea("map", kitti_scans, "-o", tmp_path / "from_scans")
    zenea("map", tmp_path / "kitti.bag", "--topic", "/kitti/velo/pointcloud", "-o",
          tmp_path / "from_bag")
    from_scans = tum_poses(tmp_path / "from_scans/trajectory_tum.txt")
    from_bag = tum_poses(tmp_path / "from_bag/trajectory_tum.txt")
    assert len(from_bag) == 6
    np.testing.assert_allclose(from_bag[:, 0], stamps_s, atol=1e-6)
    np.testing.assert_allclose(from_bag[:, 1:], from_scans[:, 1:], atol=1e-4)
    assert np.linalg.norm(from_bag[-1, 1:3]) > 0.2  # it moved, and both saw it move


def test_a_gap_or_a_step_back_between_clouds_starts_a_new_segment(kitti_scans, tmp_path):
    # The header stamps (the sensor's clock): a 2.8 s gap, then 1.1 s back, as after a reset.
    stamps_s = [100.0, 100.1, 100.2, 103.0, 103.1, 102.0]
    write_kitti_style_bag(tmp_path / "gaps.bag", sorted(kitti_scans.glob("*.bin")), stamps_s)
    zenea("map", tmp_path / "gaps.bag", "--topic", "/kitti/velo/pointcloud", "--registration",
          "odometry", "-o", tmp_path / "map")
    summary = json.load(open(tmp_path / "map/summary.json"))
    assert [r["odometry"]["new_segment"] for r in summary["revolutions"]] == [
        False, False, False, True, False, True]


def test_bad_bags_get_clear_errors(run, tmp_path):
    def fails(*arguments):
        result = subprocess.run([ZENEA, *map(str, arguments)], capture_output=True, text=True)
        assert result.returncode != 0
        return result.stdout + result.stderr

    missing = fails("map", run / "capture.bag", "--topic", "/points_raw", "-o", tmp_path / "a")
    assert "no sensor_msgs/PointCloud2 topic /points_raw" in missing
    assert "/velodyne_points" in missing  # the topics it has
    (tmp_path / "cut.bag").write_bytes((run / "capture.bag").read_bytes()[:5000])
    cut = fails("map", tmp_path / "cut.bag", "-o", tmp_path / "b")
    assert "cut.bag" in cut
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
