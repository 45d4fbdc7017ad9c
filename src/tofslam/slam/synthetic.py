"""Small synthetic worlds and flights with closed-form ranges, for tests and the benchmark.

A world is a set of vertical wall segments between a floor and a ceiling. A zone reading is
the exact range along the zone's axis to the nearest wall, floor or ceiling (one ray per zone,
no cone averaging: ranges are analytic, so tests know the true answer); beyond the reach the
zone reports status 2 ("signal fail", no target). The flight is a smooth closed path; the IMU
is its exact angular velocity and specific force (optionally with a planted gyro bias).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tofslam.geometry import Trajectory, quat_wxyz_from_rotation

STATUS_NO_TARGET = 2


@dataclass(frozen=True)
class SegmentWorld:
    """Walls as 2D segments (S, 2, 2) metres; floor and ceiling heights in the map frame."""

    segments: np.ndarray
    floor_z_m: float = 0.0
    ceiling_z_m: float = 2.6

    def cast(self, origins_xyz: np.ndarray, dirs_xyz: np.ndarray) -> np.ndarray:
        """(N,) range along unit 3D rays to the nearest wall, floor or ceiling (inf if none)."""
        o = np.asarray(origins_xyz, np.float64)
        d = np.asarray(dirs_xyz, np.float64)
        dh = d[:, :2]
        a = self.segments[:, 0, :]
        b = self.segments[:, 1, :]
        e = b - a  # (S, 2)
        # Solve o + t dh = a + u e  for t (along the horizontal projection) and u in [0, 1].
        denom = dh[:, None, 0] * e[None, :, 1] - dh[:, None, 1] * e[None, :, 0]
        ao = a[None, :, :] - o[:, None, :2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (ao[..., 0] * e[None, :, 1] - ao[..., 1] * e[None, :, 0]) / denom
            u = (ao[..., 0] * dh[:, None, 1] - ao[..., 1] * dh[:, None, 0]) / denom
        ok = (np.abs(denom) > 1e-12) & (t > 1e-9) & (u >= 0.0) & (u <= 1.0)
        t = np.where(ok, t, np.inf).min(axis=1)  # t is the 3D range because |d| = 1 and t scales dh
        with np.errstate(divide="ignore", invalid="ignore"):
            t_floor = np.where(d[:, 2] < -1e-12, (self.floor_z_m - o[:, 2]) / d[:, 2], np.inf)
            t_ceil = np.where(d[:, 2] > 1e-12, (self.ceiling_z_m - o[:, 2]) / d[:, 2], np.inf)
        return np.minimum(t, np.minimum(t_floor, t_ceil))


def box_world(width_m: float = 6.0, depth_m: float = 4.0, features: bool = True) -> SegmentWorld:
    """A rectangular room centred at the origin, with a pillar and a wall stub for detail."""
    w, h = width_m / 2, depth_m / 2
    segs = [
        [(-w, -h), (w, -h)], [(w, -h), (w, h)], [(w, h), (-w, h)], [(-w, h), (-w, -h)],
    ]
    if features:
        segs += [
            [(0.8, 0.3), (1.2, 0.3)], [(1.2, 0.3), (1.2, 0.7)], [(1.2, 0.7), (0.8, 0.7)], [(0.8, 0.7), (0.8, 0.3)],
            [(-w, -0.2), (-w + 0.8, -0.2)],
            [(-1.0, h), (-1.0, h - 0.6)],
        ]
    return SegmentWorld(np.asarray(segs, np.float64))


def corridor_world(length_m: float = 12.0, width_m: float = 1.6) -> SegmentWorld:
    """A long featureless corridor along x (closed at both ends far away)."""
    h = width_m / 2
    segs = [[(-1.0, -h), (length_m, -h)], [(-1.0, h), (length_m, h)], [(-1.0, -h), (-1.0, h)], [(length_m, -h), (length_m, h)]]
    return SegmentWorld(np.asarray(segs, np.float64))


@dataclass(frozen=True)
class SyntheticFlight:
    """A synthetic recording held in memory (same types the bag reader returns).

    Attributes:
        tof: TofPoints of a sparse recording, or None for a dense one.
        dense: list of (topic, DenseCloud) in time order for a dense recording, or None.
    """

    tof: object
    imu: object
    ground_truth: Trajectory
    tf_static: dict
    world: SegmentWorld
    dense: list | None = None


def loop_path(duration_s: float, rate_hz: float, radius_x_m: float = 1.6, radius_y_m: float = 0.9,
              height_m: float = 1.2, laps: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ellipse flown at constant angular rate, heading turning slowly: (t_s, xyz, yaw)."""
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    # Starts and ends at rest (as a real flight from hover): the phase follows u - sin(2 pi u) / (2 pi).
    u = t / duration_s
    ph = 2 * np.pi * laps * (u - np.sin(2 * np.pi * u) / (2 * np.pi))
    xyz = np.column_stack([radius_x_m * np.sin(ph), radius_y_m * (1 - np.cos(ph)) - radius_y_m * 0.5,
                           np.full_like(t, height_m)])
    yaw = 0.6 * np.sin(ph)
    return t, xyz, yaw


