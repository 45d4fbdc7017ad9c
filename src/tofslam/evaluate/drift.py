"""Where did a SLAM run drift, and what was it doing there? (Against the truth.)

A run's error rarely grows evenly: it slips in a few stretches of seconds (a corridor, a room
wider than the reach, a young map) and holds in between. This finds those stretches in the
*local* trajectory (``matches.csv``: the pose the tracker gave each matched node, before the pose
graph moved it), so it sees the drift where it was made, not after loop closures spread it out,
tells what the nodes there were like, and what the pose graph made of it (the final poses of
``quality.csv`` at the stretch's ends):

* ``degenerate_share``: the share of the stretch's drift made between nodes whose scan left a
  direction open (a corridor, a wall seen from one side). A slip at 0 % happened while the scans
  were said to constrain every direction: the matches themselves moved.
* ``match_led``: the mean innovation (match minus prediction, ``matches.csv``) along the drift's
  direction, over the matched nodes of the stretch. Positive: the matches kept pulling the pose
  the way it drifted (the map and the scans agreed on a wrong place); negative or about zero: the
  navigator dead-reckoned away while the matches held or pulled back.
* the mean point count of the matches and the share of flagged nodes.

Errors are in the ground-truth frame after the thesis's first-pose compensation
(:class:`tofslam.evaluate.thesis.OffsetCompensation`, from the first matched node for the local
poses and from the first node for the final ones, as the run's cumulated RMS). Nodes without a
match (too few hits) are not in ``matches.csv``: a stretch spans them, its drift is what the
matched nodes at its ends show. The stretches are the windows of ``window_s`` with the largest
change of the error vector (not of its length: a drift that turns an error around counts in
full), taken greedily without overlap; a window that moved the error by less than a millimetre is
none. Written by hand: evo and the thesis metric give errors, not where and how they were made.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tofslam.errors import EvaluationError
from tofslam.evaluate.consistency import MATCHES_FILE, TRUTH_FILE, _read_matches, run_files
from tofslam.evaluate.thesis import OffsetCompensation, wrap_angle_rad
from tofslam.geometry import Trajectory, ypr_from_wxyz
from tofslam.io.tum import parse_stamp_ns, read_tum

QUALITY_FILE = "quality.csv"
MIN_DRIFT_M = 1e-3  # a window that moved the error by less is no stretch


@dataclass(frozen=True)
class DriftStretch:
    """One stretch of a run where the local trajectory's error changed most.

    Attributes:
        start_s, end_s: seconds from the first node.
        drift_m: change of the error vector over the stretch, metres.
        error_start_m, error_end_m: the local error's length at its ends, metres.
        final_error_start_m, final_error_end_m: the final (pose-graph) error's length there.
        direction_xy: (2,) unit direction of the drift, ground-truth frame.
        degenerate_share: share of the drift made between nodes with a degenerate scan.
        match_led_m: mean innovation (match - prediction) along ``direction_xy`` over the matched
            nodes, metres (NaN without matches).
        mean_points: mean points per match; flagged_share: share of nodes with a flag; n_nodes.
    """

    start_s: float
    end_s: float
    drift_m: float
    error_start_m: float
    error_end_m: float
    final_error_start_m: float
    final_error_end_m: float
    direction_xy: np.ndarray
    degenerate_share: float
    match_led_m: float
    mean_points: float
    flagged_share: float
    n_nodes: int


@dataclass(frozen=True)
class DriftAnatomy:
    """Per-node errors of a run's local trajectory, matches, predictions and final poses, and its worst stretches.

    Attributes:
        t_s: (M,) matched nodes' seconds from the first node; error_xy: (M, 2) local pose minus truth;
        match_error_xy, prediction_error_xy: (M, 2) the fused match and the navigator's prediction
            minus truth (NaN without predictions).
        final_t_s: (N,) every node's seconds; final_error_xy: (N, 2) final pose minus truth.
        stretches: the worst stretches of the local trajectory, largest drift first.
        yaw_error_rad: (M,) the local heading minus the truth's, final_yaw_error_rad: (N,) the final
            one's, both after the same first-pose compensation (so the heading error made since the
            start), wrapped to [-pi, pi). The local heading is the gyro's wherever a scan cannot see a
            slow turn; the pose graph's is what the loop closures made of it.
    """

    t_s: np.ndarray
    error_xy: np.ndarray
    match_error_xy: np.ndarray
    prediction_error_xy: np.ndarray
    final_t_s: np.ndarray
    final_error_xy: np.ndarray
    stretches: list[DriftStretch]
    yaw_error_rad: np.ndarray
    final_yaw_error_rad: np.ndarray


def _final_poses(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """quality.csv's node stamps and (x, y, yaw) after the pose graph."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows or any(k not in rows[0] for k in ("t", "x", "y", "yaw")):
        raise EvaluationError(f"{path}: expected columns t, x, y, yaw and at least one node")
    stamps = np.array([parse_stamp_ns(r["t"], path, i) for i, r in enumerate(rows, start=2)], np.int64)
    vals = []
    for line_no, r in enumerate(rows, start=2):
        try:
            vals.append([float(r["x"]), float(r["y"]), float(r["yaw"])])
        except ValueError:
            raise EvaluationError(f"{path}: line {line_no}: x, y, yaw '{r['x']}, {r['y']}, {r['yaw']}' are not numbers") from None
    return stamps, np.array(vals)


