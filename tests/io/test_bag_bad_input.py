"""Foreign bags (written with plain rosbags): other field layouts are read by offset, bad ones refused."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from tofslam.errors import BagError
from tofslam.io.bag import TOPIC_GROUND_TRUTH, TOPIC_IMU, TOPIC_LIDAR_BOTTOM, TOPIC_LIDAR_TOP, TOPIC_TOF, open_recording

STORE = get_typestore(Stores.ROS2_HUMBLE)
T = STORE.types
FLOAT32, UINT8, UINT16, FLOAT64 = 7, 2, 4, 8


def header(stamp_ns: int, frame: str):
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=frame
    )


def cloud_msg(stamp_ns: int, rec: np.ndarray, fields: list[tuple[str, int, int]], h: int, w: int, row_pad: int = 0):
    step = rec.dtype.itemsize
    rows = rec.view(np.uint8).reshape(h, w * step)
    if row_pad:
        rows = np.concatenate([rows, np.full((h, row_pad), 0xAB, dtype=np.uint8)], axis=1)
    pf = [T["sensor_msgs/msg/PointField"](name=n, offset=o, datatype=d, count=1) for n, o, d in fields]
    return T["sensor_msgs/msg/PointCloud2"](
        header=header(stamp_ns, "lidar_top"), height=h, width=w, fields=pf, is_bigendian=False,
        point_step=step, row_step=w * step + row_pad, data=np.ascontiguousarray(rows).reshape(-1), is_dense=False,
    )


def write_raw(path: Path, messages: list[tuple[str, str, int, object]]) -> None:
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for topic, msgtype, stamp, msg in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=STORE)
            w.write(conns[topic], stamp, STORE.serialize_cdr(msg, msgtype))


def foreign_dense(h: int = 3, w: int = 5, seed: int = 0):
    """A cloud with range first, float64 intensity in between, padding: every offset differs from ours."""
    dt = np.dtype({"names": ["range", "intensity", "z", "y", "x"], "formats": ["<f4", "<f8", "<f4", "<f4", "<f4"],
                   "offsets": [0, 8, 16, 20, 28], "itemsize": 40})
    rng = np.random.default_rng(seed)
    rec = np.zeros(h * w, dtype=dt)
    for k in ("x", "y", "z", "intensity"):
        rec[k] = rng.normal(size=h * w)
    rec["range"] = rng.uniform(0.1, 4, h * w)
    rec["range"][3] = np.inf
    fields = [("range", 0, FLOAT32), ("intensity", 8, FLOAT64), ("z", 16, FLOAT32), ("y", 20, FLOAT32), ("x", 28, FLOAT32)]
    return rec, fields


def test_foreign_layout_read_by_field_offsets(tmp_path: Path) -> None:
    h, w = 3, 5
    rec, fields = foreign_dense(h, w)
    msgs = [(TOPIC_LIDAR_TOP, "sensor_msgs/msg/PointCloud2", 100, cloud_msg(100, rec, fields, h, w, row_pad=12)),
            (TOPIC_LIDAR_BOTTOM, "sensor_msgs/msg/PointCloud2", 100, cloud_msg(100, rec, fields, h, w))]
    write_raw(tmp_path / "bag", msgs)
    clouds = list(open_recording(tmp_path / "bag").iter_dense_clouds())
    assert len(clouds) == 2
    for _, cloud in clouds:
        np.testing.assert_array_equal(cloud.points_xyz[..., 0], rec["x"].reshape(h, w))
        np.testing.assert_array_equal(cloud.points_xyz[..., 1], rec["y"].reshape(h, w))
        np.testing.assert_array_equal(cloud.points_xyz[..., 2], rec["z"].reshape(h, w))
        np.testing.assert_array_equal(cloud.ranges_m, rec["range"].reshape(h, w))


def test_foreign_tof_layout(tmp_path: Path) -> None:
    # same fields as ours in another order and with other offsets (and a sensor field of 16 bits at an odd place)
    dt = np.dtype({"names": ["t", "status", "sensor", "zone", "x", "y", "z", "range"],
                   "formats": ["<f4", "u1", "<u2", "u1", "<f4", "<f4", "<f4", "<f4"],
                   "offsets": [0, 4, 5, 7, 8, 12, 16, 20], "itemsize": 28})
    rec = np.zeros(4, dtype=dt)
    rec["t"] = [0.0, 0.1, 0.05, 0.2]
    rec["status"] = [0, 2, 0, 4]
    rec["sensor"] = [1, 513, 2, 7]
    rec["zone"] = [0, 15, 3, 1]
    rec["x"], rec["y"], rec["z"], rec["range"] = [1, 2, 3, 4], [5, 6, 7, 8], [9, 10, 11, 12], [1.5, 2.5, 3.5, 4.5]
    fields = [("t", 0, FLOAT32), ("status", 4, UINT8), ("sensor", 5, UINT16), ("zone", 7, UINT8), ("x", 8, FLOAT32),
              ("y", 12, FLOAT32), ("z", 16, FLOAT32), ("range", 20, FLOAT32)]
    msg = cloud_msg(10**9, rec, fields, 1, 4)
    write_raw(tmp_path / "bag", [(TOPIC_TOF, "sensor_msgs/msg/PointCloud2", 10**9, msg)])
    tof = open_recording(tmp_path / "bag").tof_points()
    order = [0, 2, 1, 3]  # by t
    np.testing.assert_array_equal(tof.sensor, rec["sensor"][order])
    np.testing.assert_array_equal(tof.zone, rec["zone"][order])
    np.testing.assert_array_equal(tof.status, rec["status"][order])
    np.testing.assert_array_equal(tof.points_base[:, 1], rec["y"][order])
    np.testing.assert_array_equal(tof.stamps_ns - 10**9, np.round(rec["t"][order].astype(np.float64) * 1e9))


def test_missing_field_is_named(tmp_path: Path) -> None:
    rec, fields = foreign_dense()
    fields = [f for f in fields if f[0] != "range"]
    write_raw(tmp_path / "bag", [(TOPIC_LIDAR_TOP, "sensor_msgs/msg/PointCloud2", 1, cloud_msg(1, rec, fields, 3, 5))])
    with pytest.raises(BagError, match=r"/lidar/top: PointCloud2 lacks field range \(has: intensity, z, y, x\)"):
        list(open_recording(tmp_path / "bag").iter_dense_clouds([TOPIC_LIDAR_TOP]))


def test_nan_position_refused(tmp_path: Path) -> None:
    rec, fields = foreign_dense()
    rec["y"][4] = np.nan
    write_raw(tmp_path / "bag", [(TOPIC_LIDAR_TOP, "sensor_msgs/msg/PointCloud2", 1, cloud_msg(1, rec, fields, 3, 5))])
    with pytest.raises(BagError, match="NaN or infinite point position"):
        list(open_recording(tmp_path / "bag").iter_dense_clouds([TOPIC_LIDAR_TOP]))


def pose_msg(stamp: int, x: float):
    P = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=x, y=0.0, z=1.0),
                                     orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
    return T["geometry_msgs/msg/PoseStamped"](header=header(stamp, "map"), pose=P)


def test_nan_ground_truth_refused(tmp_path: Path) -> None:
    msgs = [(TOPIC_GROUND_TRUTH, "geometry_msgs/msg/PoseStamped", s, pose_msg(s, x)) for s, x in ((1, 0.0), (2, np.nan))]
    write_raw(tmp_path / "bag", msgs)
    with pytest.raises(BagError, match="NaN or infinite pose in message 1"):
        open_recording(tmp_path / "bag").ground_truth()


def test_header_stamps_out_of_order_refused(tmp_path: Path) -> None:
    # log times increase but the header stamps go back in time
    msgs = [(TOPIC_GROUND_TRUTH, "geometry_msgs/msg/PoseStamped", log, pose_msg(hdr, 0.1 * log))
            for log, hdr in ((1, 100), (2, 300), (3, 200))]
    write_raw(tmp_path / "bag", msgs)
    with pytest.raises(BagError, match="timestamps out of order at message 2"):
        open_recording(tmp_path / "bag").ground_truth()


def test_wrong_type_refused(tmp_path: Path) -> None:
    msgs = [(TOPIC_IMU, "geometry_msgs/msg/PoseStamped", 1, pose_msg(1, 0.0))]
    write_raw(tmp_path / "bag", msgs)
    with pytest.raises(BagError, match="topic /imu has type geometry_msgs/msg/PoseStamped, expected sensor_msgs/msg/Imu"):
        open_recording(tmp_path / "bag").imu()
