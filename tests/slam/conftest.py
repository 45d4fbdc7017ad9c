"""Shared fixtures of the SLAM tests."""

import numpy as np
import pytest


def _rms_error_m(result, flight) -> float:
    """RMS position error after the thesis's first-pose compensation (position and yaw)."""
    from scipy.spatial.transform import Rotation

    gt = flight.ground_truth.interpolate(result.trajectory.stamps_ns)
    gyaw = Rotation.from_quat(gt.quats_wxyz[:, [1, 2, 3, 0]]).as_euler("ZYX")[:, 0]
    est = result.output.poses_xy_yaw
    d = est[0, 2] - gyaw[0]
    R = np.array([[np.cos(d), -np.sin(d)], [np.sin(d), np.cos(d)]])
    g = (gt.positions_xyz[:, :2] - gt.positions_xyz[0, :2]) @ R.T + est[0, :2]
    return float(np.sqrt(np.mean(np.sum((est[:, :2] - g) ** 2, axis=1))))


@pytest.fixture
def rms_error_m():
    """The function (result, flight) -> RMS position error in metres."""
    return _rms_error_m


def _planar_scan_xy(world, pose, n: int, reach: float) -> np.ndarray:
    """(M, 2) hits of n evenly spaced horizontal rays from pose (x, y, yaw) at z = 1 m, in the scan frame."""
    ang = np.linspace(-np.pi, np.pi, n, endpoint=False) + pose[2]
    o = np.tile([pose[0], pose[1], 1.0], (n, 1))
    d = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(n)])
    r = world.cast(o, d)
    ok = r < reach
    hits = o[ok, :2] + d[ok, :2] * r[ok, None]
    c, s = np.cos(-pose[2]), np.sin(-pose[2])
    return (hits - pose[:2]) @ np.array([[c, -s], [s, c]]).T


@pytest.fixture(scope="session")
def planar_scan_xy():
    """The function (world, pose, n, reach) -> scan-frame hits of a horizontal ray fan."""
    return _planar_scan_xy
