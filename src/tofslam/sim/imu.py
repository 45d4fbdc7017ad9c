"""IMU readings from the true motion: specific force and angular rate in the body frame.

Specific force ``f_base = R_map_base^T (a_map - g_map)`` with ``g_map = (0, 0, -9.81)`` (so a
level body at rest reads +9.81 on z), from MuJoCo's acceleration of the recorded state; the
angular rate is the free joint's body-frame angular velocity. The IMU sits at base_link (the
centre of mass), so there is no lever-arm term.

Noise model (Kalibr / Forster et al. conventions), per axis and independent:
``reading = truth + bias[k] + white[k]`` with ``white ~ N(0, density^2 * rate)`` and
``bias[k+1] = bias[k] + N(0, random_walk^2 / rate)``, ``bias[0] ~ N(0, initial_std^2)``.
"""

from __future__ import annotations

import numpy as np

from tofslam.geometry import rotmat_from_wxyz
from tofslam.io.bag import ImuSamples
from tofslam.sim.config import ImuConfig
from tofslam.sim.flight import FlightLog
from tofslam.sim.vehicle import GRAVITY_MPS2


def true_imu(log: FlightLog, rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Noise-free IMU at ``rate_hz`` (must divide the physics rate).

    Returns:
        stamps_ns (N,), angular velocity (N, 3) rad/s body, specific force (N, 3) m/s^2 body.
    """
    step = int(round(log.physics_rate_hz / rate_hz))
    idx = np.arange(0, len(log), step)
    R = rotmat_from_wxyz(log.quats_wxyz[idx])  # (N, 3, 3) map <- base
    acc = log.accelerations_xyz[idx].copy()
    acc[:, 2] += GRAVITY_MPS2  # a - g with g = (0, 0, -9.81)
    f_base = np.einsum("nji,nj->ni", R, acc)  # R^T (a - g)
    return log.stamps_ns[idx], log.angular_velocity_base[idx].copy(), f_base


def simulate_imu(log: FlightLog, cfg: ImuConfig, rng: np.random.Generator) -> ImuSamples:
    """IMU samples with the configured noise (or none when ``cfg.noise`` is False).

    Args:
        log: the flown states.
        cfg: rate, frame and noise model.
        rng: generator for the noise (consumed in a fixed order: gyro, then accelerometer).
    """
    stamps, gyro, accel = true_imu(log, cfg.rate_hz)
    n = len(stamps)
    gyro_cov = accel_cov = None
    if cfg.noise:
        gyro = gyro + _noise(
            rng, n, cfg.rate_hz, cfg.gyro_noise_density_rad_s_sqrt_hz,
            cfg.gyro_bias_random_walk_rad_s2_sqrt_hz, cfg.gyro_bias_initial_std_rad_s,
        )
        accel = accel + _noise(
            rng, n, cfg.rate_hz, cfg.accel_noise_density_m_s2_sqrt_hz,
            cfg.accel_bias_random_walk_m_s3_sqrt_hz, cfg.accel_bias_initial_std_m_s2,
        )
        gyro_cov = np.eye(3) * cfg.gyro_noise_density_rad_s_sqrt_hz**2 * cfg.rate_hz
        accel_cov = np.eye(3) * cfg.accel_noise_density_m_s2_sqrt_hz**2 * cfg.rate_hz
    return ImuSamples(
        stamps_ns=stamps,
        angular_velocity_xyz=gyro,
        linear_acceleration_xyz=accel,
        orientation_wxyz=None,
        frame_id=cfg.frame_id,
        angular_velocity_covariance=gyro_cov,
        linear_acceleration_covariance=accel_cov,
    )


def _noise(
    rng: np.random.Generator, n: int, rate_hz: float, density: float, random_walk: float, initial_std: float
) -> np.ndarray:
    """(n, 3) white noise plus a random-walk bias (discretised at ``rate_hz``)."""
    white = rng.standard_normal((n, 3)) * density * np.sqrt(rate_hz)
    steps = rng.standard_normal((n, 3)) * random_walk / np.sqrt(rate_hz)
    steps[0] = rng.standard_normal(3) * initial_std
    return white + np.cumsum(steps, axis=0)
