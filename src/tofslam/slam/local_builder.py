"""Local trajectory builder: IMU propagation, scan assembly, scan-to-submap matching, submaps.

Default (``imu.estimator: ins``): the error-state inertial navigator of :mod:`tofslam.slam.ins`
carries the full state; every ray is levelled and motion-compensated with the navigator's pose
at its own time; each matched scan is a measurement of (x, y, yaw) with the matcher's
covariance, and the node takes the navigator's posterior. Measured (study thesis-2d): rows not
lost 7 -> 16 of 17, 8 x 3x3 220 ms 2.75 m 98 cm (lost) -> 35 cm; with the later changes (5 cm
grids, 1 m no-target free space, the mode-reach cut, unknown cells masked, viewpoint-limited loop
closures, the pull along walls scaled down, gyro-compensated levelling) 17 of 17 and 6.9 cm.

The alternative ``complementary`` estimator, kept for comparison, is described below.

Position and velocity are carried by the horizontal Kalman filter of :mod:`tofslam.slam.motion`
(accelerometer between scans, matched positions with their covariance at each scan); yaw is
propagated with the gyro and corrected by the matcher. The filter gives the prediction (the
matcher's start and prior) and the velocity for motion compensation; the node itself keeps the
matched position (``matcher.keep_matched_position``): with the former 2 s gravity filter the
prediction lagged the motion (velocity ~13 % short: the accelerometer's horizontal force was
partly absorbed into the tilt), and fusing it into the node on top of the matcher's prior pull
shortened every step. The z-gyro bias is estimated online from matched minus predicted yaw
(:class:`tofslam.slam.motion.YawBiasEstimator`) and removed from the yaw prediction.

Follows Cartographer's ``LocalTrajectoryBuilder2D`` (Hess et al. 2016, section IV), adapted to
sparse time-of-flight arrays:

* every ray is levelled with the attitude at *its own* time and motion-compensated to the scan's
  reference time with the IMU yaw and the predicted velocity, so read-out cycles spread over
  hundreds of milliseconds can be accumulated into one scan;
* floor and ceiling hits are dropped with a z band relative to the drone (min_z/max_z);
  free-space rays are clipped where they leave the band;
* matching: a real-time correlative search when the prediction is uncertain, then least squares
  on the bicubic grid with translation/rotation priors (:mod:`tofslam.slam.matching`), optionally
  with free-space evidence (``matcher.free_space_weight``; off by default: measured no gain);
* a corridor-like scan (a translation direction with little information) keeps the motion
  prior along that direction instead of sliding (solution remapping);
* two overlapping active submaps, each new scan inserted into both; the older one is finished
  when the newer one holds ``num_scans`` scans.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from tofslam.slam.config import SlamConfig
from tofslam.slam.grid import ProbabilityGrid
from tofslam.slam.imu import AttitudeTrack
from tofslam.slam.ins import InertialNavigator
from tofslam.slam.motion import HorizontalKalman, YawBiasEstimator
from tofslam.slam.matching import (
    GEOMETRIC_CRITERIA,
    degeneracy_of,
    free_space_samples,
    match_correlative,
    match_least_squares,
    remap_along_degenerate,
)
from tofslam.slam.readings import RangeRays


def rot2(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """2D pose composition a * b (poses as (x, y, yaw))."""
    xy = a[:2] + rot2(a[2]) @ b[:2]
    return np.array([xy[0], xy[1], wrap_angle(a[2] + b[2])])


def inverse(a: np.ndarray) -> np.ndarray:
    r = rot2(-a[2])
    xy = -(r @ a[:2])
    return np.array([xy[0], xy[1], -a[2]])


def wrap_angle(a: float) -> float:
    return float((a + math.pi) % (2.0 * math.pi) - math.pi)


def transform_xy(pose: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(N, 2) points from the pose's frame into its parent frame."""
    return xy @ rot2(pose[2]).T + pose[:2]


