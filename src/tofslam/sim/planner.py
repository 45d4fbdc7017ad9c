"""Smooth reference trajectories through mission waypoints, and their clearance check.

Geometry: minimum-snap piecewise polynomials (Mellinger & Kumar 2011; Richter, Bry & Roy
2013). With the waypoints fixed and the interior derivatives free, the minimum of the
integrated squared snap is the degree-7 spline that is C6 at the interior waypoints (the
Euler-Lagrange condition), so each leg is one square linear solve instead of a QP. Every leg
starts and ends at rest; a repeated waypoint splits the mission into legs with a stop-and-turn
between them. The spline is parametrised by a pseudo-time sigma with segment durations
proportional to segment length (the allocation that gives min-snap splines without bulges).

Timing: a time law sigma(t) is put on that fixed geometry (path-velocity decomposition, as in
time-optimal path parametrisation): the rate u = dsigma/dt is limited by the speed limit, the
centripetal acceleration in turns, the yaw rate, and (forward/backward pass along the arc
length) the tangential acceleration; it is then eroded and Gaussian-smoothed so the jerk stays
continuous, and finally scaled by one factor so the retimed reference peaks exactly at
``speed_margin`` x the speed limit or at ``max_accel_mps2`` (dividing u by a factor divides
speeds by it and accelerations by its square). Retiming never changes the geometry, so the
clearance check of the geometric path holds for any speed; and a tight turn slows the vehicle
only where it is, not along the whole leg.

Yaw: a minimum-snap spline through the waypoints' yaws on the same pseudo-time (so the yaw
rate does not stop at every waypoint), its rate limited by ``max_yaw_rate_deg_s`` through u;
a turn on the spot is a minimum-jerk (quintic) profile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import factorial
from typing import Protocol

import numpy as np
import scipy.linalg
import scipy.ndimage

from tofslam.errors import MissionError
from tofslam.sim.config import PlannerConfig
from tofslam.sim.mission import SAME_POINT_M, Mission

_DEG = 7  # polynomial degree (minimum snap)
_NC = _DEG + 1
_MIN_TURN_S = 0.5
_YAW_PEAK = 1.875  # peak / mean rate of a min-jerk profile
_CORNER_ACCEL_SHARE = 0.7  # of max_accel_mps2 allowed for centripetal acceleration
_SIGMA_STEP = 0.002  # pseudo-time grid of the time law, s
_SMOOTH_SIGMA = 0.25  # Gaussian smoothing of the time law, pseudo-seconds
_U_CAP = 4.0  # the time law may run the geometry at most this much faster than nominal


class FreeSpace(Protocol):
    """What the clearance check needs of a world (``tofslam.world.World`` has both)."""

    def is_free(self, points_xyz: np.ndarray) -> np.ndarray: ...

    def clearance_m(self, points_xyz: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class ReferenceSamples:
    """Reference states at given times (map frame).

    Attributes:
        t_s: (N,) seconds from the start of the reference.
        pos, vel, acc, jerk: (N, 3) m, m/s, m/s^2, m/s^3.
        yaw: (N,) rad (unwrapped). yaw_rate: (N,) rad/s.
    """

    t_s: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    jerk: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray

    def packed(self) -> np.ndarray:
        """(N, 14) rows as the controller reads them (control.N_REF layout)."""
        return np.column_stack([self.pos, self.vel, self.acc, self.jerk, self.yaw, self.yaw_rate])


def _basis_row(tau: float, k: int, T: float) -> np.ndarray:
    """Row giving the k-th derivative at normalised time tau of a segment of duration T."""
    row = np.zeros(_NC)
    for a in range(k, _NC):
        row[a] = factorial(a) / factorial(a - k) * tau ** (a - k) / T**k
    return row


def _basis(tau: np.ndarray, k: int) -> np.ndarray:
    """(N, 8) k-th derivative (with respect to tau) of the monomials at each tau."""
    out = np.zeros((len(tau), _NC))
    for a in range(k, _NC):
        out[:, a] = factorial(a) / factorial(a - k) * tau ** (a - k)
    return out


@dataclass(frozen=True)
class ReferenceTrajectory:
    """A fixed geometric path with a time law: hold, move and turn segments back to back.

    Attributes:
        breaks_sigma: (S + 1,) segment boundaries in pseudo-time, starting at 0.
        coeffs: (S, 8, 3) position polynomial per segment in normalised pseudo-time
            tau = (sigma - breaks_sigma[i]) / (breaks_sigma[i+1] - breaks_sigma[i]).
        yaw_coeffs: (S, 8) yaw polynomial per segment (rad, same normalised pseudo-time).
        from_waypoint, to_waypoint: (S,) waypoint indices a segment starts and ends at
            (equal for holds).
        moving: (S,) bool, True for segments that travel between two waypoints.
        law_t_s, law_sigma: (K,) the time law as a table t -> sigma (both increasing).
        law_u, law_du, law_ddu: (K,) dsigma/dt and its first two derivatives with respect to
            sigma at the table's points.
    """

    breaks_sigma: np.ndarray
    coeffs: np.ndarray
    yaw_coeffs: np.ndarray
    from_waypoint: np.ndarray
    to_waypoint: np.ndarray
    moving: np.ndarray
    law_t_s: np.ndarray
    law_sigma: np.ndarray
    law_u: np.ndarray
    law_du: np.ndarray
    law_ddu: np.ndarray

    @property
    def duration_s(self) -> float:
        return float(self.law_t_s[-1])

    @property
    def breaks_s(self) -> np.ndarray:
        """(S + 1,) segment boundaries in time."""
        return np.interp(self.breaks_sigma, self.law_sigma, self.law_t_s)

    def arrival_times_s(self) -> np.ndarray:
        """When the reference reaches each waypoint (end of the segment that arrives there)."""
        times = np.zeros(int(self.to_waypoint.max()) + 1)
        ends = self.breaks_s[1:]
        for i in range(len(self.to_waypoint)):
            if self.to_waypoint[i] != self.from_waypoint[i]:
                times[self.to_waypoint[i]] = ends[i]
        return times

    def geometry(self, sigma: np.ndarray, order: int = 3) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
        """Path derivatives with respect to pseudo-time.

        Returns:
            [p, p_s, p_ss, p_sss][: order + 1] each (N, 3); yaw (N,) and dyaw/dsigma (N,).
        """
        s = np.clip(np.asarray(sigma, dtype=np.float64), 0.0, self.breaks_sigma[-1])
        seg = np.clip(np.searchsorted(self.breaks_sigma, s, side="right") - 1, 0, len(self.coeffs) - 1)
        T = np.diff(self.breaks_sigma)[seg]
        tau = np.clip((s - self.breaks_sigma[seg]) / T, 0.0, 1.0)
        c = self.coeffs[seg]
        derivs = [np.einsum("na,nad->nd", _basis(tau, k), c) / T[:, None] ** k for k in range(order + 1)]
        cy = self.yaw_coeffs[seg]
        yaw = np.einsum("na,na->n", _basis(tau, 0), cy)
        yaw_s = np.einsum("na,na->n", _basis(tau, 1), cy) / T
        return derivs, yaw, yaw_s

    def sample(self, t_s: np.ndarray) -> ReferenceSamples:
        """Reference at times ``t_s`` (clamped to [0, duration])."""
        t = np.clip(np.asarray(t_s, dtype=np.float64), 0.0, self.duration_s)
        sigma = np.interp(t, self.law_t_s, self.law_sigma)
        u = np.interp(sigma, self.law_sigma, self.law_u)[:, None]
        du = np.interp(sigma, self.law_sigma, self.law_du)[:, None]
        ddu = np.interp(sigma, self.law_sigma, self.law_ddu)[:, None]
        (p, p1, p2, p3), yaw, yaw_s = self.geometry(sigma)
        s1 = u  # dsigma/dt
        s2 = u * du  # d2sigma/dt2
        s3 = u * (du * du + u * ddu)  # d3sigma/dt3
        vel = p1 * s1
        acc = p2 * s1**2 + p1 * s2
        jerk = p3 * s1**3 + 3.0 * p2 * s1 * s2 + p1 * s3
        return ReferenceSamples(t, p, vel, acc, jerk, yaw, yaw_s * s1[:, 0])


def min_snap_leg(points_xyz: np.ndarray, durations_s: np.ndarray) -> np.ndarray:
    """Minimum-snap rest-to-rest polynomials through ``points_xyz``.

    Args:
        points_xyz: (M + 1, D) waypoints of the leg (any number of coordinates D).
        durations_s: (M,) segment durations.

    Returns:
        (M, 8, D) coefficients in normalised time, lowest order first.
    """
    pts = np.asarray(points_xyz, dtype=np.float64)
    dims = pts.shape[1]
    T = np.asarray(durations_s, dtype=np.float64)
    m = len(T)
    n = _NC * m
    A = np.zeros((n, n))
    b = np.zeros((n, dims))
    r = 0
    for k in range(4):  # start at rest
        A[r, 0:_NC] = _basis_row(0.0, k, T[0])
        b[r] = pts[0] if k == 0 else 0.0
        r += 1
    for k in range(4):  # end at rest
        A[r, _NC * (m - 1) : _NC * m] = _basis_row(1.0, k, T[m - 1])
        b[r] = pts[m] if k == 0 else 0.0
        r += 1
    for i in range(m - 1):  # interior waypoints: pass through, C6 continuity
        a0, a1, a2 = _NC * i, _NC * (i + 1), _NC * (i + 2)
        A[r, a0:a1] = _basis_row(1.0, 0, T[i])
        b[r] = pts[i + 1]
        r += 1
        A[r, a1:a2] = _basis_row(0.0, 0, T[i + 1])
        b[r] = pts[i + 1]
        r += 1
        for k in range(1, _DEG):
            A[r, a0:a1] = _basis_row(1.0, k, T[i])
            A[r, a1:a2] = -_basis_row(0.0, k, T[i + 1])
            r += 1
    coeffs = scipy.linalg.solve(A, b)
    return coeffs.reshape(m, _NC, dims)


def _constant_coeffs(point: np.ndarray) -> np.ndarray:
    c = np.zeros((_NC, len(point)))
    c[0] = point
    return c


def _min_jerk_coeffs(y0: float, y1: float) -> np.ndarray:
    """(8,) quintic y0 + (y1 - y0)(10 tau^3 - 15 tau^4 + 6 tau^5) as degree-7 coefficients."""
    c = np.zeros(_NC)
    c[0] = y0
    c[3:6] = (y1 - y0) * np.array([10.0, -15.0, 6.0])
    return c


@dataclass
class _Piece:
    coeffs: np.ndarray  # (8, 3)
    duration_sigma: float
    yaw_coeffs: np.ndarray  # (8,)
    i_from: int
    i_to: int
    moving: bool
    leg: int  # -1 for holds and turns (identity time law)
    speed_limit: float


def _leg_segments(ref: ReferenceTrajectory, sigma: np.ndarray, first: int, last: int) -> np.ndarray:
    """Segment index of each pseudo-time, restricted to one leg's segments [first, last]."""
    return np.clip(np.searchsorted(ref.breaks_sigma, sigma, side="right") - 1, first, last)


