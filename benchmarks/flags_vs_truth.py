"""Do the SLAM's low-quality flags mark the nodes that are really off? Checked against the truth.

Usage:
    python benchmarks/flags_vs_truth.py DIR [DIR ...] [--off-m 0.5] [--on-m 0.3]

Each DIR is a `tofslam slam` run folder, or a study folder (its runs/* are taken). A run folder
needs the evaluation's trajectory_compensated.tum and ground_truth_matched.tum (written when the
recording holds ground truth) beside quality.csv. Per run, and summed over all: the share of
nodes more than --off-m from the truth (after the thesis's start-offset compensation) that carry
a flag (recall), and the share of nodes within --on-m that carry one (false alarms); both also
without the 'unverified' flag, to show what it adds.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np


def _tum(path: Path) -> np.ndarray:
    return np.loadtxt(path, comments="#", ndmin=2)


def _run(run: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(error m, flagged, flagged by more than 'unverified') per node with a ground-truth match."""
    files = [run / "quality.csv", run / "trajectory_compensated.tum", run / "ground_truth_matched.tum"]
    if not all(f.is_file() for f in files):
        return None
    with open(files[0], newline="") as f:
        rows = list(csv.DictReader(f))
    est, gt = _tum(files[1]), _tum(files[2])
    err_at = dict(zip(np.round(est[:, 0], 6), np.hypot(est[:, 1] - gt[:, 1], est[:, 2] - gt[:, 2])))
    err, flagged, other = [], [], []
    for r in rows:
        e = err_at.get(round(float(r["t"]), 6))
        if e is None:
            continue
        flags = [f for f in r["flags"].split("|") if f]
        err.append(e)
        flagged.append(bool(flags))
        other.append(any(f != "unverified" for f in flags))
    return np.array(err), np.array(flagged), np.array(other)


def _share(mask: np.ndarray, among: np.ndarray) -> str:
    return f"{100.0 * mask[among].mean():5.1f} %" if among.any() else "    -  "


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--off-m", type=float, default=0.5, help="a node this far from the truth is off")
    ap.add_argument("--on-m", type=float, default=0.3, help="a node this close to the truth is on track")
    args = ap.parse_args(argv)
    runs = []
    for d in args.dirs:
        if not d.is_dir():
            print(f"error: {d}: not a folder", file=sys.stderr)
            return 2
        runs += sorted(p for p in (d / "runs").iterdir() if p.is_dir()) if (d / "runs").is_dir() else [d]
    total = [np.zeros(0), np.zeros(0, bool), np.zeros(0, bool)]
    print(f"{'run':34s} {'off':>7s}  flagged among off (without unverified)   flagged among on track")
    for run in runs:
        got = _run(run)
        if got is None:
            print(f"{run.name:34s} skipped: no quality.csv or no evaluation")
            continue
        err, flagged, other = got
        off, on = err > args.off_m, err < args.on_m
        print(f"{run.name:34s} {100 * off.mean():5.1f} %  {_share(flagged, off)} ({_share(other, off)})"
              f"                 {_share(flagged, on)} ({_share(other, on)})")
        total = [np.concatenate([t, g]) for t, g in zip(total, got)]
    err, flagged, other = total
    if not len(err):
        print("error: no evaluated run found", file=sys.stderr)
        return 2
    off, on = err > args.off_m, err < args.on_m
    print(f"all: {len(err)} nodes, {off.sum()} off by > {args.off_m} m: {_share(flagged, off)} flagged "
          f"({_share(other, off)} without unverified); {on.sum()} within {args.on_m} m: {_share(flagged, on)} "
          f"flagged ({_share(other, on)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
