"""Tiny dense recordings for the emulation tests: a box room, the INTERFACES.md dense pattern.

Written with the project's own RecordingWriter; the dense clouds are cast with the world's
RayCaster, so every range is exact for the box.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from tofslam.geometry import Trajectory, quat_wxyz_from_ypr_deg
from tofslam.io.bag import (
    TOPIC_LIDAR_BOTTOM,
    TOPIC_LIDAR_TOP,
    DenseCloud,
    ImuSamples,
    RecordingWriter,
    StaticTransform,
)
from tofslam.world import RayCaster

RINGS, AZIMUTHS, DENSE_MAX_M = 64, 128, 4.0
LIDARS = ((TOPIC_LIDAR_TOP, "lidar_top", np.array([0.0, 0.0, 0.06]), 1.0), (TOPIC_LIDAR_BOTTOM, "lidar_bottom", np.array([0.0, 0.0, -0.10]), -1.0))


def box_room(extents=(4.0, 6.0, 3.0), centre=(0.0, 0.0, 0.5)) -> trimesh.Trimesh:
    """A closed box (walls, floor, ceiling) around ``centre``."""
    box = trimesh.creation.box(extents=extents)
    box.apply_translation(centre)
    return box


def dense_directions(sign: float) -> np.ndarray:
    """(64, 128, 3) unit rays of one hemisphere (INTERFACES.md pattern)."""
    az = np.radians(-180.0 + (np.arange(AZIMUTHS) + 0.5) * 360.0 / AZIMUTHS)
    el = np.radians(sign * (np.arange(RINGS) + 0.5) * 90.0 / RINGS)
    ce, se = np.cos(el)[:, None], np.sin(el)[:, None]
    return np.stack([ce * np.cos(az)[None], ce * np.sin(az)[None], np.broadcast_to(se, (RINGS, AZIMUTHS))], axis=-1)


def hover_trajectory(duration_s: float, rate_hz: float = 100.0, yaw_rate_deg_s: float = 0.0, position=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0)) -> Trajectory:
    n = int(round(duration_s * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    stamps = (1_000_000_000 + np.round(t * 1e9)).astype(np.int64)
    pos = np.asarray(position)[None] + t[:, None] * np.asarray(velocity)[None]
    quats = np.array([quat_wxyz_from_ypr_deg(yaw_rate_deg_s * ti, 0.0, 0.0) for ti in t])
    return Trajectory(stamps, pos, quats)


def write_dense_recording(
    folder: Path,
    mesh: trimesh.Trimesh,
    traj: Trajectory,
    rate_hz: float = 30.0,
    with_world: bool = True,
    topics: tuple[str, ...] = (TOPIC_LIDAR_TOP, TOPIC_LIDAR_BOTTOM),
) -> Path:
    """A dense recording folder (bag/, world.ply) of ``traj`` flown through ``mesh``."""
    folder.mkdir(parents=True, exist_ok=True)
    caster = RayCaster(mesh.vertices, mesh.faces)
    t0, t1 = traj.stamps_ns[0], traj.stamps_ns[-1]
    sweeps = np.arange(t0, t1 + 1, int(round(1e9 / rate_hz)), dtype=np.int64)
    poses = traj.interpolate(sweeps)
    with RecordingWriter(folder / "bag") as w:
        w.write_tf_static(
            int(t0),
            [StaticTransform("base_link", frame, off, [1, 0, 0, 0]) for _, frame, off, _ in LIDARS]
            + [StaticTransform("base_link", "imu", [0, 0, 0], [1, 0, 0, 0])],
        )
        n = len(traj)
        w.write_imu(ImuSamples(traj.stamps_ns, np.zeros((n, 3)), np.tile([0.0, 0.0, 9.81], (n, 1))))
        w.write_ground_truth(traj)
        R_all = poses.rotations.as_matrix()
        for k, stamp in enumerate(sweeps):
            R, p = R_all[k], poses.positions_xyz[k]
            for topic, frame, off, sign in LIDARS:
                if topic not in topics:
                    continue
                d = dense_directions(sign).reshape(-1, 3)
                origin = R @ off + p
                r = caster.cast(origin, d @ R.T, DENSE_MAX_M)
                xyz = d * np.where(np.isfinite(r), r, DENSE_MAX_M)[:, None]
                w.write_dense_cloud(topic, DenseCloud(int(stamp), frame, xyz.reshape(RINGS, AZIMUTHS, 3).astype(np.float32), r.reshape(RINGS, AZIMUTHS).astype(np.float32)))
    if with_world:
        mesh.export(folder / "world.ply")
    return folder


def write_gazebo_bag(
    path: Path, mesh: trimesh.Trimesh, traj: Trajectory, rows: int = 16, columns: int = 32, rate_hz: float = 30.0, bottom_rows: int | None = None
) -> dict:
    """A ROS 1 bag as the thesis recorded it (Gazebo Ray sensors as sensor_msgs/PointCloud,
    /mavros/imu/data, /gazebo/link_states); returns the matching ``gazebo`` import settings."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from tofslam.io.gazebo import LINK_STATES_MSG

    ts = get_typestore(Stores.ROS1_NOETIC)
    ts.register(get_types_from_msg(LINK_STATES_MSG, "gazebo_msgs/msg/LinkStates"))
    T = ts.types
    caster = RayCaster(mesh.vertices, mesh.faces)

    def stamp_msg(ns):
        return T["builtin_interfaces/msg/Time"](sec=int(ns // 10**9), nanosec=int(ns % 10**9))

    def header(seq, ns, frame):
        return T["std_msgs/msg/Header"](seq=seq, stamp=stamp_msg(ns), frame_id=frame)

    az = -180.0 + (np.arange(columns) + 0.5) * 360.0 / columns
    settings = {}
    dirs = {}
    for name, topic, frame, off, sign in (("lidar_top", "/lidar_top/points", "lidar_top", (0, 0, 0.06), 1.0), ("lidar_bottom", "/lidar_bottom/points", "lidar_bottom", (0, 0, -0.10), -1.0)):
        n_rows = bottom_rows if (sign < 0 and bottom_rows) else rows
        el = (np.arange(n_rows) + 0.5) * 90.0 / n_rows
        settings[name] = {
            "topic": topic, "frame_id": frame, "translation_xyz_m": list(off), "rows": n_rows, "columns": columns,
            "first_row_elevation_deg": float(sign * el[0]), "last_row_elevation_deg": float(sign * el[-1]),
            "first_column_azimuth_deg": float(az[0]), "last_column_azimuth_deg": float(az[-1]),
        }
        e, a = np.radians(sign * el)[:, None], np.radians(az)[None, :]
        dirs[name] = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.broadcast_to(np.sin(e), (n_rows, columns))], -1).reshape(-1, 3)
    events = []
    sweeps = np.arange(traj.stamps_ns[0], traj.stamps_ns[-1] + 1, int(round(1e9 / rate_hz)), dtype=np.int64)
    poses = traj.interpolate(sweeps)
    R_all = poses.rotations.as_matrix()
    P32 = T["geometry_msgs/msg/Point32"]
    for k, s in enumerate(sweeps):
        for name in ("lidar_top", "lidar_bottom"):
            cfg = settings[name]
            off = np.array(cfg["translation_xyz_m"])
            r = caster.cast(R_all[k] @ off + poses.positions_xyz[k], dirs[name] @ R_all[k].T, 4.0)
            pts = dirs[name] * np.where(np.isfinite(r), r, 4.0)[:, None]  # Gazebo: no hit at max range
            msg = T["sensor_msgs/msg/PointCloud"](
                header=header(k, int(s), name), points=[P32(*map(float, p)) for p in pts], channels=[]
            )
            events.append((int(s) + 1_000_000, cfg["topic"], "sensor_msgs/msg/PointCloud", msg))
    zero = T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](0, 0, 0), angular=T["geometry_msgs/msg/Vector3"](0, 0, 0))
    q_all = traj.rotations.as_quat()
    for k, s in enumerate(traj.stamps_ns):
        p, q = traj.positions_xyz[k], q_all[k]
        pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](*map(float, p)), orientation=T["geometry_msgs/msg/Quaternion"](*map(float, q)))
        other = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](0, 0, 0), orientation=T["geometry_msgs/msg/Quaternion"](0, 0, 0, 1))
        events.append((int(s), "/gazebo/link_states", "gazebo_msgs/msg/LinkStates", T["gazebo_msgs/msg/LinkStates"](name=["ground_plane::link", "iris::base_link"], pose=[other, pose], twist=[zero, zero])))
        V = T["geometry_msgs/msg/Vector3"]
        imu = T["sensor_msgs/msg/Imu"](
            header=header(k, int(s), "base_link"), orientation=T["geometry_msgs/msg/Quaternion"](*map(float, q)), orientation_covariance=np.zeros(9),
            angular_velocity=V(0.0, 0.0, 0.0), angular_velocity_covariance=np.zeros(9), linear_acceleration=V(0.0, 0.0, 9.81),
            linear_acceleration_covariance=np.zeros(9),
        )
        events.append((int(s) + 500_000, "/mavros/imu/data", "sensor_msgs/msg/Imu", imu))
    events.sort(key=lambda e: e[0])
    with Writer(path) as w:
        conns = {}
        for log, topic, msgtype, msg in events:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=ts)
            w.write(conns[topic], log, ts.serialize_ros1(msg, msgtype))
    return {"lidar_top": settings["lidar_top"], "lidar_bottom": settings["lidar_bottom"]}


