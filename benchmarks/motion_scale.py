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

Where the evaluation wrote trajectory_compensated.tum (the estimate in the truth's frame), the same
windows give the scale along each map axis ("along x, y": the slope of the estimated displacement
on the true one, over the windows that moved at least 0.5 m along that axis), and the
whole final trajectory is also fitted to the truth by a scale per map axis, a turn and a shift
(linear least squares, positions taken from the start): a map shrunk along y shows as a y scale
under 1, however well its motion matches over 5 s, and the RMS left after the fit says how much of
the error the fit explains.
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


def _window_pairs(stamps_ns: np.ndarray, window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(start, end) pose indices of every ``window_s`` window that ends within the trajectory."""
    t = np.asarray(stamps_ns, np.int64)
    k = np.searchsorted(t, t + int(window_s * 1e9))
    ok = k < len(t)
    return np.flatnonzero(ok), k[ok]


def window_sums(est: Trajectory, gt: Trajectory, window_s: float) -> tuple[float, float]:
    """(sum of estimated, sum of true) displacements over ``window_s`` windows (gt at est's stamps)."""
    a, b = _window_pairs(est.stamps_ns, window_s)
    d_true = np.hypot(*(gt.positions_xyz[b, :2] - gt.positions_xyz[a, :2]).T)
    d_est = np.hypot(*(est.positions_xyz[b, :2] - est.positions_xyz[a, :2]).T)
    moved = d_true > 0.5
    return float(d_est[moved].sum()), float(d_true[moved].sum())


def axis_window_scales(est_xy: np.ndarray, gt_xy: np.ndarray, stamps_ns: np.ndarray, window_s: float,
                       min_move_m: float = 0.5) -> tuple[float, float]:
    """Per map axis, the least-squares slope of the estimate's displacement over ``window_s``
    windows on the truth's (windows where the truth moved less than ``min_move_m`` along that axis
    left out; NaN when none): the local motion's scale along x and along y, which a map stretched
    along one axis and shrunk along the other shows where the length-only scale averages them out.
    ``est_xy`` must be in the truth's frame (the evaluation's compensated trajectory)."""
    a, b = _window_pairs(stamps_ns, window_s)
    de, dg = est_xy[b] - est_xy[a], gt_xy[b] - gt_xy[a]
    out = []
    for ax in (0, 1):
        m = np.abs(dg[:, ax]) > min_move_m
        out.append(float(de[m, ax] @ dg[m, ax] / (dg[m, ax] @ dg[m, ax])) if m.any() else float("nan"))
    return out[0], out[1]


def map_fit(est_xy: np.ndarray, gt_xy: np.ndarray) -> tuple[float, float, float, float, float]:
    """Fit est - gt = diag(sx - 1, sy - 1) p + turn x p + shift, p = gt - gt[0] (small turn).

    Returns:
        (sx, sy, turn in degrees, RMS error before, RMS left after the fit), distances in metres.
    """
    p = gt_xy - gt_xy[0]
    e = est_xy - gt_xy
    n = len(p)
    A = np.zeros((2 * n, 5))
    A[0::2, 0] = p[:, 0]
    A[1::2, 1] = p[:, 1]
    A[0::2, 2] = -p[:, 1]
    A[1::2, 2] = p[:, 0]
    A[0::2, 3] = 1.0
    A[1::2, 4] = 1.0
    y = e.reshape(-1)
    c = np.linalg.lstsq(A, y, rcond=None)[0]
    left = (y - A @ c).reshape(-1, 2)
    rms = lambda v: float(np.sqrt(np.mean(np.sum(v**2, axis=1))))  # noqa: E731
    return 1.0 + float(c[0]), 1.0 + float(c[1]), float(np.degrees(c[2])), rms(e), rms(left)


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
        fit = ""
        comp = run / "trajectory_compensated.tum"
        if comp.is_file() and len(c := read_tum(comp)) == len(gt):
            sx, sy, turn, before, after = map_fit(c.positions_xyz[:, :2], gt.positions_xyz[:, :2])
            wx, wy = axis_window_scales(c.positions_xyz[:, :2], gt.positions_xyz[:, :2], c.stamps_ns, args.window_s)
            fit = (f"; along x {wx:.4f}, y {wy:.4f}; map fit: x {sx:.4f}, y {sy:.4f}, turn {turn:+.2f} deg, "
                   f"RMS {100 * before:.1f} -> {100 * after:.1f} cm")
        print(f"{run.name:34s} motion scale {s_est / s_true:.4f}  ({s_true:.0f} m of windows){fit}")
        scales.append(s_est / s_true)
    if not scales:
        print("error: no evaluated run found", file=sys.stderr)
        return 2
    # The median: a run that lost track (scale 2 or 0.5) says nothing about the others.
    print(f"median of {len(scales)} runs: motion scale {float(np.median(scales)):.4f} over {args.window_s:g} s windows")
    return 0


if __name__ == "__main__":
    sys.exit(main())
