"""Is the SLAM's motion to scale? Displacements over short windows against the ground truth.

Usage:
    python benchmarks/motion_scale.py DIR [DIR ...] [--window-s 5]

Each DIR is a `tofslam slam` run folder or a study folder (its runs/* are taken); a run folder
needs trajectory.tum and the evaluation's ground_truth_matched.tum. For every node, the distance
the estimate moved over the next --window-s seconds is set against the distance the truth moved
(windows where the truth moved less than 0.5 m are left out); the ratio of the sums is the scale
of the estimated motion (1 = to scale; 0.98 = every metre flown is estimated 2 cm short). A
displacement's length does not depend on the map frame's heading, so no alignment is needed. A
scale off 1 shows as error growing with the distance flown, which loop closures then have to
pull back.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from tofslam.errors import EvaluationError
from tofslam.evaluate.app import run_folders
from tofslam.geometry import Trajectory
from tofslam.io.tum import read_tum


def window_sums(est: Trajectory, gt: Trajectory, window_s: float) -> tuple[float, float]:
    """(sum of estimated, sum of true) displacements over ``window_s`` windows (gt at est's stamps)."""
    t = est.stamps_ns
    k = np.searchsorted(t, t + int(window_s * 1e9))
    ok = k < len(t)
    a, b = np.flatnonzero(ok), k[ok]
    d_true = np.hypot(*(gt.positions_xyz[b, :2] - gt.positions_xyz[a, :2]).T)
    d_est = np.hypot(*(est.positions_xyz[b, :2] - est.positions_xyz[a, :2]).T)
    moved = d_true > 0.5
    return float(d_est[moved].sum()), float(d_true[moved].sum())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--window-s", type=float, default=5.0)
    args = ap.parse_args(argv)
    if args.window_s <= 0:
        print(f"error: --window-s {args.window_s}: expected a positive number of seconds", file=sys.stderr)
        return 2
    try:
        runs = run_folders(args.dirs)
    except EvaluationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    scales = []
    for run in runs:
        files = [run / "trajectory.tum", run / "ground_truth_matched.tum"]
        if not all(f.is_file() for f in files):
            print(f"{run.name:34s} skipped: no trajectory.tum or no evaluation")
            continue
        est, gt = (read_tum(f) for f in files)
        if len(est) != len(gt):
            print(f"{run.name:34s} skipped: {len(est)} estimated poses against {len(gt)} matched truth poses")
            continue
        s_est, s_true = window_sums(est, gt, args.window_s)
        if s_true == 0:
            print(f"{run.name:34s} skipped: the truth never moved 0.5 m in {args.window_s:g} s")
            continue
        print(f"{run.name:34s} motion scale {s_est / s_true:.4f}  ({s_true:.0f} m of windows)")
        scales.append(s_est / s_true)
    if not scales:
        print("error: no evaluated run found", file=sys.stderr)
        return 2
    # The median: a run that lost track (scale 2 or 0.5) says nothing about the others.
    print(f"median of {len(scales)} runs: motion scale {float(np.median(scales)):.4f} over {args.window_s:g} s windows")
    return 0


if __name__ == "__main__":
    sys.exit(main())
