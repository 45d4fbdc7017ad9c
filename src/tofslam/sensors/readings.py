"""Zone readings of a sensor array: zone tables, read-out schedules and the two ray sources.

Reading models (``model``):

* ``thesis`` - sections 3.4.2-3.4.3 made precise: work in base_link (each dense point moved
  there by its lidar's static transform; a ray without a return counts as the point at the
  dense max range along its ray, as in the thesis's Gazebo data); a point belongs to a zone
  when the angle between (point - mount) and the zone axis is below the zone's half-angle
  (eq. 3.1-3.4); the reading is the mean of those points (x, y, z averaged); its range is the
  distance from the mount to the mean point, and a mean point farther than the max distance is
  moved along the same direction to it (eq. 3.5-3.10). Status 0 (2 only for an empty zone).
* ``physical`` - what the VL53L1X reports: every return in the zone is weighted by its signal
  ``reflectance * cos(incidence) * solid_angle / r^2`` and the ranges are blended (ST: the
  sensor merges all returns in its field of view into one distance, near + far giving something
  in between with a larger sigma); noise, beyond-reach bias, limits and the ULD status codes
  follow the mode's figures (:mod:`tofslam.sensors.modes`). The point lies on the zone axis at
  the reported range.

Ray sources (``source``):

* ``recording`` - the dense recording's rays. The dense pattern is fixed, so the rays that can
  fall in each zone are found once per layout (section 3.4.2: "it's enough to filter for angles
  only once and use the indexes"); each sweep is then a gather + reduce over those candidates
  with the exact cone test. With zone timing, a zone read at time t uses the sweep nearest t
  (at most half a sweep period away) with the sensor placed at its pose at t relative to the
  sweep's pose (ground truth): the world is static, so that is the scene the sensor saw.
* ``cast`` - rays cast from each sensor's own mount point into the world mesh at the reading's
  exact pose, on a regular sub-zone grid (``cast_spacing_deg``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from tofslam.geometry import Trajectory
from tofslam.sensors import kernels as K
from tofslam.sensors.layout import Layout
from tofslam.sensors.modes import REFERENCE_REFLECTANCE
from tofslam.sensors.vl53l1x import sample_zone

MODELS = {"thesis": K.MODEL_THESIS, "physical": K.MODEL_PHYSICAL}


@dataclass(frozen=True)
class ZoneTable:
    """Every zone of a layout, flattened (G = total zone count).

    Attributes:
        sensor: (G,) sensor index; zone: (G,) zone index within its sensor.
        first: (S + 1,) zones of sensor s are ``first[s]:first[s+1]``.
        mount: (G, 3) mount point (base_link). rot: (G, 3, 3) R_base_zone.
        tan: (G, 2) tangents of the half-angles (zone y, z). half_max_deg: (G,) larger half-angle.
        params: (G, N_PARAMS) physical-model parameters (see kernels.P_*).
        shape: (G,) cast sample pattern per zone; shape_ptr/dirs/omega/nbr: the patterns (CSR).
    """

    sensor: np.ndarray
    zone: np.ndarray
    first: np.ndarray
    mount: np.ndarray
    rot: np.ndarray
    tan: np.ndarray
    half_max_deg: np.ndarray
    params: np.ndarray
    shape: np.ndarray
    shape_ptr: np.ndarray
    shape_dirs: np.ndarray
    shape_omega: np.ndarray
    shape_nbr: np.ndarray

    def __len__(self) -> int:
        return len(self.sensor)


def build_zone_table(layout: Layout, cast_spacing_deg: float = 0.5) -> ZoneTable:
    """Flatten a layout's zones and their model parameters."""
    sensor, zone, first, mount, rot, tan, half_max, params, shape = [], [], [0], [], [], [], [], [], []
    shapes: dict[tuple[float, float], int] = {}
    patterns = []
    for s in layout.sensors:
        fig = s.mode.figures()
        r_bs = s.rotation_base_sensor
        for z in s.mode.zones:
            sensor.append(s.index)
            zone.append(z.index)
            mount.append(s.position_base)
            rot.append(r_bs @ z.rotation_sensor_zone)
            tan.append([np.tan(np.radians(z.half_angle_h_deg)), np.tan(np.radians(z.half_angle_v_deg))])
            half_max.append(max(z.half_angle_h_deg, z.half_angle_v_deg))
            p = np.zeros(K.N_PARAMS)
            p[K.P_AREA] = z.area_fraction
            p[K.P_S_REACH] = REFERENCE_REFLECTANCE * z.area_fraction / fig.reach_m**2
            p[K.P_S_FAIL] = REFERENCE_REFLECTANCE * z.area_fraction / fig.limit_m**2
            p[K.P_NOISE_C] = fig.noise_c
            p[K.P_BIAS_B] = fig.bias_b
            p[K.P_SIGMA_LIMIT] = fig.sigma_limit_m
            p[K.P_BUDGET_MS] = s.mode.timing_budget_ms
            p[K.P_LIMIT_M] = fig.limit_m
            params.append(p)
            key = (round(z.half_angle_h_deg, 9), round(z.half_angle_v_deg, 9))
            if key not in shapes:
                shapes[key] = len(patterns)
                patterns.append(sample_zone(z.half_angle_h_deg, z.half_angle_v_deg, cast_spacing_deg))
            shape.append(shapes[key])
        first.append(len(sensor))
    ptr = np.zeros(len(patterns) + 1, dtype=np.int64)
    ptr[1:] = np.cumsum([len(p.solid_angle_sr) for p in patterns])
    return ZoneTable(
        sensor=np.asarray(sensor, dtype=np.int64),
        zone=np.asarray(zone, dtype=np.int64),
        first=np.asarray(first, dtype=np.int64),
        mount=np.ascontiguousarray(mount, dtype=np.float64),
        rot=np.ascontiguousarray(rot, dtype=np.float64),
        tan=np.ascontiguousarray(tan, dtype=np.float64),
        half_max_deg=np.asarray(half_max, dtype=np.float64),
        params=np.ascontiguousarray(params, dtype=np.float64),
        shape=np.asarray(shape, dtype=np.int64),
        shape_ptr=ptr,
        shape_dirs=np.ascontiguousarray(np.concatenate([p.dirs_zone for p in patterns])),
        shape_omega=np.ascontiguousarray(np.concatenate([p.solid_angle_sr for p in patterns])),
        shape_nbr=np.ascontiguousarray(np.concatenate([p.neighbours for p in patterns])),
    )


