"""Probability grids (log-odds occupancy) with hit/miss insertion by ray casting.

A submap is a :class:`ProbabilityGrid`: cells hold log-odds of being occupied, clamped to
``[logit(p_min), logit(p_max)]`` as in Cartographer's probability grid (Hess et al. 2016,
section IV), plus the probability itself for the scan matcher (kept in step with the log-odds
by the insertion kernel, so matching never has to convert the whole grid).

Insertion follows Cartographer's ``ProbabilityGridRangeDataInserter2D``: every hit cell gets one
hit update per scan, every cell crossed by a ray between the sensor and its hit gets one miss
update per scan, and a cell that got a hit in this scan is never also a miss. Rays that found no
target (VL53L1X status non-zero, or beyond the reach) only add free space, and, because such a
reading contradicts a wall already in the grid, their free-space ray stops at the first cell the
grid already believes occupied (so a burst of invalid readings cannot erase a wall).

With ``spare_hits`` (the default through ``grid.no_target_spares_hits``) that free space never
lowers a cell that has a hit, whichever comes first: a no-target ray stops at a cell that ever had
a hit, and a cell's first hit takes back what no-target rays carved into it before. Hand-written,
because the failure it fixes is particular to multizone ToF: a zone that fails (mostly status 1,
mixed returns at an edge, which are hits now that ``filter.sigma_fail_hits`` takes their range;
status 2 still) carved free space through walls not yet mapped, later hits landed on
the carved cells, and walls came out behind their place, so every displacement came out short.

Ray traversal is the exact grid walk of Amanatides & Woo (1987), written in numba because no
library offers a log-odds ray inserter for numpy arrays.

Grid convention: cell (row r, col c) covers x in [origin_x + c*res, origin_x + (c+1)*res) and
y in [origin_y + r*res, origin_y + (r+1)*res). Continuous grid coordinates are
``((x - origin_x) / res, (y - origin_y) / res)``; cell centres sit at integer + 0.5.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


def logit(p: float) -> float:
    """log(p / (1 - p))."""
    return float(math.log(p / (1.0 - p)))


@nb.njit(cache=True, inline="always")
def _sigmoid(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-x))


@nb.njit(cache=True, inline="always")
def _apply(logodds, prob, match, known, stamp, r, c, delta, lo_min, lo_max, scan_id, mark, floor):
    """One log-odds update of cell (r, c) unless it was already updated in this scan.

    Returns the change actually applied (0 when skipped, less than ``delta`` at a clamp).
    """
    if stamp[r, c] == scan_id:
        return 0.0
    if mark:
        stamp[r, c] = scan_id
    old = logodds[r, c]
    v = old + delta
    if v < lo_min:
        v = lo_min
    elif v > lo_max:
        v = lo_max
    logodds[r, c] = v
    p = _sigmoid(v)
    prob[r, c] = p
    match[r, c] = p if p > floor else floor
    known[r, c] = 1
    return v - old


@nb.njit(cache=True)
def insert_rays(
    logodds, prob, match, known, stamp, ever_hit, free_only_sum, spare_hits, scan_id,
    origin_x, origin_y, res,
    starts_xy, ends_xy, is_hit,
    hit_delta, miss_delta, lo_min, lo_max, stop_prob, match_floor,
):
    """Insert one scan's rays into a grid (in place).

    Args:
        logodds, prob: (H, W) float32 grid arrays; match: (H, W) float32, max(prob, match_floor),
            what the scan matchers read; known: (H, W) uint8; stamp: (H, W) int32
            per-cell id of the last scan that updated it.
        scan_id: int32 id of this insertion (unique per grid).
        origin_x, origin_y, res: grid origin (corner of cell 0, 0) and cell size, metres.
        starts_xy: (N, 2) ray origins (sensor positions) in the grid's frame, metres.
        ends_xy: (N, 2) ray ends: the hit point, or the point at the reach for a free-space ray.
        is_hit: (N,) bool; False = no target, free space only.
        hit_delta, miss_delta: log-odds increments (miss_delta < 0).
        lo_min, lo_max: log-odds clamps.
        stop_prob: a free-space-only ray stops before the first cell with probability above this.
        match_floor: lower bound of the matcher's view of a cell (see ProbabilityGrid).

    Returns:
        Number of rays whose end fell outside the grid (the caller grows grids beforehand, so
        this is 0 in normal use).
    """
    h, w = logodds.shape
    n = starts_xy.shape[0]
    outside = 0
    # Hits first, so misses of the same scan skip them (Cartographer's insert order).
    for i in range(n):
        if not is_hit[i]:
            continue
        c = int(math.floor((ends_xy[i, 0] - origin_x) / res))
        r = int(math.floor((ends_xy[i, 1] - origin_y) / res))
        if r < 0 or r >= h or c < 0 or c >= w:
            outside += 1
            continue
        if spare_hits and ever_hit[r, c] == 0 and stamp[r, c] != scan_id:
            # A wall first seen now: undo the free space no-target rays carved into it earlier.
            logodds[r, c] -= free_only_sum[r, c]
            free_only_sum[r, c] = 0.0
        ever_hit[r, c] = 1
        _apply(logodds, prob, match, known, stamp, r, c, hit_delta, lo_min, lo_max, scan_id, True, match_floor)
    # Misses along each ray (Amanatides-Woo traversal), excluding the hit cell itself.
    miss_id = scan_id  # hit cells carry scan_id; misses use the same id so each cell is updated once
    lo_min32 = np.float32(lo_min)  # the log-odds a cell held at the lower clamp stores
    for i in range(n):
        x0 = (starts_xy[i, 0] - origin_x) / res
        y0 = (starts_xy[i, 1] - origin_y) / res
        x1 = (ends_xy[i, 0] - origin_x) / res
        y1 = (ends_xy[i, 1] - origin_y) / res
        c = int(math.floor(x0))
        r = int(math.floor(y0))
        c_end = int(math.floor(x1))
        r_end = int(math.floor(y1))
        dx = x1 - x0
        dy = y1 - y0
        step_c = 1 if dx > 0 else -1
        step_r = 1 if dy > 0 else -1
        if dx != 0.0:
            t_delta_x = abs(1.0 / dx)
            t_max_x = ((c + 1 - x0) if dx > 0 else (x0 - c)) * t_delta_x
        else:
            t_delta_x = 1e30
            t_max_x = 1e30
        if dy != 0.0:
            t_delta_y = abs(1.0 / dy)
            t_max_y = ((r + 1 - y0) if dy > 0 else (y0 - r)) * t_delta_y
        else:
            t_delta_y = 1e30
            t_max_y = 1e30
        free_only = not is_hit[i]
        max_steps = abs(c_end - c) + abs(r_end - r) + 2
        for _ in range(max_steps):
            at_end = c == c_end and r == r_end
            if at_end and not free_only:
                break
            if 0 <= r < h and 0 <= c < w:
                if free_only and prob[r, c] > stop_prob and known[r, c] == 1:
                    break
                # The two commonest cases, a cell this scan already updated and one held at the lower
                # clamp (mapped free space), are decided here: as calls of _apply they cost the
                # arrays' reference counts, 61 ns a cell against 3 ns for the walk (dense rows).
                spares = free_only and spare_hits
                if spares and ever_hit[r, c] == 1:
                    break
                if stamp[r, c] != miss_id:
                    if logodds[r, c] == lo_min32:
                        stamp[r, c] = miss_id
                        taken = lo_min - logodds[r, c]  # what _apply returns there
                    else:
                        taken = _apply(logodds, prob, match, known, stamp, r, c, miss_delta, lo_min, lo_max, miss_id,
                                       True, match_floor)
                    if spares:
                        free_only_sum[r, c] += taken
            if at_end:
                break
            if t_max_x < t_max_y:
                t_max_x += t_delta_x
                c += step_c
            else:
                t_max_y += t_delta_y
                r += step_r
    return outside


class ProbabilityGrid:
    """A growable 2D log-odds occupancy grid (one submap, or the final map).

    Attributes:
        resolution_m: cell size, metres.
        origin_xy: (2,) map-frame position of the corner of cell (0, 0), metres.
        logodds: (H, W) float32; prob: (H, W) float32 (``unknown_prob`` where never observed);
        match: (H, W) float32, ``max(prob, match_floor)``: what the scan matchers read. With the
            floor at the unknown value, observed free space and unknown space look alike to the
            matcher, so the cost around a wall is symmetric; otherwise a wall seen from one side
            (free in front, unknown behind) pushes every match half a cell away from the free side.
        known: (H, W) uint8, 1 where observed.
    """

    def __init__(
        self,
        resolution_m: float,
        center_xy: np.ndarray,
        half_size_m: float,
        p_hit: float,
        p_miss: float,
        p_min: float,
        p_max: float,
        unknown_prob: float,
        match_floor: float | None = None,
    ) -> None:
        self.resolution_m = float(resolution_m)
        self.match_floor = float(unknown_prob if match_floor is None else match_floor)
        n = int(math.ceil(2.0 * half_size_m / resolution_m))
        self.origin_xy = np.asarray(center_xy, dtype=np.float64) - 0.5 * n * resolution_m
        self.hit_delta = logit(p_hit)
        self.miss_delta = logit(p_miss)
        self.lo_min = logit(p_min)
        self.lo_max = logit(p_max)
        self.unknown_prob = float(unknown_prob)
        self.logodds = np.zeros((n, n), np.float32)
        self.prob = np.full((n, n), self.unknown_prob, np.float32)
        self.match = np.full((n, n), max(self.unknown_prob, self.match_floor), np.float32)
        self.known = np.zeros((n, n), np.uint8)
        self.stamp = np.full((n, n), -1, np.int32)
        self.ever_hit = np.zeros((n, n), np.uint8)
        self.free_only_sum = np.zeros((n, n), np.float32)
        self.num_insertions = 0

    @property
    def shape(self) -> tuple[int, int]:
        return self.logodds.shape

    def ensure_contains(self, xy_min: np.ndarray, xy_max: np.ndarray, margin_m: float = 0.5) -> None:
        """Grow the grid (doubling, to keep growth rare) so the box [xy_min, xy_max] fits inside."""
        res = self.resolution_m
        h, w = self.shape
        lo = self.origin_xy
        hi = self.origin_xy + np.array([w, h]) * res
        need_lo = np.asarray(xy_min) - margin_m
        need_hi = np.asarray(xy_max) + margin_m
        if np.all(need_lo >= lo) and np.all(need_hi <= hi):
            return
        grow_lo = np.maximum(0, np.ceil((lo - need_lo) / res)).astype(int)
        grow_hi = np.maximum(0, np.ceil((need_hi - hi) / res)).astype(int)
        # Grow by at least half the current size on each side that needs it (amortized O(1)).
        grow_lo = np.where(grow_lo > 0, np.maximum(grow_lo, np.array([w, h]) // 2), 0)
        grow_hi = np.where(grow_hi > 0, np.maximum(grow_hi, np.array([w, h]) // 2), 0)
        nw = w + grow_lo[0] + grow_hi[0]
        nh = h + grow_lo[1] + grow_hi[1]
        r0, c0 = grow_lo[1], grow_lo[0]

        def grown(a: np.ndarray, fill) -> np.ndarray:
            out = np.full((nh, nw), fill, a.dtype)
            out[r0 : r0 + h, c0 : c0 + w] = a
            return out

        self.logodds = grown(self.logodds, 0.0)
        self.prob = grown(self.prob, self.unknown_prob)
        self.match = grown(self.match, max(self.unknown_prob, self.match_floor))
        self.known = grown(self.known, 0)
        self.stamp = grown(self.stamp, -1)
        self.ever_hit = grown(self.ever_hit, 0)
        self.free_only_sum = grown(self.free_only_sum, 0.0)
        self.origin_xy = self.origin_xy - grow_lo * res

    def insert(
        self, starts_xy: np.ndarray, ends_xy: np.ndarray, is_hit: np.ndarray, stop_prob: float, spare_hits: bool = False
    ) -> None:
        """Insert one scan (rays in this grid's frame, metres); grows the grid as needed.

        ``spare_hits``: no-target free space never lowers a cell that has a hit, before or after
        (see :func:`insert_rays`).
        """
        if len(ends_xy) == 0:
            return
        pts = np.concatenate([starts_xy, ends_xy])
        self.ensure_contains(pts.min(axis=0), pts.max(axis=0))
        insert_rays(
            self.logodds, self.prob, self.match, self.known, self.stamp, self.ever_hit, self.free_only_sum,
            bool(spare_hits), np.int32(self.num_insertions),
            float(self.origin_xy[0]), float(self.origin_xy[1]), self.resolution_m,
            np.ascontiguousarray(starts_xy, np.float64), np.ascontiguousarray(ends_xy, np.float64),
            np.ascontiguousarray(is_hit, np.bool_),
            self.hit_delta, self.miss_delta, self.lo_min, self.lo_max, float(stop_prob), self.match_floor,
        )
        self.num_insertions += 1

    def probability_with_unknown_nan(self) -> np.ndarray:
        """(H, W) float probabilities, NaN where never observed (for map files)."""
        out = self.prob.astype(np.float64)
        out[self.known == 0] = np.nan
        return out

    def cell_of(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) int (row, col) of map-frame points."""
        g = (np.asarray(xy, dtype=np.float64) - self.origin_xy) / self.resolution_m
        return np.column_stack([np.floor(g[:, 1]), np.floor(g[:, 0])]).astype(np.int64)

    def crop_known(self) -> tuple[np.ndarray, np.ndarray]:
        """Smallest sub-grid holding every observed cell: (probabilities with NaN, origin_xy)."""
        p = self.probability_with_unknown_nan()
        rows = np.flatnonzero(self.known.any(axis=1))
        cols = np.flatnonzero(self.known.any(axis=0))
        if len(rows) == 0:
            return p[:1, :1], self.origin_xy.copy()
        r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
        origin = self.origin_xy + np.array([c0, r0]) * self.resolution_m
        return p[r0:r1, c0:c1], origin