def write_raw_recording(
    folder: Path,
    mesh: trimesh.Trimesh,
    traj: Trajectory,
    fields: tuple[str, ...] = ("x", "y", "z", "range"),
    nan_in_cloud: int | None = None,
    swap_cloud_stamps: int | None = None,
    rate_hz: float = 30.0,
) -> Path:
    """Like write_dense_recording, but serialized with rosbags directly so the bag can be bad
    in ways RecordingWriter refuses: missing PointCloud2 fields, NaN points (in cloud k),
    header stamps out of order (clouds k and k+1 swapped)."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    caster = RayCaster(mesh.vertices, mesh.faces)
    folder.mkdir(parents=True, exist_ok=True)

    def stamp(ns):
        return T["builtin_interfaces/msg/Time"](sec=int(ns // 10**9), nanosec=int(ns % 10**9))

    def header(ns, frame):
        return T["std_msgs/msg/Header"](stamp=stamp(ns), frame_id=frame)

    V3, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    sweeps = np.arange(traj.stamps_ns[0], traj.stamps_ns[-1] + 1, int(round(1e9 / rate_hz)), dtype=np.int64)
    header_stamps = sweeps.copy()
    if swap_cloud_stamps is not None:
        k = swap_cloud_stamps
        header_stamps[[k, k + 1]] = header_stamps[[k + 1, k]]
    poses = traj.interpolate(sweeps)
    R_all = poses.rotations.as_matrix()
    pf = [T["sensor_msgs/msg/PointField"](name=f, offset=4 * i, datatype=7, count=1) for i, f in enumerate(fields)]
    with Writer(folder / "bag", version=8) as w:
        c_tf = w.add_connection("/tf_static", "tf2_msgs/msg/TFMessage", typestore=ts)
        tfs = [
            T["geometry_msgs/msg/TransformStamped"](
                header=header(int(traj.stamps_ns[0]), "base_link"), child_frame_id=frame,
                transform=T["geometry_msgs/msg/Transform"](translation=V3(*map(float, off)), rotation=Q(0.0, 0.0, 0.0, 1.0)),
            )
            for _, frame, off, _ in LIDARS
        ]
        w.write(c_tf, int(traj.stamps_ns[0]), ts.serialize_cdr(T["tf2_msgs/msg/TFMessage"](transforms=tfs), "tf2_msgs/msg/TFMessage"))
        c_imu = w.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=ts)
        c_gt = w.add_connection("/ground_truth/pose", "geometry_msgs/msg/PoseStamped", typestore=ts)
        q_all = traj.rotations.as_quat()
        for k, s in enumerate(traj.stamps_ns):
            imu = T["sensor_msgs/msg/Imu"](
                header=header(int(s), "imu"), orientation=Q(0.0, 0.0, 0.0, 1.0), orientation_covariance=np.full(9, -1.0),
                angular_velocity=V3(0.0, 0.0, 0.0), angular_velocity_covariance=np.zeros(9),
                linear_acceleration=V3(0.0, 0.0, 9.81), linear_acceleration_covariance=np.zeros(9),
            )
            w.write(c_imu, int(s), ts.serialize_cdr(imu, "sensor_msgs/msg/Imu"))
            p = traj.positions_xyz[k]
            pose = T["geometry_msgs/msg/PoseStamped"](
                header=header(int(s), "map"),
                pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](*map(float, p)), orientation=Q(*map(float, q_all[k]))),
            )
            w.write(c_gt, int(s), ts.serialize_cdr(pose, "geometry_msgs/msg/PoseStamped"))
        conns = {topic: w.add_connection(topic, "sensor_msgs/msg/PointCloud2", typestore=ts) for topic, *_ in LIDARS}
        for k, s in enumerate(sweeps):
            for topic, frame, off, sign in LIDARS:
                d = dense_directions(sign).reshape(-1, 3)
                r = caster.cast(R_all[k] @ off + poses.positions_xyz[k], d @ R_all[k].T, DENSE_MAX_M)
                xyz = d * np.where(np.isfinite(r), r, DENSE_MAX_M)[:, None]
                if nan_in_cloud == k:
                    xyz[100] = np.nan
                cols = {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "range": r}
                buf = np.column_stack([cols[f] for f in fields]).astype("<f4")
                msg = T["sensor_msgs/msg/PointCloud2"](
                    header=header(int(header_stamps[k]), frame), height=RINGS, width=AZIMUTHS, fields=pf, is_bigendian=False,
                    point_step=4 * len(fields), row_step=4 * len(fields) * AZIMUTHS, data=buf.reshape(-1).view(np.uint8), is_dense=False,
                )
                w.write(conns[topic], int(s), ts.serialize_cdr(msg, "sensor_msgs/msg/PointCloud2"))
    return folder
