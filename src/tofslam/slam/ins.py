"""Inertial navigation with an error-state Kalman filter, corrected by scan matches.

The drone's full 3D state is propagated with every IMU sample -- attitude from the gyro,
velocity and position from the specific force rotated into the world and gravity removed --
and a 15-value error state (position, velocity, attitude, gyro bias, accelerometer bias;
Sola, "Quaternion kinematics for the error-state Kalman filter", 2017, sections 5-7, attitude
error in the global frame) carries the uncertainty. Each matched scan is a measurement of the
horizontal position and the yaw. Roll and pitch need no separate gravity filter: a tilt error
makes a horizontal acceleration error ``g * dtheta`` that the position measurements expose, so
the filter corrects tilt, velocity and the biases together (the classic aided-INS coupling);
unlike a complementary filter it does not mistake sustained horizontal accelerations for
tilt. The height is not measured by a horizontal range array; a loose pseudo-measurement of
zero vertical velocity keeps the vertical channel bounded.

Rotor drag: a multirotor's thrust acts along its body z axis, so the horizontal body specific
force is the drag alone, close to ``-mu * body airspeed`` (Leishman et al., "Quadrotors and
accelerometers: state estimation with an improved dynamic model", IEEE CSM 2014). With the
coefficient known (``imu.rotor_drag_per_s`` or the recording's ``vehicle.yaml``) each scan update
can carry that measurement of the velocity, which bounds the dead-reckoning drift where a scan
leaves a direction open (a corridor, a room wider than the reach): without it a 0.05 m/s^2 bias
error grows into metres per second there (office-c, unseen: runs 100-400 m off).

Wind (``wind_sigma``, an option): the drag measures the airspeed, the velocity minus the air's,
and the air in a building moves too (draughts, the rotors' wash off walls). Taken as white noise
in ``rotor_drag_sigma``, a gust held for seconds enters every match's drag measurement with the
same sign, as many independent errors; with the option two more error states hold the air's
map-frame velocity (first-order Gauss-Markov per axis: std ``wind_sigma``, correlation time
``wind_time_s``), and ``rotor_drag_sigma`` keeps only the model's and the accelerometer's white part.

Correlated yaw fixes (``map_yaw_sigma``; the dense family's): a matched yaw is measured against maps
built from earlier matches, and a scan much like the last ones (at rest, in a slow turn, the dense
LIDAR's 30 sweeps a second) is matched with much the same error, so its error is far from white.
Taken as white, a young map's 0.2 deg offset held for a few seconds is a gyro bias of a milliradian
per second to the filter; the heading then turns with it, the scans are inserted turned, and the
next maps carry the turn on (thesis-a's dense recording with an exact gyro: the navigator's bias
went to -0.55 mrad/s in 5 s, the local heading 0.8 deg off by 50 s). With it the error state
holds a 16th value, the matched yaw's slowly varying error (first-order Gauss-Markov: std
``map_yaw_sigma``, correlation time ``map_yaw_time_s``; the matched yaw = the heading + it): the
offset goes there, and the gyro bias learns only a yaw trend that outlasts it. The heading the
scans are inserted with is the navigator's own (:attr:`InertialNavigator.yaw`), the gyro's
integral with the bias taken out, not the matches'. Held large or long it hides a real bias
(the maps follow the navigator's heading, so a bias error shows to the matches only as a steady
offset); the dense family holds it at the size of its matcher's error, the others not at all.

This replaces the loosely coupled pair "complementary attitude filter + horizontal Kalman
filter": with an IMU the quality of a flight controller's the predicted motion over a scan
(0.1-0.5 s) is good to millimetres, and weighting it properly against the matcher keeps the
sparse scans from dragging the pose along a young submap's errors.

Hand-written (numba for the per-sample loop): the filter is ~150 lines, and the libraries
that ship one (robot_localization, OpenVINS) are ROS/C++ only. gtsam's preintegration would
need a factor graph per scan for the same result at a far higher cost per step.

Time handling: the filter is causal. :meth:`InertialNavigator.advance_to` propagates to a time
(splitting the IMU's piecewise-linear signal at sample times and storing the predicted state at
every sample, so rays can be levelled and motion-compensated at their own time); a measurement
at a time before the propagated one (the dense path levels a cloud before the previous scan is
matched) rolls back to the state saved at the last update and propagates again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from tofslam.slam.imu import GRAVITY_MPS2, _qexp, _qmul, remove_heading


@dataclass(frozen=True)
class InsNoise:
    """Continuous-time IMU noise model (datasheet units) and initial uncertainties.

    Attributes:
        gyro_noise: gyro white noise density, rad/s/sqrt(Hz).
        gyro_bias_walk: gyro bias random walk, rad/s^2/sqrt(Hz).
        accel_noise: accelerometer white noise density, m/s^2/sqrt(Hz).
        accel_bias_walk: accelerometer bias random walk, m/s^3/sqrt(Hz).
        initial_velocity_sigma: m/s; initial_tilt_sigma: rad; initial_gyro_bias_sigma: rad/s;
        initial_accel_bias_sigma: m/s^2.
        gap_accel_sigma: m/s^2 and gap_rate_sigma: rad/s, unknown motion assumed across an IMU gap.
        vertical_velocity_sigma: m/s, the zero-vertical-velocity pseudo-measurement.
        rotor_drag_per_s: the rotor-drag coefficient, 1/s (drag force / mass / airspeed), which
            aids the velocity (:meth:`InertialNavigator.update_pose`); None = no drag aiding;
        rotor_drag_sigma: m/s^2, the model's specific-force std; rotor_drag_window_s: the specific
        force is averaged over this window.
        map_yaw_sigma: rad, std of the matched yaw's slowly varying error, a first-order Gauss-Markov
            process of correlation time ``map_yaw_time_s`` (0 = not modelled; see :class:`InertialNavigator`).
        wind_sigma: m/s, std of the horizontal air velocity the rotor drag measures against, a
            first-order Gauss-Markov process of correlation time ``wind_time_s`` per map axis (0 = not
            modelled: the drag's airspeed is the ground velocity, and its error is all in
            ``rotor_drag_sigma``, white).
        level_ties_accel_bias: the initial tilt error also holds the levelling's image of the
            accelerometer bias, fully correlated with it (:func:`_tie_tilt_to_accel_bias`).
    """

    gyro_noise: float
    gyro_bias_walk: float
    accel_noise: float
    accel_bias_walk: float
    initial_velocity_sigma: float
    initial_tilt_sigma: float
    initial_gyro_bias_sigma: float
    initial_accel_bias_sigma: float
    gap_accel_sigma: float
    gap_rate_sigma: float
    vertical_velocity_sigma: float
    rotor_drag_per_s: float | None = None
    rotor_drag_sigma: float = 0.03
    rotor_drag_window_s: float = 0.2
    map_yaw_sigma: float = 0.0
    map_yaw_time_s: float = 10.0
    wind_sigma: float = 0.0
    wind_time_s: float = 2.0
    level_ties_accel_bias: bool = False


@nb.njit(cache=True, inline="always")
def _qmat(q):
    w, x, y, z = q[0], q[1], q[2], q[3]
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


@nb.njit(cache=True)
def _step(x, P, w, f, dt, q_noise, gap, g):
    """One propagation step of ``dt`` with body rate ``w`` and specific force ``f`` (in place).

    x: (19,) nominal state q(4) p(3) v(3) bg(3) ba(3), the matched yaw's slow error (1) and the
    wind's map-frame x, y (2); P: the (15, 15) error covariance, then the yaw error's row and the
    wind's two when modelled (each first-order Gauss-Markov, with no coupling in the dynamics).
    q_noise: (10,) gyro, gyro-bias, accel, accel-bias densities (squared), gap accel, gap rate
    sigmas, the matched yaw error's variance and correlation time, the wind's variance and
    correlation time (a variance of 0: not modelled).
    """
    q = x[0:4]
    bg = x[10:13]
    ba = x[13:16]
    Rm = _qmat(q)
    fc = f - ba
    a = Rm @ fc
    a[2] -= g
    for k in range(3):
        x[4 + k] += x[7 + k] * dt + 0.5 * a[k] * dt * dt
        x[7 + k] += a[k] * dt
    qn = _qmul(q, _qexp((w - bg) * dt))
    qn /= math.sqrt(qn[0] ** 2 + qn[1] ** 2 + qn[2] ** 2 + qn[3] ** 2)
    x[0:4] = qn
    # Error-state transition F = I + A dt (global attitude error).
    ns = P.shape[0]
    F = np.eye(ns)
    for k in range(3):
        F[k, 3 + k] = dt
    rf = Rm @ fc
    # -[R f]x dt
    F[3, 7] = rf[2] * dt
    F[3, 8] = -rf[1] * dt
    F[4, 6] = -rf[2] * dt
    F[4, 8] = rf[0] * dt
    F[5, 6] = rf[1] * dt
    F[5, 7] = -rf[0] * dt
    for i in range(3):
        for j in range(3):
            F[3 + i, 12 + j] = -Rm[i, j] * dt
            F[6 + i, 9 + j] = -Rm[i, j] * dt
    Pn = F @ P @ F.T
    qv = q_noise[2] * dt
    qt = q_noise[0] * dt
    if gap:
        qv += (q_noise[4] * dt) ** 2
        qt += (q_noise[5] * dt) ** 2
    for k in range(3):
        Pn[3 + k, 3 + k] += qv
        Pn[6 + k, 6 + k] += qt
        Pn[9 + k, 9 + k] += q_noise[1] * dt
        Pn[12 + k, 12 + k] += q_noise[3] * dt
    iw = 15  # the wind's first error state: after the matched yaw's when that is modelled
    if q_noise[6] > 0:
        _gauss_markov_step(x, Pn, 16, 15, dt, q_noise[6], q_noise[7])
        iw = 16
    if q_noise[8] > 0:
        for j in range(2):
            _gauss_markov_step(x, Pn, 17 + j, iw + j, dt, q_noise[8], q_noise[9])
    P[:, :] = 0.5 * (Pn + Pn.T)


@nb.njit(cache=True, inline="always")
def _gauss_markov_step(x, Pn, ix, ip, dt, var, tau):
    """Advance a first-order Gauss-Markov state (e' = -e / tau + w, stationary variance ``var``) by
    ``dt``: its nominal value ``x[ix]`` and its error row/column ``ip`` of ``Pn`` (in place)."""
    a = math.exp(-dt / tau)
    x[ix] *= a
    for k in range(Pn.shape[0]):
        Pn[ip, k] *= a
        Pn[k, ip] *= a
    Pn[ip, ip] += var * (1.0 - a * a)


@nb.njit(cache=True)
def _propagate(x, P, t_cur, t_to, k_next, t_s, gyro, accel, q_noise, max_gap_s, g, hist_x):
    """Propagate from ``t_cur`` to ``t_to`` (s); store the state at every sample passed.

    ``k_next`` is the first sample with time > t_cur. Between samples the IMU signal is linear.
    Returns the new ``k_next``.
    """
    n = t_s.shape[0]
    t = t_cur
    while t < t_to - 1e-12:
        if k_next >= n:
            t_end = t_to  # beyond the last sample: hold the last one
            w = gyro[n - 1]
            f = accel[n - 1]
            gap = True
        else:
            t_end = min(t_to, t_s[k_next])
            t0 = t_s[k_next - 1] if k_next > 0 else t_s[0]
            span = t_s[k_next] - t0
            mid = 0.5 * (t + t_end)
            u = (mid - t0) / span if span > 0 else 1.0
            w = (1.0 - u) * gyro[max(k_next - 1, 0)] + u * gyro[k_next]
            f = (1.0 - u) * accel[max(k_next - 1, 0)] + u * accel[k_next]
            gap = span > max_gap_s
        dt = t_end - t
        if dt > 0:
            _step(x, P, w, f, dt, q_noise, gap, g)
        t = t_end
        if k_next < n and t >= t_s[k_next] - 1e-12:
            hist_x[k_next, :] = x
            k_next += 1
    return k_next


def _tie_tilt_to_accel_bias(P: np.ndarray, R0: np.ndarray, g: float) -> None:
    """Add to the initial covariance ``P`` (in place) the tilt error the levelling makes of an
    accelerometer bias, fully correlated with it.

    The levelled attitude maps the mean specific force ``f = R^T (0, 0, g) + b`` (at rest) to the
    vertical, so a bias ``b`` comes out as a tilt error that cancels it in the predicted
    acceleration: with the global attitude error ``dtheta`` (true ``R = Exp(dtheta) R0``) and the
    bias error ``db``, the horizontal acceleration error ``g (dtheta_y, -dtheta_x) - (R0 db)_xy`` is
    zero at that attitude. So ``dtheta_xy = J db`` with ``J = [[0, -1, 0], [1, 0, 0]] R0 / g``, on
    top of the levelling's own error (``initial_tilt_sigma``: the drone's mean acceleration over
    the levelling window over g). Taken independent, a 0.2 m/s^2 bias and a 1 deg tilt predicted
    0.26 m/s^2 of horizontal acceleration error from the first sample where the exact sum is the
    levelling's own 0.17, and the first seconds' matches, on a submap seen from one hover,
    set the motion alone (thesis-a, thesis model, 6 x 4x4 400 ms 4 m at seed 2: 5 cm short
    within 2 s of the take-off, with the IMU's prediction within 2 mm). An option
    (``imu.level_ties_accel_bias``): it measured better with the simulator's noisy IMU and worse
    with the thesis's ideal one (the config field gives the figures).
    """
    J = (np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]) @ R0) / g
    Pb = P[12:15, 12:15]
    P[6:8, 6:8] += J @ Pb @ J.T
    P[6:8, 12:15] = J @ Pb
    P[12:15, 6:8] = (J @ Pb).T


def _level_quaternion(accel: np.ndarray, gyro: np.ndarray | None = None, t_s: np.ndarray | None = None) -> np.ndarray:
    """Roll/pitch (yaw 0) quaternion wxyz of the first sample: the mean specific force of ``accel``,
    each sample first turned into the first sample's body frame with the gyro (when given), maps to +z.

    A hovering drone rocks by a few tenths of a degree; without the gyro the mean gives the
    window's mean attitude instead of the first sample's (thesis-a: 0.25 deg off, which in a
    corridor becomes 17 cm of drift in 4 s). With it, the error left is the mean acceleration over
    the window divided by g.
    """
    f = np.asarray(accel, np.float64)
    if gyro is not None and t_s is not None and len(f) > 1:
        turned = np.empty_like(f)
        turned[0] = f[0]
        Rk = np.eye(3)  # body at sample k -> body at sample 0
        for k in range(1, len(f)):
            phi = 0.5 * (gyro[k - 1] + gyro[k]) * (t_s[k] - t_s[k - 1])
            a = float(np.linalg.norm(phi))
            K = np.array([[0.0, -phi[2], phi[1]], [phi[2], 0.0, -phi[0]], [-phi[1], phi[0], 0.0]])
            if a > 1e-12:
                Rk = Rk @ (np.eye(3) + math.sin(a) / a * K + (1.0 - math.cos(a)) / a**2 * (K @ K))
            turned[k] = Rk @ f[k]
        f = turned
    f0 = f.mean(axis=0)
    nf = float(np.linalg.norm(f0))
    if nf < 1e-6:
        return np.array([1.0, 0.0, 0.0, 0.0])
    f0 = f0 / nf
    axis = np.array([f0[1], -f0[0], 0.0])
    s = float(np.linalg.norm(axis))
    if s < 1e-9:
        return np.array([1.0, 0.0, 0.0, 0.0]) if f0[2] > 0 else np.array([0.0, 1.0, 0.0, 0.0])
    ang = math.atan2(s, f0[2])
    h = 0.5 * ang
    return np.concatenate([[math.cos(h)], axis / s * math.sin(h)])


# What :meth:`InertialNavigator.state_summary` returns, in order (the run folder's quality.csv
# gets these columns). Velocity in the map frame; roll and pitch intrinsic z-y'-x''; biases in
# the body frame; sigmas from the filter's covariance (tilt errors about the map's x and y axes);
# the wind in the map frame (0 unless imu.wind_sigma_mps models it).
STATE_COLUMNS = (
    "vx_mps", "vy_mps", "roll_deg", "pitch_deg",
    "gyro_bias_x_rad_s", "gyro_bias_y_rad_s", "gyro_bias_z_rad_s",
    "accel_bias_x_mps2", "accel_bias_y_mps2", "accel_bias_z_mps2",
    "sd_vx_mps", "sd_vy_mps", "sd_tilt_x_deg", "sd_tilt_y_deg",
    "sd_gyro_bias_x_rad_s", "sd_gyro_bias_y_rad_s", "sd_gyro_bias_z_rad_s",
    "sd_accel_bias_x_mps2", "sd_accel_bias_y_mps2", "sd_accel_bias_z_mps2",
    "wind_x_mps", "wind_y_mps",
)


def roll_pitch_of(q_wxyz: np.ndarray) -> tuple[float, float]:
    """Roll and pitch (rad, intrinsic z-y'-x'', as :func:`tofslam.geometry.ypr_from_wxyz`) of one
    unit quaternion, from the rotation matrix's last row. Written out because the per-node state
    summary called scipy's Rotation 650 times a run: 0.12 s of a 2.8 s run (cProfile)."""
    w, x, y, z = (float(v) for v in q_wxyz)
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - x * z))))
    roll = math.atan2(2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))
    return roll, pitch