@dataclass
class Scan:
    """One accumulated scan in its own frame (the levelled body at ``stamp_ns``).

    Attributes:
        stamp_ns: reference time (the last ray's time).
        first_ns: the first ray's time.
        hits_xy: (H, 2) float32 hit points, metres.
        hit_origins_xy: (H, 2) float32 sensor positions the hits were seen from.
        free_origins_xy, free_ends_xy: (F, 2) float32 free-space-only rays.
        n_rays: rays that entered before filtering; n_dropped_z: hits dropped by the z band.
        sensors: sensor indices seen.
        line_xy: (L, 2) float32 surface samples joining hits of this scan (see SurfaceConfig).
        hit_keys: (H,) int64 sensor * 256 + zone of each hit (-1 for dense rays).
        hit_stamps_ns: (H,) int64 measurement time of each hit.
        bridge_xy: (B, 2) float32 surface samples joining this scan to the previous one's hits
            (set when the scan is inserted).
        hit_weights, line_weights: (H,) and (L,) float32 weights of the hits and surface samples
            in the match (empty: all 1; see ``matcher.edge_hit_weight``).
    """

    stamp_ns: int
    first_ns: int
    hits_xy: np.ndarray
    hit_origins_xy: np.ndarray
    free_origins_xy: np.ndarray
    free_ends_xy: np.ndarray
    n_rays: int
    n_dropped_z: int
    sensors: np.ndarray
    line_xy: np.ndarray
    hit_keys: np.ndarray
    hit_stamps_ns: np.ndarray
    bridge_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.float32))
    hit_weights: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))
    line_weights: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))

    @property
    def match_points(self) -> np.ndarray:
        """(H + L, 2) float64 points the matcher aligns: hits and their surface samples."""
        if len(self.line_xy) == 0:
            return self.hits_xy.astype(np.float64)
        return np.concatenate([self.hits_xy, self.line_xy]).astype(np.float64)

    @property
    def match_weights(self) -> np.ndarray | None:
        """(H + L,) float64 weights of :attr:`match_points`, or None when every point weighs 1."""
        if len(self.hit_weights) == 0:
            return None
        return np.concatenate([self.hit_weights, self.line_weights]).astype(np.float64)

    def rays_in(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(starts, ends, is_hit) of all rays in the frame where this scan sits at ``pose``."""
        # Surface samples are hit-only rays (start = end: no free space cast for them).
        extra = np.concatenate([self.line_xy, self.bridge_xy])
        starts = np.concatenate([self.hit_origins_xy, extra, self.free_origins_xy]).astype(np.float64)
        ends = np.concatenate([self.hits_xy, extra, self.free_ends_xy]).astype(np.float64)
        is_hit = np.zeros(len(ends), bool)
        is_hit[: len(self.hits_xy) + len(extra)] = True
        return transform_xy(pose, starts), transform_xy(pose, ends), is_hit


# Flags after which the next match starts with a correlative search (the prediction is not trusted).
UNCERTAIN_FLAGS = ("low_score", "few_hits", "imu_gap", "data_gap", "diverged")


@dataclass
class Submap:
    """A probability grid in the local frame, anchored at ``origin_pose`` (yaw 0)."""

    index: int
    origin_pose: np.ndarray
    grid: ProbabilityGrid
    num_scans: int = 0
    finished: bool = False
    node_ids: list[int] = field(default_factory=list)


@dataclass(frozen=True)
class MatchRecord:
    """What a node's scan match told the navigator, in the local frame (``matches.csv``).

    Attributes:
        pose: (3,) x, y, yaw the match gave (after the remap along a degenerate direction).
        covariance: (3, 3) the covariance it was fused with (x, y, yaw; loose along a
            degenerate direction).
        n_points: points in the match.
        prediction: (3,) the navigator's prediction at the scan, before the update (None
            without the inertial navigator).
        prediction_covariance: (3, 3) its covariance (None likewise).
    """

    pose: np.ndarray
    covariance: np.ndarray
    n_points: int
    prediction: np.ndarray | None = None
    prediction_covariance: np.ndarray | None = None


@dataclass
class Node:
    """A trajectory node: one matched scan.

    Attributes:
        pose_local: (3,) x, y, yaw in the local SLAM frame.
        score: mean probability of the hits at the matched pose (NaN when not matched).
        degeneracy_ratio: min/max translation information eigenvalue (NaN when not matched).
        degenerate_dir: (2,) least-constrained direction, local frame.
        flags: reasons for low quality ('low_score', 'few_hits', 'imu_gap', 'data_gap', ...;
            'map_conflict', 'open_drift', 'unverified' and 'thin' are added at the end of the run, see
            PoseGraph.mark_map_conflicts, PoseGraph.mark_open_drift, PoseGraph.mark_unverified and
            PoseGraph.mark_thin).
        submaps: indices of the submaps the node constrains (matched against / inserted into).
        matched_submap: the submap it was matched against (-1 for the first scans).
        navigator: the inertial navigator's posterior at the node (``ins.STATE_COLUMNS``), or
            None without one (the complementary estimator).
        match: the scan match fused at the node (None when it was not matched).
        map_conflict: share of its hits older submaps saw as free beyond its own submaps' share
            (``PoseGraph.map_conflicts``, set at the end of the run; NaN when not judged).
    """

    index: int
    stamp_ns: int
    pose_local: np.ndarray
    scan: Scan
    score: float
    degeneracy_ratio: float
    degenerate: bool
    degenerate_dir: np.ndarray
    flags: list[str]
    submaps: list[int]
    matched_submap: int
    inserted: bool
    used_correlative: bool
    navigator: np.ndarray | None = None
    map_conflict: float = float("nan")
    match: MatchRecord | None = None

    @property
    def low_quality(self) -> bool:
        return bool(self.flags)


def _rotz_batch(xy: np.ndarray, ang: np.ndarray) -> np.ndarray:
    c, s = np.cos(ang), np.sin(ang)
    return np.column_stack([c * xy[:, 0] - s * xy[:, 1], s * xy[:, 0] + c * xy[:, 1]])


def segment_counts(a_xy: np.ndarray, b_xy: np.ndarray, spacing_m: float) -> np.ndarray:
    """(P,) number of points :func:`segment_samples` puts between each pair."""
    return np.floor(np.linalg.norm(b_xy - a_xy, axis=1) / spacing_m).astype(np.int64)


def segment_samples(a_xy: np.ndarray, b_xy: np.ndarray, spacing_m: float) -> np.ndarray:
    """(M, 2) points strictly between each pair a_i, b_i, at most ``spacing_m`` apart."""
    if len(a_xy) == 0:
        return np.zeros((0, 2))
    d = b_xy - a_xy
    m = segment_counts(a_xy, b_xy, spacing_m)
    total = int(m.sum())
    if total == 0:
        return np.zeros((0, 2))
    seg = np.repeat(np.arange(len(a_xy)), m)
    start = np.cumsum(m) - m
    k = np.arange(total) - np.repeat(start, m) + 1
    t = k / (m[seg] + 1.0)
    return a_xy[seg] + t[:, None] * d[seg]


def surface_links(xy: np.ndarray, keys: np.ndarray, stamps_ns: np.ndarray, cycles_ns: np.ndarray,
                  zones_per_side: int | None, max_distance_m: float, max_time_s: float,
                  join_adjacent: bool) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs of hits to join: consecutive hits of one zone, and adjacent zones of one read-out.

    Args:
        xy: (H, 2) hit points; keys: (H,) sensor * 256 + zone (negative = not a zone reading).
        zones_per_side: n of the n x n zoning (zone = row * n + column), None/1 = no adjacency.
    """
    ok = keys >= 0
    idx = np.flatnonzero(ok)
    pairs_a, pairs_b = [], []
    if len(idx) > 1:
        order = idx[np.lexsort((stamps_ns[idx], keys[idx]))]
        same = keys[order[1:]] == keys[order[:-1]]
        close_t = (stamps_ns[order[1:]] - stamps_ns[order[:-1]]) * 1e-9 <= max_time_s
        sel = same & close_t
        pairs_a.append(order[:-1][sel])
        pairs_b.append(order[1:][sel])
        if join_adjacent and zones_per_side and zones_per_side > 1:
            n = zones_per_side
            _, cyc = np.unique(cycles_ns[idx], return_inverse=True)
            comp = cyc.astype(np.int64) * 65536 * 256 + keys[idx]
            srt = np.argsort(comp)
            zone = keys[idx] % 256
            has_right = (zone % n) != n - 1
            target = comp + 1
            pos = np.searchsorted(comp[srt], target)
            pos_c = np.clip(pos, 0, len(srt) - 1)
            found = has_right & (comp[srt][pos_c] == target)
            pairs_a.append(idx[found])
            pairs_b.append(idx[srt[pos_c[found]]])
    if not pairs_a:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    a = np.concatenate(pairs_a)
    b = np.concatenate(pairs_b)
    near = np.linalg.norm(xy[a] - xy[b], axis=1) <= max_distance_m
    return a[near], b[near]


