"""How well the SLAM's inertial navigator knew its own state, against the simulated truth.

Usage:
    python benchmarks/nav_vs_truth.py RUN_DIR [RECORDING] [--png FILE]

RUN_DIR is a `tofslam slam` run folder (its quality.csv holds the navigator's state and sigmas
per node); RECORDING defaults to the one named in RUN_DIR/recording.txt. The truth is the
recording's ground truth (speed, roll, pitch) and, for a simulated flight with IMU noise, its
imu_bias.csv (the biases in the IMU readings). Prints, per quantity, the RMS error and the share
of nodes where the error exceeds three of the filter's own sigmas (about 0.3 % for a consistent
filter; a large share means the filter was overconfident), and plots estimate against truth.
Speed, roll and pitch do not depend on the map frame's heading, so no alignment is needed.

With the biases known, it also checks the run log's heading diagnostic: the rate at which the
pose graph turned the local trajectory (tofslam.slam.diagnostics.heading_drift, from matches.csv's
local yaw and quality.csv's optimized one) against the z-gyro bias the navigator missed (truth
minus its estimate, averaged over the flight); the first should be minus the second.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np


def _read_quality(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows or "vx_mps" not in rows[0]:
        raise SystemExit(f"error: {path}: no navigator columns (vx_mps, ...): not an inertial-navigator run")
    cols = {}
    for key in rows[0]:
        if key == "flags":
            continue
        vals = [r[key] for r in rows]
        cols[key] = np.array([float(v) if v != "" else np.nan for v in vals])
    return cols


def _heading_rate(run: Path, q: dict[str, np.ndarray]) -> float | None:
    """The fitted rate (rad/s) of optimized minus local yaw over the matched nodes, or None."""
    from tofslam.evaluate.consistency import MATCHES_FILE, _read_matches
    from tofslam.slam.diagnostics import heading_drift

    path = run / MATCHES_FILE
    if not path.is_file():
        return None
    m = _read_matches(path)
    if len(m["stamp_ns"]) == 0:
        return None
    optimized = np.interp(m["stamp_ns"] * 1e-9, q["t"], np.unwrap(q["yaw"]))
    drift = heading_drift(m["stamp_ns"], m["local_yaw"], optimized)
    return None if drift is None else drift.rate_rad_s


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("recording", nargs="?", type=Path)
    ap.add_argument("--png", type=Path, default=None, help="plot file (default: RUN_DIR/navigator.png)")
    args = ap.parse_args(argv)

    from tofslam.errors import TofslamError
    from tofslam.io.bag import open_recording

    run = args.run_dir
    if not (run / "quality.csv").is_file():
        print(f"error: {run}: no quality.csv (not a tofslam slam run folder)", file=sys.stderr)
        return 2
    rec_path = args.recording or Path((run / "recording.txt").read_text().strip())
    q = _read_quality(run / "quality.csv")
    try:
        rec = open_recording(rec_path)
        gt = rec.ground_truth()
    except TofslamError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    stamps = np.round(q["t"] * 1e9).astype(np.int64)
    keep = (stamps - 10_000_000 >= gt.stamps_ns[0]) & (stamps + 10_000_000 <= gt.stamps_ns[-1])
    stamps = stamps[keep]
    q = {k: v[keep] for k, v in q.items()}
    a, b = gt.interpolate(stamps - 10_000_000), gt.interpolate(stamps + 10_000_000)
    v_true = np.hypot(*((b.positions_xyz - a.positions_xyz)[:, :2] / 0.02).T)
    _, pitch_true, roll_true = np.degrees(gt.interpolate(stamps).rotations.as_euler("ZYX")).T  # as the navigator's
    v_est = np.hypot(q["vx_mps"], q["vy_mps"])
    # The speed's sigma: the larger axis sigma (a bound; the axes are nearly uncorrelated).
    sd_v = np.maximum(q["sd_vx_mps"], q["sd_vy_mps"])
    sd_tilt = np.maximum(q["sd_tilt_x_deg"], q["sd_tilt_y_deg"])
    t = (stamps - stamps[0]) * 1e-9
    rows = [("speed m/s", v_est, v_true, sd_v), ("roll deg", q["roll_deg"], roll_true, sd_tilt),
            ("pitch deg", q["pitch_deg"], pitch_true, sd_tilt)]
    bias_file = Path(rec_path) / "imu_bias.csv" if Path(rec_path).is_dir() else Path(rec_path).parent / "imu_bias.csv"
    if bias_file.is_file():
        from tofslam.sim.imu import ImuBiasTrack

        try:
            gyro_true, accel_true = ImuBiasTrack.from_csv(bias_file).at(stamps)
        except ValueError as exc:
            raise SystemExit(f"error: {exc}") from None
        bias = np.column_stack([gyro_true, accel_true])
        for k, (name, unit) in enumerate([("gyro_bias", "rad_s")] * 3 + [("accel_bias", "mps2")] * 3):
            axis = "xyz"[k % 3]
            truth = bias[:, k]
            col = f"{name}_{axis}_{unit}"
            rows.append((f"{name} {axis} {unit.replace('_', '/')}", q[col], truth, q[f"sd_{col}"]))
        rate = _heading_rate(run, q)
        if rate is not None:
            missed = float(np.mean(gyro_true[:, 2] - q["gyro_bias_z_rad_s"]))
            print(f"heading correction: {-rate:+.5f} rad/s (minus the fitted rate); z-gyro bias missed "
                  f"(truth - estimate, mean): {missed:+.5f} rad/s")
    else:
        print(f"(no {bias_file.name} beside the recording: biases not checked)")
    print(f"{'quantity':<22} {'RMS error':>12} {'mean sigma':>12} {'> 3 sigma':>10}")
    for name, est, truth, sd in rows:
        err = est - truth
        over = float(np.mean(np.abs(err) > 3 * sd)) * 100
        print(f"{name:<22} {np.sqrt(np.mean(err**2)):12.4g} {np.mean(sd):12.4g} {over:9.1f}%")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(rows)
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.9 * n), sharex=True)
    for ax, (name, est, truth, sd) in zip(np.atleast_1d(axes), rows):
        ax.fill_between(t, est - 3 * sd, est + 3 * sd, color="tab:red", alpha=0.15, lw=0)
        ax.plot(t, truth, color="tab:blue", lw=1.0, label="truth")
        ax.plot(t, est, color="tab:red", lw=1.0, label="estimate (3 sigma band)")
        ax.set_ylabel(name, fontsize=8)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=8, loc="upper right")
    np.atleast_1d(axes)[-1].set_xlabel("time [s]")
    fig.suptitle(f"{run.name}: navigator against the truth", fontsize=10)
    fig.tight_layout()
    png = args.png or run / "navigator.png"
    fig.savefig(png, dpi=110)
    print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
