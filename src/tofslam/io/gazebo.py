"""The thesis's own data path: a Gazebo/PX4 ROS 1 bag converted to a dense recording.

Input (thesis section 3.3.2): two Gazebo Ray sensors publishing sensor_msgs/PointCloud (v1:
geometry_msgs/Point32[] points + channels) through gazebo_ros_block_laser, /mavros/imu/data
(sensor_msgs/Imu) and /gazebo/link_states (gazebo_msgs/LinkStates: name[], pose[], twist[] in the
world frame). Output: a recording folder per ARCHITECTURE.md (``DIR/bag/`` ROS 2 MCAP with
/lidar/top, /lidar/bottom organized PointCloud2 with ranges, /imu, /ground_truth/pose,
/tf_static; ``DIR/config.yaml``; ``DIR/summary.json``), written with RecordingWriter.

Point order: gazebo_ros_block_laser emits the vertical rays in the outer loop and the horizontal
rays in the inner loop, so a cloud of ``rows x columns`` points reshapes row-major to the
organized (H, W) grid. A ray without a hit comes out at the maximum range along the ray (the
plugin clamps the range to Gazebo's <max> - <min>) or, from other plugins, as +/-inf: both
become range +inf with the point at ``max_range_m`` along the ray.

gazebo_msgs/LinkStates is not in rosbags' Noetic store; a recorded bag carries its definition in
the connection header, which AnyReader reads.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from tofslam.config import StrictModel, atomic_write_text, model_to_yaml
from tofslam.errors import BagError, TofslamError
from tofslam.geometry import Trajectory
from tofslam.io.bag import (
    TOPIC_GROUND_TRUTH,
    TOPIC_IMU,
    TOPIC_LIDAR_BOTTOM,
    TOPIC_LIDAR_TOP,
    TOPIC_TF_STATIC,
    DenseCloud,
    ImuSamples,
    RecordingWriter,
    StaticTransform,
    check_poses,
)
from tofslam.io.output import staged_output_dir

LINK_STATES_MSG = """\
# broadcast all link states in world frame
string[] name                 # link names
geometry_msgs/Pose[] pose     # desired pose in world frame
geometry_msgs/Twist[] twist   # desired twist in world frame
"""
"""gazebo_msgs/msg/LinkStates.msg as shipped with gazebo_ros_pkgs (ROS 1)."""

MSG_POINTCLOUD = "sensor_msgs/msg/PointCloud"
MSG_LINK_STATES = "gazebo_msgs/msg/LinkStates"
MSG_IMU = "sensor_msgs/msg/Imu"


def _default_pattern_deg(n: int, lo: float, hi: float) -> tuple[float, float]:
    """First and last ray angles of n rays centred in equal bins over [lo, hi] degrees."""
    step = (hi - lo) / n
    return lo + 0.5 * step, hi - 0.5 * step


class GazeboLidarConfig(StrictModel):
    """One Gazebo lidar (a Ray sensor with gazebo_ros_block_laser).

    The ray pattern (angles of the first/last row and column) is used only to place points that
    Gazebo reports as non-finite at ``max_range_m`` along their ray; finite points keep their
    own direction. Elevation is positive up (Gazebo's vertical angle with the opposite sign).
    """

    topic: str
    frame_id: str
    translation_xyz_m: tuple[float, float, float]
    rows: int = Field(64, ge=1)
    columns: int = Field(128, ge=1)
    first_row_elevation_deg: float
    last_row_elevation_deg: float
    first_column_azimuth_deg: float = _default_pattern_deg(128, -180.0, 180.0)[0]
    last_column_azimuth_deg: float = _default_pattern_deg(128, -180.0, 180.0)[1]

    def ray_directions(self) -> np.ndarray:
        """(rows, columns, 3) float64 unit ray directions in the lidar frame."""
        el = np.deg2rad(np.linspace(self.first_row_elevation_deg, self.last_row_elevation_deg, self.rows))
        az = np.deg2rad(np.linspace(self.first_column_azimuth_deg, self.last_column_azimuth_deg, self.columns))
        ce, se = np.cos(el)[:, None], np.sin(el)[:, None]
        return np.stack(
            [ce * np.cos(az)[None, :], ce * np.sin(az)[None, :], np.broadcast_to(se, (self.rows, self.columns))], axis=-1
        )


def _top_default() -> GazeboLidarConfig:
    e0, e1 = _default_pattern_deg(64, 0.0, 90.0)
    return GazeboLidarConfig(
        topic="/lidar_top/points", frame_id="lidar_top", translation_xyz_m=(0.0, 0.0, 0.06),
        first_row_elevation_deg=e0, last_row_elevation_deg=e1,
    )


def _bottom_default() -> GazeboLidarConfig:
    e0, e1 = _default_pattern_deg(64, 0.0, 90.0)
    return GazeboLidarConfig(
        topic="/lidar_bottom/points", frame_id="lidar_bottom", translation_xyz_m=(0.0, 0.0, -0.10),
        first_row_elevation_deg=-e0, last_row_elevation_deg=-e1,
    )


class GazeboImportConfig(StrictModel):
    """How to read a Gazebo/PX4 bag (topic names, the drone's link, lidar mounts and shapes).

    Attributes:
        lidar_top, lidar_bottom: the two hemisphere lidars.
        imu_topic: sensor_msgs/Imu topic (MAVROS).
        imu_frame_id: frame written for the IMU (identity transform from base_link).
        link_states_topic: gazebo_msgs/LinkStates topic.
        link_name: the drone's base link in LinkStates (``model::link``).
        max_range_m: the range Gazebo reports for a ray without a hit (its <max> minus <min>).
        no_return_tolerance_m: a point this close to max_range_m (or beyond) is a no-return.
        time_source: stamps of clouds and IMU from their ``header`` or from the ``bag`` log time
            (LinkStates has no header and always uses the bag time).
        max_header_lag_s: with time_source header, refuse a bag whose header stamps differ from
            its log times by more than this (recorded without use_sim_time: use time_source bag).
    """

    lidar_top: GazeboLidarConfig = Field(default_factory=_top_default)
    lidar_bottom: GazeboLidarConfig = Field(default_factory=_bottom_default)
    imu_topic: str = "/mavros/imu/data"
    imu_frame_id: str = "imu"
    link_states_topic: str = "/gazebo/link_states"
    link_name: str = "iris::base_link"
    max_range_m: float = Field(4.0, gt=0)
    no_return_tolerance_m: float = Field(1e-3, ge=0)
    time_source: Literal["header", "bag"] = "header"
    max_header_lag_s: float = Field(1.0, gt=0)

    @field_validator("link_name")
    @classmethod
    def _link_not_empty(cls, v: str) -> str:
        if not v:
            raise ValueError("link name must not be empty")
        return v

    @model_validator(mode="after")
    def _distinct_topics(self) -> GazeboImportConfig:
        topics = [self.lidar_top.topic, self.lidar_bottom.topic, self.imu_topic, self.link_states_topic]
        if len(set(topics)) != len(topics):
            raise ValueError(f"input topics must be distinct, got {topics}")
        return self


@dataclass
class GazeboImportResult:
    """What a conversion produced.

    Attributes:
        out_dir: the recording folder.
        counts: output topic -> messages written.
        input_counts: input topic -> messages read.
        duration_s: time span of the ground truth.
        no_return_fraction: share of lidar rays without a hit.
        duplicate_poses_dropped: LinkStates messages with the same stamp as the previous one.
    """

    out_dir: Path
    counts: dict[str, int]
    input_counts: dict[str, int]
    duration_s: float
    no_return_fraction: float
    duplicate_poses_dropped: int = 0
    notes: list[str] = field(default_factory=list)


# --------------------------------------------------------------------------------------------
# ROS 1 wire-format readers. rosbags builds one Python object per Point32 / Pose, which for a
# 144 s flight is ~70 M objects; these read the arrays straight from the bytes instead.
# --------------------------------------------------------------------------------------------

_U32 = struct.Struct("<I")
_HDR = struct.Struct("<III")  # seq, stamp.sec, stamp.nsec


def _ros1_header(raw: memoryview) -> tuple[int, int]:
    """(stamp_ns, offset after the header) of a ROS 1 message starting with std_msgs/Header."""
    _, sec, nsec = _HDR.unpack_from(raw, 0)
    (flen,) = _U32.unpack_from(raw, 12)
    return sec * 1_000_000_000 + nsec, 16 + flen


def ros1_pointcloud_points(raw: bytes | memoryview) -> tuple[int, np.ndarray]:
    """(header stamp ns, (N, 3) float32 points) of a ROS 1 sensor_msgs/PointCloud message."""
    mv = memoryview(raw)
    stamp, pos = _ros1_header(mv)
    (n,) = _U32.unpack_from(mv, pos)
    pos += 4
    if pos + 12 * n > len(mv):
        raise ValueError(f"PointCloud claims {n} points but has {len(mv) - pos} bytes left")
    pts = np.frombuffer(mv, dtype="<f4", count=3 * n, offset=pos).reshape(n, 3)
    return stamp, pts


class _LinkStatesParser:
    """Pose of one link from ROS 1 gazebo_msgs/LinkStates bytes, caching the name list."""

    def __init__(self, link_name: str) -> None:
        self.link_name = link_name
        self._names_bytes: bytes | None = None
        self._names: list[str] = []
        self._index = -1

    def _parse_names(self, mv: memoryview) -> tuple[int, list[str]]:
        (n,) = _U32.unpack_from(mv, 0)
        pos, names = 4, []
        for _ in range(n):
            (ln,) = _U32.unpack_from(mv, pos)
            names.append(bytes(mv[pos + 4 : pos + 4 + ln]).decode("utf-8", "replace"))
            pos += 4 + ln
        return pos, names

    def pose(self, raw: bytes | memoryview) -> tuple[np.ndarray | None, list[str]]:
        """((7,) x y z qx qy qz qw or None when the link is absent, names of the message)."""
        mv = memoryview(raw)
        cached = self._names_bytes
        if cached is not None and len(mv) >= len(cached) and mv[: len(cached)] == cached:
            end = len(cached)
        else:
            end, self._names = self._parse_names(mv)
            self._names_bytes = bytes(mv[:end])
            self._index = self._names.index(self.link_name) if self.link_name in self._names else -1
        if self._index < 0:
            return None, self._names
        (n_pose,) = _U32.unpack_from(mv, end)
        if n_pose != len(self._names):
            raise ValueError(f"LinkStates has {len(self._names)} names but {n_pose} poses")
        pose = np.frombuffer(mv, dtype="<f8", count=7, offset=end + 4 + 56 * self._index)
        return pose, self._names


# --------------------------------------------------------------------------------------------
# Conversion
# --------------------------------------------------------------------------------------------


def dense_from_gazebo_points(
    points: np.ndarray, lidar: GazeboLidarConfig, max_range_m: float, tolerance_m: float, directions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Organize a Gazebo cloud and mark the rays without a hit.

    Args:
        points: (rows * columns, 3) float32, lidar frame, Gazebo's order (row-major).
        lidar: shape of the cloud.
        max_range_m: range of a ray without a hit.
        tolerance_m: a point within this of max_range_m (or beyond) is a no-return.
        directions: (rows, columns, 3) unit rays, used for non-finite points.

    Returns:
        points_xyz (rows, columns, 3) float32 and ranges_m (rows, columns) float32 (+inf = no return).
    """
    p = np.asarray(points, dtype=np.float32).reshape(lidar.rows, lidar.columns, 3)
    r = np.sqrt(np.einsum("hwk,hwk->hw", p, p, dtype=np.float64))  # inf/nan where a coordinate is
    no_return = ~(r < max_range_m - tolerance_m)
    xyz = p.copy()
    ranges = r.astype(np.float32)
    if np.any(no_return):
        # only the no-return rays are touched: moved to max range along their own direction,
        # or along the configured ray pattern when Gazebo gave no finite point
        rr = r[no_return]
        own = np.isfinite(rr) & (rr > 0)
        unit = directions[no_return].copy()
        unit[own] = p[no_return][own] / rr[own, None]
        xyz[no_return] = (unit * max_range_m).astype(np.float32)
        ranges[no_return] = np.inf
    return xyz, ranges


def convert_gazebo_bag(
    bag_path: Path,
    out_dir: Path,
    config: GazeboImportConfig | None = None,
    force: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> GazeboImportResult:
    """Convert a Gazebo/PX4 ROS 1 bag into a dense recording folder.

    Args:
        bag_path: the input bag (ROS 1 ``.bag``; a ROS 2 bag folder with the same topics works too).
        out_dir: the recording folder to create (``bag/``, ``config.yaml``, ``summary.json``).
        config: topics, link name, lidar mounts and shapes; defaults as in GazeboImportConfig.
        force: replace ``out_dir`` if it exists.
        progress: called as ``progress(messages_done, messages_total)``.

    Returns:
        Counts and figures of the conversion.

    Raises:
        BagError: unreadable bag, missing topics (naming the missing and the existing ones), the
            link name absent from LinkStates (listing the names present), a cloud whose point
            count does not match the configured shape, NaN in points or NaN/inf in poses or IMU,
            timestamps out of order.
        OutputExistsError: ``out_dir`` exists and ``force`` is False.
    """
    from rosbags.highlevel import AnyReader, AnyReaderError

    cfg = config or GazeboImportConfig()
    bag_path = Path(bag_path)
    if not bag_path.exists():
        raise BagError(f"{bag_path}: no such bag")
    if bag_path.is_file() and bag_path.suffix != ".bag":
        raise BagError(f"{bag_path}: not a ROS 1 bag (expected a .bag file)")
    try:
        reader = AnyReader([bag_path])
        reader.open()
    except (AnyReaderError, OSError) as exc:
        raise BagError(f"{bag_path}: cannot read bag ({' '.join(str(a) for a in exc.args)})") from None
    except Exception as exc:  # noqa: BLE001 - rosbags raises assorted errors on corrupt files
        raise BagError(f"{bag_path}: cannot read bag ({type(exc).__name__}: {exc})") from None
    try:
        return _convert(reader, bag_path, Path(out_dir), cfg, force, progress)
    finally:
        reader.close()


def _convert(reader: Any, bag_path: Path, out_dir: Path, cfg: GazeboImportConfig, force: bool, progress) -> GazeboImportResult:
    topics = reader.topics
    wanted = {
        cfg.lidar_top.topic: MSG_POINTCLOUD,
        cfg.lidar_bottom.topic: MSG_POINTCLOUD,
        cfg.imu_topic: MSG_IMU,
        cfg.link_states_topic: MSG_LINK_STATES,
    }
    missing = [t for t in wanted if t not in topics or topics[t].msgcount == 0]
    if missing:
        have = ", ".join(f"{t} ({(i.msgtype or '?').rsplit('/', 1)[-1]})" for t, i in sorted(topics.items())) or "none"
        raise BagError(
            f"{bag_path}: missing topic{'s' if len(missing) > 1 else ''} {', '.join(missing)} (bag has: {have})"
        )
    for t, msgtype in wanted.items():
        if topics[t].msgtype != msgtype:
            raise BagError(f"{bag_path}: topic {t} has type {topics[t].msgtype}, expected {msgtype}")

    is_ros1 = not reader.is2
    lidars = {cfg.lidar_top.topic: (cfg.lidar_top, TOPIC_LIDAR_TOP), cfg.lidar_bottom.topic: (cfg.lidar_bottom, TOPIC_LIDAR_BOTTOM)}
    directions = {t: lc.ray_directions() for t, (lc, _) in lidars.items()}
    conns = [c for c in reader.connections if c.topic in wanted]
    total = sum(topics[t].msgcount for t in wanted)
    parser = _LinkStatesParser(cfg.link_name)

    imu_rows: list[tuple] = []
    gt_stamps: list[int] = []
    gt_poses: list[np.ndarray] = []
    last_cloud: dict[str, int] = {}
    input_counts = dict.fromkeys(wanted, 0)
    dropped = 0
    rays = no_returns = 0
    max_lag_ns = int(cfg.max_header_lag_s * 1e9)

    def header_or_log(stamp_header: int, log_ns: int, topic: str) -> int:
        if cfg.time_source == "bag":
            return log_ns
        if abs(stamp_header - log_ns) > max_lag_ns:
            raise BagError(
                f"{bag_path}: topic {topic}: header stamp {stamp_header} ns is {(stamp_header - log_ns) * 1e-9:.3f} s"
                f" from the bag time (bag recorded without sim time? set time_source: bag)"
            )
        return stamp_header

    with staged_output_dir(out_dir, force) as tmp:
        with RecordingWriter(tmp / "bag", fmt="ros2") as writer:
            writer.write_tf_static(
                0,
                [
                    StaticTransform("base_link", cfg.lidar_top.frame_id, cfg.lidar_top.translation_xyz_m, [1, 0, 0, 0]),
                    StaticTransform("base_link", cfg.lidar_bottom.frame_id, cfg.lidar_bottom.translation_xyz_m, [1, 0, 0, 0]),
                    StaticTransform("base_link", cfg.imu_frame_id, [0, 0, 0], [1, 0, 0, 0]),
                ],
            )
            done = 0
            for conn, log_ns, raw in _messages(reader, conns, bag_path):
                topic = conn.topic
                input_counts[topic] += 1
                idx = input_counts[topic] - 1
                done += 1
                if progress is not None and (done % 256 == 0 or done == total):
                    progress(done, total)
                try:
                    if topic in lidars:
                        lc, out_topic = lidars[topic]
                        if is_ros1:
                            stamp, pts = ros1_pointcloud_points(raw)
                        else:
                            msg = reader.deserialize(raw, conn.msgtype)
                            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                            pts = np.array([(p.x, p.y, p.z) for p in msg.points], dtype=np.float32).reshape(-1, 3)
                    elif topic == cfg.link_states_topic:
                        if is_ros1:
                            pose, names = parser.pose(raw)
                        else:
                            msg = reader.deserialize(raw, conn.msgtype)
                            names = list(msg.name)
                            pose = None
                            if cfg.link_name in names:
                                p = msg.pose[names.index(cfg.link_name)]
                                pose = np.array([p.position.x, p.position.y, p.position.z,
                                                 p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w])
                    else:
                        msg = reader.deserialize(raw, conn.msgtype)
                except TofslamError:
                    raise
                except Exception as exc:  # noqa: BLE001 - malformed bytes
                    raise BagError(f"{bag_path}: topic {topic}: cannot decode message {idx} ({type(exc).__name__}: {exc})") from None

                if topic in lidars:
                    if len(pts) != lc.rows * lc.columns:
                        raise BagError(
                            f"{bag_path}: topic {topic}: message {idx} has {len(pts)} points, expected"
                            f" {lc.rows} x {lc.columns} = {lc.rows * lc.columns} (set rows/columns in the config)"
                        )
                    if np.isnan(pts).any():
                        raise BagError(f"{bag_path}: topic {topic}: NaN point in message {idx}")
                    stamp = header_or_log(stamp, log_ns, topic)
                    if topic in last_cloud and stamp <= last_cloud[topic]:
                        raise BagError(
                            f"{bag_path}: topic {topic}: timestamps out of order at message {idx}"
                            f" ({stamp} ns after {last_cloud[topic]} ns)"
                        )
                    last_cloud[topic] = stamp
                    xyz, ranges = dense_from_gazebo_points(pts, lc, cfg.max_range_m, cfg.no_return_tolerance_m, directions[topic])
                    rays += ranges.size
                    no_returns += int(np.count_nonzero(np.isinf(ranges)))
                    writer.write_dense_cloud(out_topic, DenseCloud(stamp, lc.frame_id, xyz, ranges))
                elif topic == cfg.link_states_topic:
                    if pose is None:
                        shown = ", ".join(names[:20]) + (f", ... ({len(names)} in all)" if len(names) > 20 else "")
                        raise BagError(
                            f"{bag_path}: topic {topic}: link '{cfg.link_name}' not in message {idx}"
                            f" (links: {shown or 'none'}); set link_name in the config"
                        )
                    if gt_stamps and log_ns == gt_stamps[-1]:
                        dropped += 1
                        continue
                    gt_stamps.append(log_ns)
                    gt_poses.append(np.array(pose, dtype=np.float64))
                else:
                    s = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                    s = header_or_log(s, log_ns, topic)
                    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
                    imu_rows.append(
                        (s, w.x, w.y, w.z, a.x, a.y, a.z, o.w, o.x, o.y, o.z, float(msg.orientation_covariance[0]))
                    )

            imu = _imu_samples(imu_rows, cfg, bag_path)
            writer.write_imu(imu)
            gt = _trajectory(gt_stamps, gt_poses, cfg, bag_path)
            writer.write_ground_truth(gt)
            counts = dict(writer.counts)
        atomic_write_text(tmp / "config.yaml", model_to_yaml(cfg))
        result = GazeboImportResult(
            out_dir=Path(out_dir),
            counts={k: counts.get(k, 0) for k in (TOPIC_LIDAR_TOP, TOPIC_LIDAR_BOTTOM, TOPIC_IMU, TOPIC_GROUND_TRUTH, TOPIC_TF_STATIC)},
            input_counts=input_counts,
            duration_s=gt.duration_s,
            no_return_fraction=no_returns / rays if rays else 0.0,
            duplicate_poses_dropped=dropped,
        )
        summary = {
            "source": str(bag_path.resolve()),
            "kind": "dense recording converted from a Gazebo bag",
            "counts": result.counts,
            "input_counts": input_counts,
            "duration_s": result.duration_s,
            "no_return_fraction": result.no_return_fraction,
            "duplicate_poses_dropped": dropped,
        }
        atomic_write_text(tmp / "summary.json", json.dumps(summary, indent=2) + "\n")
    return result


def _messages(reader: Any, conns: list, bag_path: Path):
    it = reader.messages(connections=conns)
    while True:
        try:
            item = next(it)
        except StopIteration:
            return
        except Exception as exc:  # noqa: BLE001 - corrupt chunks raise assorted rosbags errors
            raise BagError(f"{bag_path}: corrupt bag ({type(exc).__name__}: {exc})") from None
        yield item


def _imu_samples(rows: list[tuple], cfg: GazeboImportConfig, bag_path: Path) -> ImuSamples:
    a = np.asarray(rows, dtype=np.float64).reshape(-1, 12)
    stamps = np.asarray([r[0] for r in rows], dtype=np.int64)
    where = f"{bag_path}: topic {cfg.imu_topic}"
    if len(stamps) > 1 and np.any(np.diff(stamps) <= 0):
        i = int(np.argmax(np.diff(stamps) <= 0)) + 1
        raise BagError(f"{where}: timestamps out of order at message {i} ({stamps[i]} ns after {stamps[i - 1]} ns)")
    if not np.all(np.isfinite(a[:, 1:7])):
        i = int(np.argmax(~np.isfinite(a[:, 1:7]).all(axis=1)))
        raise BagError(f"{where}: NaN or infinite IMU reading in message {i}")
    quat = a[:, 7:11]
    has_ori = (a[:, 11] != -1.0) & np.isfinite(quat).all(axis=1) & (np.linalg.norm(quat, axis=1) > 1e-9)
    orientation = quat / np.linalg.norm(quat, axis=1, keepdims=True) if len(a) and np.all(has_ori) else None
    return ImuSamples(stamps, a[:, 1:4], a[:, 4:7], orientation, cfg.imu_frame_id)


def _trajectory(stamps: list[int], poses: list[np.ndarray], cfg: GazeboImportConfig, bag_path: Path) -> Trajectory:
    s = np.asarray(stamps, dtype=np.int64)
    p = np.asarray(poses, dtype=np.float64).reshape(-1, 7)
    quat_wxyz = p[:, [6, 3, 4, 5]]
    check_poses(s, p[:, :3], quat_wxyz, f"{bag_path}: topic {cfg.link_states_topic} link {cfg.link_name}")
    return Trajectory(s, p[:, :3], quat_wxyz)


__all__ = [
    "LINK_STATES_MSG",
    "GazeboImportConfig",
    "GazeboImportResult",
    "GazeboLidarConfig",
    "convert_gazebo_bag",
    "dense_from_gazebo_points",
    "ros1_pointcloud_points",
]
