"""Branch-and-bound correlative scan matching for loop closure (Hess et al. 2016, section V).

For a finished submap, :class:`PrecomputedGrids` holds grids ``M_h`` (h = 0..depth) where
``M_h(r, c)`` is the maximum cell probability over the ``2^h x 2^h`` block starting at (r, c)
(eq. 14). The score of a candidate at depth h, read from ``M_h``, bounds from above the score of
every leaf pose below it, so whole blocks of the search window are discarded without being
visited (Algorithm 3, depth-first with the best child first). Leaves score the exact discrete
probability (``M_0``), the same score :func:`brute_force_match` computes by visiting every pose,
so both return the same best pose.

Probabilities are quantised to uint8 (0..255) so a submap's pyramid stays a few MB; scores are
integer sums and comparisons are exact. The search is hand-written in numba because no Python
library implements this matcher.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from tofslam.slam.matching import angular_step_rad


@nb.njit(cache=True)
def _build_pyramid(prob_u8, depth, unknown_u8):
    h, w = prob_u8.shape
    shift = (1 << depth) - 1
    hp = h + shift
    wp = w + shift
    levels = np.full((depth + 1, hp, wp), unknown_u8, np.uint8)
    levels[0, shift:, shift:] = prob_u8
    for d in range(1, depth + 1):
        s = 1 << (d - 1)
        for r in range(hp):
            for c in range(wp):
                m = levels[d - 1, r, c]
                r2 = r + s
                c2 = c + s
                if (c2 >= wp or r2 >= hp) and unknown_u8 > m:
                    # Leaves past the padded edge score ``unknown``: the bound must cover them.
                    m = unknown_u8
                if c2 < wp:
                    v = levels[d - 1, r, c2]
                    if v > m:
                        m = v
                if r2 < hp:
                    v = levels[d - 1, r2, c]
                    if v > m:
                        m = v
                    if c2 < wp:
                        v = levels[d - 1, r2, c2]
                        if v > m:
                            m = v
                levels[d, r, c] = m
    # Level d at padded index p is the max over padded indices [p, p + 2^d) of level 0, i.e. over
    # cells [p - shift, p - shift + 2^d): the bound for every offset of a depth-d candidate.
    return levels


class PrecomputedGrids:
    """Multi-resolution max pyramid of one submap (built once when the submap is finished).

    Attributes:
        levels: (depth + 1, H + 2^depth - 1, W + 2^depth - 1) uint8; cell (r, c) of the submap
            sits at padded index (r + shift, c + shift).
        shift: 2^depth - 1.
    """

    def __init__(self, prob: np.ndarray, origin_xy: np.ndarray, resolution_m: float, unknown_prob: float, depth: int):
        self.depth = int(depth)
        self.origin_xy = np.asarray(origin_xy, dtype=np.float64).copy()
        self.resolution_m = float(resolution_m)
        self.unknown_u8 = np.uint8(round(unknown_prob * 255))
        prob_u8 = np.clip(np.rint(np.asarray(prob) * 255.0), 0, 255).astype(np.uint8)
        self.levels = _build_pyramid(prob_u8, self.depth, self.unknown_u8)
        self.shift = (1 << self.depth) - 1

    @property
    def nbytes(self) -> int:
        return int(self.levels.nbytes)


@nb.njit(cache=True)
def _discretize(pts, prior, angles, ox, oy, res):
    n_a = angles.shape[0]
    n = pts.shape[0]
    cells = np.empty((n_a, n, 2), np.int64)
    for a in range(n_a):
        cs = math.cos(angles[a])
        sn = math.sin(angles[a])
        for i in range(n):
            qx = cs * pts[i, 0] - sn * pts[i, 1] + prior[0]
            qy = sn * pts[i, 0] + cs * pts[i, 1] + prior[1]
            cells[a, i, 0] = int(math.floor((qy - oy) / res))
            cells[a, i, 1] = int(math.floor((qx - ox) / res))
    return cells


@nb.njit(cache=True)
def _score(levels, d, shift, cells, a, ix, iy, unknown):
    n = cells.shape[1]
    hp = levels.shape[1]
    wp = levels.shape[2]
    total = 0
    for i in range(n):
        r = cells[a, i, 0] + iy + shift
        c = cells[a, i, 1] + ix + shift
        if r < 0 or r >= hp or c < 0 or c >= wp:
            total += unknown
        else:
            total += levels[d, r, c]
    return total


@nb.njit(cache=True)
def _branch_and_bound(levels, shift, cells, n_lin, min_total, unknown):
    depth = levels.shape[0] - 1
    n_a = cells.shape[0]
    step_top = 1 << depth
    # Top-level candidates.
    n_top_side = (2 * n_lin) // step_top + 1
    n_top = n_a * n_top_side * n_top_side
    cap = n_top + 4 * depth * 64 + 16
    st_a = np.empty(cap, np.int64)
    st_x = np.empty(cap, np.int64)
    st_y = np.empty(cap, np.int64)
    st_d = np.empty(cap, np.int64)
    st_s = np.empty(cap, np.int64)
    top_s = np.empty(n_top, np.int64)
    top_a = np.empty(n_top, np.int64)
    top_x = np.empty(n_top, np.int64)
    top_y = np.empty(n_top, np.int64)
    k = 0
    for a in range(n_a):
        for jx in range(n_top_side):
            for jy in range(n_top_side):
                ix = -n_lin + jx * step_top
                iy = -n_lin + jy * step_top
                top_a[k] = a
                top_x[k] = ix
                top_y[k] = iy
                top_s[k] = _score(levels, depth, shift, cells, a, ix, iy, unknown)
                k += 1
    order = np.argsort(top_s)  # ascending: push low first so the best is popped first
    sp = 0
    for j in range(n_top):
        o = order[j]
        st_a[sp] = top_a[o]
        st_x[sp] = top_x[o]
        st_y[sp] = top_y[o]
        st_d[sp] = depth
        st_s[sp] = top_s[o]
        sp += 1
    best = min_total
    best_a = -1
    best_x = 0
    best_y = 0
    ch_s = np.empty(4, np.int64)
    ch_x = np.empty(4, np.int64)
    ch_y = np.empty(4, np.int64)
    while sp > 0:
        sp -= 1
        s = st_s[sp]
        if s <= best:
            continue
        d = st_d[sp]
        a = st_a[sp]
        ix = st_x[sp]
        iy = st_y[sp]
        if d == 0:
            best = s
            best_a = a
            best_x = ix
            best_y = iy
            continue
        half = 1 << (d - 1)
        nc = 0
        for dx in range(2):
            for dy in range(2):
                cx = ix + dx * half
                cy = iy + dy * half
                if cx > n_lin or cy > n_lin:
                    continue
                ch_x[nc] = cx
                ch_y[nc] = cy
                ch_s[nc] = _score(levels, d - 1, shift, cells, a, cx, cy, unknown)
                nc += 1
        # Push children in ascending score order.
        for i in range(nc):
            m = i
            for j in range(i + 1, nc):
                if ch_s[j] < ch_s[m]:
                    m = j
            ch_s[i], ch_s[m] = ch_s[m], ch_s[i]
            ch_x[i], ch_x[m] = ch_x[m], ch_x[i]
            ch_y[i], ch_y[m] = ch_y[m], ch_y[i]
        for i in range(nc):
            if ch_s[i] > best:
                if sp >= cap:
                    # Grow the stack (rare: the depth-first stack stays small).
                    ncap = cap * 2
                    st_a = np.concatenate((st_a, np.empty(cap, np.int64)))
                    st_x = np.concatenate((st_x, np.empty(cap, np.int64)))
                    st_y = np.concatenate((st_y, np.empty(cap, np.int64)))
                    st_d = np.concatenate((st_d, np.empty(cap, np.int64)))
                    st_s = np.concatenate((st_s, np.empty(cap, np.int64)))
                    cap = ncap
                st_a[sp] = a
                st_x[sp] = ch_x[i]
                st_y[sp] = ch_y[i]
                st_d[sp] = d - 1
                st_s[sp] = ch_s[i]
                sp += 1
    return best_a, best_x, best_y, best


@nb.njit(cache=True)
def _brute_force(levels, shift, cells, n_lin, unknown):
    n_a = cells.shape[0]
    best = -1
    best_a = 0
    best_x = 0
    best_y = 0
    for a in range(n_a):
        for ix in range(-n_lin, n_lin + 1):
            for iy in range(-n_lin, n_lin + 1):
                s = _score(levels, 0, shift, cells, a, ix, iy, unknown)
                if s > best:
                    best = s
                    best_a = a
                    best_x = ix
                    best_y = iy
    return best_a, best_x, best_y, best


@dataclass(frozen=True)
class GlobalMatch:
    """Best pose found by a correlative search.

    Attributes:
        pose: (3,) x, y, yaw in the submap grid's frame.
        score: mean discrete cell probability at ``pose`` (0..1).
    """

    pose: np.ndarray
    score: float


def _angles(prior_yaw: float, angular_window_rad: float, step: float) -> np.ndarray:
    n = int(math.ceil(angular_window_rad / step))
    return prior_yaw + step * np.arange(-n, n + 1, dtype=np.float64)


def branch_and_bound_match(
    grids: PrecomputedGrids,
    points_xy: np.ndarray,
    prior_pose: np.ndarray,
    linear_window_m: float,
    angular_window_rad: float,
    min_score: float,
) -> GlobalMatch | None:
    """Best pose of a scan in a submap within the window, or None if none scores ``min_score``.

    Args:
        grids: the submap's precomputed pyramid.
        points_xy: (N, 2) hit points in the scan frame, metres.
        prior_pose: (3,) centre of the search window (x, y, yaw) in the submap grid's frame.
    """
    pts = np.ascontiguousarray(points_xy, np.float64)
    if len(pts) == 0:
        return None
    res = grids.resolution_m
    max_r = float(np.max(np.hypot(pts[:, 0], pts[:, 1])))
    angles = _angles(float(prior_pose[2]), angular_window_rad, angular_step_rad(res, max_r))
    cells = _discretize(pts, np.asarray(prior_pose, np.float64), angles, grids.origin_xy[0], grids.origin_xy[1], res)
    n_lin = int(math.ceil(linear_window_m / res))
    min_total = int(math.floor(min_score * 255.0 * len(pts)))
    a, ix, iy, total = _branch_and_bound(grids.levels, grids.shift, cells, n_lin, min_total, int(grids.unknown_u8))
    if a < 0:
        return None
    pose = np.array([prior_pose[0] + ix * res, prior_pose[1] + iy * res, angles[a]])
    return GlobalMatch(pose, total / (255.0 * len(pts)))


def brute_force_match(
    grids: PrecomputedGrids,
    points_xy: np.ndarray,
    prior_pose: np.ndarray,
    linear_window_m: float,
    angular_window_rad: float,
) -> GlobalMatch:
    """Exhaustive search with the same discretisation and score (the reference for tests)."""
    pts = np.ascontiguousarray(points_xy, np.float64)
    res = grids.resolution_m
    max_r = float(np.max(np.hypot(pts[:, 0], pts[:, 1])))
    angles = _angles(float(prior_pose[2]), angular_window_rad, angular_step_rad(res, max_r))
    cells = _discretize(pts, np.asarray(prior_pose, np.float64), angles, grids.origin_xy[0], grids.origin_xy[1], res)
    n_lin = int(math.ceil(linear_window_m / res))
    a, ix, iy, total = _brute_force(grids.levels, grids.shift, cells, n_lin, int(grids.unknown_u8))
    pose = np.array([prior_pose[0] + ix * res, prior_pose[1] + iy * res, angles[a]])
    return GlobalMatch(pose, total / (255.0 * len(pts)))
