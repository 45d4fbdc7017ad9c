"""Across an IMU gap the prediction falls back to constant velocity (no held accelerometer sample)."""

import numpy as np

from tofslam.slam.config import family_defaults
from tofslam.slam.imu import AttitudeTrack
from tofslam.slam.local_builder import LocalTrajectoryBuilder

A_MPS2 = 0.5  # a constant horizontal acceleration along x


def _track():
    # 50 Hz for 2 s with 0.4 s missing (1.0-1.4 s); the held sample would integrate A over the gap.
    t = np.concatenate([np.arange(0.0, 1.0001, 0.02), np.arange(1.4, 2.0001, 0.02)])
    stamps = np.round(t * 1e9).astype(np.int64)
    acc = np.tile([A_MPS2, 0.0], (len(t), 1))
    vel = np.column_stack([A_MPS2 * t, np.zeros(len(t))])
    tilt = np.tile(np.eye(3), (len(t), 1, 1))
    return AttitudeTrack(stamps, np.zeros(len(t)), tilt, acc, vel, [(stamps[50], stamps[51])])


def test_velocity_change_is_the_integral_outside_gaps_and_zero_across_one():
    b = LocalTrajectoryBuilder(family_defaults("multizone"), _track())
    b._last_ns = int(0.2e9)
    dt, dv, dpsi = b._imu_dv(int(0.8e9))
    assert np.isclose(dt, 0.6) and np.allclose(dv, [A_MPS2 * 0.6, 0.0]) and dpsi == 0.0
    b._last_ns = int(0.9e9)
    dt, dv, _ = b._imu_dv(int(1.5e9))
    assert np.isclose(dt, 0.6) and np.allclose(dv, 0.0)
