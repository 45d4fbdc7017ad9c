"""Benchmark the 2D SLAM: processing speed (x real time) and peak memory.

Usage:
    python benchmarks/bench_slam.py [RECORDING] [--config FILE.yaml] [--repeat N]

Without RECORDING a synthetic flight is used (8 sensors, 3x3 zones, 220 ms, 2.75 m: the
realistic setup of the thesis) of ``--duration`` seconds. Prints the flight duration, the SLAM
processing time (bag reading excluded, as it is shared with every other stage), the real-time
factor, the bag reading time, and the peak traced Python memory (tracemalloc: numpy buffers
included) and the peak resident set size of a fresh process that imports the SLAM and runs it once,
as `tofslam slam` does (for the synthetic flight, generating it too; this process's own peak RSS grows from one repeated run to the next:
allocator and library caches, not the SLAM's working set; it is printed too).
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path


def _source(recording: Path | None, duration_s: float):
    if recording is None:
        from tofslam.slam.synthetic import synthetic_loop_flight

        return synthetic_loop_flight(duration_s)
    return recording


def _run_once(recording: Path | None, duration_s: float, config: Path | None) -> None:
    from tofslam.slam import run_slam

    run_slam(_source(recording, duration_s), config=config, evaluate_ground_truth=False)


def fresh_process_peak_rss_mb(recording: Path | None, duration_s: float, config: Path | None) -> float:
    """Peak RSS (MB) of a new interpreter that imports the SLAM and runs it once."""
    import multiprocessing

    proc = multiprocessing.get_context("spawn").Process(target=_run_once, args=(recording, duration_s, config))
    proc.start()
    proc.join()
    if proc.exitcode != 0:
        raise SystemExit(f"error: the fresh-process run failed (exit code {proc.exitcode})")
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recording", nargs="?", type=Path, help="recording folder or bag (default: synthetic flight)")
    ap.add_argument("--config", type=Path, default=None, help="SLAM YAML with keys to change")
    ap.add_argument("--duration", type=float, default=144.0, help="synthetic flight duration, s")
    ap.add_argument("--repeat", type=int, default=2, help="timed runs (the first one also compiles numba kernels if not cached); one more traced run measures memory")
    args = ap.parse_args(argv)
    from tofslam.threads import one_blas_thread

    one_blas_thread()  # as `tofslam slam` does (before numpy loads; the fresh process inherits it)
    from tofslam.slam import run_slam
    from tofslam.slam.app import peak_memory_of

    source = _source(args.recording, args.duration)
    if args.recording is None:
        name = f"synthetic loop, {args.duration:.0f} s, 8 sensors 3x3 220 ms 2.75 m"
    else:
        name = str(args.recording)
    fresh_rss_mb = fresh_process_peak_rss_mb(args.recording, args.duration, args.config)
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
    print(f"peak memory       {fresh_rss_mb:.0f} MB peak RSS of a fresh process running it once; {peak_mb:.0f} MB "
          f"traced (separate run); {rss_mb:.0f} MB peak RSS of this process after {len(runs) + 1} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
