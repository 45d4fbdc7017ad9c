"""Closed-form checks of the two IMU fixes: acceleration not absorbed by the gravity filter, and
the online z-gyro bias estimate.
"""

import math

import numpy as np
import pytest

from tofslam.slam.config import family_defaults
from tofslam.slam.imu import AttitudeTrack, GRAVITY_MPS2, run_attitude_filter
from tofslam.slam.local_builder import LocalTrajectoryBuilder
from tofslam.slam.motion import HorizontalKalman, YawBiasEstimator

A_MPS2 = 1.0  # horizontal acceleration along x from t0 on
T0_S = 1.0  # at rest (level, specific force +g) before


def _accelerating_stream(duration_s: float = 2.0, rate_hz: float = 200.0):
    t = np.arange(0.0, duration_s + 1e-9, 1.0 / rate_hz)
    stamps = np.round(t * 1e9).astype(np.int64)
    acc = np.tile([0.0, 0.0, GRAVITY_MPS2], (len(t), 1))
    acc[t >= T0_S, 0] = A_MPS2  # level body, specific force = a + g
    return t, stamps, np.zeros((len(t), 3)), acc


def _velocity_change(tau_s: float) -> float:
    t, stamps, gyro, acc = _accelerating_stream()
    c = family_defaults("multizone").imu
    tr = run_attitude_filter(stamps, gyro, acc, tau_s, c.max_accel_deviation_ratio, c.max_gap_s)
    v = tr.velocity_integral_at(np.array([int(T0_S * 1e9), stamps[-1]]))
    return float(v[1, 0] - v[0, 0])


def test_default_gravity_filter_keeps_a_constant_acceleration():
    cfg = family_defaults("multizone")
    t_acc = 1.0
    tau = cfg.imu.gravity_time_constant_s
    dv = _velocity_change(tau)
    # Closed form of the slow correction: a tau (1 - exp(-t/tau)), within 2.5 % of a t at 20 s.
    assert dv == pytest.approx(A_MPS2 * tau * (1.0 - math.exp(-t_acc / tau)), rel=0.01)
    assert dv == pytest.approx(A_MPS2 * t_acc, rel=0.03)
    # A gyro-only attitude (correction negligible) keeps the whole acceleration.
    assert _velocity_change(1e4) == pytest.approx(A_MPS2 * t_acc, rel=0.01)
    # And the motion filter's predicted velocity (zero bias, started at rest) is that change.
    kf = HorizontalKalman(cfg.imu.accel_noise_mps2, 0.0, cfg.imu.initial_velocity_sigma_mps, 0.0)
    kf.propagate(t_acc, np.array([dv, 0.0]))
    assert kf.velocity[0] == pytest.approx(dv, rel=1e-9)


def test_short_gravity_time_constant_absorbs_acceleration_as_in_closed_form():
    # The former 2 s constant: the tilt follows a/g with time constant tau, so the velocity
    # change over t is a tau (1 - exp(-t/tau)): 0.787 a t after 1 s (the lag seen in flight).
    tau, t_acc = 2.0, 1.0
    expected = A_MPS2 * tau * (1.0 - math.exp(-t_acc / tau))
    assert _velocity_change(tau) == pytest.approx(expected, rel=0.01)
    assert expected / (A_MPS2 * t_acc) < 0.8


def test_yaw_bias_estimator_converges_geometrically_to_a_constant_bias():
    b_true = math.radians(0.05)  # rad/s, the simulator's turn-on bias scale
    dt, tau = 0.2, 30.0
    est = YawBiasEstimator(tau)
    n = int(5 * tau / dt)
    for _ in range(n):
        # Truth: yaw constant; the gyro integrates b_true dt, the estimate removes bias_rad_s dt,
        # the (perfect) match returns the true yaw.
        predicted = (b_true - est.bias_rad_s) * dt
        est.update(0.0 - predicted, dt)
    assert est.bias_rad_s == pytest.approx(b_true * (1.0 - (1.0 - dt / tau) ** n), rel=1e-9)
    assert est.bias_rad_s == pytest.approx(b_true, rel=0.01)


def test_yaw_bias_estimator_skips_long_steps_and_can_be_disabled():
    est = YawBiasEstimator(30.0, max_step_s=2.0)
    est.update(-0.1, 5.0)
    assert est.bias_rad_s == 0.0
    off = YawBiasEstimator(0.0)
    off.update(-0.1, 0.2)
    assert off.bias_rad_s == 0.0


def test_builder_prediction_removes_the_estimated_yaw_bias():
    t = np.arange(0.0, 2.0001, 0.02)
    stamps = np.round(t * 1e9).astype(np.int64)
    b = math.radians(0.1)
    tr = AttitudeTrack(stamps, b * t, np.tile(np.eye(3), (len(t), 1, 1)), np.zeros((len(t), 2)),
                       np.zeros((len(t), 2)), [])
    lb = LocalTrajectoryBuilder(family_defaults("multizone"), tr)
    lb._last_ns = int(0.5e9)
    lb.yaw_bias.bias_rad_s = b
    _, _, dpsi = lb._imu_dv(int(1.5e9))
    assert dpsi == pytest.approx(0.0, abs=1e-12)
