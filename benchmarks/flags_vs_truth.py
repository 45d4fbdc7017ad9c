"""Do the SLAM's low-quality flags mark the nodes that are really off? Checked against the truth.

Usage:
    python benchmarks/flags_vs_truth.py DIR [DIR ...] [--off-m 0.5] [--on-m 0.3]

Each DIR is a `tofslam slam` run folder, or a study folder (its runs/* are taken). A run folder
needs the evaluation's trajectory_compensated.tum and ground_truth_matched.tum (written when the
recording holds ground truth) beside quality.csv (tofslam.evaluate.flags). Per run, and summed over all: the share of
nodes more than --off-m from the truth (after the thesis's start-offset compensation) that carry
a flag (recall), and the share of nodes within --on-m that carry one (false alarms); both also
without the stretch flags ('unverified', 'thin'), to show what they add.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tofslam.errors import EvaluationError
from tofslam.evaluate.app import run_folders
from tofslam.evaluate.flags import FlagAgreement, flag_agreement


def _share(count: int, among: int) -> str:
    return f"{100.0 * count / among:5.1f} %" if among else "    -  "


def _line(name: str, a: FlagAgreement) -> str:
    return (f"{name:34s} {_share(a.n_off, a.n_nodes)}  {_share(a.off_flagged, a.n_off)} ({_share(a.off_flagged_other, a.n_off)})"
            f"                 {_share(a.on_flagged, a.n_on)} ({_share(a.on_flagged_other, a.n_on)})")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--off-m", type=float, default=0.5, help="a node this far from the truth is off")
    ap.add_argument("--on-m", type=float, default=0.3, help="a node this close to the truth is on track")
    args = ap.parse_args(argv)
    try:
        runs = run_folders(args.dirs)
    except EvaluationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    total = FlagAgreement(0, 0, 0, 0, 0, 0, 0)
    print(f"{'run':34s} {'off':>7s}  flagged among off (without unverified, thin)   flagged among on track")
    for run in runs:
        got = flag_agreement(run, args.off_m, args.on_m)
        if got is None:
            print(f"{run.name:34s} skipped: no quality.csv or no evaluation")
            continue
        print(_line(run.name, got))
        total = total + got
    if not total.n_nodes:
        print("error: no evaluated run found", file=sys.stderr)
        return 2
    print(f"all: {total.n_nodes} nodes, {total.n_off} off by > {args.off_m} m: {_share(total.off_flagged, total.n_off)} "
          f"flagged ({_share(total.off_flagged_other, total.n_off)} without unverified, thin); {total.n_on} within "
          f"{args.on_m} m: {_share(total.on_flagged, total.n_on)} flagged ({_share(total.on_flagged_other, total.n_on)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
