"""The thesis's localization metric (section 3.6): offset compensation and per-axis RMS error.

Section 3.6.1 down-samples the ground truth to the SLAM trajectory's size; we instead
interpolate the ground truth at the estimate's timestamps (linear in position, slerp in
rotation), which gives the same pairs when the stamps coincide and no nearest-sample jitter
when they do not. Section 3.6.2 aligns the estimate with the ground truth using the *first pose
pair only*: the position offset is subtracted and the estimate is rotated by the first-pose yaw
difference (eq. 3.11-3.12; no roll/pitch alignment). Section 3.6.3 computes the RMS error per
axis (eq. 3.13) and sums them into the "cumulated RMS error" (a sum, not a norm).

Hand-written because it *is* the thesis's definition (evo has no first-pose yaw-only alignment
with a per-axis RMS sum); the maths is a planar rotation through scipy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from tofslam.geometry import Trajectory, quat_wxyz_from_rotation, ypr_from_wxyz

AXES = ("x", "y", "z")


def wrap_angle_rad(angle_rad: np.ndarray | float) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(angle_rad, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


def axes_for_dim(dim: str) -> tuple[str, ...]:
    """The axes the thesis sums over: x, y in 2D; x, y, z in 3D."""
    return AXES[:2] if dim == "2d" else AXES


@dataclass(frozen=True)
class OffsetCompensation:
    """The first-pose offset of section 3.6.2, as a map from the estimate frame to ground truth.

    ``p' = Rz(-theta) (p - p_est0) + p_gt0`` with ``theta = yaw_est0 - yaw_gt0``. Rotating by
    ``-theta`` is eq. 3.11-3.12 (``x' = x cos(theta) + y sin(theta)``, ``y' = -x sin(theta) +
    y cos(theta)``). The rotation pivots on the first estimated pose so that the first poses
    coincide after compensation; this equals the thesis's "subtract the offset, then rotate"
    whenever the trajectories start at the map origin (as Cartographer's do).

    Attributes:
        yaw_offset_rad: theta, first-pose yaw of the estimate minus that of the ground truth.
        start_estimate_xyz: (3,) first estimated position, metres, estimate frame.
        start_ground_truth_xyz: (3,) first ground-truth position, metres, map frame.
    """

    yaw_offset_rad: float
    start_estimate_xyz: np.ndarray
    start_ground_truth_xyz: np.ndarray

    @classmethod
    def from_first_poses(cls, estimate: Trajectory, ground_truth: Trajectory) -> OffsetCompensation:
        """Offsets from the first pose of each trajectory (eq. 3.11-3.12's theta and the position difference)."""
        yaw_est = float(ypr_from_wxyz(estimate.quats_wxyz[0])[0])
        yaw_gt = float(ypr_from_wxyz(ground_truth.quats_wxyz[0])[0])
        return cls(
            yaw_offset_rad=float(wrap_angle_rad(yaw_est - yaw_gt)),
            start_estimate_xyz=estimate.positions_xyz[0].copy(),
            start_ground_truth_xyz=ground_truth.positions_xyz[0].copy(),
        )

    @property
    def position_offset_xyz(self) -> np.ndarray:
        """(3,) first-pose position difference estimate - ground truth, metres."""
        return self.start_estimate_xyz - self.start_ground_truth_xyz

    def _rot(self, sign: float) -> Rotation:
        return Rotation.from_euler("z", sign * self.yaw_offset_rad)

    def apply(self, estimate: Trajectory) -> Trajectory:
        """Estimate frame -> ground-truth frame (positions and orientations)."""
        rot = self._rot(-1.0)
        pos = rot.apply(estimate.positions_xyz - self.start_estimate_xyz) + self.start_ground_truth_xyz
        quat = quat_wxyz_from_rotation(rot * estimate.rotations)
        return Trajectory(estimate.stamps_ns, pos, quat)

    def ground_truth_to_estimate_frame(self, positions_xyz: np.ndarray) -> np.ndarray:
        """(N, 3) ground-truth-frame positions -> estimate (SLAM map) frame, the inverse of :meth:`apply`.

        Used to draw the true trajectory on the SLAM map, which lives in the estimate's frame.
        """
        pts = np.asarray(positions_xyz, dtype=np.float64).reshape(-1, 3)
        return self._rot(1.0).apply(pts - self.start_ground_truth_xyz) + self.start_estimate_xyz


@dataclass(frozen=True)
class ThesisMetric:
    """Section 3.6's figures, named as the thesis's tables name them (Table 4.1, 4.2).

    Attributes:
        dim: "2d" (x + y summed) or "3d" (x + y + z summed).
        rms_error_x_m, rms_error_y_m: RMS error on the x / y axis (eq. 3.13), metres.
        rms_error_z_m: RMS error on the z axis, metres (3D only; None in 2D, where the thesis
            does not use it).
        cumulated_rms_error_m: the sum of the per-axis RMS errors over the dim's axes, metres.
        yaw_offset_deg: the first-pose yaw difference that was rotated out, degrees.
        position_offset_xyz_m: the first-pose position difference that was subtracted, metres.
        n_poses: number of compared pose pairs.
    """

    dim: str
    rms_error_x_m: float
    rms_error_y_m: float
    rms_error_z_m: float | None
    cumulated_rms_error_m: float
    yaw_offset_deg: float
    position_offset_xyz_m: list[float]
    n_poses: int


@dataclass(frozen=True)
class ThesisEvaluation:
    """The metric plus the per-pose data it came from (for plots and health figures).

    Attributes:
        metric: the scalar figures.
        compensation: the offset that was applied.
        estimate_compensated: estimate after offset compensation, in the ground-truth frame.
        errors_xyz_m: (N, 3) compensated estimate minus ground truth, metres.
        error_norm_m: (N,) position error over the dim's axes (xy in 2D, xyz in 3D), metres.
        yaw_error_rad: (N,) compensated estimated yaw minus true yaw, wrapped, radians.
    """

    metric: ThesisMetric
    compensation: OffsetCompensation
    estimate_compensated: Trajectory
    errors_xyz_m: np.ndarray
    error_norm_m: np.ndarray
    yaw_error_rad: np.ndarray


def rms(values: np.ndarray, axis: int = 0) -> np.ndarray:
    """Eq. 3.13: sqrt(sum((c_hat_i - c_i)^2) / n) of the differences ``values``."""
    v = np.asarray(values, dtype=np.float64)
    return np.sqrt(np.mean(v * v, axis=axis))


def thesis_metric(estimate: Trajectory, ground_truth_at_estimate: Trajectory, dim: str) -> ThesisEvaluation:
    """Offset-compensate the estimate (eq. 3.11-3.12) and compute the per-axis RMS (eq. 3.13).

    Args:
        estimate: N poses from SLAM, estimate frame.
        ground_truth_at_estimate: N ground-truth poses at the same stamps (interpolated).
        dim: "2d" or "3d": which axes are summed into the cumulated RMS error.

    Returns:
        ThesisEvaluation with the metric and per-pose errors.
    """
    if dim not in ("2d", "3d"):
        raise ValueError(f"dim must be '2d' or '3d', got {dim!r}")
    if len(estimate) != len(ground_truth_at_estimate) or not np.array_equal(
        estimate.stamps_ns, ground_truth_at_estimate.stamps_ns
    ):
        raise ValueError("estimate and ground truth must be sampled at the same stamps")
    comp = OffsetCompensation.from_first_poses(estimate, ground_truth_at_estimate)
    est_c = comp.apply(estimate)
    errors = est_c.positions_xyz - ground_truth_at_estimate.positions_xyz
    per_axis = rms(errors)
    n_axes = len(axes_for_dim(dim))
    yaw_err = wrap_angle_rad(ypr_from_wxyz(est_c.quats_wxyz)[:, 0] - ypr_from_wxyz(ground_truth_at_estimate.quats_wxyz)[:, 0])
    metric = ThesisMetric(
        dim=dim,
        rms_error_x_m=float(per_axis[0]),
        rms_error_y_m=float(per_axis[1]),
        rms_error_z_m=float(per_axis[2]) if dim == "3d" else None,
        cumulated_rms_error_m=float(np.sum(per_axis[:n_axes])),
        yaw_offset_deg=float(np.degrees(comp.yaw_offset_rad)),
        position_offset_xyz_m=[float(v) for v in comp.position_offset_xyz],
        n_poses=len(estimate),
    )
    return ThesisEvaluation(
        metric=metric,
        compensation=comp,
        estimate_compensated=est_c,
        errors_xyz_m=errors,
        error_norm_m=np.linalg.norm(errors[:, :n_axes], axis=1),
        yaw_error_rad=yaw_err,
    )
