"""Recording bags: every message kind round-trips through ROS 2 MCAP and ROS 1, bit for bit."""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

import numpy as np
import pytest

from tofslam.errors import BagError
from tofslam.geometry import Trajectory, quat_wxyz_from_ypr_deg
from tofslam.io.bag import (
    TOPIC_GROUND_TRUTH,
    TOPIC_IMU,
    TOPIC_LIDAR_BOTTOM,
    TOPIC_LIDAR_TOP,
    TOPIC_TOF,
    DenseCloud,
    ImuSamples,
    RecordingWriter,
    StaticTransform,
    open_recording,
)

FORMATS = ("ros2", "ros1")
T0 = 1_700_000_000_123_456_789  # a stamp with every digit significant


def bag_name(fmt: str) -> str:
    return "bag" if fmt == "ros2" else "recording.bag"


def make_cloud(stamp_ns: int, frame: str, seed: int, h: int = 4, w: int = 6) -> DenseCloud:
    rng = np.random.default_rng(seed)
    dirs = rng.normal(size=(h, w, 3))
    dirs /= np.linalg.norm(dirs, axis=2, keepdims=True)
    ranges = rng.uniform(0.3, 3.9, size=(h, w)).astype(np.float32)
    ranges[0, 1] = np.inf
    ranges[h - 1, w - 1] = np.inf
    reach = np.where(np.isfinite(ranges), ranges, 4.0)
    points = (dirs * reach[..., None]).astype(np.float32)
    return DenseCloud(stamp_ns, frame, points, ranges)


def tof_batch(seed: int, n: int):
    rng = np.random.default_rng(seed)
    return dict(
        points_base=rng.normal(size=(n, 3)).astype(np.float32),
        ranges_m=rng.uniform(0, 4, n).astype(np.float32),
        sensor=rng.integers(0, 43, n).astype(np.uint16) + np.uint16(300),  # above 255: needs 16 bits
        zone=rng.integers(0, 16, n).astype(np.uint8),
        status=rng.choice([0, 1, 2, 4, 7], n).astype(np.uint8),
        t_s=np.sort(rng.uniform(0, 0.4, n)).astype(np.float32),
    )


TRANSFORMS = [
    StaticTransform("base_link", "lidar_top", [0.0, 0.0, 0.06], [1.0, 0.0, 0.0, 0.0]),
    StaticTransform("base_link", "lidar_bottom", [0.0, 0.0, -0.10], [1.0, 0.0, 0.0, 0.0]),
    StaticTransform("base_link", "tof_07", [0.05, -0.02, 0.01], quat_wxyz_from_ypr_deg(-30.0, 10.0, 0.0)),
]


