"""Were the SLAM's scan matches and navigator predictions as accurate as their covariances said?

Usage:
    python benchmarks/match_consistency.py DIR [DIR ...] [--window 3.0]

Each DIR is a `tofslam slam` run folder of a recording with ground truth, or a study folder (its
runs/* are taken). Per run, for the fused scan matches and for the inertial navigator's
predictions (matches.csv): the mean and median position NEES (a consistent estimate gives 2 and
1.39; more is overconfident), the RMS error against the stated sigma, and the mean yaw NEES
(consistent: 1), by group: all matched nodes, clean ones (neither degenerate nor flagged),
degenerate, flagged, and clean ones by point count; and for the matches beyond the navigator's
chi^2 gate (flagged 'inconsistent'), how often the match and not the prediction it contradicted
was nearer the truth, and where the truth lay along the innovation (0 at the prediction, 1 at the
match), per run and over all. The truth is brought into the local frame over +-WINDOW s around
each node (tofslam.evaluate.consistency).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from tofslam.evaluate.app import analyse_run_dirs
from tofslam.evaluate.consistency import Consistency, GatedMatches, match_consistency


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
        if rep.gated is not None and rep.gated.n:
            print("  " + _gated_line(rep.gated))
    gated = [rep.gated for _, rep in done if rep.gated is not None and rep.gated.n]
    if gated:
        print("all runs: " + _gated_line(GatedMatches(sum(g.n for g in gated), sum(g.match_nearer for g in gated),
                                                      np.concatenate([g.shares for g in gated]))))
    return 0


def _gated_line(g: GatedMatches) -> str:
    return (f"{g.n} matches beyond the gate: the match nearer the truth in {100.0 * g.match_nearer / g.n:.0f} %, "
            f"the truth at a median {float(np.median(g.shares)):.2f} of the way from the prediction to the match")


if __name__ == "__main__":
    sys.exit(main())
