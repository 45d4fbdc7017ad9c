"""Scan-to-grid matching: smooth least squares, real-time correlative search, degeneracy.

* :func:`match_least_squares` is Cartographer's Ceres scan matcher (Hess et al. 2016, eq. (CS)):
  minimise ``sum_i (w_occ/sqrt(N) * (1 - P_smooth(T p_i)))^2 + (w_t |t - t0|)^2 + (w_r (th - th0))^2``
  over the 2D pose T = (x, y, th), with P_smooth the bicubic (Catmull-Rom, as Ceres'
  ``BiCubicInterpolator``) interpolation of the cell probabilities. There is no Ceres for
  Python, so this is a hand-written Levenberg-Marquardt in numba on the 3x3 normal equations.
  Optional free-space term: samples the scan saw as empty (along no-target cones up to the
  reach, and before each hit; :func:`free_space_samples`) add ``(w_free * w_occ/sqrt(N) *
  max(0, P_smooth(T f_j) - P_unknown))^2``: only cells believed occupied cost, unknown and free
  cells are neutral, so a cone that reaches into a mapped wall says "too close" in a direction
  the hits may not constrain (a corridor's length).
  Optional wall projection (``wall_window``): each point's gradient loses most of its component
  along the local wall (:func:`_wall_tangent`), as in point-to-line ICP, except at wall ends the
  grid saw as free (door jambs); the smooth grid's slope along a half-seen wall otherwise drags
  scans back against the motion and shortens corridors.
* :func:`match_correlative` is the real-time correlative matcher (Olson 2009; Cartographer's
  ``RealTimeCorrelativeScanMatcher2D``): exhaustive search over a window of poses, scored by the
  mean cell probability with a penalty on distance from the prior; used first when the
  prediction is uncertain.
* :func:`analyse_degeneracy` reads the information matrix of the point terms (the Gauss-Newton
  Hessian without priors) and finds a translation direction the scan does not constrain (a
  corridor), following Zhang, Kaess & Singh 2016 ("On degeneracy of optimization-based state
  estimation problems"): the solution is then remapped onto the well-constrained directions and
  the motion prior is kept along the degenerate one. :func:`geometric_information` gives a second
  view of the same question from the map's wall normals under the scan's points, and
  :func:`degeneracy_of` picks the criterion (``matcher.degeneracy_from``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _cell(prob, r, c, unknown):
    h, w = prob.shape
    if r < 0 or r >= h or c < 0 or c >= w:
        return unknown
    return prob[r, c]


@nb.njit(cache=True, inline="always")
def _cubic(f0, f1, f2, f3, t):
    """Catmull-Rom value and derivative at t in [0, 1] between f1 and f2."""
    a = -0.5 * f0 + 1.5 * f1 - 1.5 * f2 + 0.5 * f3
    b = f0 - 2.5 * f1 + 2.0 * f2 - 0.5 * f3
    c = -0.5 * f0 + 0.5 * f2
    return ((a * t + b) * t + c) * t + f1, (3.0 * a * t + 2.0 * b) * t + c


@nb.njit(cache=True)
def bicubic(prob, gx, gy, unknown):
    """Bicubic probability and its gradient at continuous grid coordinates (gx, gy).

    Cell (r, c) has its value at its centre (c + 0.5, r + 0.5). Returns (value, d/dgx, d/dgy).
    """
    u = gx - 0.5
    v = gy - 0.5
    c = int(math.floor(u))
    r = int(math.floor(v))
    tx = u - c
    ty = v - r
    vals = np.empty(4)
    ders = np.empty(4)
    for k in range(4):
        rr = r - 1 + k
        val, der = _cubic(
            _cell(prob, rr, c - 1, unknown), _cell(prob, rr, c, unknown),
            _cell(prob, rr, c + 1, unknown), _cell(prob, rr, c + 2, unknown), tx,
        )
        vals[k] = val
        ders[k] = der
    value, dvy = _cubic(vals[0], vals[1], vals[2], vals[3], ty)
    dvx, _ = _cubic(ders[0], ders[1], ders[2], ders[3], ty)
    return value, dvx, dvy


@nb.njit(cache=True)
def _wall_tangent(prob, known, gx, gy, unknown, k):
    """Local wall direction at (gx, gy) (grid units): (tx, ty, damp), or damp = 0 where there is none.

    The wall is found from the occupied excess ``max(0, P - unknown)`` of the (2k+1)^2 cells
    around the point: their weighted second moments give its tangent (major axis). A gradient's
    component along the tangent is then scaled by ``1 - damp`` with damp = 1 - lambda_min /
    lambda_max (near 1 on a straight wall, 0 at a corner or a blob). At the mapped end of a
    half-seen wall the smooth grid falls off along the wall, and that tangential pull drags a scan
    that extends the wall back against the motion; point-to-line ICP, which only measures the
    distance along the normal, has no such pull.

    With ``known`` (uint8, 1 where observed; empty = not used) the cells where the wall's line
    leaves the occupied ones decide: observed free cells mean a real end (a door jamb, whose pull
    along the wall is information and is kept), never-observed ones the end of the map; damp is
    scaled by the never-observed share of those gap cells.
    """
    h, w = prob.shape
    r0 = int(math.floor(gy))
    c0 = int(math.floor(gx))
    sw = 0.0
    sx = 0.0
    sy = 0.0
    sxx = 0.0
    syy = 0.0
    sxy = 0.0
    for dr in range(-k, k + 1):
        rr = r0 + dr
        if rr < 0 or rr >= h:
            continue
        for dc in range(-k, k + 1):
            cc = c0 + dc
            if cc < 0 or cc >= w:
                continue
            wgt = prob[rr, cc] - unknown
            if wgt <= 0.0:
                continue
            x = float(dc)
            y = float(dr)
            sw += wgt
            sx += wgt * x
            sy += wgt * y
            sxx += wgt * x * x
            syy += wgt * y * y
            sxy += wgt * x * y
    if sw <= 1e-9:
        return 1.0, 0.0, 0.0
    mx = sx / sw
    my = sy / sw
    cxx = sxx / sw - mx * mx
    cyy = syy / sw - my * my
    cxy = sxy / sw - mx * my
    tr = 0.5 * (cxx + cyy)
    dif = math.sqrt(max(0.25 * (cxx - cyy) ** 2 + cxy * cxy, 0.0))
    lmax = tr + dif
    lmin = max(tr - dif, 0.0)
    if lmax <= 1e-9:
        return 1.0, 0.0, 0.0
    if abs(cxy) > 1e-12:  # the eigenvector of lmax
        tx = lmax - cyy
        ty = cxy
    elif cxx >= cyy:
        tx = 1.0
        ty = 0.0
    else:
        tx = 0.0
        ty = 1.0
    nrm = math.sqrt(tx * tx + ty * ty)
    tx /= nrm
    ty /= nrm
    damp = 1.0 - lmin / lmax
    if known.shape[0] > 0:
        # The line's cells up to 2 past the window that are not occupied: free or never observed.
        gaps = 0
        unseen = 0
        for j in range(-(k + 2), k + 3):
            cc = c0 + int(math.floor(mx + j * tx + 0.5))
            rr = r0 + int(math.floor(my + j * ty + 0.5))
            if rr < 0 or rr >= h or cc < 0 or cc >= w:
                continue
            if prob[rr, cc] > unknown:
                continue
            gaps += 1
            if known[rr, cc] == 0:
                unseen += 1
        if gaps > 0:
            damp *= unseen / gaps
    return tx, ty, damp


@nb.njit(cache=True, inline="always")
def _grid_xy(px, py, cs, sn, pose, ox, oy, res):
    """Continuous grid coordinates of scan point (px, py) at ``pose`` (cs, sn: its yaw's cos, sin)."""
    qx = cs * px - sn * py + pose[0]
    qy = sn * px + cs * py + pose[1]
    return (qx - ox) / res, (qy - oy) / res


@nb.njit(cache=True, inline="always")
def _unobserved(known, gx, gy):
    """True where ``known`` is given (non-empty) and the cell at (gx, gy) was never observed."""
    if known.shape[0] == 0:
        return False
    kr = int(math.floor(gy))
    kc = int(math.floor(gx))
    return kr < 0 or kr >= known.shape[0] or kc < 0 or kc >= known.shape[1] or known[kr, kc] == 0


@nb.njit(cache=True)
def _wall_tangents(prob, known, ox, oy, res, unknown, pts, pose, k):
    """(N, 3) :func:`_wall_tangent` of each point at ``pose`` (k = 0: an empty array, no projection)."""
    if k <= 0:
        return np.zeros((0, 3))
    n = pts.shape[0]
    out = np.zeros((n, 3))
    cs = math.cos(pose[2])
    sn = math.sin(pose[2])
    for i in range(n):
        gx, gy = _grid_xy(pts[i, 0], pts[i, 1], cs, sn, pose, ox, oy, res)
        tx, ty, damp = _wall_tangent(prob, known, gx, gy, unknown, k)
        out[i, 0] = tx
        out[i, 1] = ty
        out[i, 2] = damp
    return out


@nb.njit(cache=True)
def _geometric_information(prob, known, ox, oy, res, unknown, pts, pose, k):
    """(2, 2) point-to-line translation information of the scan at ``pose`` from the map's wall normals.

    Each point on a mapped wall (interpolated probability above ``unknown``; observed, when
    ``known`` is given) adds ``n n^T`` for the wall's normal n from :func:`_wall_tangent` (no
    end-of-map scaling), weighted by the wall's straightness; a corner's or blob's point
    (straightness near 0) adds the same in both axes, halved. A wall mapped thick by noisy ranges
    is less straight, so a corridor of such walls keeps some information along its length (about
    0.2 of the across information for three-cell-thick walls). The rotation is held (the yaw is the
    gyro's, pulled to it by the matcher's prior): a handful of short wall pieces would otherwise
    trade rotation for translation and look degenerate. Unlike the Gauss-Newton
    information at the optimum, which is small for a point sitting on the smooth grid's crest, this
    counts the walls the scan touches and which way they face (point-to-plane ICP's localizability
    analysis, as in Tuna et al. 2023, "X-ICP").
    """
    H = np.zeros((2, 2))
    n = pts.shape[0]
    no_known = np.zeros((0, 0), np.uint8)
    cs = math.cos(pose[2])
    sn = math.sin(pose[2])
    for i in range(n):
        gx, gy = _grid_xy(pts[i, 0], pts[i, 1], cs, sn, pose, ox, oy, res)
        if _unobserved(known, gx, gy):
            continue
        val, _, _ = bicubic(prob, gx, gy, unknown)
        if val <= unknown:
            continue
        tx, ty, straight = _wall_tangent(prob, no_known, gx, gy, unknown, k)
        # The normal (-ty, tx) weighted by the straightness, plus the isotropic rest.
        iso = 0.5 * (1.0 - straight)
        H[0, 0] += straight * ty * ty + iso
        H[0, 1] -= straight * tx * ty
        H[1, 1] += straight * tx * tx + iso
    H[1, 0] = H[0, 1]
    return H


@nb.njit(cache=True)
def _cost_and_normal_eqs(prob, known, ox, oy, res, unknown, pts, wts, free_pts, w_free, pose, prior, w_occ, w_t, w_r, with_priors, walls):
    n = pts.shape[0]
    s0 = w_occ / math.sqrt(max(n, 1))
    weighted = wts.shape[0] > 0
    cs = math.cos(pose[2])
    sn = math.sin(pose[2])
    H = np.zeros((3, 3))
    g = np.zeros(3)
    cost = 0.0
    score = 0.0
    for i in range(n):
        px = pts[i, 0]
        py = pts[i, 1]
        s = s0 * wts[i] if weighted else s0
        gx, gy = _grid_xy(px, py, cs, sn, pose, ox, oy, res)
        if _unobserved(known, gx, gy):
            # Never observed: no gradient (the frontier of a half-seen wall would pull the
            # point back along the wall), but its misfit still counts in the residual scale.
            score += unknown
            cost += (s * (1.0 - unknown)) ** 2
            continue
        val, dgx, dgy = bicubic(prob, gx, gy, unknown)
        if walls.shape[0] > 0:
            along = (dgx * walls[i, 0] + dgy * walls[i, 1]) * walls[i, 2]
            dgx -= along * walls[i, 0]
            dgy -= along * walls[i, 1]
        score += val
        r_i = s * (1.0 - val)
        jx = -s * dgx / res
        jy = -s * dgy / res
        jt = jx * (-sn * px - cs * py) + jy * (cs * px - sn * py)
        J = (jx, jy, jt)
        for a in range(3):
            g[a] += J[a] * r_i
            for b in range(3):
                H[a, b] += J[a] * J[b]
        cost += r_i * r_i
    # Free-space evidence: a sample the scan saw as empty costs only where the grid believes
    # occupied (above the unknown value); unknown and free cells are neutral to it. Weighted
    # like a hit point (same 1/sqrt(N) scale) times w_free.
    sf = w_free * s0
    for i in range(free_pts.shape[0]):
        px = free_pts[i, 0]
        py = free_pts[i, 1]
        gx, gy = _grid_xy(px, py, cs, sn, pose, ox, oy, res)
        val, dgx, dgy = bicubic(prob, gx, gy, unknown)
        if val <= unknown:
            continue
        r_i = sf * (val - unknown)
        jx = sf * dgx / res
        jy = sf * dgy / res
        jt = jx * (-sn * px - cs * py) + jy * (cs * px - sn * py)
        J = (jx, jy, jt)
        for a in range(3):
            g[a] += J[a] * r_i
            for b in range(3):
                H[a, b] += J[a] * J[b]
        cost += r_i * r_i
    if with_priors:
        for a in range(2):
            ra = w_t * (pose[a] - prior[a])
            cost += ra * ra
            g[a] += w_t * ra
            H[a, a] += w_t * w_t
        rt = w_r * (pose[2] - prior[2])
        cost += rt * rt
        g[2] += w_r * rt
        H[2, 2] += w_r * w_r
    return cost, H, g, score / max(n, 1)


@nb.njit(cache=True)
def _lm_solve(prob, known, ox, oy, res, unknown, pts, wts, free_pts, w_free, initial, prior, w_occ, w_t, w_r, max_iterations, wall_k):
    pose = initial.copy()
    # The walls' directions are taken once, at the start: a match moves the points by centimetres,
    # and fixed directions make each iteration a plain point-to-line least-squares step.
    walls = _wall_tangents(prob, known, ox, oy, res, unknown, pts, pose, wall_k)
    cost, H, g, score = _cost_and_normal_eqs(prob, known, ox, oy, res, unknown, pts, wts, free_pts, w_free, pose, prior, w_occ, w_t, w_r, True, walls)
    lam = 1e-3
    for _ in range(max_iterations):
        A = H.copy()
        for a in range(3):
            A[a, a] += lam * max(H[a, a], 1e-9)
        step = -np.linalg.solve(A, g)
        cand = pose + step
        c_cost, c_H, c_g, c_score = _cost_and_normal_eqs(
            prob, known, ox, oy, res, unknown, pts, wts, free_pts, w_free, cand, prior, w_occ, w_t, w_r, True, walls
        )
        if c_cost < cost:
            pose = cand
            converged = cost - c_cost < 1e-10 * max(cost, 1e-12) or (
                abs(step[0]) < 1e-5 and abs(step[1]) < 1e-5 and abs(step[2]) < 1e-6
            )
            cost, H, g, score = c_cost, c_H, c_g, c_score
            lam = max(lam * 0.3, 1e-7)
            if converged:
                break
        else:
            lam *= 10.0
            if lam > 1e6:
                break
    cost_pts, H_pts, _, score = _cost_and_normal_eqs(prob, known, ox, oy, res, unknown, pts, wts, free_pts, w_free, pose, prior, w_occ, w_t, w_r, False, walls)
    return pose, cost, H_pts, score, cost_pts


@dataclass(frozen=True)
class MatchResult:
    """Outcome of one scan match.

    Attributes:
        pose: (3,) x, y (metres), yaw (radians) of the scan in the grid's frame.
        score: mean interpolated probability of the scan points at ``pose`` (0..1).
        information: (3, 3) Gauss-Newton information of the point terms alone (no priors).
        cost: final least-squares cost including priors.
        points_cost: the point terms' share of ``cost``; n_points: number of points.
        geometric_information: (2, 2) point-to-line translation information from the map's wall normals at
            ``pose`` (:func:`_geometric_information`), or None when not asked for.
    """

    pose: np.ndarray
    score: float
    information: np.ndarray
    cost: float
    points_cost: float = float("nan")
    n_points: int = 0
    geometric_information: np.ndarray | None = None

    def translation_covariance(self, min_sigma_m: float, max_sigma_m: float) -> np.ndarray:
        """(2, 2) covariance of the matched translation: sigma^2 H^-1 (rotation marginalised).

        sigma^2 is the residual variance of the point terms (points_cost / (N - 3)), the usual
        least-squares estimate; eigenvalues are clamped to [min_sigma_m^2, max_sigma_m^2] so a
        perfect fit is not taken as exact and an unconstrained direction stays finite.
        """
        H = np.asarray(self.information, float)
        htt = H[:2, :2]
        if H[2, 2] > 1e-12:
            htt = htt - np.outer(H[:2, 2], H[2, :2]) / H[2, 2]
        evals, evecs = np.linalg.eigh(0.5 * (htt + htt.T))
        sigma2 = self.points_cost / max(self.n_points - 3, 1) if np.isfinite(self.points_cost) else 1.0
        var = sigma2 / np.maximum(evals, 1e-12)
        var = np.clip(var, min_sigma_m**2, max_sigma_m**2)
        return (evecs * var) @ evecs.T


    def yaw_variance(self, min_sigma_rad: float, max_sigma_rad: float = math.pi) -> float:
        """Variance of the matched yaw, translation marginalised (same residual scale as above)."""
        H = np.asarray(self.information, float)
        sigma2 = self.points_cost / max(self.n_points - 3, 1) if np.isfinite(self.points_cost) else 1.0
        htt = H[:2, :2]
        hrr = H[2, 2]
        if abs(np.linalg.det(htt)) > 1e-18:
            hrr = hrr - H[2, :2] @ np.linalg.solve(htt, H[:2, 2])
        var = sigma2 / max(hrr, 1e-12)
        return float(np.clip(var, min_sigma_rad**2, max_sigma_rad**2))


def match_least_squares(
    grid_prob: np.ndarray,
    origin_xy: np.ndarray,
    resolution_m: float,
    unknown_prob: float,
    points_xy: np.ndarray,
    initial_pose: np.ndarray,
    prior_pose: np.ndarray,
    occupied_space_weight: float,
    translation_weight: float,
    rotation_weight: float,
    max_iterations: int = 20,
    free_points_xy: np.ndarray | None = None,
    free_space_weight: float = 0.0,
    known: np.ndarray | None = None,
    wall_window: int = 0,
    geometric_window: int = 0,
    weights: np.ndarray | None = None,
) -> MatchResult:
    """Refine a scan pose on the smooth grid (see module docstring).

    Args:
        grid_prob: (H, W) float32 cell probabilities.
        origin_xy: (2,) corner of cell (0, 0), metres.
        points_xy: (N, 2) hit points in the scan frame, metres.
        initial_pose, prior_pose: (3,) x, y, yaw; the search starts at ``initial_pose`` and the
            translation/rotation priors pull toward ``prior_pose``.
        free_points_xy: (M, 2) samples the scan saw as empty (along no-target cones and before
            each hit), scan frame; each costs ``free_space_weight`` times a hit's weight times
            its excess probability over ``unknown_prob`` (see :func:`free_space_samples`).
        free_space_weight: 0 = free space ignored (Cartographer's matcher).
        known: (H, W) uint8, 1 where the grid was observed; points in never-observed cells then
            get no gradient, only their misfit ``(1 - unknown_prob)`` in the cost (None = off).
        wall_window: cells either side of a point over which the local wall is found; the
            gradient's component along it is scaled down (:func:`_wall_tangent`), except at ends
            the grid saw as free when ``known`` is given; 0 = off.
        geometric_window: > 0 also returns the point-to-line information from the wall normals
            found over this many cells either side of each point (degeneracy from the geometry).
        weights: (N,) per-point weights (residual and Jacobian scaled by them; the 1/sqrt(N)
            scale still counts points), None = all 1.
    """
    pts = np.ascontiguousarray(points_xy, np.float64)
    if weights is None:
        wts = np.zeros(0)
    else:
        wts = np.ascontiguousarray(weights, np.float64)
        if wts.shape != (len(pts),):
            raise ValueError(f"match_least_squares: weights of shape {wts.shape}, expected ({len(pts)},)")
    free = np.zeros((0, 2)) if free_points_xy is None or free_space_weight <= 0 else free_points_xy
    free = np.ascontiguousarray(free, np.float64)
    kn = np.zeros((0, 0), np.uint8) if known is None else known
    pose, cost, H, score, cost_pts = _lm_solve(
        grid_prob, kn, float(origin_xy[0]), float(origin_xy[1]), float(resolution_m), float(unknown_prob),
        pts, wts, free, float(free_space_weight), np.asarray(initial_pose, np.float64),
        np.asarray(prior_pose, np.float64), float(occupied_space_weight), float(translation_weight),
        float(rotation_weight), int(max_iterations), int(wall_window),
    )
    geo = None
    if geometric_window > 0:
        geo = geometric_information(grid_prob, origin_xy, resolution_m, unknown_prob, pts, pose, geometric_window, known)
    return MatchResult(pose, float(score), H, float(cost), float(cost_pts), len(pts), geo)


def geometric_information(
    grid_prob: np.ndarray,
    origin_xy: np.ndarray,
    resolution_m: float,
    unknown_prob: float,
    points_xy: np.ndarray,
    pose: np.ndarray,
    window: int,
    known: np.ndarray | None = None,
) -> np.ndarray:
    """(2, 2) translation information of ``points_xy`` (scan frame) at ``pose`` from the grid's wall
    normals, found over ``window`` cells either side of each point (:func:`_geometric_information`);
    with ``known``, points in never-observed cells add nothing."""
    kn = np.zeros((0, 0), np.uint8) if known is None else known
    return _geometric_information(
        grid_prob, kn, float(origin_xy[0]), float(origin_xy[1]), float(resolution_m), float(unknown_prob),
        np.ascontiguousarray(points_xy, np.float64), np.asarray(pose, np.float64), int(window),
    )


def free_space_samples(
    hit_origins_xy: np.ndarray,
    hits_xy: np.ndarray,
    free_origins_xy: np.ndarray,
    free_ends_xy: np.ndarray,
    spacing_m: float,
    hit_margin_m: float,
    min_distance_m: float,
    max_rays: int,
) -> np.ndarray:
    """(M, 2) points a scan observed as empty: along no-target rays to their end, along hit rays
    up to ``hit_margin_m`` before the hit; evenly from ``min_distance_m`` off the sensor to that
    stop point (both included), at most ``spacing_m`` apart. All inputs (K, 2) metres, scan frame.

    At most ``max_rays`` rays are used (evenly sub-sampled, no-target rays first: they carry the
    evidence hits cannot give, "no wall along this cone up to the reach").
    """
    o = np.concatenate([np.asarray(free_origins_xy, np.float64), np.asarray(hit_origins_xy, np.float64)])
    e = np.concatenate([np.asarray(free_ends_xy, np.float64), np.asarray(hits_xy, np.float64)])
    n_free = len(free_ends_xy)
    if len(o) == 0 or max_rays <= 0:
        return np.zeros((0, 2))
    if len(o) > max_rays:
        k_free = min(n_free, max_rays)
        sel_f = np.linspace(0, n_free - 1, k_free).round().astype(np.int64) if k_free else np.zeros(0, np.int64)
        k_hit = max_rays - k_free
        n_hit = len(o) - n_free
        sel_h = n_free + np.linspace(0, n_hit - 1, k_hit).round().astype(np.int64) if k_hit and n_hit else np.zeros(0, np.int64)
        sel = np.concatenate([sel_f, sel_h])
        o, e = o[sel], e[sel]
        n_free = len(sel_f)
    d = e - o
    length = np.linalg.norm(d, axis=1)
    stop = length.copy()
    stop[n_free:] -= hit_margin_m
    # ceil + 1 samples, evenly from min_distance_m to the stop point (both included).
    span = np.maximum(stop - min_distance_m, 0.0)
    m = np.ceil(span / spacing_m - 1e-9).astype(np.int64) + 1
    m[stop < min_distance_m] = 0
    total = int(m.sum())
    if total == 0:
        return np.zeros((0, 2))
    ray = np.repeat(np.arange(len(o)), m)
    start = np.cumsum(m) - m
    k = np.arange(total) - np.repeat(start, m)
    step = span[ray] / np.maximum(m[ray] - 1, 1)
    dist = min_distance_m + k * step
    u = d[ray] / np.maximum(length[ray], 1e-12)[:, None]
    return o[ray] + dist[:, None] * u


@nb.njit(cache=True)
def _correlative(prob, ox, oy, res, unknown, pts, prior, lin_window, ang_window, ang_step, w_trans, w_rot):
    n = pts.shape[0]
    h, w = prob.shape
    n_lin = int(math.ceil(lin_window / res))
    n_ang = int(math.ceil(ang_window / ang_step))
    best = -1.0
    best_pose = prior.copy()
    best_raw = 0.0
    cells_r = np.empty(n, np.int64)
    cells_c = np.empty(n, np.int64)
    for ia in range(-n_ang, n_ang + 1):
        th = prior[2] + ia * ang_step
        cs = math.cos(th)
        sn = math.sin(th)
        for i in range(n):
            qx = cs * pts[i, 0] - sn * pts[i, 1] + prior[0]
            qy = sn * pts[i, 0] + cs * pts[i, 1] + prior[1]
            cells_c[i] = int(math.floor((qx - ox) / res))
            cells_r[i] = int(math.floor((qy - oy) / res))
        for iy in range(-n_lin, n_lin + 1):
            for ix in range(-n_lin, n_lin + 1):
                total = 0.0
                for i in range(n):
                    r = cells_r[i] + iy
                    c = cells_c[i] + ix
                    if r < 0 or r >= h or c < 0 or c >= w:
                        total += unknown
                    else:
                        total += prob[r, c]
                raw = total / n
                d = math.hypot(ix * res, iy * res)
                penal = raw * math.exp(-((d * w_trans + abs(ia * ang_step) * w_rot) ** 2))
                if penal > best:
                    best = penal
                    best_raw = raw
                    best_pose[0] = prior[0] + ix * res
                    best_pose[1] = prior[1] + iy * res
                    best_pose[2] = th
    return best_pose, best_raw


def angular_step_rad(resolution_m: float, max_range_m: float) -> float:
    """Angle at which the farthest point moves by one cell (Hess et al. 2016, eq. 7)."""
    r = max(max_range_m, resolution_m)
    return float(math.acos(max(-1.0, 1.0 - resolution_m**2 / (2.0 * r * r))))


def match_correlative(
    grid_prob: np.ndarray,
    origin_xy: np.ndarray,
    resolution_m: float,
    unknown_prob: float,
    points_xy: np.ndarray,
    prior_pose: np.ndarray,
    linear_window_m: float,
    angular_window_rad: float,
    translation_delta_cost_weight: float,
    rotation_delta_cost_weight: float,
) -> tuple[np.ndarray, float]:
    """Exhaustive windowed search around ``prior_pose``; returns (best pose (3,), mean probability)."""
    pts = np.ascontiguousarray(points_xy, np.float64)
    max_r = float(np.max(np.hypot(pts[:, 0], pts[:, 1]))) if len(pts) else resolution_m
    step = angular_step_rad(resolution_m, max_r)
    pose, raw = _correlative(
        grid_prob, float(origin_xy[0]), float(origin_xy[1]), float(resolution_m), float(unknown_prob), pts,
        np.asarray(prior_pose, np.float64), float(linear_window_m), float(angular_window_rad), step,
        float(translation_delta_cost_weight), float(rotation_delta_cost_weight),
    )
    return pose, float(raw)


@dataclass(frozen=True)
class Degeneracy:
    """How well a scan constrains translation.

    Attributes:
        ratio: smallest / largest eigenvalue of the translation information (rotation
            marginalised out), 0..1; small = one direction nearly unconstrained.
        direction_xy: (2,) unit vector (grid frame) of the least-constrained translation.
        degenerate: ratio below the configured threshold.
    """

    ratio: float
    direction_xy: np.ndarray
    degenerate: bool


def analyse_degeneracy(information: np.ndarray, ratio_threshold: float) -> Degeneracy:
    """Degeneracy of a match from its (3, 3) point-term information matrix (Zhang et al. 2016),
    the rotation marginalised out; or from a (2, 2) translation information, the rotation held."""
    H = np.asarray(information, dtype=np.float64)
    htt = H[:2, :2]
    if H.shape == (3, 3) and H[2, 2] > 1e-12:
        # Schur complement: information on translation with the rotation free to adjust.
        htt = htt - np.outer(H[:2, 2], H[2, :2]) / H[2, 2]
    evals, evecs = np.linalg.eigh(0.5 * (htt + htt.T))
    lo, hi = max(float(evals[0]), 0.0), float(evals[1])
    ratio = lo / hi if hi > 1e-12 else 0.0
    return Degeneracy(ratio, evecs[:, 0].copy(), ratio < ratio_threshold)


# The degeneracy criteria that read the wall normals (a match must be asked for them).
GEOMETRIC_CRITERIA = frozenset({"geometric", "either"})


def degeneracy_of(result: MatchResult, criterion: str, ratio_threshold: float) -> Degeneracy:
    """Degeneracy of a match by ``criterion``: "gradient" (its Gauss-Newton information),
    "geometric" (its wall normals; ``result`` must carry them), or "either" (degenerate when one of
    the two says so; the direction is that of the lower ratio)."""
    if criterion == "gradient":
        return analyse_degeneracy(result.information, ratio_threshold)
    if criterion not in GEOMETRIC_CRITERIA:
        raise ValueError(f"unknown degeneracy criterion {criterion!r}")
    if result.geometric_information is None:
        raise ValueError(f"degeneracy criterion {criterion!r} needs the match's geometric information")
    geo = analyse_degeneracy(result.geometric_information, ratio_threshold)
    if criterion == "geometric":
        return geo
    grad = analyse_degeneracy(result.information, ratio_threshold)
    return grad if grad.ratio < geo.ratio else geo


def remap_along_degenerate(
    matched_pose: np.ndarray, prior_pose: np.ndarray, degeneracy: Degeneracy
) -> np.ndarray:
    """Keep the matched correction only across the degenerate direction (solution remapping).

    Along ``degeneracy.direction_xy`` the translation reverts to the motion prior; across it and
    in rotation the matched pose is kept.
    """
    if not degeneracy.degenerate:
        return np.asarray(matched_pose, dtype=np.float64).copy()
    out = np.asarray(matched_pose, dtype=np.float64).copy()
    d = degeneracy.direction_xy
    delta = out[:2] - prior_pose[:2]
    out[:2] = out[:2] - d * float(d @ delta)
    return out
