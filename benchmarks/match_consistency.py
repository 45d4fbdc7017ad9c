"""Were the SLAM's scan matches and navigator predictions as accurate as their covariances said?

Usage:
    python benchmarks/match_consistency.py DIR [DIR ...] [--window 3.0]

Each DIR is a `tofslam slam` run folder of a recording with ground truth, or a study folder (its
runs/* are taken). Per run, for the fused scan matches and for the inertial navigator's
predictions (matches.csv): the mean and median position NEES (a consistent estimate gives 2 and
1.39; more is overconfident), the RMS error against the stated sigma, and the mean yaw NEES
(consistent: 1), by group: all matched nodes, clean ones (neither degenerate nor flagged),
degenerate, flagged, and clean ones by point count. The truth is brought into the local frame
over +-WINDOW s around each node (tofslam.evaluate.consistency).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tofslam.evaluate.app import analyse_run_dirs
from tofslam.evaluate.consistency import Consistency, match_consistency


def _line(what: str, g: Consistency) -> str:
    return (f"  {what:10s} {g.name:24s} {g.n:5d}  {g.nees_mean:7.2f} {g.nees_median:7.2f}  "
            f"{g.rms_error_m * 100:6.1f} {g.sigma_m * 100:6.1f}  {g.yaw_nees_mean:7.2f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--window", type=float, default=3.0, help="seconds either side of a node for the local alignment")
    args = ap.parse_args(argv)
    if args.window <= 0:
        print(f"error: --window {args.window}: expected seconds > 0", file=sys.stderr)
        return 2
    done = analyse_run_dirs(args.dirs, lambda r: match_consistency(r, args.window), "matches.csv and ground truth")
    if done is None:
        return 2
    for run, rep in done:
        print(f"{run.name}\n  {'':10s} {'group':24s} {'nodes':>5s}  {'NEES':>7s} {'median':>7s}  "
              f"{'err cm':>6s} {'sd cm':>6s}  {'yawNEES':>7s}")
        for g in rep.matches:
            print(_line("match", g))
        for g in rep.predictions:
            print(_line("prediction", g))
    return 0


if __name__ == "__main__":
    sys.exit(main())