def range_edges(rays: RangeRays, zones_per_side: int | None, step_m: float) -> np.ndarray:
    """(N,) bool: zone hits whose horizontal neighbour zone (same sensor, same read-out) found no
    target or a range more than ``step_m`` away.

    Such a zone's cone straddles a wall's end or a step in depth, and its one range is a blend of
    both surfaces (the VL53L1X reports one target per zone). Zones are numbered ``row * n + column``
    with the columns horizontal (tofslam.sensors.vl53l1x); rays without a zone are never edges.
    """
    n = len(rays)
    edge = np.zeros(n, bool)
    if not zones_per_side or zones_per_side < 2 or n < 2:
        return edge
    zn = zones_per_side
    idx = np.flatnonzero((rays.sensor >= 0) & (rays.zone >= 0))
    if len(idx) < 2:
        return edge
    _, cyc = np.unique(rays.cycle_ns[idx], return_inverse=True)
    comp = (cyc.astype(np.int64) * 65536 + rays.sensor[idx].astype(np.int64)) * 256 + rays.zone[idx]
    srt = np.argsort(comp, kind="stable")
    comp_s = comp[srt]
    rng = np.linalg.norm(rays.ends_base[idx] - rays.origins_base[idx], axis=1)
    hit = rays.is_hit[idx]
    col = rays.zone[idx] % zn
    for step, has in ((1, col != zn - 1), (-1, col != 0)):
        target = comp + step
        pos = np.clip(np.searchsorted(comp_s, target), 0, len(comp_s) - 1)
        found = has & (comp_s[pos] == target)
        nb = srt[pos]
        jump = found & hit & (~hit[nb] | (np.abs(rng - rng[nb]) > step_m))
        edge[idx[jump]] = True
    return edge


