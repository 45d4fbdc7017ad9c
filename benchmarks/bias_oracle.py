"""What an exact IMU bias would be worth: the SLAM as recorded against the SLAM with the simulator's
bias taken out of the IMU samples.

Usage:
    python benchmarks/bias_oracle.py RECORDING [RECORDING ...] [--bias gyro-z|gyro|accel|all] [--config FILE.yaml]

Each RECORDING is a simulated recording with IMU noise (a study's ``sparse/<row>``, or a
``tofslam simulate`` folder): its ``imu_bias.csv`` holds the bias in every IMU reading. The 2D
SLAM runs twice on it (the family's defaults, or ``--config``): once on the samples as recorded,
once with the chosen part of that bias (linearly interpolated to each sample) subtracted. The
difference is an upper bound on what a better bias estimator could bring on this flight; the
second run's navigator still estimates a bias, now around zero. Prints per recording the thesis's
cumulated RMS, the SE(3) ATE and the worst error of both runs, and the sums.

Only a simulation knows its bias, so this is a diagnostic, not a mode of the SLAM.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

import numpy as np

PARTS = ("gyro-z", "gyro", "accel", "all")


def debiased(imu, track, part: str):
    """``imu`` (tofslam.io.bag.ImuSamples) with ``part`` of ``track``'s bias (tofslam.sim.imu.ImuBiasTrack) taken out."""
    if part not in PARTS:
        raise ValueError(f"bias part '{part}': expected one of {', '.join(PARTS)}")
    g_bias, a_bias = track.at(imu.stamps_ns)
    gyro = np.array(imu.angular_velocity_xyz, np.float64)
    accel = np.array(imu.linear_acceleration_xyz, np.float64)
    if part == "gyro-z":
        gyro[:, 2] -= g_bias[:, 2]
    if part in ("gyro", "all"):
        gyro -= g_bias
    if part in ("accel", "all"):
        accel -= a_bias
    return dataclasses.replace(imu, angular_velocity_xyz=gyro, linear_acceleration_xyz=accel)


def _figures(result) -> dict[str, float]:
    m = result.metrics
    ate = m.standard.ate_se3_m
    return {"cumulated_cm": 100 * m.thesis.cumulated_rms_error_m, "ate_cm": 100 * ate.rmse if ate is not None else float("nan"),
            "max_m": m.health.max_error_m}


def measure(recording: Path, part: str, config: Path | None) -> tuple[dict[str, float], dict[str, float]]:
    """(figures as recorded, figures with ``part`` of the bias taken out) of one recording."""
    from tofslam.errors import TofslamError
    from tofslam.sim.imu import ImuBiasTrack
    from tofslam.slam import app

    bias_file = recording / "imu_bias.csv"
    if not bias_file.is_file():
        raise TofslamError(f"{recording}: no imu_bias.csv: not a simulated recording with IMU noise")
    try:
        track = ImuBiasTrack.from_csv(bias_file)
    except ValueError as exc:
        raise TofslamError(str(exc)) from None
    runs = []
    read = app._Inputs.imu
    for take_out in (False, True):
        if take_out:
            app._Inputs.imu = lambda self: debiased(read(self), track, part)
        try:
            with tempfile.TemporaryDirectory() as tmp:
                result = app.run_slam(recording, config, out_dir=Path(tmp) / "run")
        finally:
            app._Inputs.imu = read
        if result.metrics is None:
            raise TofslamError(f"{recording}: the recording has no ground truth to measure against")
        runs.append(_figures(result))
    return runs[0], runs[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recordings", nargs="+", type=Path)
    ap.add_argument("--bias", default="gyro-z", choices=PARTS, help="the part of the bias to take out (default gyro-z)")
    ap.add_argument("--config", type=Path, help="SLAM config YAML with the keys to change (seed included)")
    args = ap.parse_args(argv)
    from tofslam.errors import TofslamError

    for rec in args.recordings:
        if not rec.is_dir():
            print(f"error: {rec}: no such recording folder", file=sys.stderr)
            return 2
    print(f"bias taken out: {args.bias}")
    print(f"{'recording':<44} {'cumulated RMS [cm]':>22} {'ATE [cm]':>16} {'worst [m]':>14}")
    sums = np.zeros(2)
    for rec in args.recordings:
        try:
            a, b = measure(rec, args.bias, args.config)
        except TofslamError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        sums += (a["cumulated_cm"], b["cumulated_cm"])
        print(f"{str(rec)[-44:]:<44} {a['cumulated_cm']:9.1f} -> {b['cumulated_cm']:8.1f} {a['ate_cm']:7.1f} -> {b['ate_cm']:6.1f} "
              f"{a['max_m']:6.2f} -> {b['max_m']:5.2f}")
    if len(args.recordings) > 1:
        print(f"{'sum':<44} {sums[0]:9.1f} -> {sums[1]:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
