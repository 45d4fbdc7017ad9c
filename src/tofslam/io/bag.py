"""Recordings as ROS bags: writing and reading the topics of ARCHITECTURE.md through rosbags.

A recording is written with :class:`RecordingWriter` (ROS 2 bag with MCAP storage by default,
ROS 1 ``.bag`` with ``fmt="ros1"``) and read with :func:`open_recording`, which accepts a
recording folder (``DIR/bag/`` or ``DIR/recording.bag`` inside) or any ROS 1 / ROS 2 bag.

Speed matters here: a 144 s dense flight is 8640 organized clouds of 8192 points (1.1 GB), so a
cloud is serialized as one contiguous ``(H, W, 4)`` float32 buffer (rosbags copies numpy arrays
with a memoryview, no per-point work), and PointCloud2 payloads are decoded with
``np.frombuffer`` and a structured dtype built from the message's own field offsets.

Timestamps: the bag's log time of every message equals its header stamp, so the files hold no
wall-clock time and the same input gives byte-identical bags.
"""

from __future__ import annotations

import os
import queue
import shutil
import tempfile
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from tofslam.errors import BagError, TofslamError
from tofslam.geometry import Trajectory

TOPIC_LIDAR_TOP = "/lidar/top"
TOPIC_LIDAR_BOTTOM = "/lidar/bottom"
TOPIC_IMU = "/imu"
TOPIC_GROUND_TRUTH = "/ground_truth/pose"
TOPIC_TF_STATIC = "/tf_static"
TOPIC_TOF = "/tof/points"

MSG_POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
MSG_IMU = "sensor_msgs/msg/Imu"
MSG_POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
MSG_TF = "tf2_msgs/msg/TFMessage"

FRAME_MAP = "map"
FRAME_BASE = "base_link"

# sensor_msgs/PointField datatype constants -> numpy scalar types.
_POINTFIELD_DTYPES: dict[int, np.dtype] = {
    1: np.dtype(np.int8),
    2: np.dtype(np.uint8),
    3: np.dtype(np.int16),
    4: np.dtype(np.uint16),
    5: np.dtype(np.int32),
    6: np.dtype(np.uint32),
    7: np.dtype(np.float32),
    8: np.dtype(np.float64),
}
_POINTFIELD_CODES = {v: k for k, v in _POINTFIELD_DTYPES.items()}

# Dense cloud layout: x y z range, float32, 16 bytes per point.
DENSE_FIELDS: tuple[tuple[str, int, np.dtype], ...] = (
    ("x", 0, np.dtype(np.float32)),
    ("y", 4, np.dtype(np.float32)),
    ("z", 8, np.dtype(np.float32)),
    ("range", 12, np.dtype(np.float32)),
)
DENSE_POINT_STEP = 16

# /tof/points layout: mixed field sizes, laid out with natural alignment (24 bytes per point).
TOF_FIELDS: tuple[tuple[str, int, np.dtype], ...] = (
    ("x", 0, np.dtype(np.float32)),
    ("y", 4, np.dtype(np.float32)),
    ("z", 8, np.dtype(np.float32)),
    ("range", 12, np.dtype(np.float32)),
    ("sensor", 16, np.dtype(np.uint16)),
    ("zone", 18, np.dtype(np.uint8)),
    ("status", 19, np.dtype(np.uint8)),
    ("t", 20, np.dtype(np.float32)),
)
TOF_POINT_STEP = 24
_TOF_DTYPE = np.dtype(
    {
        "names": [f[0] for f in TOF_FIELDS],
        "formats": [f[2].newbyteorder("<") for f in TOF_FIELDS],
        "offsets": [f[1] for f in TOF_FIELDS],
        "itemsize": TOF_POINT_STEP,
    }
)

# ROS 1 has no tf2_msgs in rosbags' Noetic store; this is tf2_msgs/TFMessage.msg verbatim.
_TFMESSAGE_MSG = "geometry_msgs/TransformStamped[] transforms\n"

_INF_TIME = (2147483647, 4294967295)  # rmw "infinite" duration (sec, nsec) as rosbag2 records it


# --------------------------------------------------------------------------------------------
# Data classes
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StaticTransform:
    """A fixed transform ``T_parent_child`` (p_parent = R @ p_child + t).

    Attributes:
        parent: parent frame id (e.g. ``base_link``).
        child: child frame id (e.g. ``lidar_top``).
        translation_xyz: (3,) float64, metres, child origin in the parent frame.
        quat_wxyz: (4,) float64, unit quaternion parent <- child.
    """

    parent: str
    child: str
    translation_xyz: np.ndarray
    quat_wxyz: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.translation_xyz, dtype=np.float64).reshape(3)
        q = np.asarray(self.quat_wxyz, dtype=np.float64).reshape(4)
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
            raise BagError(f"static transform {self.parent} -> {self.child}: non-finite translation or rotation")
        norm = float(np.linalg.norm(q))
        if norm < 1e-9:
            raise BagError(f"static transform {self.parent} -> {self.child}: zero quaternion")
        object.__setattr__(self, "translation_xyz", t)
        object.__setattr__(self, "quat_wxyz", q / norm)

    def matrix(self) -> np.ndarray:
        """(4, 4) homogeneous transform T_parent_child."""
        from tofslam.geometry import transform_matrix

        return transform_matrix(self.translation_xyz, self.quat_wxyz)


