"""The SLAM literature's metrics through evo (used as a library, not re-implemented).

ATE = evo's APE on the translation part after SE(3) Umeyama alignment (Umeyama 1991, no scale),
and after origin alignment only (first poses made identical); rotation APE after SE(3)
alignment; RPE over 1 m of travelled ground-truth path and over 1 s. evo's ``align``,
``align_origin`` and ``project`` change the trajectory in place, so every call works on a copy.
In 2D both trajectories are projected onto the XY plane first (evo's ``project``: z = 0,
orientation reduced to yaw), since a 2D SLAM estimate carries no meaningful height.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from tofslam.geometry import Trajectory

@dataclass(frozen=True)
class ErrorStats:
    """Statistics of one evo error series (units in the owner's field name).

    Attributes:
        rmse, mean, median, std, min, max: evo's StatisticsType values.
        n: number of error samples (poses for APE, pose pairs for RPE).
    """

    rmse: float
    mean: float
    median: float
    std: float
    min: float
    max: float
    n: int


@dataclass(frozen=True)
class StandardMetrics:
    """ATE/RPE figures.

    Attributes:
        ate_se3_m: APE translation after SE(3) Umeyama alignment, metres (None when the
            positions are degenerate for Umeyama, e.g. all on one line: the alignment is not unique).
        ate_origin_m: APE translation after aligning the first poses only, metres.
        ape_rotation_se3_deg: APE rotation angle after SE(3) alignment, degrees.
        rpe_per_m_translation_m: RPE translation over 1 m of ground-truth path, metres per metre
            (None if the path is shorter than 1 m).
        rpe_per_m_rotation_deg: RPE rotation angle over the same pairs, degrees per metre.
        rpe_per_s_translation_m: RPE translation over 1 s, metres per second (both trajectories
            interpolated on a 1 s grid; None for flights shorter than 1 s).
        rpe_per_s_rotation_deg: RPE rotation angle over 1 s, degrees per second.
        se3_alignment_yaw_deg, se3_alignment_translation_m: the Umeyama transform's yaw and
            translation (how far the frames were apart).
    """

    ate_se3_m: ErrorStats | None
    ate_origin_m: ErrorStats
    ape_rotation_se3_deg: ErrorStats | None
    rpe_per_m_translation_m: ErrorStats | None
    rpe_per_m_rotation_deg: ErrorStats | None
    rpe_per_s_translation_m: ErrorStats | None
    rpe_per_s_rotation_deg: ErrorStats | None
    se3_alignment_yaw_deg: float | None
    se3_alignment_translation_m: list[float] | None


def to_evo(traj: Trajectory, t0_ns: int, dim: str):
    """tofslam Trajectory -> evo PoseTrajectory3D (seconds relative to ``t0_ns``; XY-projected in 2D)."""
    from evo.core.trajectory import Plane, PoseTrajectory3D

    out = PoseTrajectory3D(
        positions_xyz=traj.positions_xyz.copy(),
        orientations_quat_wxyz=traj.quats_wxyz.copy(),
        timestamps=(traj.stamps_ns - t0_ns).astype(np.float64) * 1e-9,
    )
    if dim == "2d":
        out.project(Plane.XY)
    return out


def _stats(metric) -> ErrorStats:
    s = metric.get_all_statistics()
    return ErrorStats(
        rmse=float(s["rmse"]),
        mean=float(s["mean"]),
        median=float(s["median"]),
        std=float(s["std"]),
        min=float(s["min"]),
        max=float(s["max"]),
        n=int(len(metric.error)),
    )


def _ape(ref, est, relation) -> ErrorStats:
    from evo.core import metrics

    ape = metrics.APE(relation)
    ape.process_data((ref, est))
    return _stats(ape)


def _rpe(ref, est, relation, delta: float, unit, pairs_from_reference: bool) -> ErrorStats | None:
    from evo.core import filters, metrics

    rpe = metrics.RPE(relation, delta=delta, delta_unit=unit, all_pairs=False, pairs_from_reference=pairs_from_reference)
    try:
        rpe.process_data((ref, est))
    except filters.FilterException:  # trajectory shorter than one delta: no pair to compare
        return None
    return _stats(rpe)


def standard_metrics(estimate: Trajectory, ground_truth: Trajectory, dim: str) -> StandardMetrics:
    """ATE (SE(3) and origin alignment), rotation APE and RPE per metre / per second via evo.

    Args:
        estimate: N poses, estimate frame.
        ground_truth: N poses at the same stamps, map frame.
        dim: "2d" (XY-projected) or "3d".
    """
    from evo.core import metrics
    from evo.core.geometry import GeometryException
    from evo.core.units import Unit

    rel_t = metrics.PoseRelation.translation_part
    rel_r = metrics.PoseRelation.rotation_angle_deg
    t0 = int(ground_truth.stamps_ns[0])
    ref = to_evo(ground_truth, t0, dim)
    est_raw = to_evo(estimate, t0, dim)

    est_se3 = copy.deepcopy(est_raw)
    try:
        r_a, t_a, _ = est_se3.align(ref, correct_scale=False)
    except GeometryException:  # collinear / single-point path: no unique SE(3) alignment
        est_se3 = r_a = t_a = None
    est_origin = copy.deepcopy(est_raw)
    est_origin.align_origin(ref)

    # RPE over 1 s: resample both on a regular 1 s grid so consecutive frames are 1 s apart
    # (evo's RPE has delta units frames / metres / angles, not seconds).
    grid = np.arange(estimate.stamps_ns[0], estimate.stamps_ns[-1] + 1, 1_000_000_000, dtype=np.int64)
    rpe_s_t = rpe_s_r = None
    if len(grid) >= 2:
        ref_s = to_evo(ground_truth.interpolate(grid), t0, dim)
        est_s = to_evo(estimate.interpolate(grid), t0, dim)
        rpe_s_t = _rpe(ref_s, est_s, rel_t, 1, Unit.frames, False)
        rpe_s_r = _rpe(ref_s, est_s, rel_r, 1, Unit.frames, False)

    return StandardMetrics(
        ate_se3_m=_ape(ref, est_se3, rel_t) if est_se3 is not None else None,
        ate_origin_m=_ape(ref, est_origin, rel_t),
        ape_rotation_se3_deg=_ape(ref, est_se3, rel_r) if est_se3 is not None else None,
        rpe_per_m_translation_m=_rpe(ref, est_raw, rel_t, 1.0, Unit.meters, True),
        rpe_per_m_rotation_deg=_rpe(ref, est_raw, rel_r, 1.0, Unit.meters, True),
        rpe_per_s_translation_m=rpe_s_t,
        rpe_per_s_rotation_deg=rpe_s_r,
        se3_alignment_yaw_deg=float(np.degrees(np.arctan2(r_a[1, 0], r_a[0, 0]))) if r_a is not None else None,
        se3_alignment_translation_m=[float(v) for v in t_a] if t_a is not None else None,
    )
