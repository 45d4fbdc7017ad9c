"""Can a real vehicle's rotor drag be calibrated from its own SLAM run? Checked on simulated flights.

Usage:
    python benchmarks/drag_calibration.py REC [REC ...] [--window 1.0] [--slam]

Each REC is a sparse recording folder from `tofslam emulate` (ground truth inside, the simulated
vehicle's vehicle.yaml beside it). Per recording, the coefficient `tofslam calibrate drag` fits
from the recording's /ground_truth (a motion-capture flight), and, with --slam, from the
trajectory of a SLAM run with rotor drag off (the calibration flight of a vehicle without
motion capture), are set against the simulated vehicle's own value. With --slam the run is then
repeated with the calibrated coefficient and with the vehicle.yaml one, and the thesis's
cumulated RMS of the three runs is printed: the workflow on real hardware is "fly, SLAM without
drag, calibrate, SLAM with it".
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from tofslam.calibrate import calibrate_rotor_drag
from tofslam.errors import TofslamError
from tofslam.sim.vehicle import read_rotor_drag


def _slam_cm(rec: Path, out: Path, cfg: dict) -> float:
    from tofslam.slam import run_slam

    res = run_slam(rec, config=cfg, out_dir=out, force=True)
    return res.metrics.thesis.cumulated_rms_error_m * 100.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recs", nargs="+", type=Path)
    ap.add_argument("--window", type=float, default=1.0)
    ap.add_argument("--slam", action="store_true", help="also calibrate from a SLAM run without drag, and compare runs")
    args = ap.parse_args(argv)
    print(f"{'recording':28s} {'vehicle':>8s} {'gt fit':>15s}" + (f" {'slam fit':>15s} {'no drag':>8s} {'calib.':>8s} {'vehicle':>8s}"
                                                               if args.slam else ""))
    with tempfile.TemporaryDirectory() as tmp:
        for rec in args.recs:
            try:
                truth = read_rotor_drag(rec / "vehicle.yaml")
                gt = calibrate_rotor_drag(rec, None, args.window)
                line = (f"{rec.name:28s} {truth:8.4f} {gt.rotor_drag_per_s:8.4f} ({(gt.rotor_drag_per_s / truth - 1) * 100:+4.1f}%)")
                if args.slam:
                    run = Path(tmp) / rec.name
                    off = _slam_cm(rec, run / "off", {"imu": {"rotor_drag": False}})
                    fit = calibrate_rotor_drag(rec, run / "off" / "trajectory.tum", args.window)
                    cal = _slam_cm(rec, run / "cal", {"imu": {"rotor_drag_per_s": fit.rotor_drag_per_s}})
                    veh = _slam_cm(rec, run / "veh", {})
                    line += (f" {fit.rotor_drag_per_s:8.4f} ({(fit.rotor_drag_per_s / truth - 1) * 100:+4.1f}%)"
                             f" {off:6.1f}cm {cal:6.1f}cm {veh:6.1f}cm")
            except TofslamError as exc:
                line = f"{rec.name:28s} error: {exc}"
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
