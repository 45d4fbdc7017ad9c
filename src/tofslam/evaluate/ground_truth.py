"""Ground truth for an evaluation: from a recording (folder or bag) or a TUM file, and the pairing
of estimated poses with ground-truth poses at the estimate's stamps (section 3.6.1)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tofslam.errors import EvaluationError
from tofslam.geometry import Trajectory

_BAG_SUFFIXES = (".bag", ".mcap", ".db3")


def _span_text(traj: Trajectory) -> str:
    from tofslam.io.tum import format_stamp_s

    return f"[{format_stamp_s(traj.stamps_ns[0])}, {format_stamp_s(traj.stamps_ns[-1])}] s"


def load_ground_truth(source: Path) -> Trajectory:
    """The true trajectory T_map_base from a recording folder, a bag, or a TUM file.

    A directory or a ``.bag``/``.mcap``/``.db3`` path is read as a recording through
    :func:`tofslam.io.bag.open_recording` (topic ``/ground_truth/pose``); any other file as TUM.

    Raises:
        EvaluationError: the path does not exist, or the recording has no ground-truth pose topic.
        BagError / TrajectoryError: the bag or TUM file is unreadable or malformed.
    """
    source = Path(source)
    if not source.exists():
        raise EvaluationError(f"{source}: ground truth not found (expected a recording folder, a bag or a TUM file)")
    if source.is_dir() or source.suffix in _BAG_SUFFIXES:
        from tofslam.io.bag import TOPIC_GROUND_TRUTH, open_recording

        rec = open_recording(source)
        traj = rec.ground_truth()
        if traj is None or len(traj) == 0:
            have = ", ".join(rec.topics) or "no topics"
            raise EvaluationError(
                f"{source}: recording has no ground-truth pose topic {TOPIC_GROUND_TRUTH} (topics: {have})"
            )
        return traj
    from tofslam.io.tum import read_tum

    return read_tum(source)


@dataclass(frozen=True)
class PosePairs:
    """Estimated poses inside the ground truth's span and the ground truth at their stamps.

    Attributes:
        estimate: M estimated poses (estimate frame).
        ground_truth: M ground-truth poses interpolated at the same stamps (map frame).
        n_outside: estimated poses outside the ground truth's time span (not compared).
        n_in_ground_truth_gaps: estimated poses inside the span but with no ground-truth sample
            within ``max_diff_s`` (a hole in the ground truth; not compared).
    """

    estimate: Trajectory
    ground_truth: Trajectory
    n_outside: int
    n_in_ground_truth_gaps: int


def pair_with_ground_truth(
    estimate: Trajectory,
    ground_truth: Trajectory,
    estimate_name: str = "estimate",
    ground_truth_name: str = "ground truth",
    max_diff_s: float = 0.1,
    min_poses: int = 3,
) -> PosePairs:
    """Bring the ground truth to the estimate's stamps (linear position, slerp rotation).

    The thesis down-samples the ground truth to the estimate's size (section 3.6.1); we
    interpolate between the two ground-truth poses around each estimated stamp instead. As in
    evo's association (``evo.core.sync.matching_time_indices``, used here), an estimated pose
    is only compared if a ground-truth sample lies within ``max_diff_s`` of it, so a hole in the
    ground truth is not bridged by interpolation; the interpolation itself runs on integer
    nanoseconds (:meth:`Trajectory.interpolate`), not evo's float seconds.

    Raises:
        EvaluationError: empty estimate, ground truth with fewer than 2 poses, no time overlap
            (both time ranges in the message), or fewer than ``min_poses`` poses to compare.
    """
    from evo.core.sync import matching_time_indices

    if len(estimate) == 0:
        raise EvaluationError(f"{estimate_name}: empty estimate (no poses)")
    if len(ground_truth) < 2:
        raise EvaluationError(f"{ground_truth_name}: ground truth has {len(ground_truth)} pose(s), need at least 2")
    inside = ground_truth.covers(estimate.stamps_ns)
    n_in = int(np.count_nonzero(inside))
    if n_in == 0:
        raise EvaluationError(
            f"no time overlap: {estimate_name} spans {_span_text(estimate)}, "
            f"{ground_truth_name} spans {_span_text(ground_truth)}"
        )
    t0 = int(ground_truth.stamps_ns[0])
    near, _ = matching_time_indices(
        (estimate.stamps_ns - t0).astype(np.float64) * 1e-9,
        (ground_truth.stamps_ns - t0).astype(np.float64) * 1e-9,
        max_diff=max_diff_s,
    )
    keep = np.zeros(len(estimate), dtype=bool)
    keep[np.asarray(near, dtype=np.int64)] = True
    keep &= inside
    n_keep = int(np.count_nonzero(keep))
    if n_keep < min_poses:
        raise EvaluationError(
            f"only {n_keep} pose(s) of {estimate_name} {_span_text(estimate)} have ground truth within "
            f"{max_diff_s:g} s in {ground_truth_name} {_span_text(ground_truth)}; need at least {min_poses}"
        )
    est = Trajectory(estimate.stamps_ns[keep], estimate.positions_xyz[keep], estimate.quats_wxyz[keep])
    return PosePairs(
        estimate=est,
        ground_truth=ground_truth.interpolate(est.stamps_ns),
        n_outside=len(estimate) - n_in,
        n_in_ground_truth_gaps=n_in - n_keep,
    )


def recording_truth_and_world(recording: Path, world_path: Path | None = None):
    """(recording, ground truth, world) of a recording checked against its world.

    ``world_path`` defaults to the ``world.ply`` the simulation or emulation wrote beside the
    recording (for a real flight: a mesh of the room, given).

    Raises:
        ValueError: no ground truth in the recording, a bare bag without ``world_path``, or no mesh
            at ``world_path``.
    """
    from tofslam.io.bag import open_recording
    from tofslam.world.world import load_world

    rec = open_recording(recording)
    gt = rec.ground_truth()
    if gt is None:
        raise ValueError(f"{recording}: no /ground_truth in the recording")
    if world_path is None:
        if rec.folder is None:
            raise ValueError(f"{recording}: a bare bag, so there is no world.ply beside it (give --world)")
        world_path = rec.folder / "world.ply"
    if not Path(world_path).exists():
        raise ValueError(f"{world_path}: no world mesh (give --world)")
    return rec, gt, load_world(world_path)