@dataclass(frozen=True)
class ImuSamples:
    """IMU readings in the body frame.

    Attributes:
        stamps_ns: (N,) int64, strictly increasing.
        angular_velocity_xyz: (N, 3) float64, rad/s, body frame.
        linear_acceleration_xyz: (N, 3) float64, m/s^2, specific force (+9.81 on z at rest, level).
        orientation_wxyz: (N, 4) float64 or None when the IMU gives no orientation.
        frame_id: frame of the readings.
        angular_velocity_covariance: (3, 3) float64 rad^2/s^2 or None (unknown, written as zeros).
        linear_acceleration_covariance: (3, 3) float64 m^2/s^4 or None (unknown, zeros).
    """

    stamps_ns: np.ndarray
    angular_velocity_xyz: np.ndarray
    linear_acceleration_xyz: np.ndarray
    orientation_wxyz: np.ndarray | None = None
    frame_id: str = "imu"
    angular_velocity_covariance: np.ndarray | None = None
    linear_acceleration_covariance: np.ndarray | None = None

    def __post_init__(self) -> None:
        stamps = np.asarray(self.stamps_ns, dtype=np.int64).reshape(-1)
        n = len(stamps)
        gyro = np.asarray(self.angular_velocity_xyz, dtype=np.float64).reshape(n, 3)
        acc = np.asarray(self.linear_acceleration_xyz, dtype=np.float64).reshape(n, 3)
        object.__setattr__(self, "stamps_ns", stamps)
        object.__setattr__(self, "angular_velocity_xyz", gyro)
        object.__setattr__(self, "linear_acceleration_xyz", acc)
        if self.orientation_wxyz is not None:
            object.__setattr__(self, "orientation_wxyz", np.asarray(self.orientation_wxyz, dtype=np.float64).reshape(n, 4))
        for name in ("angular_velocity_covariance", "linear_acceleration_covariance"):
            cov = getattr(self, name)
            if cov is not None:
                object.__setattr__(self, name, np.asarray(cov, dtype=np.float64).reshape(3, 3))

    def __len__(self) -> int:
        return len(self.stamps_ns)


@dataclass(frozen=True)
class DenseCloud:
    """One organized sweep of a dense LIDAR hemisphere.

    Attributes:
        stamp_ns: sweep time (all rays cast at this instant).
        frame_id: ``lidar_top`` or ``lidar_bottom``.
        points_xyz: (H, W, 3) float32, metres, sensor frame: the hit point, or the point at max
            range along the ray when there is no return.
        ranges_m: (H, W) float32, metres, +inf where there is no return.
    """

    stamp_ns: int
    frame_id: str
    points_xyz: np.ndarray
    ranges_m: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.ranges_m.shape)  # type: ignore[return-value]


@dataclass(frozen=True)
class TofPoints:
    """Every zone reading of a sparse recording, flattened, in time order.

    Attributes:
        stamps_ns: (N,) int64, when each zone was measured (header stamp + t).
        header_stamps_ns: (N,) int64, the stamp of the message that carried the reading.
        points_base: (N, 3) float32, metres, the reported point in base_link.
        ranges_m: (N,) float32, metres.
        sensor: (N,) uint16 sensor index.
        zone: (N,) uint8 zone index within the sensor.
        status: (N,) uint8 VL53L1X range status (0 = valid).
    """

    stamps_ns: np.ndarray
    header_stamps_ns: np.ndarray
    points_base: np.ndarray
    ranges_m: np.ndarray
    sensor: np.ndarray
    zone: np.ndarray
    status: np.ndarray

    def __len__(self) -> int:
        return len(self.stamps_ns)


# --------------------------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------------------------


def _split_ns(stamp_ns: int) -> tuple[int, int]:
    stamp_ns = int(stamp_ns)
    if stamp_ns < 0:
        raise BagError(f"negative timestamp {stamp_ns} ns; bags need stamps >= 0")
    return stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _strip_frame(frame: str) -> str:
    return frame[1:] if frame.startswith("/") else frame


def _typestore(fmt: str):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    if fmt == "ros2":
        return get_typestore(Stores.ROS2_HUMBLE)
    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg(_TFMESSAGE_MSG, MSG_TF))
    return store


def pointcloud2_dtype(fields: Sequence[Any], point_step: int, is_bigendian: bool, source: str) -> np.dtype:
    """Structured dtype of one PointCloud2 point, from the message's own field list.

    Args:
        fields: sensor_msgs/PointField sequence (name, offset, datatype, count).
        point_step: bytes per point.
        is_bigendian: byte order of the data.
        source: names the topic in errors.

    Raises:
        BagError: unknown datatype or a field that does not fit in point_step.
    """
    order = ">" if is_bigendian else "<"
    names, formats, offsets = [], [], []
    for f in fields:
        base = _POINTFIELD_DTYPES.get(int(f.datatype))
        if base is None:
            raise BagError(f"{source}: PointCloud2 field '{f.name}' has unknown datatype {f.datatype}")
        count = max(int(f.count), 1)
        fmt = base.newbyteorder(order) if count == 1 else np.dtype((base.newbyteorder(order), (count,)))
        if int(f.offset) + fmt.itemsize > point_step:
            raise BagError(
                f"{source}: PointCloud2 field '{f.name}' (offset {f.offset}) does not fit in point_step {point_step}"
            )
        if f.name in names:
            continue
        names.append(f.name)
        formats.append(fmt)
        offsets.append(int(f.offset))
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": point_step})


