"""Closed-form synthetic trajectories shared by the evaluation tests (fixture ``synth``)."""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tofslam.geometry import Trajectory, quat_wxyz_from_rotation

T0_NS = 1_700_000_000_000_000_000


def yaw_rotation(yaw_rad) -> Rotation:
    return Rotation.from_euler("z", np.reshape(yaw_rad, (-1, 1)))


def lissajous(duration_s: float = 30.0, rate_hz: float = 50.0, z_amp_m: float = 0.3) -> Trajectory:
    """A curvy flight: x, y Lissajous, z oscillating, yaw along the path, small roll/pitch."""
    t = np.arange(0.0, duration_s + 1e-9, 1.0 / rate_hz)
    pos = np.column_stack([2.0 + 3.0 * np.sin(0.21 * t), -1.0 + 2.0 * np.sin(0.37 * t + 0.4), 1.0 + z_amp_m * np.sin(0.5 * t)])
    yaw = 0.4 + 0.8 * np.sin(0.13 * t)
    rot = Rotation.from_euler("ZYX", np.column_stack([yaw, 0.05 * np.sin(t), 0.04 * np.cos(0.7 * t)]))
    stamps = T0_NS + np.round(t * 1e9).astype(np.int64)
    return Trajectory(stamps, pos, quat_wxyz_from_rotation(rot))


def in_other_frame(traj: Trajectory, yaw_rad: float, start_xyz, positions_offset=None) -> Trajectory:
    """The same motion expressed in a frame that starts at ``start_xyz`` with its yaw off by ``yaw_rad``:
    p_est = Rz(yaw) (p_gt - p_gt0) + start, R_est = Rz(yaw) R_gt; ``positions_offset`` (N, 3) is added
    to p_gt before the change of frame (a known error in the ground-truth frame)."""
    p = traj.positions_xyz if positions_offset is None else traj.positions_xyz + positions_offset
    rz = yaw_rotation(yaw_rad)[0]
    pos = rz.apply(p - traj.positions_xyz[0]) + np.asarray(start_xyz, dtype=float)
    return Trajectory(traj.stamps_ns, pos, quat_wxyz_from_rotation(rz * traj.rotations))


@pytest.fixture()
def synth() -> SimpleNamespace:
    """The helpers above, handed to tests as a fixture (test files cannot import each other
    under pytest's importlib import mode)."""
    return SimpleNamespace(T0_NS=T0_NS, yaw_rotation=yaw_rotation, lissajous=lissajous, in_other_frame=in_other_frame)
