"""Are the zone readings stamped when they were measured? Checked against the world while the drone turns.

Usage:
    python benchmarks/reading_timing.py RECORDING [RECORDING ...] [--world FILE] [--min-rate 0.4]
        [--shifts -30,-15,-8,-4,0,4,8,15,30]

RECORDING is a sparse recording folder with ground truth (an emulation's output, a study's
sparse/ROW, or a real flight with motion capture and a mesh of the room). Every valid reading's
reported point is put into the world from the true pose at its stamp plus a shift, and its distance
to the nearest surface of the world mesh (``--world``, by default the ``world.ply`` beside the
recording) is taken, for the readings measured while the drone yawed faster than ``--min-rate``
rad/s. A stamp late by d ms turns each point by rate x d about the sensor, off its wall: the mean
distance is smallest at a shift of -d. The table gives the mean (each distance clipped at 0.3 m)
and the median per shift, and the best shift. Readings closer than 0.8 m or farther than 2.2 m are
left out (near ones barely move, far ones carry the reach's compression).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

MIN_RANGE_M = 0.8
MAX_RANGE_M = 2.2
MAX_READINGS = 6000
"""Readings kept per recording (evenly sub-sampled): enough for a millimetre-level mean."""


def shift_profile(recording: Path, world_path: Path | None, shifts_ms: list[float], min_rate: float,
                  stamp_offset_ns: int = 0) -> tuple[int, list[tuple[float, float, float]]]:
    """(readings used, [(shift ms, mean distance m, median distance m)]).

    ``stamp_offset_ns`` is added to every reading's stamp first (a planted timing error).
    """
    from tofslam.evaluate.ground_truth import recording_truth_and_world

    rec, gt, world = recording_truth_and_world(recording, world_path)
    tof = rec.tof_points()
    stamps = tof.stamps_ns.astype(np.int64) + int(stamp_offset_ns)
    margin = int(max(abs(s) for s in shifts_ms) * 1e6) + 10_000_000
    ok = (tof.status == 0) & gt.covers(stamps - margin) & gt.covers(stamps + margin)
    ok &= (tof.ranges_m >= MIN_RANGE_M) & (tof.ranges_m <= MAX_RANGE_M)
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        raise ValueError(f"{recording}: no valid reading within the ground truth's time span")
    # Yaw rate at each reading from the truth (+-10 ms).
    uniq, inv = np.unique(stamps[idx], return_inverse=True)
    before = gt.interpolate(uniq - 10_000_000).rotations
    after = gt.interpolate(uniq + 10_000_000).rotations
    rate = ((before.inv() * after).as_rotvec()[:, 2] / 0.02)[inv]
    idx = idx[np.abs(rate) > min_rate]
    if len(idx) == 0:
        raise ValueError(f"{recording}: the drone never yaws faster than {min_rate:g} rad/s while it reads")
    idx = idx[:: max(1, len(idx) // MAX_READINGS)]
    points = tof.points_base[idx].astype(np.float64)
    rows = []
    for shift in shifts_ms:
        s = stamps[idx] + int(round(shift * 1e6))
        u, i = np.unique(s, return_inverse=True)
        T = gt.interpolate(u).matrices()[i]
        world_pts = np.einsum("nij,nj->ni", T[:, :3, :3], points) + T[:, :3, 3]
        d = world.clearance_m(world_pts)
        rows.append((float(shift), float(np.mean(np.minimum(d, 0.3))), float(np.median(d))))
    return len(idx), rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recordings", nargs="+", type=Path)
    ap.add_argument("--world", type=Path, default=None, help="world mesh or description (default: RECORDING/world.ply)")
    ap.add_argument("--min-rate", type=float, default=0.4, help="readings taken while the yaw rate exceeds this, rad/s")
    ap.add_argument("--shifts", default="-30,-15,-8,-4,0,4,8,15,30", help="pose time shifts to try, ms")
    args = ap.parse_args(argv)
    try:
        shifts = [float(x) for x in args.shifts.split(",")]
    except ValueError:
        print(f"error: --shifts {args.shifts!r}: expected comma-separated milliseconds, e.g. -10,0,10", file=sys.stderr)
        return 2
    if args.min_rate < 0:
        print(f"error: --min-rate {args.min_rate}: expected a rate of 0 rad/s or more", file=sys.stderr)
        return 2
    from tofslam.errors import TofslamError

    for rec in args.recordings:
        try:
            n, rows = shift_profile(rec, args.world, shifts, args.min_rate)
        except (ValueError, TofslamError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        print(f"{rec.name}: {n} readings at a yaw rate over {args.min_rate:g} rad/s")
        for shift, mean, median in rows:
            print(f"  shift {shift:+7.1f} ms: distance to the walls mean {1000 * mean:6.2f} mm, median {1000 * median:6.2f} mm")
        best = min(rows, key=lambda r: r[1])
        print(f"  best shift {best[0]:+.1f} ms (the readings' stamps are {-best[0]:+.1f} ms off, to the shifts' step)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