def _leg_time_law(
    ref: ReferenceTrajectory, first: int, last: int, limits: np.ndarray, cfg: PlannerConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Time law of one moving leg, segments ``first`` to ``last`` (see the module docstring).

    Args:
        ref: the geometry (a ReferenceTrajectory whose time law is not used here).
        limits: (S,) speed limit of every segment of ``ref`` (only this leg's are read).

    Returns:
        sigma grid (K,), u, du/dsigma, d2u/dsigma2 on it.
    """
    sigma0, sigma1 = ref.breaks_sigma[first], ref.breaks_sigma[last + 1]
    k = max(16, int(math.ceil((sigma1 - sigma0) / _SIGMA_STEP)) + 1)
    sigma = np.linspace(sigma0, sigma1, k)
    h = sigma[1] - sigma[0]
    (_, p1, p2), _, yaw_s = ref.geometry(sigma, order=2)
    v_lim = limits[_leg_segments(ref, sigma, first, last)] * cfg.speed_margin
    a_n = _CORNER_ACCEL_SHARE * cfg.max_accel_mps2
    a_t = math.sqrt(cfg.max_accel_mps2**2 - a_n**2)
    yaw_rate_max = math.radians(cfg.max_yaw_rate_deg_s)
    speed = np.linalg.norm(p1, axis=1)
    tangent = p1 / np.maximum(speed, 1e-12)[:, None]
    normal = np.linalg.norm(p2 - np.sum(p2 * tangent, axis=1)[:, None] * tangent, axis=1)
    with np.errstate(divide="ignore"):
        u_max = np.minimum.reduce(
            [
                v_lim / speed,
                np.sqrt(a_n / normal),
                yaw_rate_max / np.abs(yaw_s),
                np.full(k, _U_CAP),
            ]
        )
    # Tangential acceleration: forward/backward pass on the path speed w = |p_s| u over arc length.
    w_max = u_max * speed
    ds = 0.5 * (speed[1:] + speed[:-1]) * h
    w2 = w_max**2
    w2[0] = w2[-1] = 0.0
    for i in range(1, k):
        w2[i] = min(w2[i], w2[i - 1] + 2.0 * a_t * ds[i - 1])
    for i in range(k - 2, -1, -1):
        w2[i] = min(w2[i], w2[i + 1] + 2.0 * a_t * ds[i])
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(speed > 1e-9, np.sqrt(w2) / speed, _U_CAP)
    u = np.minimum(np.nan_to_num(u, nan=_U_CAP), u_max)
    # Where the path speed is ~0 (the leg's rest ends) u is free: take the nearest defined value
    # rather than the cap, so the smoothing below does not pull a spike into the leg.
    u = np.maximum(u, 1e-3)
    # Erode then smooth: the smoothed law stays (almost) under the bound and is C-infinity.
    width = max(1, int(round(_SMOOTH_SIGMA / h)))
    u = scipy.ndimage.minimum_filter1d(u, size=2 * width + 1, mode="nearest")
    u = scipy.ndimage.gaussian_filter1d(u, sigma=width / 2.0, mode="nearest")
    du = np.gradient(u, h)
    ddu = np.gradient(du, h)
    return sigma, u, du, ddu


def _peaks(ref: ReferenceTrajectory, sigma: np.ndarray, u: np.ndarray, du: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Speed, acceleration magnitude and |yaw rate| of the retimed path at the grid points."""
    (_, p1, p2), _, yaw_s = ref.geometry(sigma, order=2)
    uu = u[:, None]
    vel = p1 * uu
    acc = p2 * uu**2 + p1 * (uu * du[:, None])
    return np.linalg.norm(vel, axis=1), np.linalg.norm(acc, axis=1), np.abs(yaw_s * u)


def plan_reference(mission: Mission, cfg: PlannerConfig) -> ReferenceTrajectory:
    """Minimum-snap path through the mission's waypoints with a speed-, acceleration- and
    yaw-rate-limited time law, plus holds at the start and end.
    """
    pos = mission.positions_xyz
    yaw = np.radians(mission.yaw_deg)
    n = len(pos)
    yaw_rate_max = math.radians(cfg.max_yaw_rate_deg_s)
    # A per-waypoint speed overrides the default (the parser caps it at MAX_ALLOWED_SPEED_MPS).
    speeds = np.where(np.isnan(mission.speed_mps), cfg.max_speed_mps, mission.speed_mps)
    stop = np.linalg.norm(np.diff(pos, axis=0), axis=1) < SAME_POINT_M  # turn on the spot
    pieces: list[_Piece] = []
    if cfg.hold_start_s > 0:
        pieces.append(_Piece(_constant_coeffs(pos[0]), cfg.hold_start_s, _min_jerk_coeffs(yaw[0], yaw[0]), 0, 0, False, -1, 0.0))
    i = 0
    leg = 0
    while i < n - 1:
        if stop[i]:
            T_turn = max(_MIN_TURN_S, _YAW_PEAK * abs(yaw[i + 1] - yaw[i]) / yaw_rate_max)
            pieces.append(_Piece(_constant_coeffs(pos[i]), T_turn, _min_jerk_coeffs(yaw[i], yaw[i + 1]), i, i + 1, False, -1, 0.0))
            i += 1
            continue
        j = i
        while j < n - 1 and not stop[j]:
            j += 1
        idx = np.arange(i, j + 1)
        dist = np.linalg.norm(np.diff(pos[idx], axis=0), axis=1)
        Tg = dist / speeds[idx[:-1]]  # pseudo-time: uniform speed, the bulge-free allocation
        if len(Tg) > 1:
            Tg[0] *= 2.0  # into / out of rest
            Tg[-1] *= 2.0
        else:
            Tg *= 35.0 / 16.0
        coeffs = min_snap_leg(np.column_stack([pos[idx], yaw[idx]]), Tg)
        for s in range(len(Tg)):
            pieces.append(
                _Piece(coeffs[s, :, :3], float(Tg[s]), coeffs[s, :, 3], int(idx[s]), int(idx[s + 1]), True, leg, float(speeds[idx[s]]))
            )
        leg += 1
        i = j
    if cfg.hold_end_s > 0:
        pieces.append(_Piece(_constant_coeffs(pos[-1]), cfg.hold_end_s, _min_jerk_coeffs(yaw[-1], yaw[-1]), n - 1, n - 1, False, -1, 0.0))

    breaks = np.concatenate([[0.0], np.cumsum([p.duration_sigma for p in pieces])])
    geo = ReferenceTrajectory(
        breaks_sigma=breaks,
        coeffs=np.stack([p.coeffs for p in pieces]),
        yaw_coeffs=np.stack([p.yaw_coeffs for p in pieces]),
        from_waypoint=np.array([p.i_from for p in pieces], dtype=int),
        to_waypoint=np.array([p.i_to for p in pieces], dtype=int),
        moving=np.array([p.moving for p in pieces], dtype=bool),
        law_t_s=np.array([0.0, 1.0]),
        law_sigma=np.array([0.0, 1.0]),
        law_u=np.ones(2),
        law_du=np.zeros(2),
        law_ddu=np.zeros(2),
    )
    limits = np.array([p.speed_limit for p in pieces])
    # Time law, piece by piece: identity on holds and turns, retimed on each moving leg.
    grids: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    s = 0
    while s < len(pieces):
        if pieces[s].leg < 0:
            # identity law; the extra point just after the start keeps u = 1 over the whole
            # piece once the start point is dropped in the join below
            sig = np.array([breaks[s], breaks[s] + 1e-9, breaks[s + 1]])
            grids.append((sig, np.ones(3), np.zeros(3), np.zeros(3)))
            s += 1
            continue
        e = s
        while e < len(pieces) and pieces[e].leg == pieces[s].leg:
            e += 1
        sig, u, du, ddu = _leg_time_law(geo, s, e - 1, limits, cfg)
        vpk, apk, ypk = _peaks(geo, sig, u, du)
        seg = _leg_segments(geo, sig, s, e - 1)
        ratio = max(
            float(np.max(vpk / (limits[seg] * cfg.speed_margin))),
            math.sqrt(float(apk.max()) / cfg.max_accel_mps2),
            float(ypk.max()) / yaw_rate_max,
        )
        # One factor makes the binding limit exact (u / f: speeds / f, accelerations / f^2).
        f = ratio * 1.0005
        grids.append((sig, u / f, du / f, ddu / f))
        s = e
    # Times piece by piece (a trapezoid never spans two pieces), then joined: each piece after
    # the first drops its first point, which coincides with the previous piece's last one.
    # Pieces meet where the path is at rest, so u may jump there without any physical effect.
    sig_parts, u_parts, du_parts, ddu_parts, t_parts = [], [], [], [], []
    t_end = 0.0
    for i, (sig, u_, du_, ddu_) in enumerate(grids):
        t_piece = t_end + np.concatenate([[0.0], np.cumsum(np.diff(sig) * 0.5 * (1.0 / u_[1:] + 1.0 / u_[:-1]))])
        keep = slice(0, None) if i == 0 else slice(1, None)
        for parts, arr in ((sig_parts, sig), (u_parts, u_), (du_parts, du_), (ddu_parts, ddu_), (t_parts, t_piece)):
            parts.append(arr[keep])
        t_end = float(t_piece[-1])
    sigma, u, du, ddu, t = (np.concatenate(p) for p in (sig_parts, u_parts, du_parts, ddu_parts, t_parts))
    return ReferenceTrajectory(
        breaks_sigma=breaks,
        coeffs=geo.coeffs,
        yaw_coeffs=geo.yaw_coeffs,
        from_waypoint=geo.from_waypoint,
        to_waypoint=geo.to_waypoint,
        moving=geo.moving,
        law_t_s=t,
        law_sigma=sigma,
        law_u=u,
        law_du=du,
        law_ddu=ddu,
    )


def check_mission_clearance(
    mission: Mission, reference: ReferenceTrajectory, world: FreeSpace, cfg: PlannerConfig
) -> float:
    """Refuse a mission whose waypoints or smoothed path come closer than the clearance.

    Every waypoint must lie in the building's air (``world.is_free``) at least ``clearance_m``
    from every surface; the smoothed path, sampled every ``path_check_step_m`` or closer, must
    keep the same clearance. The time law does not change the path, so this holds at any speed.

    Returns:
        The smallest clearance found along the path, metres.

    Raises:
        MissionError: naming the waypoint (number, coordinates, line) or the segment (between
            waypoints i and i+1) and the distance found.
    """
    pts = mission.positions_xyz
    free = np.asarray(world.is_free(pts), dtype=bool)
    for i in np.flatnonzero(~free):
        raise MissionError(
            f"{mission.source}: {mission.describe(int(i))} is not in the building's air (outside it or inside a wall)"
        )
    clear = np.asarray(world.clearance_m(pts), dtype=np.float64)
    for i in np.flatnonzero(clear < cfg.clearance_m):
        raise MissionError(
            f"{mission.source}: {mission.describe(int(i))} is {clear[i]:.3f} m from the nearest surface; "
            f"at least {cfg.clearance_m:g} m required"
        )
    sigmas: list[np.ndarray] = []
    seg_of: list[np.ndarray] = []
    Tg = np.diff(reference.breaks_sigma)
    for s in np.flatnonzero(reference.moving):
        probe = reference.breaks_sigma[s] + np.linspace(0.0, Tg[s], 64)
        (_, p1), _, _ = reference.geometry(probe, order=1)
        length = float(np.linalg.norm(p1, axis=1).max()) * Tg[s]
        n = max(2, int(math.ceil(length / cfg.path_check_step_m)) + 1)
        sigmas.append(reference.breaks_sigma[s] + np.linspace(0.0, Tg[s], n))
        seg_of.append(np.full(n, s))
    if not sigmas:
        return float(clear.min())
    sig = np.concatenate(sigmas)
    seg = np.concatenate(seg_of)
    (path,), _, _ = reference.geometry(sig, order=0)
    free_path = np.asarray(world.is_free(path), dtype=bool)
    clear_path = np.asarray(world.clearance_m(path), dtype=np.float64)
    clear_path = np.where(free_path, clear_path, -clear_path)
    bad = np.flatnonzero(clear_path < cfg.clearance_m)
    if len(bad):
        s = seg[bad[0]]
        in_seg = bad[seg[bad] == s]
        k = in_seg[np.argmin(clear_path[in_seg])]
        a = int(reference.from_waypoint[s])
        x, y, z = path[k]
        what = (
            f"leaves the building's air at ({x:.2f}, {y:.2f}, {z:.2f})"
            if clear_path[k] < 0
            else f"comes within {clear_path[k]:.3f} m of a surface at ({x:.2f}, {y:.2f}, {z:.2f})"
        )
        raise MissionError(
            f"{mission.source}: the smoothed path between waypoints {a + 1} and {a + 2} {what}; "
            f"at least {cfg.clearance_m:g} m required (add a waypoint or move them away from the wall)"
        )
    return float(min(clear_path.min(), clear.min()))