def write_everything(path: Path, fmt: str) -> dict:
    """Write one of each message kind, deliberately interleaving topics out of global order."""
    n_imu = 25
    imu_stamps = T0 + np.arange(n_imu, dtype=np.int64) * 20_000_000
    rng = np.random.default_rng(1)
    imu = ImuSamples(
        imu_stamps,
        rng.normal(size=(n_imu, 3)),
        rng.normal(size=(n_imu, 3)) + [0, 0, 9.81],
        None,
        "imu",
        np.diag([1e-4, 2e-4, 3e-4]),
        np.diag([0.01, 0.02, 0.03]),
    )
    gt_stamps = T0 + np.arange(50, dtype=np.int64) * 10_000_000
    yaw = np.linspace(0, 170, 50)
    quats = np.array([quat_wxyz_from_ypr_deg(y, 3.0, -2.0) for y in yaw])
    gt = Trajectory(gt_stamps, rng.normal(size=(50, 3)), quats)
    clouds_top = [make_cloud(T0 + i * 33_333_333, "lidar_top", i) for i in range(5)]
    clouds_bottom = [make_cloud(T0 + i * 33_333_333 + 1, "lidar_bottom", 100 + i) for i in range(5)]
    tof = [(T0 + 400_000_000 * k, tof_batch(k, 7 + k)) for k in range(3)]
    with RecordingWriter(path, fmt=fmt) as w:
        # later topics first, then earlier ones: the bag must still read back in time order
        for c in clouds_bottom:
            w.write_dense_cloud(TOPIC_LIDAR_BOTTOM, c)
        w.write_ground_truth(gt)
        w.write_tf_static(T0, TRANSFORMS)
        for c in clouds_top:
            w.write_dense_cloud(TOPIC_LIDAR_TOP, c)
        w.write_imu(imu)
        for stamp, batch in tof:
            w.write_tof_points(stamp, **batch)
    return dict(imu=imu, gt=gt, top=clouds_top, bottom=clouds_bottom, tof=tof)


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_message_kind_round_trips(tmp_path: Path, fmt: str) -> None:
    folder = tmp_path / "rec"
    folder.mkdir()
    written = write_everything(folder / bag_name(fmt), fmt)
    rec = open_recording(folder)
    assert rec.folder == folder
    assert rec.count(TOPIC_LIDAR_TOP) == 5 and rec.count(TOPIC_IMU) == 25 and rec.count(TOPIC_TOF) == 3
    assert rec.topics[TOPIC_IMU] == ("sensor_msgs/msg/Imu", 25)

    imu = rec.imu()
    np.testing.assert_array_equal(imu.stamps_ns, written["imu"].stamps_ns)
    np.testing.assert_array_equal(imu.angular_velocity_xyz, written["imu"].angular_velocity_xyz)
    np.testing.assert_array_equal(imu.linear_acceleration_xyz, written["imu"].linear_acceleration_xyz)
    assert imu.orientation_wxyz is None and imu.frame_id == "imu"
    np.testing.assert_array_equal(imu.angular_velocity_covariance, np.diag([1e-4, 2e-4, 3e-4]))
    np.testing.assert_array_equal(imu.linear_acceleration_covariance, np.diag([0.01, 0.02, 0.03]))

    gt = rec.ground_truth()
    np.testing.assert_array_equal(gt.stamps_ns, written["gt"].stamps_ns)
    np.testing.assert_array_equal(gt.positions_xyz, written["gt"].positions_xyz)
    np.testing.assert_allclose(gt.quats_wxyz, written["gt"].quats_wxyz, rtol=0, atol=1e-15)

    tfs = rec.tf_static()
    assert set(tfs) == {"lidar_top", "lidar_bottom", "tof_07"}
    np.testing.assert_array_equal(tfs["lidar_bottom"].translation_xyz, [0.0, 0.0, -0.10])
    np.testing.assert_allclose(tfs["tof_07"].quat_wxyz, TRANSFORMS[2].quat_wxyz, atol=1e-15)
    assert tfs["tof_07"].parent == "base_link"

    got = list(rec.iter_dense_clouds())
    # time order across the two topics: top_i at T0+i*dt, bottom_i one nanosecond later
    assert [t for t, _ in got] == [TOPIC_LIDAR_TOP, TOPIC_LIDAR_BOTTOM] * 5
    for i, (topic, cloud) in enumerate(got):
        ref = (written["top"] if topic == TOPIC_LIDAR_TOP else written["bottom"])[i // 2]
        assert cloud.stamp_ns == ref.stamp_ns and cloud.frame_id == ref.frame_id
        assert cloud.points_xyz.shape == (4, 6, 3) and cloud.points_xyz.dtype == np.float32
        np.testing.assert_array_equal(cloud.points_xyz, ref.points_xyz)
        np.testing.assert_array_equal(cloud.ranges_m, ref.ranges_m)  # +inf kept
        assert np.isposinf(cloud.ranges_m[0, 1])

    tof = rec.tof_points()
    headers = np.concatenate([np.full(len(b["t_s"]), s) for s, b in written["tof"]])
    t_all = np.concatenate([b["t_s"] for _, b in written["tof"]])
    expect_stamps = headers + np.round(t_all.astype(np.float64) * 1e9).astype(np.int64)
    order = np.argsort(expect_stamps, kind="stable")
    np.testing.assert_array_equal(tof.stamps_ns, expect_stamps[order])
    np.testing.assert_array_equal(tof.header_stamps_ns, headers[order])
    for key, got_arr in (("points_base", tof.points_base), ("ranges_m", tof.ranges_m), ("sensor", tof.sensor),
                         ("zone", tof.zone), ("status", tof.status)):
        ref_arr = np.concatenate([b[key] for _, b in written["tof"]])[order]
        np.testing.assert_array_equal(got_arr, ref_arr)
    assert tof.sensor.dtype == np.uint16 and tof.sensor.min() >= 300


@pytest.mark.parametrize("fmt", FORMATS)
def test_imu_orientation_round_trips_and_missing_topic_gives_none(tmp_path: Path, fmt: str) -> None:
    stamps = np.array([10, 20, 30], dtype=np.int64) * 1_000_000
    q = np.array([quat_wxyz_from_ypr_deg(10.0 * k, 0, 0) for k in range(3)])
    with RecordingWriter(tmp_path / bag_name(fmt), fmt=fmt) as w:
        w.write_imu(ImuSamples(stamps, np.zeros((3, 3)), np.tile([0, 0, 9.81], (3, 1)), q, "base_link"))
    rec = open_recording(tmp_path / bag_name(fmt))
    imu = rec.imu()
    np.testing.assert_allclose(imu.orientation_wxyz, q, atol=1e-15)
    assert imu.frame_id == "base_link" and imu.angular_velocity_covariance is None
    assert rec.ground_truth() is None
    assert rec.tf_static() == {}


@pytest.mark.parametrize("fmt", FORMATS)
def test_interrupted_writer_leaves_nothing(tmp_path: Path, fmt: str) -> None:
    path = tmp_path / bag_name(fmt)
    with pytest.raises(RuntimeError, match="boom"):
        with RecordingWriter(path, fmt=fmt) as w:
            w.write_dense_cloud(TOPIC_LIDAR_TOP, make_cloud(T0, "lidar_top", 0))
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_writer_refuses_existing_path_and_out_of_order(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    with pytest.raises(BagError, match="exists"):
        with RecordingWriter(tmp_path / "bag"):
            pass
    with pytest.raises(BagError, match="out of order"):
        with RecordingWriter(tmp_path / "b2") as w:
            w.write_dense_cloud(TOPIC_LIDAR_TOP, make_cloud(T0 + 5, "lidar_top", 0))
            w.write_dense_cloud(TOPIC_LIDAR_TOP, make_cloud(T0, "lidar_top", 1))
    assert not (tmp_path / "b2").exists()


def _digest(path: Path) -> dict[str, str]:
    files = sorted(p for p in ([path] if path.is_file() else path.rglob("*")) if p.is_file())
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


@pytest.mark.parametrize("fmt", FORMATS)
def test_same_input_gives_identical_bytes(tmp_path: Path, fmt: str, monkeypatch: pytest.MonkeyPatch) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    write_everything(a / bag_name(fmt), fmt)
    # The second bag is written "a year later": any wall-clock stamp in the files would differ.
    # (rosbags' writers read no clock; this guards against that changing.)
    real_time, real_time_ns = time.time, time.time_ns
    monkeypatch.setattr(time, "time", lambda: real_time() + 3.2e7)
    monkeypatch.setattr(time, "time_ns", lambda: real_time_ns() + 32_000_000_000_000_000)
    write_everything(b / bag_name(fmt), fmt)
    da, db = _digest(a / bag_name(fmt)), _digest(b / bag_name(fmt))
    assert da == db and len(da) == (2 if fmt == "ros2" else 1)
    if fmt == "ros2":
        # the MCAP file is named after the final bag folder, not the temporary one
        assert set(da) == {"metadata.yaml", "bag.mcap"}
    # no wall-clock time anywhere: the only times in the metadata are the message stamps
    if fmt == "ros2":
        meta = (a / "bag" / "metadata.yaml").read_text()
        assert f"nanoseconds_since_epoch: {T0}" in meta


def test_require_names_missing_and_existing_topics(tmp_path: Path) -> None:
    with RecordingWriter(tmp_path / "bag") as w:
        w.write_imu(ImuSamples([1, 2], np.zeros((2, 3)), np.zeros((2, 3))))
    rec = open_recording(tmp_path / "bag")
    rec.require([TOPIC_IMU])
    with pytest.raises(BagError) as err:
        rec.require([TOPIC_LIDAR_TOP, TOPIC_IMU, TOPIC_GROUND_TRUTH])
    msg = str(err.value)
    assert "\n" not in msg
    assert "missing topics /lidar/top, /ground_truth/pose" in msg
    assert "bag has: /imu (Imu, 2)" in msg
    with pytest.raises(BagError, match="missing topics /lidar/top, /lidar/bottom"):
        list(rec.iter_dense_clouds())


def test_not_a_bag(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="no such recording"):
        open_recording(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="not a recording"):
        open_recording(tmp_path / "empty")
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(BagError, match="not a bag"):
        open_recording(tmp_path / "x.txt")
    (tmp_path / "fake.bag").write_bytes(b"not a rosbag at all")
    with pytest.raises(BagError, match="cannot read bag"):
        open_recording(tmp_path / "fake.bag")


def test_writer_refuses_nan_cloud(tmp_path: Path) -> None:
    cloud = make_cloud(T0, "lidar_top", 0)
    bad = cloud.points_xyz.copy()
    bad[1, 1, 2] = np.nan
    with pytest.raises(BagError, match="NaN or infinite point position"):
        with RecordingWriter(tmp_path / "bag") as w:
            w.write_dense_cloud(TOPIC_LIDAR_TOP, DenseCloud(T0, "lidar_top", bad, cloud.ranges_m))
    assert not (tmp_path / "bag").exists()
