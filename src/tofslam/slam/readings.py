"""Range readings as rays in base_link: the SLAM's one input format for sparse and dense data.

Every zone reading (sparse) or LIDAR ray (dense) becomes a ray from its sensor's mount point:
a *hit* ends at the reported point; a reading with no valid target (status non-zero, no return,
or at/beyond the reach) becomes a *free-space* ray along its axis to the reach, never a hit. The
exception is a sigma fail (status 1) that reports a range: the zone saw targets whose returns
spread, and with ``sigma_fail_hits`` it is a hit at that range like a valid reading.

Zone axes for no-target readings come from the valid readings of the same zone (mean direction
from the sensor origin), so any ROI layout works without knowing it; a zone that never reported
a valid target falls back to its sensor's optical axis (x of its ``tof_NN`` frame).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from tofslam.errors import SlamError
from tofslam.sensors.kernels import STATUS_SIGMA_FAIL


@dataclass(frozen=True)
class RangeRays:
    """A time-ordered batch of rays in base_link.

    Attributes:
        stamps_ns: (N,) int64, when each ray was measured.
        cycle_ns: (N,) int64, read-out cycle (message header stamp) each ray belongs to.
        origins_base: (N, 3) float64 sensor mount points, metres.
        ends_base: (N, 3) float64 hit point, or the point at the reach for a free-space ray.
        is_hit: (N,) bool.
        sensor: (N,) int32 sensor index (-1 for dense LIDAR rays).
        zone: (N,) int32 zone index within the sensor (-1 for dense LIDAR rays).
    """

    stamps_ns: np.ndarray
    cycle_ns: np.ndarray
    origins_base: np.ndarray
    ends_base: np.ndarray
    is_hit: np.ndarray
    sensor: np.ndarray
    zone: np.ndarray

    def __len__(self) -> int:
        return len(self.stamps_ns)

    def take(self, idx) -> RangeRays:
        return RangeRays(
            self.stamps_ns[idx], self.cycle_ns[idx], self.origins_base[idx], self.ends_base[idx],
            self.is_hit[idx], self.sensor[idx], self.zone[idx],
        )

    @staticmethod
    def concatenate(parts: list[RangeRays]) -> RangeRays:
        return RangeRays(*(np.concatenate([getattr(p, f) for p in parts]) for f in (
            "stamps_ns", "cycle_ns", "origins_base", "ends_base", "is_hit", "sensor", "zone")))


@dataclass(frozen=True)
class ReachEstimate:
    """What the recording says about the sensors' reach.

    Attributes:
        reach_m: length of free-space rays of no-target readings.
        max_hit_range_m: valid readings at or beyond this are treated as no target (clamped).
        clamped_share: share of valid readings found piled up at the reach (the thesis's emulation
            shortens readings beyond the maximum distance to it, section 3.4.2).
        smear_from_m: valid readings from here up to the hit limit are dropped, neither hit nor
            free space (a smear toward the reach, see :func:`estimate_reach`; inf = none found).
        smear_ratio: reading density in the top band over the band below it (NaN: not checked);
            smear_share: share of valid readings in the smear.
    """

    reach_m: float
    max_hit_range_m: float
    clamped_share: float
    smear_from_m: float = float("inf")
    smear_ratio: float = float("nan")
    smear_share: float = 0.0


SMEAR_RATIO = 2.0
"""A top band holding this many times the readings of the band below it is a smear."""
SMEAR_MIN_READINGS = 200
"""Readings the band below must hold for the density ratio to be trusted."""


def estimate_reach(ranges_m: np.ndarray, valid: np.ndarray, reach_cfg: float | None, max_hit_cfg: float | None,
                   smear_band_m: float | None = None) -> ReachEstimate:
    """Reach and hit limit from the config, or from the valid ranges when the config says null.

    A clamp shows as a pile of valid readings within 5 mm of the largest one; then those readings
    are free space (as Cartographer's max_range below the filter's maximum does, thesis 3.5.1).

    A smear (``smear_band_m`` given): in a building the readings thin out with range, so when the
    last ``smear_band_m`` below the largest unclamped reading holds more than SMEAR_RATIO times
    the readings of the band before it, readings are being pushed toward the reach: zone cones
    that straddle it and average what they saw. On thesis-a with the thesis reading model at 4 m
    (13 x 4x4 30 Hz, seed 0) the readings reported at 3.5-4 m were 69.5 % more than 10 cm off,
    median -79.5 cm, against 28.5 % at 3-3.5 m. The ratio (seed 0) was 2.48-2.78 on the thesis
    model's multizone 4 m rows, 2.35 at 2x2 and 1.53 at 1x1 (a 27 degree cone), against 0.74-0.86
    on its 2.75 m rows and 0.65-1.35 on the physical model's rows. Hand-written: a check of this
    recording's own range histogram, which no library makes.
    """
    r = np.asarray(ranges_m, np.float64)[np.asarray(valid, bool)]
    r = r[np.isfinite(r)]
    if len(r) == 0:
        raise SlamError("no valid range readings in the recording (every reading has a non-zero status or no range)")
    r_max = float(r.max())
    clamped = float(np.mean(r >= r_max - 0.005))
    reach = float(reach_cfg) if reach_cfg is not None else r_max
    if max_hit_cfg is not None:
        max_hit = float(max_hit_cfg)
    elif clamped > 0.005:
        max_hit = r_max - 0.005
    else:
        max_hit = np.inf
    smear_from, ratio, smear_share = np.inf, float("nan"), 0.0
    if smear_band_m is not None:
        rest = r[r < min(max_hit, r_max - 0.005 if clamped > 0.005 else np.inf)]
        if len(rest):
            top = float(rest.max())
            n_top = int(np.sum(rest >= top - smear_band_m))
            n_below = int(np.sum((rest >= top - 2 * smear_band_m) & (rest < top - smear_band_m)))
            if n_below >= SMEAR_MIN_READINGS:
                ratio = n_top / n_below
                if ratio > SMEAR_RATIO:
                    smear_from = top - smear_band_m
                    smear_share = n_top / len(r)
    return ReachEstimate(reach, max_hit, clamped, smear_from, ratio, smear_share)


def sensor_mounts(tf_static: dict, sensors: np.ndarray) -> tuple[dict[int, np.ndarray], dict[int, np.ndarray], list[int]]:
    """Mount point and optical axis in base_link of each sensor from ``tof_NN`` static frames.

    Returns:
        (origins by sensor, axes by sensor, sensors without a frame: origin 0 and axis from data).
    """
    from tofslam.geometry import rotmat_from_wxyz

    origins: dict[int, np.ndarray] = {}
    axes: dict[int, np.ndarray] = {}
    missing: list[int] = []
    for s in np.unique(sensors).tolist():
        tf = tf_static.get(f"tof_{s:02d}") or tf_static.get(f"tof_{s}")
        if tf is None:
            missing.append(int(s))
            continue
        origins[int(s)] = np.asarray(tf.translation_xyz, np.float64)
        axes[int(s)] = rotmat_from_wxyz(tf.quat_wxyz)[:, 0]
    return origins, axes, missing


_CHUNK = 65536
"""Readings converted to rays per pass (bounds the temporaries of :func:`tof_rays`)."""


def hit_limits(n_sensors: int, reach: ReachEstimate, sensor_max_hit_m: dict[int, float] | None) -> np.ndarray:
    """(n_sensors,) range from which each sensor's valid readings count as no target (see :func:`tof_rays`)."""
    limit_of = np.full(n_sensors, reach.max_hit_range_m)
    for s, lim in (sensor_max_hit_m or {}).items():
        if 0 <= s < n_sensors:
            limit_of[s] = min(float(lim), reach.max_hit_range_m)
    return limit_of


