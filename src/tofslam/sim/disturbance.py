"""Seeded disturbances: light indoor turbulence and rotor thrust noise.

All three are Ornstein-Uhlenbeck processes (first-order Gauss-Markov, the continuous-time
analogue of a Dryden filter of order one), sampled exactly at the control rate:
``x[k+1] = phi x[k] + std sqrt(1 - phi^2) w[k]`` with ``phi = exp(-dt / tau)``, which keeps the
stationary standard deviation at ``std`` for any rate. Each process starts from its stationary
distribution so there is no warm-up transient.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from tofslam.sim.config import DisturbanceConfig

#: Columns of the disturbance table read by the controller tick (control.controller_tick).
N_DIST = 10


def ornstein_uhlenbeck(rng: np.random.Generator, n: int, dims: int, std: float, tau_s: float, dt_s: float) -> np.ndarray:
    """(n, dims) stationary OU samples with standard deviation ``std`` and time constant ``tau_s``."""
    if std == 0.0 or n == 0:
        return np.zeros((n, dims))
    phi = float(np.exp(-dt_s / tau_s))
    w = rng.standard_normal((n, dims)) * std * np.sqrt(1.0 - phi * phi)
    w[0] = rng.standard_normal(dims) * std
    return _first_order_filter(w, phi)


@njit(cache=True)
def _first_order_filter(w: np.ndarray, phi: float) -> np.ndarray:  # pragma: no cover - numba
    """x[0] = w[0], x[k] = phi x[k-1] + w[k] along axis 0 (scipy.signal.lfilter([1], [1, -phi]);
    a numba loop here because importing scipy.signal alone costs most of a second)."""
    x = np.empty_like(w)
    x[0] = w[0]
    for k in range(1, w.shape[0]):
        x[k] = phi * x[k - 1] + w[k]
    return x


def disturbance_table(cfg: DisturbanceConfig, n_ticks: int, dt_s: float, rng: np.random.Generator) -> np.ndarray:
    """Disturbances for every control tick.

    Args:
        cfg: processes' strengths and time constants; all zero if ``cfg.enabled`` is False.
        n_ticks: number of control ticks.
        dt_s: control period, s.
        rng: the flight's generator (consumed in a fixed order: wind, torque, thrust).

    Returns:
        (n_ticks, 10): wind velocity (map, m/s, 3), body torque (base, N m, 3), rotor thrust
        noise factors (4).
    """
    table = np.zeros((n_ticks, N_DIST))
    if not cfg.enabled:
        return table
    table[:, 0:3] = ornstein_uhlenbeck(rng, n_ticks, 3, cfg.wind_std_mps, cfg.wind_time_constant_s, dt_s)
    table[:, 3:6] = ornstein_uhlenbeck(rng, n_ticks, 3, cfg.torque_std_n_m, cfg.torque_time_constant_s, dt_s)
    table[:, 6:10] = ornstein_uhlenbeck(
        rng, n_ticks, 4, cfg.thrust_noise_std, cfg.thrust_noise_time_constant_s, dt_s
    )
    return table
