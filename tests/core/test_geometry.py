"""Quaternion conventions and trajectory interpolation against closed-form values."""

import numpy as np
import pytest

from tofslam.errors import TrajectoryError
from tofslam.geometry import Trajectory, quat_wxyz_from_ypr_deg, rotmat_from_wxyz, ypr_from_wxyz


def test_yaw_rotates_x_to_y() -> None:
    R = rotmat_from_wxyz(quat_wxyz_from_ypr_deg(90.0, 0.0, 0.0))
    np.testing.assert_allclose(R @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)


def test_positive_pitch_tilts_nose_down() -> None:
    R = rotmat_from_wxyz(quat_wxyz_from_ypr_deg(0.0, 30.0, 0.0))
    nose = R @ [1.0, 0.0, 0.0]
    np.testing.assert_allclose(nose, [np.cos(np.radians(30)), 0.0, -np.sin(np.radians(30))], atol=1e-12)


def test_ypr_round_trip() -> None:
    q = quat_wxyz_from_ypr_deg(-120.0, 10.0, -5.0)
    np.testing.assert_allclose(np.degrees(ypr_from_wxyz(q)), [-120.0, 10.0, -5.0], atol=1e-9)


def test_interpolation_midpoint() -> None:
    q0 = quat_wxyz_from_ypr_deg(0, 0, 0)
    q1 = quat_wxyz_from_ypr_deg(90, 0, 0)
    traj = Trajectory(np.array([0, 2_000_000_000]), np.array([[0, 0, 0], [2, 4, 0]], float), np.stack([q0, q1]))
    mid = traj.interpolate(np.array([500_000_000]))
    np.testing.assert_allclose(mid.positions_xyz[0], [0.5, 1.0, 0.0])
    np.testing.assert_allclose(np.degrees(ypr_from_wxyz(mid.quats_wxyz[0]))[0], 22.5, atol=1e-9)


def test_interpolation_outside_span_is_an_error() -> None:
    traj = Trajectory(np.array([0, 10]), np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1)))
    with pytest.raises(TrajectoryError, match="outside trajectory span"):
        traj.interpolate(np.array([11]))


def test_non_increasing_stamps_rejected() -> None:
    with pytest.raises(TrajectoryError, match="not increasing at index 2"):
        Trajectory(np.array([0, 5, 5]), np.zeros((3, 3)), np.tile([1.0, 0, 0, 0], (3, 1)))