# --------------------------------------------------------------------------------------------
# Schedules
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Schedule:
    """Zone readings to produce, sorted by measurement time.

    Attributes:
        zone_id: (N,) index into the ZoneTable.
        stamps_ns: (N,) when the zone is measured.
        header_ns: (N,) start of the read-out cycle the reading belongs to (message stamp).
        cycle: (N,) global cycle id (readings of one sensor's cycle share it).
    """

    zone_id: np.ndarray
    stamps_ns: np.ndarray
    header_ns: np.ndarray
    cycle: np.ndarray

    def __len__(self) -> int:
        return len(self.zone_id)

    def take(self, keep: np.ndarray) -> Schedule:
        return Schedule(self.zone_id[keep], self.stamps_ns[keep], self.header_ns[keep], self.cycle[keep])


def _sorted(zone_id, stamps, header, cycle) -> Schedule:
    zone_id = np.asarray(zone_id, dtype=np.int64)
    stamps = np.asarray(stamps, dtype=np.int64)
    header = np.asarray(header, dtype=np.int64)
    cycle = np.asarray(cycle, dtype=np.int64)
    order = np.lexsort((zone_id, stamps))
    return Schedule(zone_id[order], stamps[order], header[order], cycle[order])


def zone_schedule(layout: Layout, table: ZoneTable, t0_ns: int, t1_ns: int, cycle_ms: float | None = None) -> Schedule:
    """Single-shot read-out: each sensor measures its zones one after another, cycle after cycle.

    All sensors start their first cycle at ``t0_ns`` (a data collector triggering them
    together); zone k of a cycle starting at c is measured at ``c + (k + 0.5) * slot`` (the
    middle of its slot); only complete cycles ending by ``t1_ns`` are kept.

    Args:
        cycle_ms: override every sensor's cycle time (None: the mode's figure).
    """
    zone_ids, stamps, headers, cycles = [], [], [], []
    cycle_base = 0
    for s in layout.sensors:
        fig = s.mode.figures()
        cycle_ns = int(round((cycle_ms if cycle_ms is not None else fig.cycle_ms) * 1e6))
        n_zones = s.mode.zone_count
        count = max(0, (int(t1_ns) - int(t0_ns)) // cycle_ns)
        starts = int(t0_ns) + np.arange(count, dtype=np.int64) * cycle_ns
        offsets = np.round((np.arange(n_zones) + 0.5) * cycle_ns / n_zones).astype(np.int64)
        g0 = table.first[s.index]
        zone_ids.append(np.tile(np.arange(g0, g0 + n_zones), count))
        stamps.append((starts[:, None] + offsets[None, :]).reshape(-1))
        headers.append(np.repeat(starts, n_zones))
        cycles.append(np.repeat(cycle_base + np.arange(count), n_zones))
        cycle_base += count
    if not zone_ids:
        return _sorted([], [], [], [])
    return _sorted(np.concatenate(zone_ids), np.concatenate(stamps), np.concatenate(headers), np.concatenate(cycles))


class ThesisKeeper:
    """Section 3.4.1: a sweep is used by a sensor only if its sampling time has passed since the last one it used."""

    def __init__(self, layout: Layout, table: ZoneTable, cycle_ms: float | None = None):
        self.table = table
        self.sampling_ns = np.array(
            [
                int(round((cycle_ms if cycle_ms is not None else s.mode.figures().thesis_sampling_ms) * 1e6))
                for s in layout.sensors
            ],
            dtype=np.int64,
        )
        self.last = np.full(len(layout.sensors), np.iinfo(np.int64).min // 2, dtype=np.int64)
        self.cycles = 0

    def readings_at(self, stamp_ns: int) -> Schedule:
        """Readings (every zone, t = 0) of the sensors that keep the sweep at ``stamp_ns``."""
        keep = stamp_ns - self.last >= self.sampling_ns
        sensors = np.nonzero(keep)[0]
        self.last[sensors] = stamp_ns
        if len(sensors) == 0:
            return _sorted([], [], [], [])
        zone_ids = np.concatenate([np.arange(self.table.first[s], self.table.first[s + 1]) for s in sensors])
        counts = np.diff(self.table.first)[sensors]
        cycle = np.repeat(self.cycles + np.arange(len(sensors)), counts)
        self.cycles += len(sensors)
        stamps = np.full(len(zone_ids), stamp_ns, dtype=np.int64)
        return _sorted(zone_ids, stamps, stamps, cycle)


def thesis_schedule_clock(layout: Layout, table: ZoneTable, t0_ns: int, t1_ns: int, cycle_ms: float | None = None) -> Schedule:
    """Thesis timing without a sweep clock (direct cast): every zone at the sampling instants."""
    zone_ids, stamps, cycles = [], [], []
    base = 0
    for s in layout.sensors:
        period = int(round((cycle_ms if cycle_ms is not None else s.mode.figures().thesis_sampling_ms) * 1e6))
        starts = np.arange(int(t0_ns), int(t1_ns) + 1, period, dtype=np.int64)
        n_zones = s.mode.zone_count
        g0 = table.first[s.index]
        zone_ids.append(np.tile(np.arange(g0, g0 + n_zones), len(starts)))
        stamps.append(np.repeat(starts, n_zones))
        cycles.append(np.repeat(base + np.arange(len(starts)), n_zones))
        base += len(starts)
    z, st, c = np.concatenate(zone_ids), np.concatenate(stamps), np.concatenate(cycles)
    return _sorted(z, st, st, c)


# --------------------------------------------------------------------------------------------
# Poses
# --------------------------------------------------------------------------------------------


class PoseInterpolator:
    """T_map_base at arbitrary stamps: linear position, slerp rotation; built once (the
    Trajectory.interpolate helper rebuilds its Slerp on every call)."""

    def __init__(self, traj: Trajectory):
        self.t0 = int(traj.stamps_ns[0])
        self.t_ref = (traj.stamps_ns - self.t0).astype(np.float64)
        self.pos = traj.positions_xyz
        self.slerp = Slerp(self.t_ref, traj.rotations)
        self.span = (int(traj.stamps_ns[0]), int(traj.stamps_ns[-1]))
        self.quats_xyzw = traj.rotations.as_quat()

    def at(self, stamp_ns: int) -> tuple[np.ndarray, np.ndarray]:
        """((3, 3), (3,)) pose at one stamp, the same interpolation as ``__call__``.

        Written out for a single stamp because a scipy Slerp call costs ~0.25 ms, which at one
        call per dense sweep is a fifth of the recording source's time budget.
        """
        t = float(np.clip(int(stamp_ns) - self.t0, self.t_ref[0], self.t_ref[-1]))
        i = int(np.clip(np.searchsorted(self.t_ref, t, side="right") - 1, 0, len(self.t_ref) - 2))
        f = (t - self.t_ref[i]) / (self.t_ref[i + 1] - self.t_ref[i])
        pos = self.pos[i] + f * (self.pos[i + 1] - self.pos[i])
        q0, q1 = self.quats_xyzw[i], self.quats_xyzw[i + 1]
        dot = float(q0 @ q1)
        if dot < 0.0:
            q1, dot = -q1, -dot
        if dot > 0.9995:
            q = q0 + f * (q1 - q0)
        else:
            theta = np.arccos(dot)
            q = (np.sin((1.0 - f) * theta) * q0 + np.sin(f * theta) * q1) / np.sin(theta)
        return Rotation.from_quat(q / np.linalg.norm(q)).as_matrix(), pos

    def __call__(self, stamps_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((N, 3, 3) R_map_base, (N, 3) p_map_base)."""
        t = (np.asarray(stamps_ns, dtype=np.int64) - self.t0).astype(np.float64)
        t = np.clip(t, self.t_ref[0], self.t_ref[-1])
        pos = np.column_stack([np.interp(t, self.t_ref, self.pos[:, k]) for k in range(3)])
        return self.slerp(t).as_matrix(), pos

    def max_rates(self) -> tuple[float, float]:
        """(max speed m/s, max angular rate rad/s) between consecutive poses."""
        if len(self.t_ref) < 2:
            return 0.0, 0.0
        dt = np.diff(self.t_ref) * 1e-9
        v = np.linalg.norm(np.diff(self.pos, axis=0), axis=1) / dt
        rots = self.slerp(self.t_ref)
        w = (rots[:-1].inv() * rots[1:]).magnitude() / dt
        return float(v.max()), float(w.max())


# --------------------------------------------------------------------------------------------
# Dense recording source
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DensePattern:
    """The fixed ray pattern of the dense lidars, in base_link.

    Attributes:
        lidar_rot, lidar_trans: (L, 3, 3), (L, 3) static T_base_lidar.
        ray_lidar, ray_index: (R,) lidar and flat ray index of each global ray.
        origins, dirs: (R, 3) ray origin and unit direction in base_link.
        omega: (R,) solid angle per ray; nbr: (R, 4) global ids of grid neighbours (-1 none).
        shapes: (H, W) of each lidar.
    """

    lidar_rot: np.ndarray
    lidar_trans: np.ndarray
    ray_lidar: np.ndarray
    ray_index: np.ndarray
    origins: np.ndarray
    dirs: np.ndarray
    omega: np.ndarray
    nbr: np.ndarray
    shapes: tuple[tuple[int, int], ...]


def dense_pattern(points_xyz: list[np.ndarray], T_base_lidar: list[np.ndarray]) -> DensePattern:
    """Ray directions, solid angles and grid neighbours from one sweep of each lidar.

    Args:
        points_xyz: per lidar (H, W, 3) points of a sweep (every ray has a point: the hit or
            the max-range point along it, so each ray's direction is known).
        T_base_lidar: per lidar (4, 4) static transform.
    """
    rots, trans, lid, idx, origins, dirs, omegas, nbrs, shapes = [], [], [], [], [], [], [], [], []
    offset = 0
    for li, (pts, T) in enumerate(zip(points_xyz, T_base_lidar)):
        h, w = pts.shape[:2]
        shapes.append((h, w))
        p = pts.astype(np.float64)
        norm = np.linalg.norm(p, axis=-1, keepdims=True)
        u = np.where(norm > 0, p / np.where(norm > 0, norm, 1.0), 0.0)
        # Solid angle per ray from the chords to its grid neighbours (one-sided at the edges);
        # the azimuth wraps when the columns span the full circle.
        wraps = w > 2 and np.linalg.norm(u[:, 0] - u[:, -1], axis=-1).mean() < 1.5 * np.linalg.norm(u[:, 0] - u[:, 1], axis=-1).mean()
        if wraps:
            du = 0.5 * np.linalg.norm(np.roll(u, -1, axis=1) - np.roll(u, 1, axis=1), axis=-1)
        else:
            du = np.linalg.norm(np.gradient(u, axis=1), axis=-1) if w > 1 else np.ones((h, w))
        dv = np.linalg.norm(np.gradient(u, axis=0), axis=-1) if h > 1 else np.ones((h, w))
        omega = du * dv
        rows, cols = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
        flat = rows * w + cols

        def at(r, c, ok):
            return np.where(ok, offset + (np.clip(r, 0, h - 1) * w + np.clip(c, 0, w - 1) % w), -1)

        if wraps:
            left, right = at(rows, (cols - 1) % w, True), at(rows, (cols + 1) % w, True)
        else:
            left, right = at(rows, cols - 1, cols > 0), at(rows, cols + 1, cols < w - 1)
        lower, upper = at(rows - 1, cols, rows > 0), at(rows + 1, cols, rows < h - 1)
        R, t = T[:3, :3], T[:3, 3]
        rots.append(R)
        trans.append(t)
        lid.append(np.full(h * w, li, dtype=np.int64))
        idx.append(flat.reshape(-1).astype(np.int64))
        origins.append(np.broadcast_to(t, (h * w, 3)))
        dirs.append(u.reshape(-1, 3) @ R.T)
        omegas.append(omega.reshape(-1))
        nbrs.append(np.stack([left, right, lower, upper], axis=-1).reshape(-1, 4))
        offset += h * w
    return DensePattern(
        lidar_rot=np.ascontiguousarray(rots, dtype=np.float64),
        lidar_trans=np.ascontiguousarray(trans, dtype=np.float64),
        ray_lidar=np.concatenate(lid),
        ray_index=np.concatenate(idx),
        origins=np.ascontiguousarray(np.concatenate(origins)),
        dirs=np.ascontiguousarray(np.concatenate(dirs)),
        omega=np.ascontiguousarray(np.concatenate(omegas)),
        nbr=np.ascontiguousarray(np.concatenate(nbrs)).astype(np.int64),
        shapes=tuple(shapes),
    )


def candidate_sets(
    pattern: DensePattern, table: ZoneTable, margin_deg: float, min_range_m: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """CSR (ptr (G+1,), ray ids) of the dense rays that can fall in each zone (section 3.4.2).

    Args:
        margin_deg: extra angle around each zone's cone, covering the sensor's motion between
            a sweep and the zone's read-out time (for points beyond a near distance; nearer
            returns are handled per sweep, see :func:`read_dense_sweep`).
        min_range_m: the sets cover returns at this lidar range or farther; pass the same
            value as ``near_range_m`` to :func:`read_dense_sweep`, which tests nearer returns
            against every zone. A lidar origin just in front of a sensor (the up and down
            sensors of sphere-43) would otherwise make every ray of that lidar a candidate.
    """
    axes = np.ascontiguousarray(table.rot[:, :, 0])
    thr = np.radians(table.half_max_deg + margin_deg)
    cos_thr = np.cos(np.minimum(thr, np.radians(179.0)))
    # Seen from the mount, a return at range >= s_min lies within asin(|o - m| / s_min) of its
    # ray direction: rays farther than that from the cone cannot qualify (one dot product).
    offset = np.linalg.norm(table.mount[:, None, :] - pattern.lidar_trans[None, :, :], axis=-1)  # (G, L)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(min_range_m > 0, offset / max(min_range_m, 1e-12), np.inf)
    beta = np.where(ratio < 1.0, np.arcsin(np.minimum(ratio, 1.0)), np.pi)
    cos_reject = np.where(thr[:, None] + beta < np.pi, np.cos(np.minimum(thr[:, None] + beta, np.pi)), -2.0)
    mask = np.zeros((len(table), len(pattern.dirs)), dtype=np.bool_)
    K.candidate_mask(
        pattern.origins, pattern.dirs, pattern.ray_lidar, table.mount, axes, cos_thr, np.ascontiguousarray(cos_reject),
        float(min_range_m), mask,
    )
    ptr = np.zeros(len(table) + 1, dtype=np.int64)
    ptr[1:] = np.cumsum(mask.sum(axis=1))
    return ptr, np.nonzero(mask)[1].astype(np.int64)


@dataclass
class ReadingsOut:
    """Outputs of a batch of readings (base_link at each reading's time)."""

    points_base: np.ndarray
    ranges_m: np.ndarray
    status: np.ndarray

    @classmethod
    def empty(cls, n: int) -> ReadingsOut:
        return cls(np.full((n, 3), np.nan), np.full(n, np.nan), np.zeros(n, dtype=np.uint8))


def read_dense_sweep(
    points: np.ndarray,
    ranges: np.ndarray,
    pattern: DensePattern,
    cand: tuple[np.ndarray, np.ndarray],
    table: ZoneTable,
    zone_id: np.ndarray,
    sweep_rot: np.ndarray,
    sweep_pos: np.ndarray,
    reading_rot: np.ndarray,
    reading_pos: np.ndarray,
    noise: np.ndarray,
    model: str,
    reflectance: float,
    max_range_m: float,
    near_range_m: float = 0.0,
) -> ReadingsOut:
    """Zone readings from one sweep (see :func:`tofslam.sensors.kernels.dense_readings`).

    Args:
        points: (L, P, 3) float32 sweep points per lidar (its own frame).
        ranges: (L, P) float32 (+inf = no return).
        zone_id: (N,) zones to read.
        sweep_rot, sweep_pos: (3, 3), (3,) T_map_base at the sweep.
        reading_rot, reading_pos: (N, 3, 3), (N, 3) T_map_base at each reading's time.
        noise: (N,) standard normal draws.
        near_range_m: rays returning nearer than this (lidar range) are tested against every
            zone: the candidate sets are exact only beyond it (see :func:`candidate_sets`).
    """
    n = len(zone_id)
    out = ReadingsOut.empty(n)
    if n == 0:
        return out
    flat = ranges.reshape(-1)
    is_near = flat < near_range_m
    near_idx = np.flatnonzero(is_near).astype(np.int64) if near_range_m > 0 else np.empty(0, dtype=np.int64)
    K.dense_readings(
        points, ranges, pattern.lidar_rot, pattern.lidar_trans, pattern.ray_lidar, pattern.ray_index, pattern.omega,
        pattern.nbr, cand[0], cand[1], near_idx, is_near, np.ascontiguousarray(zone_id, dtype=np.int64),
        np.ascontiguousarray(sweep_rot, dtype=np.float64), np.ascontiguousarray(sweep_pos, dtype=np.float64),
        np.ascontiguousarray(reading_rot, dtype=np.float64), np.ascontiguousarray(reading_pos, dtype=np.float64),
        table.mount, table.rot, table.tan, table.params, np.ascontiguousarray(noise, dtype=np.float64),
        MODELS[model], float(reflectance), float(max_range_m), out.points_base, out.ranges_m, out.status,
    )
    return out


# --------------------------------------------------------------------------------------------
# Direct cast source
# --------------------------------------------------------------------------------------------


def read_cast(
    caster,
    table: ZoneTable,
    zone_id: np.ndarray,
    rot_map_base: np.ndarray,
    pos_map_base: np.ndarray,
    noise: np.ndarray,
    model: str,
    reflectance: float,
    max_range_m: float,
    cast_range_m: float,
    no_return_m: float,
    max_rays: int = 2_000_000,
) -> ReadingsOut:
    """Zone readings by casting each zone's sub-zone rays from the sensor at its pose.

    Args:
        caster: object with ``cast(origins (N,3), dirs (N,3), max_range_m) -> (N,) float32``.
        zone_id: (N,) zones; rot_map_base/pos_map_base: (N, 3, 3)/(N, 3) pose per reading.
        cast_range_m: rays are cast this far (+inf beyond).
        no_return_m: thesis model: range of a ray without a hit.
        max_rays: rays per cast batch (memory bound).
    """
    n = len(zone_id)
    out = ReadingsOut.empty(n)
    if n == 0:
        return out
    zone_id = np.ascontiguousarray(zone_id, dtype=np.int64)
    per = np.diff(table.shape_ptr)[table.shape[zone_id]]
    model_id = MODELS[model]
    start = 0
    while start < n:
        # As many readings as fit in max_rays (at least one).
        cum = np.cumsum(per[start:])
        stop = start + max(1, int(np.searchsorted(cum, max_rays, side="right")))
        sl = slice(start, stop)
        ray_ptr = np.zeros(stop - start + 1, dtype=np.int64)
        ray_ptr[1:] = np.cumsum(per[sl])
        total = int(ray_ptr[-1])
        origins = np.empty((total, 3), dtype=np.float32)  # what Embree takes: no conversion copy
        dirs = np.empty((total, 3), dtype=np.float32)
        K.cast_rays(
            zone_id[sl], np.ascontiguousarray(rot_map_base[sl]), np.ascontiguousarray(pos_map_base[sl]), table.mount,
            table.rot, table.shape, table.shape_ptr, table.shape_dirs, ray_ptr, origins, dirs,
        )
        hits = np.ascontiguousarray(caster.cast(origins, dirs, cast_range_m), dtype=np.float32)
        part = ReadingsOut.empty(stop - start)
        K.cast_readings(
            hits, ray_ptr, zone_id[sl], table.mount, table.rot, table.shape, table.shape_ptr, table.shape_dirs,
            table.shape_omega, table.shape_nbr, table.params, np.ascontiguousarray(noise[sl], dtype=np.float64),
            model_id, float(reflectance), float(no_return_m), float(max_range_m), part.points_base, part.ranges_m,
            part.status,
        )
        out.points_base[sl] = part.points_base
        out.ranges_m[sl] = part.ranges_m
        out.status[sl] = part.status
        start = stop
    return out


__all__ = [
    "DensePattern",
    "PoseInterpolator",
    "ReadingsOut",
    "Schedule",
    "ThesisKeeper",
    "ZoneTable",
    "build_zone_table",
    "candidate_sets",
    "dense_pattern",
    "read_cast",
    "read_dense_sweep",
    "thesis_schedule_clock",
    "zone_schedule",
]