def _yaw_of(R: np.ndarray) -> np.ndarray:
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])


@nb.njit(cache=True)
def _blend_states(t, t_s, hist, last, t_cur, x_cur):
    """(N, 3, 3) rotations and (N, 3) positions at times ``t`` (s) from the stored states
    ``hist[:last + 1]`` at ``t_s`` and the current state ``x_cur`` at ``t_cur`` (past the last
    sample): each a linear blend of the bracketing states, the quaternion renormalised (sign
    aligned first). One compiled loop: the numpy version spent 0.1 ms a call in small array ops,
    twice per scan."""
    n = len(t)
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    ts = t_s[: last + 1]
    for i in range(n):
        idx = min(max(np.searchsorted(ts, t[i]), 1), last + 1)
        tail = idx > last
        nxt = min(idx, last)
        t0 = ts[idx - 1]
        x0 = hist[idx - 1]
        if tail:
            t1 = t_cur
            x1 = x_cur
        else:
            t1 = ts[nxt]
            x1 = hist[nxt]
        w = (t[i] - t0) / max(t1 - t0, 1e-12)
        w = min(max(w, 0.0), 1.0)
        dot = 0.0
        for k in range(4):
            dot += x0[k] * x1[k]
        sgn = 1.0 if dot > 0 else (-1.0 if dot < 0 else 0.0)
        q = np.empty(4)
        nq = 0.0
        for k in range(4):
            q[k] = x0[k] * (1.0 - w) + x1[k] * w * sgn
            nq += q[k] * q[k]
        nq = math.sqrt(nq)
        for k in range(4):
            q[k] /= nq
        R[i] = _qmat(q)
        for k in range(3):
            p[i, k] = x0[4 + k] * (1.0 - w) + x1[4 + k] * w
    return R, p


