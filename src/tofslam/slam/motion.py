"""Horizontal motion filter: IMU-propagated position/velocity, corrected by scan matches.

A small linear Kalman filter (state: position, velocity and a horizontal accelerometer bias in
the map frame, 6 values) replaces a constant-velocity extrapolator. Between scans it integrates
the accelerometer's horizontal specific force (rotated with the attitude filter, so a roll/pitch
error shows up as a slowly varying bias, which the bias state absorbs); at each scan the matched
position is a measurement whose covariance comes from the matcher's information matrix, so a
direction the scan does not constrain (a corridor) is left to the IMU prediction. This is the
"loosely coupled" INS/scan-matching fusion of e.g. Hess et al.'s pose extrapolator with IMU
(Cartographer's ImuBasedPoseExtrapolator) reduced to the horizontal plane; written by hand
because it is 6 states and a dozen lines of numpy.
"""

from __future__ import annotations

import numpy as np


class HorizontalKalman:
    """Position/velocity/accel-bias filter in the map plane.

    Args:
        accel_noise_mps2: white acceleration noise (IMU noise plus model error), m/s^2.
        bias_walk_mps2_per_sqrt_s: random walk of the horizontal accelerometer bias.
        initial_velocity_sigma_mps: uncertainty of the initial velocity (the drone may not start at rest).
        initial_bias_sigma_mps2: uncertainty of the initial bias.
    """

    def __init__(self, accel_noise_mps2: float, bias_walk_mps2_per_sqrt_s: float,
                 initial_velocity_sigma_mps: float, initial_bias_sigma_mps2: float) -> None:
        self.x = np.zeros(6)
        self.P = np.diag([1e-6, 1e-6, initial_velocity_sigma_mps**2, initial_velocity_sigma_mps**2,
                          initial_bias_sigma_mps2**2, initial_bias_sigma_mps2**2])
        self.q_a = accel_noise_mps2**2
        self.q_b = bias_walk_mps2_per_sqrt_s**2

    @property
    def position(self) -> np.ndarray:
        return self.x[:2].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.x[2:4].copy()

    def predicted(self, dt_s: float, dv_imu_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(x, P) propagated by ``dt_s`` with the IMU velocity change ``dv_imu_xy`` (map frame).

        Returns:
            (x (6,), P (6, 6), F (6, 6), Q (6, 6)) without changing the filter.
        """
        dt = float(dt_s)
        I2 = np.eye(2)
        F = np.eye(6)
        F[0:2, 2:4] = dt * I2
        F[0:2, 4:6] = -0.5 * dt * dt * I2
        F[2:4, 4:6] = -dt * I2
        u = np.zeros(6)
        u[0:2] = 0.5 * dt * np.asarray(dv_imu_xy)
        u[2:4] = np.asarray(dv_imu_xy)
        x = F @ self.x + u
        Q = np.zeros((6, 6))
        Q[0:2, 0:2] = self.q_a * dt**3 / 3.0 * I2
        Q[0:2, 2:4] = Q[2:4, 0:2] = self.q_a * dt**2 / 2.0 * I2
        Q[2:4, 2:4] = self.q_a * dt * I2
        Q[4:6, 4:6] = self.q_b * dt * I2
        P = F @ self.P @ F.T + Q
        return x, P, F, Q

    def propagate(self, dt_s: float, dv_imu_xy: np.ndarray) -> None:
        self.x, self.P, _, _ = self.predicted(dt_s, dv_imu_xy)

    def innovation_distance(self, z_xy: np.ndarray, R: np.ndarray) -> float:
        """Squared Mahalanobis distance of a position measurement from the prediction (chi^2, 2 dof)."""
        S = self.P[:2, :2] + R
        r = np.asarray(z_xy) - self.x[:2]
        return float(r @ np.linalg.solve(S, r))

    def update_position(self, z_xy: np.ndarray, R: np.ndarray) -> None:
        """Kalman update with a measured position ``z_xy`` (2,) of covariance ``R`` (2, 2)."""
        H = np.zeros((2, 6))
        H[0, 0] = H[1, 1] = 1.0
        S = H @ self.P @ H.T + R
        K = self.P @ H.T @ np.linalg.inv(S)
        self.x = self.x + K @ (np.asarray(z_xy) - self.x[:2])
        self.P = (np.eye(6) - K @ H) @ self.P
        self.P = 0.5 * (self.P + self.P.T)


class YawBiasEstimator:
    """Online z-gyro bias from matched yaw vs gyro-integrated yaw (a first-order observer).

    The rest calibration only removes the bias seen in the first second and misses the turn-on
    bias when the drone is not still then, and any random walk later. Between two matched scans
    the gyro predicts ``yaw_prev + dpsi - b dt``; the matched yaw differs from it by
    ``-(b_true - b) dt`` plus match noise. Each match moves ``b`` by the share ``dt / tau`` of the
    rate residual ``-innovation / dt``, i.e. ``b`` follows the true bias with time constant ``tau``
    (exponential convergence for a constant bias) while averaging match noise over ``tau``.
    Hand-written: one state and two lines.

    Args:
        time_constant_s: convergence time constant, s (0 disables the estimator).
        max_step_s: steps longer than this (gaps, lost tracking) are skipped.
    """

    def __init__(self, time_constant_s: float, max_step_s: float = 2.0) -> None:
        self.tau = float(time_constant_s)
        self.max_step_s = float(max_step_s)
        self.bias_rad_s = 0.0

    def update(self, innovation_rad: float, dt_s: float) -> None:
        """Feed one matched yaw minus predicted yaw (rad) over a step of ``dt_s`` seconds."""
        if self.tau <= 0 or not (0.0 < dt_s <= self.max_step_s):
            return
        gain = min(1.0, dt_s / self.tau)
        self.bias_rad_s += gain * (-float(innovation_rad) / dt_s)
