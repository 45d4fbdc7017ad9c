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

from dataclasses import dataclass
from pathlib import Path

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


@dataclass(frozen=True)
class ImuBiasTrack:
    """The biases the simulated IMU's readings carry (the truth an estimator's biases are checked against).

    Attributes:
        stamps_ns: (N,) the IMU stamps.
        gyro_bias: (N, 3) rad/s, body frame; accel_bias: (N, 3) m/s^2, body frame.
    """

    stamps_ns: np.ndarray
    gyro_bias: np.ndarray
    accel_bias: np.ndarray

    def to_csv(self, rate_hz: float = 10.0) -> str:
        """CSV of the track sampled at about ``rate_hz``: t (s from the first stamp), gyro xyz, accel xyz."""
        dt = np.diff(self.stamps_ns)
        step = max(1, int(round(1e9 / rate_hz / float(np.median(dt))))) if len(dt) else 1
        idx = np.arange(0, len(self.stamps_ns), step)
        t = (self.stamps_ns[idx] - self.stamps_ns[0]) * 1e-9
        rows = np.column_stack([t, self.gyro_bias[idx], self.accel_bias[idx]])
        head = "t_s,gyro_bias_x_rad_s,gyro_bias_y_rad_s,gyro_bias_z_rad_s,accel_bias_x_mps2,accel_bias_y_mps2,accel_bias_z_mps2"
        body = "\n".join(",".join(f"{v:.9g}" for v in r) for r in rows)
        return f"# stamp of t = 0: {int(self.stamps_ns[0])} ns\n{head}\n{body}\n"

    @classmethod
    def from_csv(cls, path) -> "ImuBiasTrack":
        """Read what :meth:`to_csv` wrote (a simulated recording's ``imu_bias.csv``).

        Raises:
            ValueError: the file is not in that format (names it and what was expected).
        """
        lines = Path(path).read_text().splitlines()
        try:
            t0 = int(lines[0].split(":")[1].split()[0])
            data = np.loadtxt(lines[2:], delimiter=",", ndmin=2)
        except (IndexError, ValueError) as exc:
            raise ValueError(f"{path}: expected '# stamp of t = 0: N ns', a header and rows of t_s and six biases") from exc
        if data.shape[1] != 7 or len(data) == 0:
            raise ValueError(f"{path}: expected rows of 7 values (t_s, gyro xyz, accel xyz), got {data.shape}")
        stamps = t0 + np.round(data[:, 0] * 1e9).astype(np.int64)
        return cls(stamps, data[:, 1:4].copy(), data[:, 4:7].copy())

    def at(self, stamps_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(gyro (N, 3), accel (N, 3)) biases at ``stamps_ns``, linearly interpolated (held past the ends)."""
        t = np.asarray(stamps_ns, np.int64)
        x = (self.stamps_ns - self.stamps_ns[0]).astype(np.float64)
        q = (t - self.stamps_ns[0]).astype(np.float64)
        g = np.column_stack([np.interp(q, x, self.gyro_bias[:, k]) for k in range(3)])
        a = np.column_stack([np.interp(q, x, self.accel_bias[:, k]) for k in range(3)])
        return g, a


def simulate_imu(log: FlightLog, cfg: ImuConfig, rng: np.random.Generator) -> ImuSamples:
    """IMU samples with the configured noise (or none when ``cfg.noise`` is False)."""
    return simulate_imu_and_bias(log, cfg, rng)[0]


def simulate_imu_and_bias(
    log: FlightLog, cfg: ImuConfig, rng: np.random.Generator
) -> tuple[ImuSamples, ImuBiasTrack | None]:
    """IMU samples with the configured noise, and the biases in them (None without noise).

    Args:
        log: the flown states.
        cfg: rate, frame and noise model.
        rng: generator for the noise (consumed in a fixed order: gyro, then accelerometer).
    """
    stamps, gyro, accel = true_imu(log, cfg.rate_hz)
    n = len(stamps)
    gyro_cov = accel_cov = None
    track = None
    if cfg.noise:
        white_g, bias_g = _noise(
            rng, n, cfg.rate_hz, cfg.gyro_noise_density_rad_s_sqrt_hz,
            cfg.gyro_bias_random_walk_rad_s2_sqrt_hz, cfg.gyro_bias_initial_std_rad_s,
        )
        white_a, bias_a = _noise(
            rng, n, cfg.rate_hz, cfg.accel_noise_density_m_s2_sqrt_hz,
            cfg.accel_bias_random_walk_m_s3_sqrt_hz, cfg.accel_bias_initial_std_m_s2,
        )
        gyro = gyro + (white_g + bias_g)  # summed as before: recordings stay bit-identical
        accel = accel + (white_a + bias_a)
        gyro_cov = np.eye(3) * cfg.gyro_noise_density_rad_s_sqrt_hz**2 * cfg.rate_hz
        accel_cov = np.eye(3) * cfg.accel_noise_density_m_s2_sqrt_hz**2 * cfg.rate_hz
        track = ImuBiasTrack(stamps.copy(), bias_g, bias_a)
    samples = ImuSamples(
        stamps_ns=stamps,
        angular_velocity_xyz=gyro,
        linear_acceleration_xyz=accel,
        orientation_wxyz=None,
        frame_id=cfg.frame_id,
        angular_velocity_covariance=gyro_cov,
        linear_acceleration_covariance=accel_cov,
    )
    return samples, track


def _noise(
    rng: np.random.Generator, n: int, rate_hz: float, density: float, random_walk: float, initial_std: float
) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) white noise and (n, 3) random-walk bias (discretised at ``rate_hz``)."""
    white = rng.standard_normal((n, 3)) * density * np.sqrt(rate_hz)
    steps = rng.standard_normal((n, 3)) * random_walk / np.sqrt(rate_hz)
    steps[0] = rng.standard_normal(3) * initial_std
    return white, np.cumsum(steps, axis=0)