def _far_sigma_fail(status: np.ndarray, rng: np.ndarray, limit: np.ndarray, share: float) -> np.ndarray:
    """Sigma-fail readings at or beyond ``share`` of their hit limit but below it (the ones dropped)."""
    return (status == STATUS_SIGMA_FAIL) & (rng >= share * limit) & (rng < limit)


def sigma_fail_dropped(tof, reach: ReachEstimate, sensor_max_hit_m: dict[int, float] | None, share: float) -> int:
    """How many sigma-fail readings :func:`tof_rays` drops at ``sigma_fail_share`` = ``share``."""
    sensor = tof.sensor.astype(np.int64)
    if len(sensor) == 0:
        return 0
    limit = hit_limits(int(sensor.max()) + 1, reach, sensor_max_hit_m)[sensor]
    with np.errstate(invalid="ignore"):
        far = _far_sigma_fail(tof.status, tof.ranges_m.astype(np.float64), limit, share)
    return int(np.sum(np.all(np.isfinite(tof.points_base[far]), axis=1)))


def tof_rays(tof, tf_static: dict, reach: ReachEstimate, min_range_m: float,
             sensor_max_hit_m: dict[int, float] | None = None,
             sigma_fail_hits: bool = False, sigma_fail_share: float | None = None) -> tuple[RangeRays, list[int]]:
    """Rays of every zone reading of a sparse recording.

    Args:
        tof: :class:`tofslam.io.bag.TofPoints`.
        tf_static: child frame -> StaticTransform (``tof_NN`` frames give the mount points).
        reach: see :func:`estimate_reach`.
        min_range_m: valid readings closer than this are dropped.
        sensor_max_hit_m: per sensor index, valid readings at or beyond this count as no target
            too (the mode's reach, :func:`mode_reaches`); sensors not listed use ``reach`` alone.
        sigma_fail_hits: readings of status 1 (sigma fail) that carry a range are hits like valid
            ones (a VL53L1X reports the range of a zone whose returns spread: their blend).
        sigma_fail_share: sigma-fail readings at or beyond this share of their sensor's hit limit
            (its mode's reach, else the recording's; none when neither is known) are dropped,
            neither hit nor free space; None = kept up to the limit valid readings have.

    Returns:
        (rays, sensors without a tf_static frame).
    """
    n = len(tof)
    sensor = tof.sensor.astype(np.int32)
    origins_by, axes_by, missing = sensor_mounts(tf_static, sensor)
    n_sensors = int(sensor.max()) + 1 if n else 0
    origin_of = np.zeros((n_sensors, 3))
    limit_of = hit_limits(n_sensors, reach, sensor_max_hit_m)
    for s, o in origins_by.items():
        origin_of[s] = o
    key = sensor.astype(np.int64) * 256 + tof.zone.astype(np.int64)
    ukeys, inv = np.unique(key, return_inverse=True)
    # Two passes over chunks of readings: float64 (n, 3) temporaries of a 500k-reading flight
    # took 260 MB at once.
    chunks = [slice(a, min(a + _CHUNK, n)) for a in range(0, n, _CHUNK)]

    def _valid(c: slice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pts = tof.points_base[c].astype(np.float64)
        rng = tof.ranges_m[c].astype(np.float64)
        vec = pts - origin_of[sensor[c]]
        norm = np.linalg.norm(vec, axis=1)
        status = tof.status[c]
        ranged = (status == 0) | ((status == STATUS_SIGMA_FAIL) & sigma_fail_hits)
        ok = ranged & np.isfinite(rng) & np.all(np.isfinite(pts), axis=1) & (norm > 1e-6)
        return ok, vec, norm

    # Mean axis per (sensor, zone) from valid readings.
    dir_sum = np.zeros((len(ukeys), 3))
    valid_all = np.zeros(n, bool)
    for c in chunks:
        ok, vec, norm = _valid(c)
        valid_all[c] = ok
        np.add.at(dir_sum, inv[c][ok], vec[ok] / norm[ok, None])
    dn = np.linalg.norm(dir_sum, axis=1)
    zone_axis = np.zeros_like(dir_sum)
    found = dn > 1e-9
    zone_axis[found] = dir_sum[found] / dn[found, None]
    for k in np.flatnonzero(~found):
        s = int(ukeys[k] // 256)
        zone_axis[k] = axes_by.get(s, np.array([1.0, 0.0, 0.0]))
    parts = []
    for c in chunks:
        valid = valid_all[c]
        rng = tof.ranges_m[c].astype(np.float64)
        limit = limit_of[sensor[c]]
        hit = valid & (rng < np.minimum(limit, reach.smear_from_m)) & (rng >= min_range_m)
        keep = hit | ~valid | (rng >= limit)  # a smeared reading is neither hit nor free space
        if sigma_fail_hits and sigma_fail_share is not None:
            # Dropped, not free space: the zone did see a target, only not where it says.
            far_sf = valid & _far_sigma_fail(tof.status[c], rng, limit, sigma_fail_share)
            hit &= ~far_sf
            keep &= ~far_sf
        org = origin_of[sensor[c][keep]]
        ends = np.where(hit[keep, None], tof.points_base[c][keep].astype(np.float64),
                        org + zone_axis[inv[c][keep]] * reach.reach_m)
        parts.append(RangeRays(
            tof.stamps_ns[c][keep].astype(np.int64), tof.header_stamps_ns[c][keep].astype(np.int64), org, ends,
            hit[keep], sensor[c][keep], tof.zone[c][keep].astype(np.int32),
        ))
    if not parts:
        return RangeRays(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)),
                         np.zeros(0, bool), np.zeros(0, np.int32), np.zeros(0, np.int32)), missing
    rays = RangeRays.concatenate(parts) if len(parts) > 1 else parts[0]
    return rays, missing


