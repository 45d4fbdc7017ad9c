"""How far is each valid zone reading from the surface along its zone axis? Checked against the world.

Usage:
    python benchmarks/reading_accuracy.py RECORDING [RECORDING ...] [--world FILE] [--bands 0,1,2,3,4,6] [--status 1]
        [--by reported]

RECORDING is a sparse recording folder (an emulation's output, or a study's sparse/ROW) with ground
truth. Every valid reading (status 0) is put where the SLAM puts it: on its zone axis at the reported
range, seen from the sensor's mount at the drone's true pose at the reading's time. The same ray is
cast into the world mesh (``--world``, by default the ``world.ply`` the emulation wrote beside the
recording), and the table gives, per band of the true (cast) range, the reported minus the true
range: median, 10th and 90th percentile, mean (each error clipped to +-1 m) and the share more than
10 cm off. ``--by reported`` bands the readings by their reported range instead: what the SLAM
sees, where a reading compressed from beyond the reach lands among true ones
(``filter.mode_reach_hit_share``). This shows what the
reading model does to the geometry the SLAM sees: the thesis model's cone averages (mixed walls and
corners, means moved to the max distance) against the physical model's signal-weighted blend, its
noise and its compression beyond the mode's reach. ``--status 1`` measures the sigma-fail readings
instead, which the physical model (like the sensor) reports with their range and the SLAM takes as
hits (``filter.sigma_fail_hits``).
"""

from __future__ import annotations

import argparse
import sys
from itertools import pairwise
from pathlib import Path

import numpy as np


def reading_errors(recording: Path, world_path: Path | None, status: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(reported range, cast range) of every reading of ``status`` (0 valid, 1 sigma fail with a
    range) with ground truth, metres (cast NaN: no surface)."""
    from dataclasses import fields

    from tofslam.evaluate.ground_truth import recording_truth_and_world
    from tofslam.io.bag import TofPoints
    from tofslam.slam.readings import estimate_reach, tof_rays

    rec, gt, world = recording_truth_and_world(recording, world_path)
    tof = rec.tof_points()
    reach = estimate_reach(tof.ranges_m, tof.status == 0, None, None)
    if status not in (0, 1):
        raise ValueError(f"status {status}: only status 0 (valid) and 1 (sigma fail) readings carry a range")
    if status == 1:
        keep = tof.status == 1
        tof = TofPoints(*(getattr(tof, f.name)[keep] for f in fields(TofPoints)))
    rays, _ = tof_rays(tof, rec.tf_static(), reach, 0.0, None, sigma_fail_hits=status == 1)
    rays = rays.take(np.flatnonzero(rays.is_hit & gt.covers(rays.stamps_ns)))
    if len(rays) == 0:
        raise ValueError(f"{recording}: no valid reading within the ground truth's time span")
    stamps, inv = np.unique(rays.stamps_ns, return_inverse=True)
    T = gt.interpolate(stamps).matrices()[inv]
    origin = np.einsum("nij,nj->ni", T[:, :3, :3], rays.origins_base) + T[:, :3, 3]
    end = np.einsum("nij,nj->ni", T[:, :3, :3], rays.ends_base) + T[:, :3, 3]
    d = end - origin
    reported = np.linalg.norm(d, axis=1)
    cast = world.raycaster().cast(origin, d / reported[:, None], 20.0)
    return reported, cast


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recordings", nargs="+", type=Path)
    ap.add_argument("--world", type=Path, default=None, help="world mesh or description (default: RECORDING/world.ply)")
    ap.add_argument("--bands", default="0,1,2,3,4,6", help="edges of the range bands, metres")
    ap.add_argument("--by", choices=("true", "reported"), default="true",
                    help="band the readings by their true (cast) range (default) or by their reported one")
    ap.add_argument("--status", type=int, default=0,
                    help="readings of this status: 0 valid (default), 1 sigma fail (the physical model keeps their range)")
    args = ap.parse_args(argv)
    try:
        edges = [float(x) for x in args.bands.split(",")]
    except ValueError:
        print(f"error: --bands {args.bands!r}: expected comma-separated metres, e.g. 0,1,2,3", file=sys.stderr)
        return 2
    if len(edges) < 2 or any(b <= a for a, b in pairwise(edges)):
        print(f"error: --bands {args.bands!r}: expected at least two increasing edges", file=sys.stderr)
        return 2
    from tofslam.errors import TofslamError

    print(f"{'recording / ' + args.by + ' range':34s} {'readings':>8s} {'median':>8s} {'p10':>8s} {'p90':>8s} {'mean':>8s} "
          f"{'>10 cm':>7s}  (reported - true, cm)")
    for rec in args.recordings:
        try:
            reported, cast = reading_errors(rec, args.world, args.status)
        except (ValueError, TofslamError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        ok = np.isfinite(cast)
        what = "valid readings" if args.status == 0 else "sigma-fail readings with a range"
        print(f"{rec.name:34s} {len(cast):8d} {what}, {100.0 * (1 - ok.mean()):.1f} % with no surface on the axis")
        band_of = cast if args.by == "true" else reported
        for lo, hi in pairwise(edges):
            m = ok & (band_of >= lo) & (band_of < hi)
            if not m.any():
                continue
            err = (reported[m] - cast[m]) * 100.0
            p10, med, p90 = np.percentile(err, [10, 50, 90])
            print(f"  {lo:g}-{hi:g} m{'':{28 - len(f'{lo:g}-{hi:g} m')}s} {int(m.sum()):8d} {med:8.1f} {p10:8.1f} {p90:8.1f} "
                  f"{np.mean(np.clip(err, -100.0, 100.0)):8.1f} {100.0 * np.mean(np.abs(err) > 10.0):6.1f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