def _yaw_error(estimate: Trajectory, truth: Trajectory) -> np.ndarray:
    """Heading of ``estimate`` minus that of ``truth`` (same stamps), wrapped to [-pi, pi)."""
    return wrap_angle_rad(ypr_from_wxyz(estimate.quats_wxyz)[:, 0] - ypr_from_wxyz(truth.quats_wxyz)[:, 0])


def _as_trajectory(stamps_ns: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> Trajectory:
    quats = np.column_stack([np.cos(yaw / 2), np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2)])
    return Trajectory(stamps_ns, np.column_stack([x, y, np.zeros_like(x)]), quats)


def _stretches(t, err, innovation, degenerate, points, flagged, final_t, final_err, window_s, top) -> list[DriftStretch]:
    n = len(t)
    end = np.searchsorted(t, t + window_s, side="right") - 1
    drift = np.linalg.norm(err[end] - err, axis=1)
    step = np.zeros(n)
    step[1:] = np.linalg.norm(np.diff(err, axis=0), axis=1)
    taken = np.zeros(n, bool)

    def final_at(ts: float) -> float:
        return float(np.linalg.norm([np.interp(ts, final_t, final_err[:, k]) for k in range(2)]))

    out: list[DriftStretch] = []
    for i in np.argsort(-drift, kind="stable"):
        if len(out) >= top or drift[i] < MIN_DRIFT_M:
            break
        j = int(end[i])
        if j <= i or taken[i:j + 1].any():
            continue
        taken[i:j + 1] = True
        d = err[j] - err[i]
        u = d / max(float(np.linalg.norm(d)), 1e-12)
        made = step[i + 1:j + 1]
        deg = degenerate[i + 1:j + 1] > 0
        inn = innovation[i:j + 1] @ u
        inn = inn[np.isfinite(inn)]
        out.append(DriftStretch(
            start_s=float(t[i]), end_s=float(t[j]), drift_m=float(drift[i]),
            error_start_m=float(np.linalg.norm(err[i])), error_end_m=float(np.linalg.norm(err[j])),
            final_error_start_m=final_at(t[i]), final_error_end_m=final_at(t[j]),
            direction_xy=u, degenerate_share=float(made[deg].sum() / max(made.sum(), 1e-12)),
            match_led_m=float(np.mean(inn)) if len(inn) else float("nan"),
            mean_points=float(np.mean(points[i:j + 1])), flagged_share=float(np.mean(flagged[i:j + 1])),
            n_nodes=j - i + 1,
        ))
    return out


def drift_anatomy(run_dir: Path, window_s: float = 5.0, top: int = 3) -> DriftAnatomy:
    """Errors of ``run_dir``'s local trajectory, matches, predictions and final poses against its
    truth, and the ``top`` stretches of ``window_s`` where the local error changed most (see the
    module docstring).

    Raises:
        EvaluationError: a missing or malformed quality.csv, matches.csv or ground_truth_matched.tum,
            a window that is not positive, or fewer than 3 matched nodes with a truth.
    """
    if not window_s > 0:
        raise EvaluationError(f"window {window_s} s: expected a positive number of seconds")
    qpath, mpath, tpath = run_files(run_dir, QUALITY_FILE, MATCHES_FILE, TRUTH_FILE)
    truth = read_tum(tpath)
    at = {int(s): i for i, s in enumerate(truth.stamps_ns.tolist())}

    def with_truth(stamps: np.ndarray) -> tuple[np.ndarray, Trajectory]:
        idx = np.array([at.get(int(s), -1) for s in stamps], np.int64)
        keep = idx >= 0
        k = idx[keep]
        return keep, Trajectory(truth.stamps_ns[k], truth.positions_xyz[k], truth.quats_wxyz[k])

    c = _read_matches(mpath)
    keep, gt = with_truth(c["stamp_ns"])
    if keep.sum() < 3:
        raise EvaluationError(f"{mpath}: {int(keep.sum())} matched nodes have a truth in {tpath.name}; need 3")
    c = {k: v[keep] for k, v in c.items()}
    local = _as_trajectory(c["stamp_ns"], c["local_x"], c["local_y"], c["local_yaw"])
    comp = OffsetCompensation.from_first_poses(local, gt)
    g = gt.positions_xyz[:, :2]

    def error(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return comp.apply(_as_trajectory(c["stamp_ns"], x, y, np.zeros_like(x))).positions_xyz[:, :2] - g

    err = error(c["local_x"], c["local_y"])
    m_err = error(c["match_x"], c["match_y"])
    p_err = error(c["pred_x"], c["pred_y"]) if "pred_x" in c else np.full_like(m_err, np.nan)

    f_stamps, f_pose = _final_poses(qpath)
    f_keep, f_gt = with_truth(f_stamps)
    final = _as_trajectory(f_stamps[f_keep], *f_pose[f_keep].T)
    f_comp = OffsetCompensation.from_first_poses(final, f_gt)
    f_err = f_comp.apply(final).positions_xyz[:, :2] - f_gt.positions_xyz[:, :2]
    yaw_err = _yaw_error(comp.apply(local), gt)
    f_yaw_err = _yaw_error(f_comp.apply(final), f_gt)
    t0 = f_stamps[f_keep][0]
    t = (c["stamp_ns"] - t0) * 1e-9
    f_t = (f_stamps[f_keep] - t0) * 1e-9
    stretches = _stretches(t, err, m_err - p_err, c["degenerate"], c["n_points"], c["flagged"], f_t, f_err,
                           window_s, top)
    return DriftAnatomy(t, err, m_err, p_err, f_t, f_err, stretches, yaw_err, f_yaw_err)
