"""How right were a SLAM run's loop closures, and did the pose graph keep the right ones?

Usage:
    python benchmarks/closure_anatomy.py DIR [DIR ...] [--wrong 0.15] [--top 5]

Each DIR is a `tofslam slam` run folder of a recording with ground truth, or a study folder (its
runs/* are taken). Per run: the closures the final graph accepted (residual within
``loop_closure.verified_max_residual_m``) and those it overruled, each group's error against the
truth (tofslam.evaluate.closures: the closure's pose of its node, carried into the truth frame by
its submap's own local-to-truth fit, minus the node's truth): the RMS and worst of translation and
yaw, how many accepted ones are wrong by more than WRONG metres (the graph believed them) and how
many overruled ones are within it (the graph refused a right one); for a run whose closures are
shaped (``loop_closure.weak_direction_from``), the errors along and across each closure's weak
direction; then the TOP accepted closures with the largest error. A robust kernel that bounds
the pull of an overruled closure does not remove it: many overruled ones, all far off, still turn
the graph (see drift_anatomy.py's heading).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from tofslam.evaluate.app import analyse_run_dirs
from tofslam.evaluate.closures import closure_errors


def _group(name: str, err_m: np.ndarray, yaw_rad: np.ndarray) -> str:
    if not len(err_m):
        return f"{name} 0"
    return (f"{name} {len(err_m)}: error RMS {np.sqrt(np.mean(err_m**2)) * 100:.1f} cm (worst {err_m.max() * 100:.1f}), "
            f"yaw RMS {math.degrees(float(np.sqrt(np.mean(yaw_rad**2)))):.2f} deg "
            f"(worst {math.degrees(float(np.abs(yaw_rad).max())):.2f})")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--wrong", type=float, default=0.15, help="a closure off by more than this is wrong, metres")
    ap.add_argument("--top", type=int, default=5, help="accepted closures listed, largest error first")
    args = ap.parse_args(argv)
    if args.wrong <= 0 or args.top < 0:
        print("error: --wrong must be > 0 m and --top at least 0", file=sys.stderr)
        return 2
    done = analyse_run_dirs(args.dirs, closure_errors, "closures.csv, matches.csv and ground truth")
    if done is None:
        return 2
    for run, c in done:
        err = c.error_m
        acc = c.accepted
        print(f"{run.name}: {len(err)} closures with a truth; "
              f"{int((acc & (err > args.wrong)).sum())} accepted but off by more than {args.wrong * 100:.0f} cm, "
              f"{int((~acc & (err <= args.wrong)).sum())} overruled but within it")
        print("  " + _group("accepted", err[acc], c.error_yaw_rad[acc]))
        print("  " + _group("overruled", err[~acc], c.error_yaw_rad[~acc]))
        shaped = np.isfinite(c.weak_sigma_m)
        if shaped.any():
            along, across = c.error_along_weak_m, c.error_across_weak_m
            parts = []
            for name, sel in (("accepted", shaped & acc), ("overruled", shaped & ~acc)):
                if sel.any():
                    parts.append(f"{name} {np.sqrt(np.mean(along[sel]**2)) * 100:.1f} along / "
                                 f"{np.sqrt(np.mean(across[sel]**2)) * 100:.1f} across cm RMS")
            print(f"  against their weak direction (median sigma along it {np.median(c.weak_sigma_m[shaped]) * 100:.1f} cm): "
                  + "; ".join(parts))
        order = [i for i in np.argsort(-err) if acc[i]][:args.top]
        for i in order:
            print(f"  {c.t_s[i]:7.1f} s node {c.node[i]:4d} -> submap {c.submap[i]:2d}: "
                  f"off {c.error_xy[i, 0] * 100:+6.1f}, {c.error_xy[i, 1] * 100:+6.1f} cm, "
                  f"yaw {math.degrees(c.error_yaw_rad[i]):+5.2f} deg, residual {c.residual_m[i] * 100:.1f} cm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