def mode_reaches(layout, share: float = 1.0) -> dict[int, float]:
    """Sensor index -> ``share`` of its operating mode's reach (:meth:`OperatingMode.figures`), metres.

    Beyond the reach a VL53L1X still reports valid ranges, but compressed toward it as the signal
    fades: thesis sections 4.1.2 and 4.2.4 measured 2.75 m at a true 3 m for 4x4 and 3x3 zones,
    and the physical reading model reproduces it (about -15 cm at a true 2.5-3 m for 3x3, long
    preset). Such hits shift whole walls toward the drone, so the SLAM counts them as no target.

    The reach holds for a target facing the zone. An oblique wall returns less signal, about the
    cos of its incidence, so its readings are compressed from ``reach * sqrt(cos)`` on: the
    SLAM's hits stop at a ``share`` of the reach (``filter.mode_reach_hit_share``).
    """
    return {int(s.index): float(share) * float(s.mode.figures().reach_m) for s in layout.sensors}


def dense_cloud_rays(cloud, T_base_lidar: np.ndarray, tilt: np.ndarray, min_z_m: float, max_z_m: float,
                     min_range_m: float, reach_m: float) -> RangeRays:
    """Rays of one dense LIDAR sweep, pre-filtered to those that can enter a 2D scan.

    Rays whose end, levelled with the sweep's attitude, falls outside the z band (floor and
    ceiling hits, steep free-space rays) are dropped here already: they are most of the 8192
    rays of a hemisphere and would never be inserted.

    Args:
        cloud: :class:`tofslam.io.bag.DenseCloud`.
        T_base_lidar: (4, 4) static transform of the cloud's frame.
        tilt: (3, 3) roll/pitch rotation at the sweep time (body -> gravity-aligned heading frame).
    """
    rng = cloud.ranges_m.reshape(-1).astype(np.float64)
    pts = cloud.points_xyz.reshape(-1, 3).astype(np.float64)
    R = T_base_lidar[:3, :3]
    t = T_base_lidar[:3, 3]
    ends = pts @ R.T + t
    hit = np.isfinite(rng) & (rng >= min_range_m) & (rng < reach_m)
    free = ~np.isfinite(rng) | (rng >= reach_m)
    lvl_z = ends @ tilt[2] if tilt is not None else ends[:, 2]
    org_z = float(tilt[2] @ t)
    margin = 0.05
    keep_hit = hit & (lvl_z >= min_z_m - margin) & (lvl_z <= max_z_m + margin)
    # Free rays: keep those that stay in the band for at least 1/2 of their length.
    dz = lvl_z - org_z
    half_z = org_z + 0.5 * dz
    keep_free = free & (half_z >= min_z_m) & (half_z <= max_z_m)
    keep = keep_hit | keep_free
    n = int(keep.sum())
    return RangeRays(
        np.full(n, cloud.stamp_ns, np.int64), np.full(n, cloud.stamp_ns, np.int64), np.tile(t, (n, 1)),
        ends[keep], keep_hit[keep], np.full(n, -1, np.int32), np.full(n, -1, np.int32),
    )


def iter_cycles(rays: RangeRays) -> Iterator[RangeRays]:
    """Split rays into read-out cycles (runs of equal ``cycle_ns``, in time order)."""
    if len(rays) == 0:
        return
    # Already in cycle order (the usual case): slices are views, no copy of the readings.
    order = None if np.all(np.diff(rays.cycle_ns) >= 0) else np.argsort(rays.cycle_ns, kind="stable")
    c = rays.cycle_ns if order is None else rays.cycle_ns[order]
    cuts = np.concatenate([[0], np.flatnonzero(np.diff(c)) + 1, [len(rays)]])
    for a, b in zip(cuts[:-1], cuts[1:]):
        yield rays.take(slice(int(a), int(b)) if order is None else order[a:b])