def assemble_scan(rays: RangeRays, track: AttitudeTrack | InertialNavigator, theta_ref: float, velocity_map: np.ndarray,
                  cfg: SlamConfig, zones_per_side: int | None = None) -> Scan:
    """Level, filter and motion-compensate a batch of rays into one scan.

    Args:
        rays: the rays of one or more read-out cycles.
        track: attitude filter output.
        theta_ref: predicted map yaw at the reference time (to turn the map velocity into the scan frame).
        velocity_map: (2,) predicted horizontal velocity in the map frame, m/s.
    """
    f = cfg.filter
    t_ref = int(rays.stamps_ns.max())
    if isinstance(track, InertialNavigator):
        # The navigator's own track: attitude and position at every ray's time.
        tilt, dyaw, shift = track.relative_motion(rays.stamps_ns, t_ref)
    else:
        tilt = track.tilt_at(rays.stamps_ns)
        dt_s = (rays.stamps_ns - t_ref).astype(np.float64) * 1e-9
        dyaw = track.yaw_at(rays.stamps_ns) - track.yaw_at(np.array([t_ref]))[0]
        v_scan = rot2(-theta_ref) @ np.asarray(velocity_map, np.float64)
        shift = dt_s[:, None] * v_scan[None, :]
    o_l = np.einsum("nij,nj->ni", tilt, rays.origins_base)
    e_l = np.einsum("nij,nj->ni", tilt, rays.ends_base)
    hit = rays.is_hit.copy()
    in_band = (e_l[:, 2] >= f.min_z_m) & (e_l[:, 2] <= f.max_z_m)
    n_dropped_z = int(np.sum(hit & ~in_band))
    # Free rays leaving the band are clipped where they cross it.
    d = e_l - o_l
    s = np.ones(len(d))
    up = ~hit & (e_l[:, 2] > f.max_z_m) & (d[:, 2] > 1e-9)
    dn = ~hit & (e_l[:, 2] < f.min_z_m) & (d[:, 2] < -1e-9)
    s[up] = (f.max_z_m - o_l[up, 2]) / d[up, 2]
    s[dn] = (f.min_z_m - o_l[dn, 2]) / d[dn, 2]
    s = np.clip(s, 0.0, 1.0)
    e_free = o_l + s[:, None] * d
    free_len = np.linalg.norm(e_free[:, :2] - o_l[:, :2], axis=1)
    keep_hit = hit & in_band
    keep_free = ~hit & (free_len > 0.2)
    # Motion compensation to the reference time.
    o_xy = _rotz_batch(o_l[:, :2], dyaw) + shift
    e_xy = _rotz_batch(np.where(keep_free[:, None], e_free, e_l)[:, :2], dyaw) + shift
    hits = e_xy[keep_hit]
    hit_o = o_xy[keep_hit]
    keys = np.where(rays.sensor >= 0, rays.sensor.astype(np.int64) * 256 + rays.zone, -1)[keep_hit]
    h_stamps = rays.stamps_ns[keep_hit]
    h_cycles = rays.cycle_ns[keep_hit]
    m = cfg.matcher
    weighted = m.edge_hit_weight < 1.0
    h_w = np.zeros(0, np.float32)
    if weighted:
        h_w = np.where(range_edges(rays, zones_per_side, m.edge_range_step_m), m.edge_hit_weight, 1.0)[keep_hit]
    if f.voxel_size_m > 0 and len(hits):
        key = np.floor(hits / f.voxel_size_m).astype(np.int64)
        _, first = np.unique(key[:, 0] * 1_000_003 + key[:, 1], return_index=True)
        first.sort()
        hits, hit_o, keys, h_stamps, h_cycles = hits[first], hit_o[first], keys[first], h_stamps[first], h_cycles[first]
        if weighted:
            h_w = h_w[first]
    sf = cfg.surfaces
    line = np.zeros((0, 2))
    l_w = np.zeros(0, np.float32)
    if sf.enabled and len(hits) > 1:
        a, b = surface_links(hits, keys, h_stamps, h_cycles, zones_per_side, sf.max_link_distance_m,
                             sf.max_link_time_s, sf.join_adjacent_zones)
        line = segment_samples(hits[a], hits[b], cfg.grid.resolution_m)
        if weighted:
            # A surface sample weighs what the lighter of the two hits it joins weighs.
            l_w = np.repeat(np.minimum(h_w[a], h_w[b]), segment_counts(hits[a], hits[b], cfg.grid.resolution_m))
    fo = o_xy[keep_free]
    fe = e_xy[keep_free]
    if len(fe) > f.max_free_rays_per_scan:
        idx = np.linspace(0, len(fe) - 1, f.max_free_rays_per_scan).round().astype(int) if f.max_free_rays_per_scan else np.zeros(0, int)
        fo, fe = fo[idx], fe[idx]
    return Scan(
        stamp_ns=t_ref, first_ns=int(rays.stamps_ns.min()), hits_xy=hits.astype(np.float32),
        hit_origins_xy=hit_o.astype(np.float32), free_origins_xy=fo.astype(np.float32),
        free_ends_xy=fe.astype(np.float32), n_rays=len(rays), n_dropped_z=n_dropped_z,
        sensors=np.unique(rays.sensor), line_xy=line.astype(np.float32), hit_keys=keys, hit_stamps_ns=h_stamps,
        hit_weights=np.asarray(h_w, np.float32), line_weights=np.asarray(l_w, np.float32),
    )