def decode_pointcloud2(msg: Any, required: Sequence[str], source: str) -> np.ndarray:
    """View a PointCloud2's data as an (H, W) structured array (no per-point Python).

    Args:
        msg: deserialized sensor_msgs/PointCloud2.
        required: field names that must be present.
        source: names the topic in errors.

    Returns:
        (height, width) structured array viewing the message data (read-only).

    Raises:
        BagError: a required field is missing or the data size does not match the header.
    """
    names = [f.name for f in msg.fields]
    missing = [n for n in required if n not in names]
    if missing:
        raise BagError(
            f"{source}: PointCloud2 lacks field{'s' if len(missing) > 1 else ''} {', '.join(missing)}"
            f" (has: {', '.join(names) or 'none'})"
        )
    h, w, step, row_step = int(msg.height), int(msg.width), int(msg.point_step), int(msg.row_step)
    dtype = pointcloud2_dtype(msg.fields, step, bool(msg.is_bigendian), source)
    data = msg.data
    if row_step < w * step or len(data) < h * row_step:
        raise BagError(
            f"{source}: PointCloud2 data has {len(data)} bytes, expected {h} x {row_step} (width {w} x point_step {step})"
        )
    buf = np.asarray(data, dtype=np.uint8)[: h * row_step].reshape(h, row_step)[:, : w * step]
    if row_step != w * step:  # padded rows: make the points contiguous first
        buf = np.ascontiguousarray(buf)
    return buf.reshape(-1).view(dtype).reshape(h, w)


def _pointfields(store: Any, fields: Sequence[tuple[str, int, np.dtype]]) -> list[Any]:
    PointField = store.types["sensor_msgs/msg/PointField"]
    return [PointField(name=n, offset=o, datatype=_POINTFIELD_CODES[dt], count=1) for n, o, dt in fields]


def _check_increasing(stamps: np.ndarray, what: str, strict: bool = True) -> None:
    if len(stamps) < 2:
        return
    d = np.diff(stamps)
    bad = d <= 0 if strict else d < 0
    if np.any(bad):
        i = int(np.argmax(bad)) + 1
        raise BagError(f"{what}: timestamps out of order at message {i} ({stamps[i]} ns after {stamps[i - 1]} ns)")


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