def make_flight(
    world: SegmentWorld,
    t_s: np.ndarray,
    positions_xyz: np.ndarray,
    yaw_rad: np.ndarray,
    n_sensors: int = 8,
    zones_per_side: int = 3,
    cycle_s: float = 0.22,
    reach_m: float = 2.75,
    imu_rate_hz: float = 200.0,
    gyro_bias_z_rad_s: float = 0.0,
    accel_bias_xy_mps2: tuple[float, float] = (0.0, 0.0),
    start_ns: int = 1_000_000_000,
) -> SyntheticFlight:
    """Emulate a ring of VL53L1X sensors and an IMU along a path (all analytic).

    Args:
        t_s: (K,) path times (dense, e.g. 100 Hz); positions_xyz: (K, 3); yaw_rad: (K,), level flight.
        n_sensors: sensors evenly on the horizontal ring, 5 cm from the centre.
        zones_per_side: n for n x n thesis zones (axes at ((i + 0.5)/n - 0.5) * 27 degrees).
        cycle_s: read-out cycle of every sensor; zone k is measured at k/n^2 of the cycle.
        gyro_bias_z_rad_s, accel_bias_xy_mps2: constant IMU biases (body frame) added to the exact readings.
    """
    from scipy.spatial.transform import Rotation

    from tofslam.io.bag import ImuSamples, StaticTransform, TofPoints

    n = zones_per_side
    fov = 27.0
    zone_h = np.radians([((i + 0.5) / n - 0.5) * fov for j in range(n) for i in range(n)])
    zone_v = np.radians([((j + 0.5) / n - 0.5) * fov for j in range(n) for i in range(n)])
    az = 2 * np.pi * np.arange(n_sensors) / n_sensors
    mount = np.column_stack([0.05 * np.cos(az), 0.05 * np.sin(az), np.zeros(n_sensors)])
    tf_static = {}
    for s in range(n_sensors):
        q = quat_wxyz_from_rotation(Rotation.from_euler("z", az[s]))
        tf_static[f"tof_{s:02d}"] = StaticTransform("base_link", f"tof_{s:02d}", mount[s], q)
    t0, t1 = float(t_s[0]), float(t_s[-1])
    cyc = np.arange(t0 + cycle_s, t1 - 1e-6, cycle_s)
    rows = []
    for c_end in cyc:
        for s in range(n_sensors):
            tz = c_end - cycle_s + (np.arange(n * n) + 1) * cycle_s / (n * n)
            rows.append((np.full(n * n, c_end), tz, np.full(n * n, s), np.arange(n * n)))
    header = np.concatenate([r[0] for r in rows])
    tz = np.concatenate([r[1] for r in rows])
    sensor = np.concatenate([r[2] for r in rows]).astype(np.int64)
    zone = np.concatenate([r[3] for r in rows]).astype(np.int64)
    px = np.interp(tz, t_s, positions_xyz[:, 0])
    py = np.interp(tz, t_s, positions_xyz[:, 1])
    pz = np.interp(tz, t_s, positions_xyz[:, 2])
    yw = np.interp(tz, t_s, np.unwrap(yaw_rad))
    a_body = az[sensor] + zone_h[zone]
    b = zone_v[zone]
    d_body = np.column_stack([np.cos(b) * np.cos(a_body), np.cos(b) * np.sin(a_body), np.sin(b)])
    c, s_ = np.cos(yw), np.sin(yw)
    d_map = np.column_stack([c * d_body[:, 0] - s_ * d_body[:, 1], s_ * d_body[:, 0] + c * d_body[:, 1], d_body[:, 2]])
    m_body = mount[sensor]
    o_map = np.column_stack([px + c * m_body[:, 0] - s_ * m_body[:, 1], py + s_ * m_body[:, 0] + c * m_body[:, 1], pz])
    rng = world.cast(o_map, d_map)
    status = np.where(rng <= reach_m, 0, STATUS_NO_TARGET).astype(np.uint8)
    rng_rep = np.where(status == 0, rng, 0.0)
    pts = m_body + d_body * rng_rep[:, None]
    pts[status != 0] = np.nan
    to_ns = lambda x: (start_ns + np.round(np.asarray(x) * 1e9)).astype(np.int64)  # noqa: E731
    order = np.argsort(to_ns(tz), kind="stable")
    tof = TofPoints(
        stamps_ns=to_ns(tz)[order], header_stamps_ns=to_ns(header)[order], points_base=pts[order].astype(np.float32),
        ranges_m=rng_rep[order].astype(np.float32), sensor=sensor[order].astype(np.uint16),
        zone=zone[order].astype(np.uint8), status=status[order],
    )
    # IMU: exact angular rate and specific force of the level path.
    ti = np.arange(t0, t1, 1.0 / imu_rate_hz)
    yaw_u = np.unwrap(yaw_rad)
    vx = np.gradient(positions_xyz[:, 0], t_s)
    vy = np.gradient(positions_xyz[:, 1], t_s)
    ax = np.interp(ti, t_s, np.gradient(vx, t_s))
    ay = np.interp(ti, t_s, np.gradient(vy, t_s))
    wz = np.interp(ti, t_s, np.gradient(yaw_u, t_s)) + gyro_bias_z_rad_s
    yi = np.interp(ti, t_s, yaw_u)
    ci, si = np.cos(yi), np.sin(yi)
    acc = np.column_stack([ci * ax + si * ay + accel_bias_xy_mps2[0], -si * ax + ci * ay + accel_bias_xy_mps2[1],
                           np.full_like(ti, 9.80665)])
    gyro = np.column_stack([np.zeros_like(ti), np.zeros_like(ti), wz])
    imu = ImuSamples(to_ns(ti), gyro, acc)
    gt = Trajectory(to_ns(t_s), positions_xyz, quat_wxyz_from_rotation(Rotation.from_euler("z", yaw_u[:, None])))
    return SyntheticFlight(tof, imu, gt, tf_static, world)


