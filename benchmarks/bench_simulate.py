"""Benchmark of ``simulate``: the full thesis-a flight with the dense LIDAR (issue 2 "Speed").

Prints the wall time of the whole ``simulate`` call (plan, dynamics, IMU, 2 x 64 x 128 rays per
sweep at 30 Hz, bag, world mesh, plot), how many times faster than real time that is, the rays
per second of the whole call, the rays per second raw Embree reaches on the same rays in the
same run (one ``RayCaster.cast`` over a batch of the flight's own sweeps, best of 3, the world's
default caster on every core), their ratio, and the peak memory (ru_maxrss of this process and
its children). Targets: <= 15 s wall (>= 10x real time), <= 1.5 GB.

Usage: .venv/bin/python benchmarks/bench_simulate.py [--world thesis-a] [--out DIR] [--format ros2|ros1]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import tempfile
import time
from pathlib import Path

from tofslam.threads import one_blas_thread

one_blas_thread()  # as the tofslam command does, before numpy loads

import numpy as np  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="thesis-a")
    parser.add_argument("--out", type=Path, default=None, help="recording folder (default: a temporary one, removed)")
    parser.add_argument("--format", default="ros2", choices=["ros2", "ros1"])
    parser.add_argument("--raw-sweeps", type=int, default=120, help="sweeps in the raw Embree batch")
    args = parser.parse_args()

    t_import = time.perf_counter()
    from tofslam.sim import SimConfig, simulate
    from tofslam.sim.config import LidarConfig
    from tofslam.sim.lidar import DenseLidar
    from tofslam.world import load_world

    import_s = time.perf_counter() - t_import
    tmp = None
    out = args.out
    if out is None:
        tmp = Path(tempfile.mkdtemp(prefix="bench_simulate."))
        out = tmp / "rec"
    try:
        cfg = SimConfig(world=args.world, format=args.format)
        world = load_world(args.world)
        cpu0 = resource.getrusage(resource.RUSAGE_SELF)
        t0 = time.perf_counter()
        result = simulate(cfg, out, force=True, world=world)
        wall = time.perf_counter() - t0
        cpu1 = resource.getrusage(resource.RUSAGE_SELF)
        cpu_s = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
        load = os.getloadavg()[0]

        # Raw Embree on the same rays: a batch of this flight's sweeps, one cast call.
        log = result.flight
        stamps = np.linspace(log.stamps_ns[0], log.stamps_ns[-1], args.raw_sweeps).astype(np.int64)
        poses = log.trajectory().interpolate(stamps)
        lidar = DenseLidar(world.raycaster(), LidarConfig(), seed=0)
        origins, dirs = lidar.rays(poses.positions_xyz, poses.rotations.as_matrix())
        caster = world.raycaster()
        raw = []
        for _ in range(3):
            t = time.perf_counter()
            caster.cast(origins, dirs, cfg.lidar.max_range_m)
            raw.append(time.perf_counter() - t)
        raw_rays_s = len(origins) / min(raw)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)

    rays_s = result.rays_cast / wall
    peak_mb = (
        resource.getrusage(resource.RUSAGE_SELF).ru_maxrss + resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    ) / 1024.0
    print(f"world                 {result.world_name} ({result.mission.source}, {len(result.mission)} waypoints)")
    print(f"flight                {result.duration_s:.1f} s, {result.distance_m:.1f} m, max {result.max_speed_mps:.3f} m/s")
    print(f"roll / pitch          {result.roll_range_deg[0]:+.2f}..{result.roll_range_deg[1]:+.2f} / "
          f"{result.pitch_range_deg[0]:+.2f}..{result.pitch_range_deg[1]:+.2f} deg")
    print(f"messages              {result.message_counts}")
    print(f"imports               {import_s:.2f} s (not in the wall time)")
    print("stages                " + ", ".join(f"{k} {v:.2f}" for k, v in result.timings_s.items()))
    print(f"wall time             {wall:.2f} s  (target <= 15 s)")
    print(f"CPU time              {cpu_s:.2f} s ({cpu_s / wall:.2f} cores busy on average; load average {load:.2f} "
          f"from everything on this {os.cpu_count()}-core machine)")
    print(f"x real time           {result.duration_s / wall:.1f}  (target >= 10)")
    print(f"rays cast             {result.rays_cast / 1e6:.1f} M")
    print(f"rays/s simulate       {rays_s / 1e6:.2f} M/s (whole call)")
    print(f"rays/s LIDAR stage    {result.rays_cast / result.timings_s['lidar_and_bag_s'] / 1e6:.2f} M/s (casting + bag)")
    print(f"rays/s raw Embree     {raw_rays_s / 1e6:.2f} M/s ({len(origins) / 1e6:.2f} M rays of the same flight, one cast)")
    print(f"ratio                 {rays_s / raw_rays_s:.2f} (simulate / raw Embree)")
    print(f"peak memory           {peak_mb:.0f} MB  (target <= 1536 MB)")


if __name__ == "__main__":
    main()
