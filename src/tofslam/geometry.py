"""Rotations, rigid transforms and time-stamped trajectories (REP 103: x forward, y left, z up).

Quaternions are ``(w, x, y, z)`` (``quat_wxyz``) everywhere in the code; ROS messages and TUM
files use ``(x, y, z, w)`` and are converted at the file boundary. Rotations act on column
vectors: ``p_parent = R_parent_child @ p_child + t_parent_child``. Rotation maths goes through
scipy's Rotation, not hand-written formulas.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from tofslam.errors import TrajectoryError


def wxyz_to_xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz -> (..., 4) xyzw."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    return q[..., [1, 2, 3, 0]]


def xyzw_to_wxyz(quat_xyzw: np.ndarray) -> np.ndarray:
    """(..., 4) xyzw -> (..., 4) wxyz."""
    q = np.asarray(quat_xyzw, dtype=np.float64)
    return q[..., [3, 0, 1, 2]]


def rotation_from_wxyz(quat_wxyz: np.ndarray) -> Rotation:
    """scipy Rotation from wxyz quaternion(s)."""
    return Rotation.from_quat(wxyz_to_xyzw(quat_wxyz))


def quat_wxyz_from_rotation(rot: Rotation) -> np.ndarray:
    """wxyz quaternion(s) with non-negative w (a canonical sign, so equal rotations compare equal)."""
    q = xyzw_to_wxyz(rot.as_quat())
    sign = np.where(q[..., :1] < 0.0, -1.0, 1.0)
    return q * sign


def rotmat_from_wxyz(quat_wxyz: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz -> (..., 3, 3) rotation matrices."""
    return rotation_from_wxyz(quat_wxyz).as_matrix()


def quat_wxyz_from_ypr_deg(yaw_deg: float, pitch_deg: float, roll_deg: float) -> np.ndarray:
    """Body orientation from yaw (about z), then pitch (about y'), then roll (about x'').

    This is the aerospace intrinsic z-y'-x'' convention; positive pitch tilts the x axis
    *down* (right-hand rule about y), as in REP 103.
    """
    rot = Rotation.from_euler("ZYX", [yaw_deg, pitch_deg, roll_deg], degrees=True)
    return quat_wxyz_from_rotation(rot)


def ypr_from_wxyz(quat_wxyz: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz -> (..., 3) yaw, pitch, roll in radians (intrinsic z-y'-x'')."""
    return rotation_from_wxyz(quat_wxyz).as_euler("ZYX")


def transform_matrix(translation_xyz: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """4x4 homogeneous transform from a translation and a wxyz quaternion."""
    T = np.eye(4)
    T[:3, :3] = rotmat_from_wxyz(quat_wxyz)
    T[:3, 3] = translation_xyz
    return T


@dataclass(frozen=True)
class Trajectory:
    """Time-stamped poses ``T_map_base``.

    Attributes:
        stamps_ns: (N,) int64, strictly increasing, nanoseconds.
        positions_xyz: (N, 3) float64, metres, in the map frame.
        quats_wxyz: (N, 4) float64, unit quaternions map <- base.
    """

    stamps_ns: np.ndarray
    positions_xyz: np.ndarray
    quats_wxyz: np.ndarray

    def __post_init__(self) -> None:
        stamps = np.asarray(self.stamps_ns, dtype=np.int64)
        pos = np.asarray(self.positions_xyz, dtype=np.float64).reshape(-1, 3)
        quat = np.asarray(self.quats_wxyz, dtype=np.float64).reshape(-1, 4)
        if not (len(stamps) == len(pos) == len(quat)):
            raise TrajectoryError(
                f"trajectory arrays differ in length: {len(stamps)} stamps, {len(pos)} positions, {len(quat)} quaternions"
            )
        if len(stamps) > 1 and np.any(np.diff(stamps) <= 0):
            i = int(np.argmax(np.diff(stamps) <= 0))
            raise TrajectoryError(f"trajectory timestamps not increasing at index {i + 1} ({stamps[i + 1]} ns after {stamps[i]} ns)")
        norms = np.linalg.norm(quat, axis=1)
        if len(quat) and (not np.all(np.isfinite(norms)) or np.any(norms < 1e-9)):
            raise TrajectoryError("trajectory has a zero or non-finite quaternion")
        object.__setattr__(self, "stamps_ns", stamps)
        object.__setattr__(self, "positions_xyz", pos)
        object.__setattr__(self, "quats_wxyz", quat / norms[:, None] if len(quat) else quat)

    def __len__(self) -> int:
        return len(self.stamps_ns)

    @property
    def duration_s(self) -> float:
        return 0.0 if len(self) < 2 else float(self.stamps_ns[-1] - self.stamps_ns[0]) * 1e-9

    @property
    def rotations(self) -> Rotation:
        return rotation_from_wxyz(self.quats_wxyz)

    def covers(self, stamps_ns: np.ndarray) -> np.ndarray:
        """(M,) bool: which stamps lie within the trajectory's time span."""
        s = np.asarray(stamps_ns, dtype=np.int64)
        return (s >= self.stamps_ns[0]) & (s <= self.stamps_ns[-1])

    def interpolate(self, stamps_ns: np.ndarray) -> Trajectory:
        """Poses at ``stamps_ns``: linear in position, slerp in rotation.

        Raises:
            TrajectoryError: a stamp lies outside the trajectory's span.
        """
        s = np.asarray(stamps_ns, dtype=np.int64)
        if len(self) < 2:
            raise TrajectoryError("cannot interpolate a trajectory with fewer than 2 poses")
        if not np.all(self.covers(s)):
            bad = s[~self.covers(s)][0]
            raise TrajectoryError(
                f"stamp {bad} ns outside trajectory span [{self.stamps_ns[0]}, {self.stamps_ns[-1]}] ns"
            )
        t0 = self.stamps_ns[0]
        t_ref = (self.stamps_ns - t0).astype(np.float64)
        t_q = (s - t0).astype(np.float64)
        pos = np.column_stack([np.interp(t_q, t_ref, self.positions_xyz[:, k]) for k in range(3)])
        rot = Slerp(t_ref, self.rotations)(t_q)
        return Trajectory(s, pos, quat_wxyz_from_rotation(rot))

    def matrices(self) -> np.ndarray:
        """(N, 4, 4) homogeneous transforms T_map_base."""
        T = np.tile(np.eye(4), (len(self), 1, 1))
        T[:, :3, :3] = self.rotations.as_matrix()
        T[:, :3, 3] = self.positions_xyz
        return T