class InertialNavigator:
    """Error-state Kalman filter over one IMU stream (see module docstring).

    Args:
        stamps_ns: (M,) int64 increasing IMU stamps.
        gyro: (M, 3) rad/s; accel: (M, 3) m/s^2 specific force, body frame.
        noise: the noise model.
        max_gap_s: consecutive samples farther apart are a gap (logged, inflated noise).
        level_window_s: the initial roll/pitch come from the mean specific force over this window
            (gyro-compensated, :func:`_level_quaternion`).
    """

    def __init__(self, stamps_ns: np.ndarray, gyro: np.ndarray, accel: np.ndarray, noise: InsNoise,
                 max_gap_s: float, level_window_s: float = 0.05) -> None:
        self.stamps_ns = np.asarray(stamps_ns, np.int64)
        if len(self.stamps_ns) < 2:
            raise ValueError("the IMU stream needs at least two samples")
        self._t0 = int(self.stamps_ns[0])
        self.t_s = (self.stamps_ns - self._t0).astype(np.float64) * 1e-9
        self.gyro = np.ascontiguousarray(gyro, np.float64)
        self.accel = np.ascontiguousarray(accel, np.float64)
        self.noise = noise
        self.max_gap_s = float(max_gap_s)
        self._qn = np.array([noise.gyro_noise**2, noise.gyro_bias_walk**2, noise.accel_noise**2,
                             noise.accel_bias_walk**2, noise.gap_accel_sigma, noise.gap_rate_sigma, noise.map_yaw_sigma**2,
                             noise.map_yaw_time_s, noise.wind_sigma**2, noise.wind_time_s])
        n0 = max(2, int(np.searchsorted(self.t_s, level_window_s)))
        x = np.zeros(19)
        x[0:4] = _level_quaternion(self.accel[:n0], self.gyro[:n0], self.t_s[:n0])
        self.x = x
        self._has_map_yaw = noise.map_yaw_sigma > 0
        self._has_wind = noise.wind_sigma > 0
        # The wind's two error states follow the yaw error's (when modelled).
        self._iw = 16 if self._has_map_yaw else 15
        self.n_err = self._iw + (2 if self._has_wind else 0)
        P = np.zeros((self.n_err, self.n_err))
        P[0:3, 0:3] = np.eye(3) * 1e-8
        P[3:6, 3:6] = np.eye(3) * noise.initial_velocity_sigma**2
        P[6, 6] = P[7, 7] = noise.initial_tilt_sigma**2
        P[8, 8] = 1e-8  # the map frame is the initial heading
        P[9:12, 9:12] = np.eye(3) * noise.initial_gyro_bias_sigma**2
        P[12:15, 12:15] = np.eye(3) * noise.initial_accel_bias_sigma**2
        if noise.level_ties_accel_bias:
            _tie_tilt_to_accel_bias(P, _qmat(x[0:4]), GRAVITY_MPS2)
        if self._has_map_yaw:
            P[15, 15] = noise.map_yaw_sigma**2
        if self._has_wind:
            P[self._iw, self._iw] = P[self._iw + 1, self._iw + 1] = noise.wind_sigma**2
        self.P = P
        self.t = 0.0
        self.k_next = 1
        self.hist = np.zeros((len(self.t_s), 19))
        self.hist[0] = x
        self._checkpoint = (self.t, self.k_next, self.x.copy(), self.P.copy())
        # The last pose update's prediction: (x, y, yaw) and its (3, 3) covariance, before the update.
        self.last_prediction: tuple[np.ndarray, np.ndarray] | None = None
        dt = np.diff(self.t_s)
        gap_idx = np.flatnonzero(dt > self.max_gap_s)
        self.gaps = [(int(self.stamps_ns[i]), int(self.stamps_ns[i + 1])) for i in gap_idx]

    # -- time ---------------------------------------------------------------------------------
    def _sec(self, stamp_ns: int) -> float:
        return (int(stamp_ns) - self._t0) * 1e-9

    def advance_to(self, stamp_ns: int) -> None:
        """Propagate the state to ``stamp_ns`` (no-op if already there or beyond)."""
        t_to = self._sec(stamp_ns)
        if t_to <= self.t:
            return
        self.k_next = _propagate(self.x, self.P, self.t, t_to, self.k_next, self.t_s, self.gyro, self.accel,
                                 self._qn, self.max_gap_s, GRAVITY_MPS2, self.hist)
        self.t = t_to

    def _rewind_to(self, stamp_ns: int) -> None:
        t_to = self._sec(stamp_ns)
        if t_to >= self.t:
            self.advance_to(stamp_ns)
            return
        t, k, x, P = self._checkpoint
        if t_to < t:
            raise ValueError("a measurement older than the last one cannot be applied")
        self.t, self.k_next, self.x, self.P = t, k, x.copy(), P.copy()
        self.advance_to(stamp_ns)

    # -- state --------------------------------------------------------------------------------
    @property
    def rotation(self) -> np.ndarray:
        return _qmat(self.x[0:4])

    @property
    def yaw(self) -> float:
        """The heading of the attitude (the gyro's integral, bias taken out)."""
        R = _qmat(self.x[0:4])
        return math.atan2(R[1, 0], R[0, 0])

    @property
    def map_yaw(self) -> float:
        """The yaw a scan match is expected to give: :attr:`yaw` plus the matched yaw's slow error
        (the same without ``map_yaw_sigma``)."""
        return self.yaw + float(self.x[16])

    @property
    def position(self) -> np.ndarray:
        return self.x[4:7].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.x[7:10].copy()

    @property
    def gyro_bias(self) -> np.ndarray:
        return self.x[10:13].copy()

    @property
    def accel_bias(self) -> np.ndarray:
        return self.x[13:16].copy()

    def state_summary(self) -> np.ndarray:
        """(len(STATE_COLUMNS),) the current state and its sigmas, in the order of ``STATE_COLUMNS``."""
        roll, pitch = roll_pitch_of(self.x[0:4])
        sd = np.sqrt(np.maximum(np.diag(self.P), 0.0))
        return np.concatenate([
            self.x[7:9], [math.degrees(roll), math.degrees(pitch)], self.x[10:16],
            sd[3:5], np.degrees(sd[6:8]), sd[9:15], self.x[17:19],
        ])

    def _states_at(self, stamps_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3, 3) rotations and (N, 3) positions at past stamps (linear blend between samples).

        Stamps past the last stored sample use the current state's time as the upper bracket.
        """
        t = (np.asarray(stamps_ns, np.int64) - self._t0).astype(np.float64) * 1e-9
        return _blend_states(t, self.t_s, self.hist, self.k_next - 1, self.t, self.x)

    def tilt_at(self, stamps_ns: np.ndarray) -> np.ndarray:
        """(N, 3, 3) roll/pitch rotations (R = Rz(yaw) @ tilt) at ``stamps_ns`` (propagates if needed)."""
        stamps_ns = np.asarray(stamps_ns, np.int64)
        if len(stamps_ns):
            self.advance_to(int(stamps_ns.max()))
        R, _ = self._states_at(stamps_ns)
        return remove_heading(R, _yaw_of(R))

    def relative_motion(self, stamps_ns: np.ndarray, ref_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tilt (N, 3, 3), yaw change (N,) and horizontal shift (N, 2) of each stamp relative to ``ref_ns``.

        The shift is the position at the stamp minus the position at ``ref_ns``, in the heading frame at
        ``ref_ns``: a ray levelled with ``tilt`` at its own time lands in the reference frame at
        ``Rz(dyaw) xy + shift``.
        """
        stamps_ns = np.asarray(stamps_ns, np.int64)
        self.advance_to(max(int(stamps_ns.max()) if len(stamps_ns) else ref_ns, int(ref_ns)))
        # The rays of one dense sweep share its stamp: the states are found once per stamp.
        uniq, inv = np.unique(stamps_ns, return_inverse=True)
        R, p = self._states_at(np.append(uniq, ref_ns))
        yaw = _yaw_of(R)
        dyaw = yaw[:-1] - yaw[-1]
        c, s = math.cos(yaw[-1]), math.sin(yaw[-1])
        d = p[:-1, :2] - p[-1, :2]
        shift = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
        return remove_heading(R[:-1], yaw[:-1])[inv], dyaw[inv], shift[inv]

    def gap_overlaps(self, t0_ns: int, t1_ns: int) -> bool:
        return any(a < t1_ns and b > t0_ns for a, b in self.gaps)

    # -- measurement --------------------------------------------------------------------------
    def predict_pose(self, stamp_ns: int) -> np.ndarray:
        """(x, y, yaw) at ``stamp_ns`` (propagating if needed; for a past stamp, from the stored track)."""
        self.advance_to(stamp_ns)
        R, p = self._states_at(np.array([stamp_ns], np.int64))
        return np.array([p[0, 0], p[0, 1], float(_yaw_of(R[0]))])

    def _residual(self, z: np.ndarray) -> np.ndarray:
        r = np.asarray(z, np.float64) - np.array([self.x[4], self.x[5], self.map_yaw])
        r[2] = (r[2] + math.pi) % (2 * math.pi) - math.pi
        return r

    def _pose_jacobian(self) -> np.ndarray:
        H = np.zeros((3, self.n_err))
        H[0, 0] = H[1, 1] = 1.0
        # d yaw / d(global attitude error): yaw = atan2(R10, R00) and R -> (I + [dtheta]x) R give
        # dR10 = dz R00 - dx R20, dR00 = dy R20 - dz R10, so d yaw = dz - R20 (R00 dx + R10 dy) / (R00^2 + R10^2)
        # (exactly 1 on z when level).
        R = _qmat(self.x[0:4])
        n2 = max(R[0, 0] ** 2 + R[1, 0] ** 2, 1e-12)
        H[2, 6] = -R[2, 0] * R[0, 0] / n2
        H[2, 7] = -R[2, 0] * R[1, 0] / n2
        H[2, 8] = 1.0
        if self._has_map_yaw:
            H[2, 15] = 1.0  # the matched yaw carries its slow error
        return H

    # -- rotor drag ---------------------------------------------------------------------------
    def _mean_specific_force(self) -> np.ndarray:
        """(3,) body specific force averaged over the drag window ending at the current time."""
        hi = max(self.k_next, 1)
        lo = int(np.searchsorted(self.t_s, self.t - self.noise.rotor_drag_window_s))
        lo = min(lo, hi - 1)
        return self.accel[lo:hi].mean(axis=0)

    @property
    def drag_per_s(self) -> float | None:
        """The rotor-drag coefficient in use (1/s), or None when drag aiding is off."""
        return self.noise.rotor_drag_per_s

    def _drag_rows(self, mu: float) -> tuple[np.ndarray, np.ndarray]:
        """Residual (2,) and Jacobian (2, n_err) of the rotor-drag measurement of the body specific force.

        h = -mu (R^T (v - w))_xy + ba_xy, w the wind (zero unless modelled). With the global attitude
        error (R_true = Exp(dtheta) R), R_true^T a = R^T a + R^T [a]x dtheta.
        """
        Rm = self.rotation
        v = self.x[7:10] - np.array([self.x[17], self.x[18], 0.0])  # the airspeed
        h = -mu * (Rm.T @ v) + self.x[13:16]
        r = self._mean_specific_force()[:2] - h[:2]
        vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
        H = np.zeros((2, self.n_err))
        H[:, 3:6] = -mu * Rm.T[:2]
        H[:, 6:9] = -mu * (Rm.T @ vx)[:2]
        H[0, 12] = H[1, 13] = 1.0
        if self._has_wind:
            H[:, self._iw:self._iw + 2] = mu * Rm.T[:2, :2]
        return r, H

    def update_pose(self, stamp_ns: int, z: np.ndarray, R: np.ndarray, use_drag: bool = True,
                    drag_direction: np.ndarray | None = None, fade_beyond_chi2: float | None = None,
                    max_fade: float = 1.0) -> float:
        """Kalman update with a measured (x, y, yaw) ``z`` of covariance ``R`` (3, 3) at ``stamp_ns``.

        A zero-vertical-velocity pseudo-measurement rides along (the height channel is otherwise
        blind), and with rotor drag on (and a coefficient known) the drag measurement of the
        horizontal body velocity (:meth:`_drag_rows`).

        With ``fade_beyond_chi2``, a measurement farther than that from the prediction first scales
        the covariance by its chi^2 over it, at most ``max_fade`` times (fading memory: the
        prediction it contradicts was overconfident), so it pulls the state, and the velocity and
        biases behind it, further.

        Returns:
            The pose measurement's squared Mahalanobis distance from the prediction (chi^2, 3 dof),
            before any fading.
        """
        self._rewind_to(stamp_ns)
        mu = self.drag_per_s if use_drag else None
        m = 4 if mu is None else (5 if drag_direction is not None else 6)
        H = np.zeros((m, self.n_err))
        H[:3] = self._pose_jacobian()
        H[3, 5] = 1.0
        r = np.zeros(m)
        r[:3] = self._residual(z)
        r[3] = -self.x[9]
        Rf = np.zeros((m, m))
        Rf[:3, :3] = R
        Rf[3, 3] = self.noise.vertical_velocity_sigma**2
        if mu is not None:
            rd, Hd = self._drag_rows(mu)
            if drag_direction is not None:
                # Only along a map-frame direction (the one the scan left open): the body-frame
                # rows turned by the heading, then projected. The direction comes from the match,
                # so the heading is the match's (the slow error included): with the navigator's
                # office-c's dense row measured 64.1 cm summed over seeds 0-4, with this 43.0.
                c, sn = math.cos(self.map_yaw), math.sin(self.map_yaw)
                u = np.asarray(drag_direction, np.float64)
                ub = np.array([c * u[0] + sn * u[1], -sn * u[0] + c * u[1]])  # the direction in the body frame
                rd, Hd = np.array([ub @ rd]), (ub @ Hd)[None, :]
            r[4:], H[4:] = rd, Hd
            Rf[4:, 4:] = np.eye(m - 4) * self.noise.rotor_drag_sigma**2
        S = H @ self.P @ H.T + Rf
        self.last_prediction = (np.array([self.x[4], self.x[5], self.map_yaw]), H[:3] @ self.P @ H[:3].T)
        d2 = float(r[:3] @ np.linalg.solve(S[:3, :3], r[:3]))
        if fade_beyond_chi2 is not None and d2 > fade_beyond_chi2:
            self.P = self.P * min(d2 / fade_beyond_chi2, max_fade)
            S = H @ self.P @ H.T + Rf
        K = np.linalg.solve(S, H @ self.P).T
        self._correct(K, H, r, Rf)
        return d2

    def _correct(self, K: np.ndarray, H: np.ndarray, r: np.ndarray, Rf: np.ndarray) -> None:
        """Apply the error-state correction K r (Joseph-form covariance) and checkpoint the posterior."""
        dx = K @ r
        self.x[4:7] += dx[0:3]
        self.x[7:10] += dx[3:6]
        q = _qmul(_qexp(dx[6:9]), self.x[0:4])
        self.x[0:4] = q / np.linalg.norm(q)
        self.x[10:13] += dx[9:12]
        self.x[13:16] += dx[12:15]
        if self._has_map_yaw:
            self.x[16] += dx[15]
        if self._has_wind:
            self.x[17:19] += dx[self._iw:self._iw + 2]
        IKH = np.eye(self.n_err) - K @ H
        P = IKH @ self.P @ IKH.T + K @ Rf @ K.T
        self.P = 0.5 * (P + P.T)
        self._checkpoint = (self.t, self.k_next, self.x.copy(), self.P.copy())

    def update_drag(self, stamp_ns: int) -> None:
        """Kalman update with the rotor-drag measurement (and zero vertical velocity) alone, for a
        scan that could not be matched; nothing without a drag coefficient."""
        mu = self.drag_per_s
        if mu is None:
            return
        self._rewind_to(stamp_ns)
        rd, Hd = self._drag_rows(mu)
        H = np.zeros((3, self.n_err))
        H[0, 5] = 1.0
        H[1:] = Hd
        r = np.concatenate([[-self.x[9]], rd])
        Rf = np.diag([self.noise.vertical_velocity_sigma**2, self.noise.rotor_drag_sigma**2,
                      self.noise.rotor_drag_sigma**2])
        S = H @ self.P @ H.T + Rf
        K = np.linalg.solve(S, H @ self.P).T
        self._correct(K, H, r, Rf)

    def drag_velocity_gap(self, stamp_ns: int) -> tuple[np.ndarray, np.ndarray] | None:
        """The body-frame horizontal airspeed the rotor drag implies minus the navigator's velocity.

        -(f - b_a) / mu from the specific force averaged over the drag window, against the
        navigator's velocity turned into the body frame. Near zero (the wind, the drag model's
        error) while the navigator tracks; a persistent gap of a metre per second means it has run
        away with a map built from its own wrong velocity.

        Returns:
            (gap (2,), its (2, 2) covariance from the state's and the drag model's), or None
            without a drag coefficient.
        """
        mu = self.drag_per_s
        if mu is None:
            return None
        self.advance_to(stamp_ns)
        rd, Hd = self._drag_rows(mu)
        # rd = f - h(x): the gap is -rd / mu; its covariance from the state's and the drag model's.
        cov = (Hd @ self.P @ Hd.T + np.eye(2) * self.noise.rotor_drag_sigma**2) / mu**2
        return -rd / mu, cov

    def restart_after_divergence(self, stamp_ns: int, sigma_mps: float) -> None:
        """Restart after a divergence: velocity zero with ``sigma_mps``, tilt and biases uncertain again.

        A runaway velocity is the symptom; its cause is a roll/pitch or bias estimate the filter
        holds too confidently (a few bad matches can move them). Restarting only the velocity let
        the same wrong acceleration run it away again and again: thesis-2d-physical's 8 x 4x4 row
        at seed 2 restarted at 50 nodes and ended 186 m off; with this restart, once, and 16 m
        (a jump the loop closure's 1 m window cannot undo). The x/y tilt, gyro-bias and
        accelerometer-bias uncertainties go back to their initial values with their correlations
        cut, so the next matches re-estimate them; the estimates are kept (zeroing them measured
        worse: 64 m). Heading and position keep theirs: the map frame does not restart.
        """
        self._rewind_to(stamp_ns)
        self.x[7:10] = 0.0
        n = self.noise
        reopen = [(3, sigma_mps), (4, sigma_mps), (5, sigma_mps), (6, n.initial_tilt_sigma), (7, n.initial_tilt_sigma)]
        reopen += [(i, n.initial_gyro_bias_sigma) for i in (9, 10)]
        reopen += [(i, n.initial_accel_bias_sigma) for i in (12, 13)]
        if self._has_wind:
            reopen += [(self._iw + j, n.wind_sigma) for j in range(2)]
        for i, sigma in reopen:
            self.P[i, :] = 0.0
            self.P[:, i] = 0.0
            self.P[i, i] = sigma**2
        self._checkpoint = (self.t, self.k_next, self.x.copy(), self.P.copy())
