"""How well would the pose graph's own marginals state each node's error?

Usage:
    python benchmarks/graph_marginals.py RECORDING [RECORDING ...] [--config FILE.yaml]

Each RECORDING is a recording folder with ground truth (a study's ``sparse/<row>`` or a simulated
flight). The 2D SLAM runs on it (the family's defaults, or ``--config``), and at the end each
node's position covariance from gtsam's marginals of the final graph
(:meth:`tofslam.slam.pose_graph.PoseGraph.node_position_covariances`) is set against the node's
error from the truth, both in the ground truth's frame after the thesis's first-pose alignment.
Per run: the RMS error, the RMS stated sigma (the square root of the covariance's trace), the mean
NEES (the squared error in the covariance's metric: 2 if the marginals were calibrated) and the
share of nodes inside their 95 % ellipse (95 % if calibrated).

Why the run's flags are hand-written instead (tofslam.slam.pose_graph's docstring quotes what this
measured): the graph counts one local estimate once per node, so its marginals understate the drift.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

CHI2_2DOF_95 = 5.991  # the 95 % quantile of chi^2 with 2 degrees of freedom


def nees_summary(err: np.ndarray, cov: np.ndarray) -> dict[str, float]:
    """Errors (N, 2) against their stated covariances (N, 2, 2): the RMS error and sigma (metres),
    the mean NEES and the share of errors inside their 95 % ellipse."""
    nees = np.einsum("ni,nij,nj->n", err, np.linalg.inv(cov), err)
    return {
        "nodes": float(len(err)),
        "rms_error_m": float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
        "rms_sigma_m": float(np.sqrt(np.mean(np.trace(cov, axis1=1, axis2=2)))),
        "mean_nees": float(np.mean(nees)),
        "inside_95": float(np.mean(nees <= CHI2_2DOF_95)),
    }


def measure(recording: Path, config: Path | None) -> dict[str, float]:
    """Run the SLAM on ``recording`` and compare the final graph's node marginals with the truth."""
    from tofslam.io.tum import read_tum
    from tofslam.slam import slam2d
    from tofslam.slam.app import run_slam
    from tofslam.slam.local_builder import rot2

    captured: dict[str, np.ndarray] = {}
    finish = slam2d.Slam2D.finish

    def finish_and_capture(self):  # the graph is gone once run_slam returns: read it at the end of the run
        out = finish(self)
        captured["cov"] = self.graph.node_position_covariances()
        captured["stamps"] = np.array([n.stamp_ns for n in self.local.nodes], np.int64)
        return out

    slam2d.Slam2D.finish = finish_and_capture
    try:
        with tempfile.TemporaryDirectory() as tmp:
            result = run_slam(recording, config, out_dir=Path(tmp) / "run")
            if result.metrics is None:
                raise SystemExit(f"error: {recording}: the recording has no ground truth to measure against")
            est = read_tum(Path(tmp) / "run" / "trajectory_compensated.tum")
            gt = read_tum(Path(tmp) / "run" / "ground_truth_matched.tum")
    finally:
        slam2d.Slam2D.finish = finish
    # The compensated estimate is the estimate turned by minus the first-pose yaw offset (and
    # shifted): its covariances turn with it.
    turn = rot2(-math.radians(result.metrics.thesis.yaw_offset_deg))
    row = {int(s): i for i, s in enumerate(captured["stamps"])}  # the last node of a shared stamp, as the trajectory
    idx = np.array([row[int(s)] for s in est.stamps_ns])
    cov = turn @ captured["cov"][idx] @ turn.T
    return nees_summary(est.positions_xyz[:, :2] - gt.positions_xyz[:, :2], cov)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recordings", nargs="+", type=Path)
    ap.add_argument("--config", type=Path, help="SLAM config YAML with the keys to change (seed included)")
    args = ap.parse_args(argv)
    from tofslam.errors import TofslamError

    for rec in args.recordings:
        if not rec.exists():
            print(f"error: {rec}: no such recording", file=sys.stderr)
            return 2
    print(f"{'recording':<50} {'nodes':>6} {'RMS error':>10} {'RMS sigma':>10} {'mean NEES':>10} {'in 95 %':>8}")
    for rec in args.recordings:
        try:
            m = measure(rec, args.config)
        except TofslamError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        print(f"{str(rec)[-50:]:<50} {m['nodes']:6.0f} {100 * m['rms_error_m']:8.1f} cm {100 * m['rms_sigma_m']:7.1f} cm "
              f"{m['mean_nees']:10.1f} {100 * m['inside_95']:7.0f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
