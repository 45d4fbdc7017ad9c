"""Benchmark the 2D SLAM: processing speed (x real time) and peak memory.

Usage:
    python benchmarks/bench_slam.py [RECORDING] [--config FILE.yaml] [--repeat N]

Without RECORDING a synthetic flight is used (8 sensors, 3x3 zones, 220 ms, 2.75 m: the
realistic setup of the thesis) of ``--duration`` seconds. Prints the flight duration, the SLAM
processing time (bag reading excluded, as it is shared with every other stage), the real-time
factor, the bag reading time, and the peak traced Python memory (tracemalloc: numpy buffers
included) plus the process's peak resident set size.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recording", nargs="?", type=Path, help="recording folder or bag (default: synthetic flight)")
    ap.add_argument("--config", type=Path, default=None, help="SLAM YAML with keys to change")
    ap.add_argument("--duration", type=float, default=144.0, help="synthetic flight duration, s")
    ap.add_argument("--repeat", type=int, default=2, help="timed runs (the first one also compiles numba kernels if not cached); one more traced run measures memory")
    args = ap.parse_args(argv)

    from tofslam.slam import run_slam
    from tofslam.slam.app import peak_memory_of

    if args.recording is None:
        from tofslam.slam.synthetic import synthetic_loop_flight

        source = synthetic_loop_flight(args.duration)
        name = f"synthetic loop, {args.duration:.0f} s, 8 sensors 3x3 220 ms 2.75 m"
    else:
        source = args.recording
        name = str(args.recording)
    runs = []
    # Timed runs untraced (tracemalloc slows every allocation: 2x on the dense path), then one
    # traced run for the memory peak.
    for _ in range(args.repeat):
        t = time.perf_counter()
        result = run_slam(source, config=args.config, evaluate_ground_truth=False)
        runs.append((result, time.perf_counter() - t))
    _, peak_mb = peak_memory_of(lambda: run_slam(source, config=args.config, evaluate_ground_truth=False))
    result, wall = runs[-1]
    best = min(r.processing_s for r, _ in runs)
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"recording         {name}")
    print(f"family            {result.family}")
    print(f"flight            {result.flight_duration_s:.1f} s, {len(result.output.nodes)} nodes, "
          f"{result.output.n_submaps} submaps, {result.output.n_loop_closures} loop closures")
    print(f"SLAM processing   {best:.2f} s (best of {len(runs)}) -> {result.flight_duration_s / best:.1f}x real time")
    print(f"bag reading       {result.read_s:.2f} s; wall time of the last run {wall:.2f} s")
    print(f"peak memory       {peak_mb:.0f} MB traced (separate run), {rss_mb:.0f} MB peak RSS of the process")
    return 0


if __name__ == "__main__":
    sys.exit(main())