class LocalTrajectoryBuilder:
    """Scan-to-submap tracking in the local frame (see module docstring)."""

    def __init__(self, cfg: SlamConfig, track: AttitudeTrack | InertialNavigator, zones_per_side: int | None = None) -> None:
        self.cfg = cfg
        self.track = track
        self.ins = track if isinstance(track, InertialNavigator) else None
        self.zones_per_side = zones_per_side
        self._last_zone_hit: dict[int, tuple[int, float, float]] = {}  # zone key -> (stamp, x, y), local frame
        self.submaps: list[Submap] = []
        self.active: list[Submap] = []
        self.nodes: list[Node] = []
        self.finished_events: list[int] = []  # submap indices finished since last poll
        self._pose = np.zeros(3)
        c = cfg.imu
        self.kf = HorizontalKalman(c.accel_noise_mps2, c.accel_bias_walk_mps2_per_sqrt_s, c.initial_velocity_sigma_mps,
                                   c.initial_accel_bias_sigma_mps2)
        self.yaw_bias = YawBiasEstimator(c.yaw_bias_time_constant_s)
        self._last_ns: int | None = None
        self._last_inserted: tuple[int, np.ndarray] | None = None
        self._uncertain = True
        self._drag_gaps: deque[tuple[int, np.ndarray, np.ndarray]] = deque()
        self._last_match_inconsistent = False  # the last fused match was beyond the navigator's chi^2 gate

    # -- prediction ---------------------------------------------------------------------------
    def _imu_dv(self, stamp_ns: int) -> tuple[float, np.ndarray, float]:
        """(dt, IMU velocity change in the map frame, yaw change) since the last node."""
        tr = self.track
        dt = (stamp_ns - self._last_ns) * 1e-9
        psi = tr.yaw_at(np.array([self._last_ns, stamp_ns]))
        dv = np.zeros(2)
        # Across an IMU gap the integral holds one sample for the whole gap: constant velocity instead.
        if self.cfg.imu.use_accelerometer_velocity and not tr.gap_overlaps(self._last_ns, stamp_ns):
            vi = tr.velocity_integral_at(np.array([self._last_ns, stamp_ns]))
            dv = rot2(self._pose[2] - psi[0]) @ (vi[1] - vi[0])
        return dt, dv, float(psi[1] - psi[0]) - self.yaw_bias.bias_rad_s * dt

    def predict(self, stamp_ns: int) -> tuple[np.ndarray, np.ndarray]:
        """Predicted pose (3,) and velocity (2,) at ``stamp_ns`` from the motion filter and the IMU."""
        if self.ins is not None:
            return self.ins.predict_pose(stamp_ns), self.ins.velocity[:2]
        if self._last_ns is None:
            return np.array([0.0, 0.0, 0.0]), np.zeros(2)
        dt, dv, dpsi = self._imu_dv(stamp_ns)
        x, _, _, _ = self.kf.predicted(dt, dv)
        return np.array([x[0], x[1], self._pose[2] + dpsi]), x[2:4].copy()

    def mark_uncertain(self) -> None:
        """Ask for a correlative search at the next match (after gaps or lost tracking)."""
        self._uncertain = True

    # -- submaps ------------------------------------------------------------------------------
    def _new_submap(self, pose: np.ndarray) -> Submap:
        g = self.cfg.grid
        reach = 4.0
        grid = ProbabilityGrid(g.resolution_m, pose[:2], reach + 1.0, g.hit_probability, g.miss_probability,
                               g.min_probability, g.max_probability, g.unknown_probability, g.match_floor_probability)
        sm = Submap(len(self.submaps), np.array([pose[0], pose[1], 0.0]), grid)
        self.submaps.append(sm)
        self.active.append(sm)
        return sm

    def _bridge(self, node: Node) -> None:
        """Join this scan's first hit of each zone to the zone's last inserted hit (local frame)."""
        sc = node.scan
        sf = self.cfg.surfaces
        if not sf.enabled or len(sc.hit_keys) == 0:
            return
        local = transform_xy(node.pose_local, sc.hits_xy.astype(np.float64))
        order = np.lexsort((sc.hit_stamps_ns, sc.hit_keys))
        keys = sc.hit_keys[order]
        first = np.ones(len(keys), bool)
        first[1:] = keys[1:] != keys[:-1]
        last = np.ones(len(keys), bool)
        last[:-1] = keys[1:] != keys[:-1]
        a, b = [], []
        # Plain floats: a loop over the zones of every scan, where numpy scalars cost more than the work.
        lx, ly = local[:, 0].tolist(), local[:, 1].tolist()
        stamps, hit_keys = sc.hit_stamps_ns.tolist(), sc.hit_keys.tolist()
        for i in order[first].tolist():
            k = hit_keys[i]
            prev = self._last_zone_hit.get(k)
            if k < 0 or prev is None:
                continue
            if (stamps[i] - prev[0]) * 1e-9 <= sf.max_link_time_s and \
                    math.hypot(lx[i] - prev[1], ly[i] - prev[2]) <= sf.max_link_distance_m:
                a.append((prev[1], prev[2]))
                b.append((lx[i], ly[i]))
        for i in order[last].tolist():
            k = hit_keys[i]
            if k >= 0:
                self._last_zone_hit[k] = (stamps[i], lx[i], ly[i])
        if a:
            pts = segment_samples(np.asarray(a), np.asarray(b), self.cfg.grid.resolution_m)
            inv = inverse(node.pose_local)
            sc.bridge_xy = transform_xy(inv, pts).astype(np.float32)

    def _insert(self, node: Node) -> None:
        if not self.active:
            self._new_submap(node.pose_local)
        self._bridge(node)
        starts, ends, is_hit = node.scan.rays_in(node.pose_local)
        for sm in self.active:
            sm.grid.insert(starts, ends, is_hit, self.cfg.grid.free_ray_stop_probability,
                           self.cfg.grid.no_target_spares_hits)
            sm.num_scans += 1
            sm.node_ids.append(node.index)
            if sm.index not in node.submaps:
                node.submaps.append(sm.index)
        if self.active[-1].num_scans >= self.cfg.submaps.num_scans:
            if len(self.active) >= 2:
                done = self.active.pop(0)
                done.finished = True
                self.finished_events.append(done.index)
            self._new_submap(node.pose_local)

    def _motion_filter_passes(self, stamp_ns: int, pose: np.ndarray) -> bool:
        if self._last_inserted is None:
            return True
        t0, p0 = self._last_inserted
        mf = self.cfg.motion_filter
        return (
            (stamp_ns - t0) * 1e-9 >= mf.max_time_s
            or float(np.hypot(*(pose[:2] - p0[:2]))) >= mf.max_distance_m
            or abs(wrap_angle(pose[2] - p0[2])) >= math.radians(mf.max_angle_deg)
        )

    def _fuse(self, t_ref: int, pose: np.ndarray, match_cov: np.ndarray, res, degenerate: bool, ddir: np.ndarray,
              flags: list[str]) -> tuple[np.ndarray, MatchRecord]:
        """Correct the navigator with the matched pose; return its posterior (x, y, yaw) and the record."""
        cfg = self.cfg
        R = np.zeros((3, 3))
        R[:2, :2] = match_cov
        if degenerate:
            R[:2, :2] += (cfg.pose_graph.degenerate_sigma_m**2) * np.outer(ddir, ddir)
        R[2, 2] = res.yaw_variance(math.radians(cfg.matcher.yaw_sigma_deg))
        # Rotor drag (when the navigator has a coefficient): where the scan leaves the velocity open.
        when = cfg.imu.rotor_drag_when
        use_drag = when == "always" or degenerate or bool(flags)
        direction = ddir if when == "open_direction" and degenerate and not flags else None
        gate = cfg.matcher.max_innovation_chi2
        fade = cfg.imu.fade_after_inconsistent
        after = self._last_match_inconsistent and fade is not None
        self._last_match_inconsistent = self.ins.update_pose(t_ref, pose, R, use_drag, direction, gate if after else None,
                                                             fade or 1.0) > gate
        if self._last_match_inconsistent:
            flags.append("inconsistent")
        prediction, prediction_cov = self.ins.last_prediction
        return self._navigator_pose(), MatchRecord(pose.copy(), R, res.n_points, prediction, prediction_cov)

    def _drag_diverged(self, t_ref: int) -> np.ndarray | None:
        """The mean drag velocity gap (body frame) over the window when it exceeds ``imu.drag_divergence_mps``."""
        c = self.cfg.imu
        if c.drag_divergence_mps is None:
            return None
        got = self.ins.drag_velocity_gap(t_ref)
        if got is None:
            return None
        gap, cov = got
        window_ns = int(c.drag_divergence_window_s * 1e9)
        self._drag_gaps.append((t_ref, gap, cov))
        while self._drag_gaps and self._drag_gaps[0][0] < t_ref - window_ns:
            self._drag_gaps.popleft()
        if t_ref - self._drag_gaps[0][0] < 0.9 * window_ns:
            return None  # the window is not full yet
        mean = np.mean([g for _, g, _ in self._drag_gaps], axis=0)
        cov = np.mean([k for _, _, k in self._drag_gaps], axis=0)  # the drag model's error is not averaged away
        if float(np.hypot(*mean)) <= c.drag_divergence_mps or float(mean @ np.linalg.solve(cov, mean)) <= c.drag_divergence_chi2:
            return None
        self._drag_gaps.clear()
        return mean

    def _navigator_pose(self) -> np.ndarray:
        """The navigator's posterior (x, y, yaw)."""
        x = self.ins.x
        return np.array([x[4], x[5], wrap_angle(self.ins.yaw)])

    # -- one scan -----------------------------------------------------------------------------
    def add_rays(self, rays: RangeRays, extra_flags: list[str] | None = None) -> Node:
        """Assemble ``rays`` into a scan, match it, insert it; return the new node."""
        cfg = self.cfg
        t_ref = int(rays.stamps_ns.max())
        pred, v_pred = self.predict(t_ref)
        scan = assemble_scan(rays, self.track, pred[2], v_pred, cfg, self.zones_per_side)
        flags = list(extra_flags or [])
        score = float("nan")
        ratio = float("nan")
        degenerate = False
        ddir = np.zeros(2)
        used_corr = False
        matched = -1
        record = None
        pose = pred.copy()
        if self.active and len(scan.hits_xy) >= cfg.scan.min_hits:
            sm = self.active[0]
            matched = sm.index
            g = sm.grid
            pts = scan.match_points
            init = pred
            mode = cfg.correlative.mode
            if mode == "always" or (mode == "auto" and self._uncertain):
                init, _ = match_correlative(
                    g.match, g.origin_xy, g.resolution_m, g.unknown_prob, pts, pred,
                    cfg.correlative.linear_window_m, math.radians(cfg.correlative.angular_window_deg),
                    cfg.correlative.translation_delta_cost_weight, cfg.correlative.rotation_delta_cost_weight,
                )
                used_corr = True
            m = cfg.matcher
            free_pts = None
            if m.free_space_weight > 0:
                free_pts = free_space_samples(
                    scan.hit_origins_xy, scan.hits_xy, scan.free_origins_xy, scan.free_ends_xy, g.resolution_m,
                    m.free_space_hit_margin_m, m.free_space_hit_margin_m, m.free_space_max_rays,
                )
            res = match_least_squares(
                g.match, g.origin_xy, g.resolution_m, g.unknown_prob, pts, init, pred,
                m.occupied_space_weight, m.translation_weight, m.rotation_weight, m.max_iterations,
                free_pts, m.free_space_weight, g.known if m.skip_unknown else None, m.wall_window_cells,
                max(m.wall_window_cells, 2) if m.degeneracy_from in GEOMETRIC_CRITERIA else 0,
                scan.match_weights,
            )
            deg = degeneracy_of(res, m.degeneracy_from, m.degeneracy_ratio)
            match_cov = res.translation_covariance(m.position_sigma_m, cfg.pose_graph.degenerate_sigma_m)
            pose = remap_along_degenerate(res.pose, pred, deg)
            pose[2] = wrap_angle(pose[2])
            score, ratio, degenerate, ddir = res.score, deg.ratio, deg.degenerate, deg.direction_xy
            if self.ins is None and self._last_ns is not None and score >= m.low_score and not used_corr:
                self.yaw_bias.update(wrap_angle(pose[2] - pred[2]), (t_ref - self._last_ns) * 1e-9)
            if score < m.low_score:
                flags.append("low_score")
            cells = g.cell_of(transform_xy(pose, scan.hits_xy.astype(np.float64)))
            inside = (cells[:, 0] >= 0) & (cells[:, 0] < g.shape[0]) & (cells[:, 1] >= 0) & (cells[:, 1] < g.shape[1])
            seen = np.zeros(len(cells), bool)
            seen[inside] = g.known[cells[inside, 0], cells[inside, 1]] == 1
            unmapped = float(1.0 - seen.mean()) if len(seen) else 1.0
            if unmapped > m.max_unmapped_share:
                # Mostly new walls: the match rests on little mapped structure (drift risk).
                flags.append("unmapped")
        elif self.active:
            flags.append("few_hits")
        if self.ins is not None:
            if matched >= 0:
                pose, record = self._fuse(t_ref, pose, match_cov, res, degenerate, ddir, flags)
            elif cfg.imu.rotor_drag_unmatched and self._last_ns is not None and self.ins.drag_per_s is not None:
                # No match (too few hits, a room wider than the reach): the drag alone checks the
                # velocity the navigator dead-reckons on.
                self.ins.update_drag(t_ref)
                pose = self._navigator_pose()
        # Motion filter: propagate with the IMU, then take the matched position as a measurement
        # whose covariance follows the scan's information (loose along a degenerate direction).
        elif self._last_ns is not None:
            dt, dv, _ = self._imu_dv(t_ref)
            self.kf.propagate(dt, dv)
        if self.ins is None and matched >= 0:
            R = match_cov
            if degenerate:
                # Along the degenerate direction the remapped pose is the prediction: no information.
                R = R + (cfg.pose_graph.degenerate_sigma_m**2) * np.outer(ddir, ddir)
            R3 = np.zeros((3, 3))
            R3[:2, :2] = R
            R3[2, 2] = res.yaw_variance(math.radians(cfg.matcher.yaw_sigma_deg))
            record = MatchRecord(pose.copy(), R3, res.n_points)
            d2 = self.kf.innovation_distance(pose[:2], R)
            if d2 > cfg.matcher.max_innovation_chi2:
                # Scan and IMU disagree beyond chance: one of them is wrong (slip, wrong match).
                flags.append("inconsistent")
            self.kf.update_position(pose[:2], R)
            if not cfg.matcher.keep_matched_position:
                pose[:2] = self.kf.position
        elif self.ins is None:
            self.kf.x[:2] = pose[:2]
        # A correlative search next time after a bad or missing match or an input gap; the
        # "unmapped"/"inconsistent" flags only report risk.
        drag_gap = self._drag_diverged(t_ref) if self.ins is not None else None
        if drag_gap is not None:
            # The drag says the drone flies at another speed than the navigator, for seconds on end:
            # it has run away with a map built from its own velocity. Restart it, search wide
            # (restarting at the drag's velocity instead measured worse: office-c's 6 x 4x4 row at
            # seed 0, without the chi^2 test, 58.7 m cumulated RMS against 26.8 m).
            self.ins.restart_after_divergence(t_ref, cfg.imu.initial_velocity_sigma_mps)
            flags.append("diverged")
        elif self.ins is not None and float(np.hypot(*self.ins.velocity[:2])) > cfg.imu.max_speed_mps:
            # Faster than the drone can fly: the navigator has diverged (a tilt or bias estimate
            # run away while the map it built moved with it). Restart it, search wide.
            self.ins.restart_after_divergence(t_ref, cfg.imu.initial_velocity_sigma_mps)
            flags.append("diverged")
        self._uncertain = any(f in UNCERTAIN_FLAGS for f in flags)
        node = Node(
            index=len(self.nodes), stamp_ns=t_ref, pose_local=pose, scan=scan, score=score,
            degeneracy_ratio=ratio, degenerate=degenerate, degenerate_dir=ddir, flags=flags,
            submaps=[matched] if matched >= 0 else [], matched_submap=matched, inserted=False,
            used_correlative=used_corr, navigator=None if self.ins is None else self.ins.state_summary(),
            match=record,
        )
        self.nodes.append(node)
        if len(scan.hits_xy) + len(scan.free_ends_xy) > 0 and self._motion_filter_passes(t_ref, pose):
            self._insert(node)
            node.inserted = True
            self._last_inserted = (t_ref, pose.copy())
        self._pose = pose
        self._last_ns = t_ref
        return node