def synthetic_loop_flight(duration_s: float = 20.0, seed_offset_m: float = 0.0, **kwargs) -> SyntheticFlight:
    """A loop around the pillar of :func:`box_world` (the default test and benchmark flight)."""
    world = box_world()
    t, xyz, yaw = loop_path(duration_s, 100.0)
    xyz = xyz + np.array([seed_offset_m, 0.0, 0.0])
    return make_flight(world, t, xyz, yaw, **kwargs)


def write_recording(flight: SyntheticFlight, folder, include_imu: bool = True, include_ground_truth: bool = True):
    """Write a synthetic flight as a recording folder (``folder/bag``) with the project's writer.

    Returns:
        The recording folder.
    """
    from pathlib import Path

    from tofslam.io.bag import RecordingWriter

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    tof = flight.tof
    with RecordingWriter(folder / "bag") as w:
        w.write_tf_static(int(flight.imu.stamps_ns[0]), list(flight.tf_static.values()))
        if include_imu:
            w.write_imu(flight.imu)
        if include_ground_truth:
            w.write_ground_truth(flight.ground_truth)
        if flight.dense is not None:
            for topic, cloud in flight.dense:
                w.write_dense_cloud(topic, cloud)
            return folder
        order = np.argsort(tof.header_stamps_ns, kind="stable")
        hs = tof.header_stamps_ns[order]
        cuts = np.flatnonzero(np.diff(hs)) + 1
        for idx in np.split(order, cuts):
            stamp = int(tof.header_stamps_ns[idx[0]])
            w.write_tof_points(stamp, tof.points_base[idx], tof.ranges_m[idx], tof.sensor[idx], tof.zone[idx],
                               tof.status[idx], ((tof.stamps_ns[idx] - stamp) * 1e-9).astype(np.float32))
    return folder


