"""Where did a SLAM run drift, and were its scans degenerate there or did the matches lead?

Usage:
    python benchmarks/drift_anatomy.py DIR [DIR ...] [--window 5] [--top 3]
        [--nodes FROM:TO] [--every N] [--png]

Each DIR is a `tofslam slam` run folder of a recording with ground truth, or a study folder (its
runs/* are taken). Per run, the TOP stretches of WINDOW seconds where the local trajectory's
error (the tracker's pose before the pose graph; thesis first-pose compensation, ground-truth
frame) changed most: the drift, the local error at both ends and the final (pose-graph) one, the
share of the drift made between degenerate nodes, the mean innovation (match minus prediction)
along the drift ("match-led" > 0: the matches pulled the pose the way it drifted), points per
match and flagged share (tofslam.evaluate.drift); and the heading error made since the start (RMS
and worst) of the local and of the final trajectory: where the local one is far off and the final
one close, the gyro's bias turned the local maps and the loop closures turned them back; the
other way round, the closures bent a good heading. ``--nodes 12:27`` also prints every EVERY-th
matched node in that span: the local, match and prediction errors in cm. ``--png`` writes
RUN/drift.png: the local and final errors per axis over time with the stretches shaded.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from tofslam.evaluate.app import analyse_run_dirs
from tofslam.evaluate.drift import DriftAnatomy, drift_anatomy


def _span(text: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}': expected FROM:TO in seconds, e.g. 12:27") from None
    if not b > a:
        raise argparse.ArgumentTypeError(f"'{text}': TO must be after FROM")
    return a, b


def _rms_worst_deg(err_rad: np.ndarray) -> str:
    return (f"RMS {math.degrees(float(np.sqrt(np.mean(err_rad**2)))):.2f} deg "
            f"(worst {math.degrees(float(np.abs(err_rad).max())):.2f})")


def _plot(run: Path, a: DriftAnatomy) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tofslam.io.output import save_figure

    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(a.t_s, a.error_xy[:, k] * 100, color="black", lw=1.0, label="local trajectory")
        ax.plot(a.final_t_s, a.final_error_xy[:, k] * 100, color="tab:blue", lw=1.0, label="final (pose graph)")
        ax.plot(a.t_s, a.match_error_xy[:, k] * 100, ".", ms=2, color="tab:red", label="matches")
        for s in a.stretches:
            ax.axvspan(s.start_s, s.end_s, color="tab:orange", alpha=0.2, lw=0)
        ax.set_ylabel(f"error {'xy'[k]} [cm]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{run.name}: error against the truth (shaded: the largest local drifts)", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, run / "drift.png", dpi=110)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--window", type=float, default=5.0, help="stretch length, seconds")
    ap.add_argument("--top", type=int, default=3, help="stretches per run")
    ap.add_argument("--nodes", type=_span, default=None, help="FROM:TO seconds: print the matched nodes in it")
    ap.add_argument("--every", type=int, default=1, help="with --nodes: every N-th node")
    ap.add_argument("--png", action="store_true", help="write RUN/drift.png")
    args = ap.parse_args(argv)
    if args.window <= 0 or args.top < 1 or args.every < 1:
        print("error: --window must be > 0 s, --top and --every at least 1", file=sys.stderr)
        return 2
    done = analyse_run_dirs(args.dirs, lambda r: drift_anatomy(r, args.window, args.top),
                            "quality.csv, matches.csv and ground truth")
    if done is None:
        return 2
    for run, a in done:
        print(f"{run.name}: local error at the end {np.linalg.norm(a.error_xy[-1]) * 100:.1f} cm, "
              f"final {np.linalg.norm(a.final_error_xy[-1]) * 100:.1f} cm")
        print(f"  heading against the truth since the start: local {_rms_worst_deg(a.yaw_error_rad)}, "
              f"final {_rms_worst_deg(a.final_yaw_error_rad)}")
        print(f"  {'stretch s':>13s} {'drift cm':>8s} {'local cm':>13s} {'final cm':>13s} {'degen %':>7s} "
              f"{'match-led cm':>12s} {'points':>6s} {'flagged %':>9s}")
        for s in a.stretches:
            print(f"  {s.start_s:6.1f}-{s.end_s:6.1f} {s.drift_m * 100:8.1f} {s.error_start_m * 100:6.1f}->"
                  f"{s.error_end_m * 100:5.1f} {s.final_error_start_m * 100:6.1f}->{s.final_error_end_m * 100:5.1f} "
                  f"{s.degenerate_share * 100:7.0f} {s.match_led_m * 100:12.2f} {s.mean_points:6.0f} "
                  f"{s.flagged_share * 100:9.0f}")
        if args.nodes is not None:
            lo, hi = args.nodes
            sel = np.nonzero((a.t_s >= lo) & (a.t_s <= hi))[0][::args.every]
            print(f"  {'t s':>7s} {'local x, y cm':>15s} {'match x, y cm':>15s} {'prediction x, y cm':>19s}")
            for i in sel:
                print(f"  {a.t_s[i]:7.2f} {a.error_xy[i, 0] * 100:7.1f} {a.error_xy[i, 1] * 100:7.1f} "
                      f"{a.match_error_xy[i, 0] * 100:7.1f} {a.match_error_xy[i, 1] * 100:7.1f} "
                      f"{a.prediction_error_xy[i, 0] * 100:9.1f} {a.prediction_error_xy[i, 1] * 100:9.1f}")
        if args.png:
            print(f"  wrote {_plot(run, a)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
