"""IMU attitude filter and horizontal acceleration for the local trajectory builder.

Rotation comes from integrating the gyro; roll and pitch are pulled toward the gravity
direction measured by the accelerometer with a complementary filter of time constant
``gravity_time_constant_s`` (Cartographer's ``ImuTracker``: the gravity estimate is an
exponential moving average of the measured specific force, and the orientation is rotated so
it maps that estimate to +z). The accelerometer cannot tell tilt from horizontal acceleration,
so the correction must be slow: the tilt error follows a/g low-passed with ``tau`` and the
velocity change over t comes out ``tau/t (1 - exp(-t/tau))`` of the truth (0.79 at tau = 2 s
over 1 s, the former default); the horizontal acceleration is the specific force rotated with
this gyro-propagated attitude minus g. Yaw is integrated gyro only; scan matching and the
online yaw-bias estimate of the local builder correct it.

The filter runs once over the whole IMU stream in numba (a Python loop over ~10^4-10^5 samples
with scipy rotations would cost a noticeable share of the real-time budget), and the results are
then interpolated at every zone reading's own time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

GRAVITY_MPS2 = 9.80665


@nb.njit(cache=True, inline="always")
def _qmul(a, b):
    return np.array([
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ])


@nb.njit(cache=True, inline="always")
def _qexp(v):
    ang = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if ang < 1e-12:
        return np.array([1.0, 0.5 * v[0], 0.5 * v[1], 0.5 * v[2]])
    s = math.sin(0.5 * ang) / ang
    return np.array([math.cos(0.5 * ang), v[0] * s, v[1] * s, v[2] * s])


@nb.njit(cache=True, inline="always")
def _qrot(q, v):
    w, x, y, z = q[0], q[1], q[2], q[3]
    # R(q) v, expanded.
    return np.array([
        (1 - 2 * (y * y + z * z)) * v[0] + 2 * (x * y - w * z) * v[1] + 2 * (x * z + w * y) * v[2],
        2 * (x * y + w * z) * v[0] + (1 - 2 * (x * x + z * z)) * v[1] + 2 * (y * z - w * x) * v[2],
        2 * (x * z - w * y) * v[0] + 2 * (y * z + w * x) * v[1] + (1 - 2 * (x * x + y * y)) * v[2],
    ])


@nb.njit(cache=True)
def _run_filter(t_s, gyro, accel, tau_s, max_dev, g):
    n = t_s.shape[0]
    quats = np.empty((n, 4))
    acc_h = np.zeros((n, 2))
    q = np.array([1.0, 0.0, 0.0, 0.0])
    # Initial attitude from the first accelerometer samples (level the body).
    m = min(n, 10)
    f0 = np.zeros(3)
    for i in range(m):
        f0 += accel[i]
    nf = math.sqrt(f0[0] ** 2 + f0[1] ** 2 + f0[2] ** 2)
    if nf > 1e-6:
        f0 /= nf
        # Rotation taking body-frame f0 to +z (shortest arc).
        axis = np.array([f0[1], -f0[0], 0.0])  # f0 x z
        s = math.sqrt(axis[0] ** 2 + axis[1] ** 2)
        if s > 1e-9:
            ang = math.atan2(s, f0[2])
            q = _qexp(axis / s * ang)
    quats[0] = q
    for k in range(1, n):
        dt = t_s[k] - t_s[k - 1]
        if dt > 0:
            w = 0.5 * (gyro[k - 1] + gyro[k])
            q = _qmul(q, _qexp(w * dt))
            f = accel[k]
            nf = math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2)
            if abs(nf - g) < max_dev * g and nf > 1e-6:
                # Measured "up" in the world; rotate the estimate a share alpha toward it.
                up = _qrot(q, f / nf)
                alpha = 1.0 - math.exp(-dt / tau_s)
                axis = np.array([up[1], -up[0], 0.0])  # up x z
                s = math.sqrt(axis[0] ** 2 + axis[1] ** 2)
                if s > 1e-12:
                    ang = math.atan2(s, up[2]) * alpha
                    q = _qmul(_qexp(axis / s * ang), q)
        nq = math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
        q = q / nq
        quats[k] = q
    for k in range(n):
        fw = _qrot(quats[k], accel[k])
        acc_h[k, 0] = fw[0]
        acc_h[k, 1] = fw[1]
    return quats, acc_h


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices of (N, 4) wxyz unit quaternions."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    R = np.empty((len(q), 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - w * z)
    R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y)
    R[:, 2, 1] = 2 * (y * z + w * x)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def remove_heading(R: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(N, 3, 3) tilt = Rz(yaw)^T @ R: the roll/pitch part of body rotations R with heading ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    Rz_T = np.zeros_like(R)
    Rz_T[:, 0, 0] = c
    Rz_T[:, 0, 1] = s
    Rz_T[:, 1, 0] = -s
    Rz_T[:, 1, 1] = c
    Rz_T[:, 2, 2] = 1.0
    return Rz_T @ R


@dataclass(frozen=True)
class AttitudeTrack:
    """The attitude filter's output over the IMU stream.

    Attributes:
        stamps_ns: (M,) int64 IMU stamps.
        yaw_rad: (M,) unwrapped gyro-integrated yaw (relative; scan matching fixes the offset).
        tilt: (M, 3, 3) roll/pitch rotation (R = Rz(yaw) @ tilt): body -> gravity-aligned heading frame.
        accel_world_xy: (M, 2) horizontal acceleration in the filter's world frame, m/s^2.
        velocity_integral_xy: (M, 2) running integral of ``accel_world_xy``, m/s.
        gaps: list of (start_ns, end_ns) where consecutive samples were more than ``max_gap_s`` apart.
    """

    stamps_ns: np.ndarray
    yaw_rad: np.ndarray
    tilt: np.ndarray
    accel_world_xy: np.ndarray
    velocity_integral_xy: np.ndarray
    gaps: list[tuple[int, int]]

    def yaw_at(self, stamps_ns: np.ndarray) -> np.ndarray:
        t = (np.asarray(stamps_ns, np.int64) - self.stamps_ns[0]).astype(np.float64)
        ref = (self.stamps_ns - self.stamps_ns[0]).astype(np.float64)
        return np.interp(t, ref, self.yaw_rad)

    def velocity_integral_at(self, stamps_ns: np.ndarray) -> np.ndarray:
        t = (np.asarray(stamps_ns, np.int64) - self.stamps_ns[0]).astype(np.float64)
        ref = (self.stamps_ns - self.stamps_ns[0]).astype(np.float64)
        return np.column_stack([np.interp(t, ref, self.velocity_integral_xy[:, k]) for k in range(2)])

    def tilt_at(self, stamps_ns: np.ndarray) -> np.ndarray:
        """(N, 3, 3) tilt rotations at arbitrary stamps (linear blend of the two bracketing samples).

        Between 50-200 Hz samples the tilt changes by well under a degree, so the blend departs
        from a rotation by O(angle^2) ~ 1e-5: far below the ranging error, and much cheaper than
        re-orthonormalising every matrix.
        """
        t = np.asarray(stamps_ns, np.int64)
        idx = np.clip(np.searchsorted(self.stamps_ns, t), 1, len(self.stamps_ns) - 1)
        t0 = self.stamps_ns[idx - 1]
        t1 = self.stamps_ns[idx]
        w = np.clip((t - t0) / np.maximum(t1 - t0, 1), 0.0, 1.0)[:, None, None]
        return (1.0 - w) * self.tilt[idx - 1] + w * self.tilt[idx]

    def gap_overlaps(self, t0_ns: int, t1_ns: int) -> bool:
        return any(a < t1_ns and b > t0_ns for a, b in self.gaps)


def rest_gyro_bias(stamps_ns: np.ndarray, gyro: np.ndarray, accel: np.ndarray, window_s: float,
                   max_rate: float, max_accel_std: float) -> np.ndarray | None:
    """Gyro bias (3,) rad/s from the first ``window_s`` if the drone sat still then, else None.

    A drone waits on the ground before take-off; its gyro mean then is the bias (the usual
    "calibrate at rest" step of flight controllers).
    """
    if window_s <= 0 or len(stamps_ns) < 10:
        return None
    m = (stamps_ns - stamps_ns[0]) * 1e-9 <= window_s
    if m.sum() < 10:
        return None
    g, a = gyro[m], accel[m]
    # Judge rest on means and spreads, not single samples: gyro noise alone exceeds any tight
    # per-sample threshold.
    if np.max(np.abs(g.mean(axis=0))) > max_rate or np.max(np.std(a, axis=0)) > max_accel_std:
        return None
    return g.mean(axis=0)


def run_attitude_filter(
    stamps_ns: np.ndarray,
    angular_velocity_xyz: np.ndarray,
    linear_acceleration_xyz: np.ndarray,
    gravity_time_constant_s: float,
    max_accel_deviation_ratio: float,
    max_gap_s: float,
    gyro_bias_xyz: np.ndarray | None = None,
) -> AttitudeTrack:
    """Run the complementary attitude filter over an IMU stream.

    Args:
        stamps_ns: (M,) int64, increasing.
        angular_velocity_xyz: (M, 3) rad/s, body frame.
        linear_acceleration_xyz: (M, 3) m/s^2 specific force (+g on z at rest, level).
        gyro_bias_xyz: (3,) rad/s subtracted from every rate, or None.
    """
    stamps = np.asarray(stamps_ns, np.int64)
    t_s = (stamps - stamps[0]).astype(np.float64) * 1e-9
    gyro = np.asarray(angular_velocity_xyz, np.float64)
    if gyro_bias_xyz is not None:
        gyro = gyro - np.asarray(gyro_bias_xyz, np.float64)[None, :]
    quats, acc_h_world = _run_filter(
        t_s, np.ascontiguousarray(gyro),
        np.ascontiguousarray(linear_acceleration_xyz, np.float64), float(gravity_time_constant_s),
        float(max_accel_deviation_ratio), GRAVITY_MPS2,
    )
    R = rotation_matrices(quats)
    yaw = np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    tilt = remove_heading(R, yaw)
    dt = np.diff(t_s)
    vel = np.zeros((len(t_s), 2))
    if len(t_s) > 1:
        vel[1:] = np.cumsum(0.5 * (acc_h_world[1:] + acc_h_world[:-1]) * dt[:, None], axis=0)
    gap_idx = np.flatnonzero(dt > max_gap_s)
    gaps = [(int(stamps[i]), int(stamps[i + 1])) for i in gap_idx]
    return AttitudeTrack(stamps, yaw, tilt, acc_h_world, vel, gaps)