class RecordingWriter:
    """Write a recording bag; appears under ``bag_path`` only when the ``with`` block succeeds.

    ``fmt="ros2"``: ``bag_path`` is a ROS 2 bag folder with MCAP storage (metadata.yaml +
    ``<name>.mcap``). ``fmt="ros1"``: ``bag_path`` is a ROS 1 ``.bag`` file. Everything is
    written under a temporary sibling name and renamed at the end; on an exception the partial
    bag is deleted. Topics are created on first use; messages may be written in any order
    across topics, but within a topic in time order.

    Example:
        with RecordingWriter(out / "bag") as w:
            w.write_tf_static(0, transforms)
            w.write_dense_cloud(TOPIC_LIDAR_TOP, cloud)
    """

    def __init__(self, bag_path: Path, fmt: Literal["ros2", "ros1"] = "ros2") -> None:
        if fmt not in ("ros2", "ros1"):
            raise BagError(f"bag format '{fmt}': expected 'ros2' or 'ros1'")
        self.bag_path = Path(bag_path)
        self.fmt = fmt
        # readers (rosbags' AnyReader, ROS tools) tell the formats apart by the .bag suffix
        if (fmt == "ros1") != (self.bag_path.suffix == ".bag"):
            want = "a file name ending in .bag" if fmt == "ros1" else "a folder name not ending in .bag"
            raise BagError(f"{self.bag_path}: a {fmt} bag needs {want}")
        self._store = _typestore(fmt)
        self._types = self._store.types
        self._writer: Any = None
        self._tmpdir: Path | None = None
        self._conns: dict[str, Any] = {}
        self._last_stamp: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self._dense_fields = _pointfields(self._store, DENSE_FIELDS)
        self._tof_fields = _pointfields(self._store, TOF_FIELDS)
        # Serialized messages go to a single I/O thread through a bounded FIFO: the file writes
        # release the GIL, so they overlap the caller's work (ray casting) while the order of
        # messages, and so the bytes of the file, stay exactly those of a sequential write.
        self._queue: queue.Queue | None = None
        self._thread: threading.Thread | None = None
        self._io_error: BaseException | None = None

    # context management ---------------------------------------------------------------------
    def __enter__(self) -> RecordingWriter:
        self.open()
        return self

    def __exit__(self, exc_type, exc, tb) -> Literal[False]:
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False

    def open(self) -> None:
        """Create the temporary bag. Prefer the context manager."""
        if self.bag_path.exists():
            raise BagError(f"{self.bag_path}: bag path exists, not overwriting")
        self.bag_path.parent.mkdir(parents=True, exist_ok=True)
        self._tmpdir = Path(tempfile.mkdtemp(prefix=f".{self.bag_path.name}.", suffix=".partial", dir=self.bag_path.parent))
        # The bag keeps its final name inside the temporary folder, so the MCAP file inside a
        # ROS 2 bag folder is named after the final folder, as rosbag2 names it.
        inner = self._tmpdir / self.bag_path.name
        if self.fmt == "ros2":
            from rosbags.rosbag2 import StoragePlugin, Writer

            self._writer = Writer(inner, version=9, storage_plugin=StoragePlugin.MCAP)
        else:
            from rosbags.rosbag1 import Writer

            self._writer = Writer(inner)
        self._writer.open()
        self._io_error = None
        self._start_io()

    def _start_io(self) -> None:
        self._queue = queue.Queue(maxsize=64)
        self._thread = threading.Thread(target=self._io_loop, args=(self._queue,), name="bag-writer", daemon=True)
        self._thread.start()

    def _io_loop(self, q: queue.Queue) -> None:
        while True:
            item = q.get()
            if item is None:
                return
            if self._io_error is not None:
                continue  # drain after a failure; the caller sees the error on its next write
            try:
                self._writer.write(*item)
            except BaseException as exc:  # noqa: BLE001 - handed to the calling thread
                self._io_error = exc

    def _stop_io(self) -> None:
        if self._thread is not None and self._queue is not None:
            self._queue.put(None)
            self._thread.join()
        self._thread = None
        self._queue = None

    def _raise_io_error(self) -> None:
        if self._io_error is not None:
            exc, self._io_error = self._io_error, None
            raise BagError(f"{self.bag_path}: writing failed ({type(exc).__name__}: {exc})") from exc

    def close(self) -> None:
        """Finish the bag and move it into place."""
        assert self._writer is not None and self._tmpdir is not None
        try:
            self._stop_io()
            self._raise_io_error()
            self._writer.close()
            os.replace(self._tmpdir / self.bag_path.name, self.bag_path)
        except BaseException:
            self._writer = None
            self._discard()
            raise
        self._writer = None
        self._discard()

    def abort(self) -> None:
        """Drop everything written so far."""
        self._stop_io()
        self._io_error = None
        if self._writer is not None and self.fmt == "ros2":
            try:
                self._writer.abort()
            except Exception:  # noqa: BLE001 - best effort, the folder is removed anyway
                pass
        elif self._writer is not None and getattr(self._writer, "bio", None) is not None:
            self._writer.bio.close()
        self._writer = None
        self._discard()

    def _discard(self) -> None:
        if self._tmpdir is not None:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
            self._tmpdir = None

    # connections ----------------------------------------------------------------------------
    def _connection(self, topic: str, msgtype: str, latched: bool = False) -> Any:
        conn = self._conns.get(topic)
        if conn is not None:
            if conn.msgtype != msgtype:
                raise BagError(f"topic {topic}: already holds {conn.msgtype}, cannot also write {msgtype}")
            return conn
        if self._writer is None:
            raise BagError(f"{self.bag_path}: writer is not open (use it as a context manager)")
        # rosbags writes connection records into the open chunk: let the I/O thread finish
        # its queue first so the two never touch the chunk at the same time.
        self._stop_io()
        self._raise_io_error()
        try:
            conn = self._add_connection(topic, msgtype, latched)
        finally:
            self._start_io()
        self._conns[topic] = conn
        self.counts[topic] = 0
        return conn

    def _add_connection(self, topic: str, msgtype: str, latched: bool) -> Any:
        if self.fmt == "ros2":
            qos = ()
            if latched:
                from rosbags.interfaces import (
                    Qos,
                    QosDurability,
                    QosHistory,
                    QosLiveliness,
                    QosReliability,
                    QosTime,
                )

                inf = QosTime(*_INF_TIME)
                qos = (
                    Qos(
                        QosHistory.KEEP_LAST,
                        1,
                        QosReliability.RELIABLE,
                        QosDurability.TRANSIENT_LOCAL,
                        inf,
                        inf,
                        QosLiveliness.AUTOMATIC,
                        inf,
                        False,
                    ),
                )
            conn = self._writer.add_connection(topic, msgtype, typestore=self._store, offered_qos_profiles=qos)
        else:
            conn = self._writer.add_connection(
                topic, msgtype, typestore=self._store, latching=1 if latched else None
            )
        return conn

    def _write(self, topic: str, msgtype: str, stamp_ns: int, msg: Any, latched: bool = False) -> None:
        conn = self._connection(topic, msgtype, latched)
        last = self._last_stamp.get(topic)
        if last is not None and stamp_ns < last:
            raise BagError(f"topic {topic}: message at {stamp_ns} ns written after one at {last} ns (out of order)")
        if self.fmt == "ros2":
            raw = self._store.serialize_cdr(msg, msgtype)
        else:
            raw = self._store.serialize_ros1(msg, msgtype)
        self._raise_io_error()
        assert self._queue is not None
        self._queue.put((conn, int(stamp_ns), raw))
        self._last_stamp[topic] = int(stamp_ns)
        self.counts[topic] += 1

    def _header_seq(self, topic: str, stamp_ns: int, frame_id: str) -> Any:
        sec, nsec = _split_ns(stamp_ns)
        stamp = self._types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
        if self.fmt == "ros1":
            return self._types["std_msgs/msg/Header"](seq=self.counts.get(topic, 0), stamp=stamp, frame_id=frame_id)
        return self._types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    # messages -------------------------------------------------------------------------------
    def write_tf_static(self, stamp_ns: int, transforms: Sequence[StaticTransform]) -> None:
        """All static transforms in one tf2_msgs/TFMessage on /tf_static (latched / transient-local)."""
        T = self._types
        items = []
        for tf in transforms:
            q = tf.quat_wxyz
            items.append(
                T["geometry_msgs/msg/TransformStamped"](
                    header=self._header_seq(TOPIC_TF_STATIC, stamp_ns, tf.parent),
                    child_frame_id=tf.child,
                    transform=T["geometry_msgs/msg/Transform"](
                        translation=T["geometry_msgs/msg/Vector3"](*map(float, tf.translation_xyz)),
                        rotation=T["geometry_msgs/msg/Quaternion"](float(q[1]), float(q[2]), float(q[3]), float(q[0])),
                    ),
                )
            )
        self._write(TOPIC_TF_STATIC, MSG_TF, stamp_ns, T[MSG_TF](transforms=items), latched=True)

    def write_imu(self, samples: ImuSamples, topic: str = TOPIC_IMU) -> None:
        """One sensor_msgs/Imu per sample.

        Orientation is written when given, otherwise orientation_covariance[0] = -1 (REP 145,
        sensor_msgs/Imu: "no estimate"). Covariances left unknown are all zeros, as Imu.msg says.
        """
        T = self._types
        Imu, Vec, Quat = T[MSG_IMU], T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
        stamps = samples.stamps_ns
        _check_increasing(stamps, f"IMU samples for {topic}")
        gyro = samples.angular_velocity_xyz.tolist()
        acc = samples.linear_acceleration_xyz.tolist()
        zeros = np.zeros(9)
        gyro_cov = zeros if samples.angular_velocity_covariance is None else samples.angular_velocity_covariance.reshape(9)
        acc_cov = zeros if samples.linear_acceleration_covariance is None else samples.linear_acceleration_covariance.reshape(9)
        if samples.orientation_wxyz is None:
            quats = None
            ori_cov = zeros.copy()
            ori_cov[0] = -1.0
        else:
            quats = samples.orientation_wxyz.tolist()
            ori_cov = zeros
        no_ori = Quat(0.0, 0.0, 0.0, 1.0)
        for i, stamp in enumerate(stamps.tolist()):
            q = no_ori if quats is None else Quat(quats[i][1], quats[i][2], quats[i][3], quats[i][0])
            msg = Imu(
                header=self._header_seq(topic, stamp, samples.frame_id),
                orientation=q,
                orientation_covariance=ori_cov,
                angular_velocity=Vec(*gyro[i]),
                angular_velocity_covariance=gyro_cov,
                linear_acceleration=Vec(*acc[i]),
                linear_acceleration_covariance=acc_cov,
            )
            self._write(topic, MSG_IMU, stamp, msg)

    def write_ground_truth(self, traj: Trajectory, topic: str = TOPIC_GROUND_TRUTH) -> None:
        """One geometry_msgs/PoseStamped per pose (map -> base_link), frame ``map``."""
        T = self._types
        PoseStamped, Pose = T[MSG_POSE_STAMPED], T["geometry_msgs/msg/Pose"]
        Point, Quat = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"]
        if not np.all(np.isfinite(traj.positions_xyz)):
            raise BagError(f"ground truth for {topic}: NaN or infinite position")
        pos = traj.positions_xyz.tolist()
        quat = traj.quats_wxyz.tolist()
        for i, stamp in enumerate(traj.stamps_ns.tolist()):
            q = quat[i]
            msg = PoseStamped(
                header=self._header_seq(topic, stamp, FRAME_MAP),
                pose=Pose(position=Point(*pos[i]), orientation=Quat(q[1], q[2], q[3], q[0])),
            )
            self._write(topic, MSG_POSE_STAMPED, stamp, msg)

    def write_dense_cloud(self, topic: str, cloud: DenseCloud) -> None:
        """An organized PointCloud2 (H x W), fields x y z range float32, is_dense false."""
        ranges = np.asarray(cloud.ranges_m, dtype=np.float32)
        points = np.asarray(cloud.points_xyz, dtype=np.float32)
        if ranges.ndim != 2 or points.shape != ranges.shape + (3,):
            raise BagError(
                f"dense cloud for {topic}: points {points.shape} and ranges {ranges.shape} must be (H, W, 3) and (H, W)"
            )
        h, w = ranges.shape
        if not np.isfinite(points).all() or np.isnan(ranges).any():
            raise BagError(f"dense cloud for {topic} at {cloud.stamp_ns} ns: NaN or infinite point position, or NaN range")
        # One contiguous (H, W, 4) buffer; rosbags copies it as a memoryview (memcpy).
        buf = np.empty((h, w, 4), dtype="<f4")
        buf[..., :3] = points
        buf[..., 3] = ranges
        msg = self._types[MSG_POINTCLOUD2](
            header=self._header_seq(topic, cloud.stamp_ns, cloud.frame_id),
            height=h,
            width=w,
            fields=self._dense_fields,
            is_bigendian=False,
            point_step=DENSE_POINT_STEP,
            row_step=DENSE_POINT_STEP * w,
            data=buf.reshape(-1).view(np.uint8),
            is_dense=False,
        )
        self._write(topic, MSG_POINTCLOUD2, cloud.stamp_ns, msg)

    def write_tof_points(
        self,
        stamp_ns: int,
        points_base: np.ndarray,
        ranges_m: np.ndarray,
        sensor: np.ndarray,
        zone: np.ndarray,
        status: np.ndarray,
        t_s: np.ndarray,
        topic: str = TOPIC_TOF,
    ) -> None:
        """One unorganized PointCloud2 (1 x N) in base_link with the zone readings of a cycle.

        Args:
            stamp_ns: header stamp.
            points_base: (N, 3) metres, base_link.
            ranges_m: (N,) metres.
            sensor: (N,) sensor index (uint16).
            zone: (N,) zone index (uint8).
            status: (N,) VL53L1X range status (uint8).
            t_s: (N,) seconds after ``stamp_ns`` when each zone was measured.
        """
        pts = np.asarray(points_base, dtype=np.float32).reshape(-1, 3)
        n = len(pts)
        arrays = {"range": ranges_m, "sensor": sensor, "zone": zone, "status": status, "t": t_s}
        for name, arr in arrays.items():
            if np.shape(arr) != (n,):
                raise BagError(f"tof points for {topic}: '{name}' has shape {np.shape(arr)}, expected ({n},)")
        rec = np.empty(n, dtype=_TOF_DTYPE)
        rec["x"], rec["y"], rec["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
        rec["range"] = ranges_m
        rec["sensor"] = np.asarray(sensor).astype(np.uint16, casting="unsafe")
        rec["zone"] = np.asarray(zone).astype(np.uint8, casting="unsafe")
        rec["status"] = np.asarray(status).astype(np.uint8, casting="unsafe")
        rec["t"] = t_s
        msg = self._types[MSG_POINTCLOUD2](
            header=self._header_seq(topic, stamp_ns, FRAME_BASE),
            height=1,
            width=n,
            fields=self._tof_fields,
            is_bigendian=False,
            point_step=TOF_POINT_STEP,
            row_step=TOF_POINT_STEP * n,
            data=rec.view(np.uint8).reshape(-1),
            is_dense=False,
        )
        self._write(topic, MSG_POINTCLOUD2, stamp_ns, msg)


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


def _find_bag(path: Path) -> tuple[Path, Path | None]:
    """Return (bag path, recording folder or None) for a recording folder or a bag path."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such recording or bag")
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            parent = path.parent
            folder = parent if path.name == "bag" else None
            return path, folder
        if (path / "bag" / "metadata.yaml").is_file():
            return path / "bag", path
        if (path / "recording.bag").is_file():
            return path / "recording.bag", path
        raise BagError(f"{path}: not a recording (expected bag/metadata.yaml or recording.bag inside) nor a ROS 2 bag folder")
    if path.suffix != ".bag":
        raise BagError(f"{path}: not a bag (expected a ROS 1 .bag file, a ROS 2 bag folder or a recording folder)")
    return path, (path.parent if path.name == "recording.bag" else None)


class Recording:
    """Read access to a recording's bag; each method opens the bag, reads and closes it.

    Attributes:
        folder: the recording folder (holds world.ply, mission.csv, config.yaml, layout.yaml
            when present), or None when a bare bag was given.
        bag_path: the bag (ROS 2 folder or ROS 1 file).
        topics: topic -> (message type, message count).
    """

    def __init__(self, bag_path: Path, folder: Path | None) -> None:
        self.bag_path = Path(bag_path)
        self.folder = folder
        with self._reader() as reader:
            self.topics: dict[str, tuple[str, int]] = {
                name: (info.msgtype or "(mixed types)", int(info.msgcount)) for name, info in sorted(reader.topics.items())
            }

    def __repr__(self) -> str:
        return f"Recording({str(self.bag_path)!r}, {len(self.topics)} topics)"

    def _reader(self):
        from rosbags.highlevel import AnyReader, AnyReaderError

        outer = self

        class _Ctx:
            def __enter__(self_inner):
                try:
                    self_inner.r = AnyReader([outer.bag_path])
                    self_inner.r.open()
                except (AnyReaderError, FileNotFoundError, OSError) as exc:
                    raise BagError(f"{outer.bag_path}: cannot read bag ({_one_line(exc)})") from None
                except Exception as exc:  # noqa: BLE001 - rosbags raises assorted errors on corrupt files
                    raise BagError(f"{outer.bag_path}: cannot read bag ({type(exc).__name__}: {_one_line(exc)})") from None
                return self_inner.r

            def __exit__(self_inner, *exc):
                self_inner.r.close()
                return False

        return _Ctx()

    # queries --------------------------------------------------------------------------------
    def count(self, topic: str) -> int:
        """Number of messages on ``topic`` (0 when absent)."""
        return self.topics.get(topic, ("", 0))[1]

    def require(self, topics: Sequence[str]) -> None:
        """Raise BagError naming the missing topics and listing the existing ones."""
        missing = [t for t in topics if self.count(t) == 0]
        if missing:
            have = ", ".join(f"{t} ({self.topics[t][0].rsplit('/', 1)[-1]}, {self.topics[t][1]})" for t in self.topics)
            raise BagError(
                f"{self.bag_path}: missing topic{'s' if len(missing) > 1 else ''} {', '.join(missing)}"
                f" (bag has: {have or 'no topics'})"
            )

    def _check_type(self, topic: str, msgtype: str) -> None:
        self.require([topic])
        have = self.topics[topic][0]
        if have != msgtype:
            raise BagError(f"{self.bag_path}: topic {topic} has type {have}, expected {msgtype}")

    def _messages(self, topics: Sequence[str]) -> Iterator[tuple[str, int, Any]]:
        """(topic, log time, deserialized message), in log-time order across ``topics``."""
        with self._reader() as reader:
            conns = [c for c in reader.connections if c.topic in topics]
            it = reader.messages(connections=conns)
            while True:
                try:
                    conn, t_ns, raw = next(it)
                except StopIteration:
                    return
                except Exception as exc:  # noqa: BLE001 - rosbags reader errors on corrupt data
                    raise BagError(f"{self.bag_path}: corrupt bag ({type(exc).__name__}: {_one_line(exc)})") from None
                try:
                    msg = reader.deserialize(raw, conn.msgtype)
                except Exception as exc:  # noqa: BLE001 - rosbags serde errors vary
                    raise BagError(
                        f"{self.bag_path}: topic {conn.topic}: cannot decode message at {t_ns} ns ({_one_line(exc)})"
                    ) from None
                yield conn.topic, t_ns, msg

    # typed readers --------------------------------------------------------------------------
    def imu(self, topic: str = TOPIC_IMU) -> ImuSamples:
        """All IMU samples of ``topic``.

        Raises:
            BagError: topic missing or of another type, NaN values, timestamps out of order.
        """
        self._check_type(topic, MSG_IMU)
        rows: list[tuple] = []
        frame = ""
        gyro_cov = acc_cov = None
        for _, _, m in self._messages([topic]):
            av, la, q = m.angular_velocity, m.linear_acceleration, m.orientation
            rows.append(
                (_stamp_ns(m.header), av.x, av.y, av.z, la.x, la.y, la.z, q.w, q.x, q.y, q.z, m.orientation_covariance[0])
            )
            if len(rows) == 1:
                frame = _strip_frame(m.header.frame_id)
                gc, ac = np.asarray(m.angular_velocity_covariance), np.asarray(m.linear_acceleration_covariance)
                gyro_cov = gc.reshape(3, 3).copy() if gc[0] != -1.0 and np.any(gc) else None
                acc_cov = ac.reshape(3, 3).copy() if ac[0] != -1.0 and np.any(ac) else None
        stamps = np.array([r[0] for r in rows], dtype=np.int64)
        a = np.array([r[1:] for r in rows], dtype=np.float64).reshape(-1, 11)
        gyro, acc, quat, has_ori = a[:, 0:3], a[:, 3:6], a[:, 6:10], a[:, 10] != -1.0
        i = len(rows)
        _check_increasing(stamps, f"{self.bag_path}: topic {topic}")
        if not (np.all(np.isfinite(gyro)) and np.all(np.isfinite(acc))):
            bad = int(np.argmax(~(np.isfinite(gyro).all(1) & np.isfinite(acc).all(1))))
            raise BagError(f"{self.bag_path}: topic {topic}: NaN or infinite IMU reading in message {bad}")
        # Orientation only when every sample has one (covariance[0] != -1 per sensor_msgs/Imu and
        # a usable quaternion: some drivers leave it all zeros without setting the -1 flag).
        norms = np.linalg.norm(np.where(np.isfinite(quat), quat, 0.0), axis=1)
        has_ori &= np.isfinite(quat).all(axis=1) & (norms > 1e-9)
        orientation = quat / norms[:, None] if i and np.all(has_ori) else None
        return ImuSamples(stamps, gyro, acc, orientation, frame or "imu", gyro_cov, acc_cov)

    def ground_truth(self, topic: str = TOPIC_GROUND_TRUTH) -> Trajectory | None:
        """The ground-truth trajectory T_map_base, or None when the bag has no such topic.

        Raises:
            BagError: wrong type, NaN/inf poses, timestamps out of order.
        """
        if self.count(topic) == 0:
            return None
        self._check_type(topic, MSG_POSE_STAMPED)
        stamps, pos, quat = [], [], []
        for _, _, m in self._messages([topic]):
            stamps.append(_stamp_ns(m.header))
            p, q = m.pose.position, m.pose.orientation
            pos.append((p.x, p.y, p.z))
            quat.append((q.w, q.x, q.y, q.z))
        stamps_a, pos_a, quat_a = np.asarray(stamps, dtype=np.int64), np.asarray(pos), np.asarray(quat)
        check_poses(stamps_a, pos_a, quat_a, f"{self.bag_path}: topic {topic}")
        return Trajectory(stamps_a, pos_a, quat_a)

    def tf_static(self) -> dict[str, StaticTransform]:
        """Static transforms keyed by child frame (empty when the bag has no /tf_static)."""
        out: dict[str, StaticTransform] = {}
        if self.count(TOPIC_TF_STATIC) == 0:
            return out
        self._check_type(TOPIC_TF_STATIC, MSG_TF)
        for _, _, m in self._messages([TOPIC_TF_STATIC]):
            for tf in m.transforms:
                t, q = tf.transform.translation, tf.transform.rotation
                child = _strip_frame(tf.child_frame_id)
                out[child] = StaticTransform(
                    _strip_frame(tf.header.frame_id), child, np.array([t.x, t.y, t.z]), np.array([q.w, q.x, q.y, q.z])
                )
        return out

    def iter_dense_clouds(
        self, topics: Sequence[str] = (TOPIC_LIDAR_TOP, TOPIC_LIDAR_BOTTOM)
    ) -> Iterator[tuple[str, DenseCloud]]:
        """Stream the dense clouds of ``topics`` in time order (one chunk in memory at a time).

        Yields:
            (topic, DenseCloud) with points_xyz (H, W, 3) float32 and ranges_m (H, W) float32.

        Raises:
            BagError: missing topic, wrong type, missing field x/y/z/range, NaN positions,
                timestamps out of order within a topic.
        """
        topics = tuple(topics)
        self.require(topics)
        for t in topics:
            self._check_type(t, MSG_POINTCLOUD2)
        last: dict[str, int] = {}
        for topic, _, m in self._messages(topics):
            stamp = _stamp_ns(m.header)
            if topic in last and stamp < last[topic]:
                raise BagError(f"{self.bag_path}: topic {topic}: timestamps out of order ({stamp} ns after {last[topic]} ns)")
            last[topic] = stamp
            rec = decode_pointcloud2(m, ("x", "y", "z", "range"), f"{self.bag_path}: topic {topic}")
            xyz = _xyz_of(rec)
            if not np.all(np.isfinite(xyz)):
                raise BagError(f"{self.bag_path}: topic {topic}: NaN or infinite point position in the cloud at {stamp} ns")
            ranges = np.asarray(rec["range"], dtype=np.float32)
            yield topic, DenseCloud(stamp, _strip_frame(m.header.frame_id), xyz, ranges)

    def tof_points(self, topic: str = TOPIC_TOF) -> TofPoints:
        """Every zone reading of ``topic``, flattened and sorted by measurement time.

        Raises:
            BagError: missing topic or field, NaN in a valid reading (status 0), header
                timestamps out of order.
        """
        self._check_type(topic, MSG_POINTCLOUD2)
        required = tuple(f[0] for f in TOF_FIELDS)
        headers, chunks = [], []
        for _, _, m in self._messages([topic]):
            rec = decode_pointcloud2(m, required, f"{self.bag_path}: topic {topic}").reshape(-1)
            headers.append(_stamp_ns(m.header))
            # Copy into our own layout field by field: the input may use any offsets/types.
            out = np.empty(len(rec), dtype=_TOF_DTYPE)
            for name in required:
                out[name] = rec[name]
            chunks.append(out)
        header_arr = np.asarray(headers, dtype=np.int64)
        _check_increasing(header_arr, f"{self.bag_path}: topic {topic}", strict=False)
        counts = np.array([len(c) for c in chunks], dtype=np.int64)
        allrec = np.concatenate(chunks) if chunks else np.empty(0, dtype=_TOF_DTYPE)
        header_stamps = np.repeat(header_arr, counts)
        t = allrec["t"].astype(np.float64)
        if not np.all(np.isfinite(t)):
            raise BagError(f"{self.bag_path}: topic {topic}: NaN or infinite 't' in a zone reading")
        stamps = header_stamps + np.round(t * 1e9).astype(np.int64)
        xyz = np.column_stack([allrec["x"], allrec["y"], allrec["z"]]).astype(np.float32)
        valid = allrec["status"] == 0
        if not (np.all(np.isfinite(xyz[valid])) and np.all(np.isfinite(allrec["range"][valid]))):
            raise BagError(f"{self.bag_path}: topic {topic}: NaN or infinite position/range in a valid (status 0) reading")
        order = np.argsort(stamps, kind="stable")
        return TofPoints(
            stamps_ns=stamps[order],
            header_stamps_ns=header_stamps[order],
            points_base=xyz[order],
            ranges_m=allrec["range"][order].astype(np.float32),
            sensor=allrec["sensor"][order].astype(np.uint16),
            zone=allrec["zone"][order].astype(np.uint8),
            status=allrec["status"][order].astype(np.uint8),
        )


def _xyz_of(rec: np.ndarray) -> np.ndarray:
    """(..., 3) float32 positions from a structured PointCloud2 view."""
    shape = rec.shape
    out = np.empty(shape + (3,), dtype=np.float32)
    out[..., 0] = rec["x"]
    out[..., 1] = rec["y"]
    out[..., 2] = rec["z"]
    return out


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(a) for a in exc.args) if exc.args else type(exc).__name__
    return " ".join(text.split())


def check_poses(stamps_ns: np.ndarray, positions_xyz: np.ndarray, quats_wxyz: np.ndarray, what: str) -> None:
    """Raise BagError for NaN/inf poses, zero quaternions or timestamps not increasing."""
    finite = np.isfinite(positions_xyz).all(axis=1) & np.isfinite(quats_wxyz).all(axis=1)
    if not np.all(finite):
        i = int(np.argmax(~finite))
        raise BagError(f"{what}: NaN or infinite pose in message {i} (stamp {stamps_ns[i]} ns)")
    zero = np.linalg.norm(quats_wxyz, axis=1) < 1e-9
    if np.any(zero):
        i = int(np.argmax(zero))
        raise BagError(f"{what}: zero quaternion in message {i} (stamp {stamps_ns[i]} ns)")
    _check_increasing(np.asarray(stamps_ns, dtype=np.int64), what)


def open_recording(path: Path) -> Recording:
    """Open a recording folder (``bag/`` or ``recording.bag`` inside) or a bag path.

    Raises:
        BagError: the path does not exist, is not a bag, or cannot be read.
    """
    bag_path, folder = _find_bag(Path(path))
    try:
        return Recording(bag_path, folder)
    except TofslamError:
        raise
    except Exception as exc:  # noqa: BLE001 - corrupt bags raise assorted rosbags errors
        raise BagError(f"{bag_path}: cannot read bag ({type(exc).__name__}: {_one_line(exc)})") from None


__all__ = [
    "DENSE_FIELDS",
    "DENSE_POINT_STEP",
    "TOF_FIELDS",
    "TOF_POINT_STEP",
    "TOPIC_GROUND_TRUTH",
    "TOPIC_IMU",
    "TOPIC_LIDAR_BOTTOM",
    "TOPIC_LIDAR_TOP",
    "TOPIC_TF_STATIC",
    "TOPIC_TOF",
    "DenseCloud",
    "ImuSamples",
    "Recording",
    "RecordingWriter",
    "StaticTransform",
    "TofPoints",
    "check_poses",
    "decode_pointcloud2",
    "open_recording",
    "pointcloud2_dtype",
]