def make_dense_flight(world: SegmentWorld, t_s: np.ndarray, positions_xyz: np.ndarray, yaw_rad: np.ndarray,
                      rate_hz: float = 30.0, rings: int = 64, azimuths: int = 128, max_range_m: float = 4.0,
                      imu_rate_hz: float = 200.0, start_ns: int = 1_000_000_000) -> SyntheticFlight:
    """The dense LIDAR pair of INTERFACES.md (64 x 128 rays per hemisphere, 30 Hz) along a path.

    Rays follow the documented pattern: azimuth column j at -180 + (j + 0.5) * 360/W degrees,
    top ring i at +(i + 0.5) * 90/H degrees, bottom ring i at -(i + 0.5) * 90/H degrees; frames
    lidar_top (0, 0, +0.06) and lidar_bottom (0, 0, -0.10). No return: range +inf and the point
    at max range along the ray.
    """
    from scipy.spatial.transform import Rotation

    from tofslam.io.bag import TOPIC_LIDAR_BOTTOM, TOPIC_LIDAR_TOP, DenseCloud, StaticTransform

    sparse_like = make_flight(world, t_s, positions_xyz, yaw_rad, n_sensors=1, zones_per_side=1, imu_rate_hz=imu_rate_hz,
                              start_ns=start_ns)
    az = np.radians(-180.0 + (np.arange(azimuths) + 0.5) * 360.0 / azimuths)
    el = np.radians((np.arange(rings) + 0.5) * 90.0 / rings)
    frames = {"lidar_top": (TOPIC_LIDAR_TOP, np.array([0.0, 0.0, 0.06]), el),
              "lidar_bottom": (TOPIC_LIDAR_BOTTOM, np.array([0.0, 0.0, -0.10]), -el)}
    tf = {name: StaticTransform("base_link", name, off, np.array([1.0, 0.0, 0.0, 0.0])) for name, (_, off, _) in frames.items()}
    clouds = []
    yaw_u = np.unwrap(yaw_rad)
    for ts in np.arange(t_s[0] + 1.0 / rate_hz, t_s[-1], 1.0 / rate_hz):
        p = np.array([np.interp(ts, t_s, positions_xyz[:, k]) for k in range(3)])
        yw = float(np.interp(ts, t_s, yaw_u))
        stamp = int(start_ns + round(ts * 1e9))
        for name, (topic, off, elev) in frames.items():
            e, a = np.meshgrid(elev, az, indexing="ij")  # (H, W)
            d_s = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1).reshape(-1, 3)
            d_m = Rotation.from_euler("z", yw).apply(d_s)
            o_m = p + Rotation.from_euler("z", yw).apply(off)
            r = world.cast(np.tile(o_m, (len(d_m), 1)), d_m)
            r = np.where(r <= max_range_m, r, np.inf)
            pts = d_s * np.where(np.isfinite(r), r, max_range_m)[:, None]
            clouds.append((topic, DenseCloud(stamp, name, pts.reshape(rings, azimuths, 3).astype(np.float32),
                                             r.reshape(rings, azimuths).astype(np.float32))))
    return SyntheticFlight(None, sparse_like.imu, sparse_like.ground_truth, tf, world, clouds)
