"""Benchmark: emulate the thesis's heaviest case, 43 sensors (sphere-43) at 4x4, over a 144 s flight.

Targets (issue 3): from a 30 Hz dense recording in 5 s or less (candidate index sets computed
once, section 3.4.2), and by direct casting into the world mesh in 10 s or less. Prints the
wall time and the zone readings per second of each run.

Input: ``--recording DIR`` (e.g. the simulated thesis-a flight), or else a dense recording of
the same size is synthesized once into the cache folder: the INTERFACES.md dense pattern
(2 x 64 x 128 rays, 4 m, 30 Hz) cast in the built-in thesis-a building along a slow 144 s
circle (0.5 m radius around the free point with the most clearance) with a steady yaw, plus 100 Hz ground truth and IMU; world.ply beside it.

Usage:
    .venv/bin/python benchmarks/bench_emulate.py [--recording DIR] [--cache DIR] [--seconds 144]
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

from tofslam.threads import one_blas_thread

one_blas_thread()  # as the tofslam command does, before numpy loads

import numpy as np  # noqa: E402


def synthesize(folder: Path, seconds: float) -> Path:
    """A dense recording with the thesis's size (see module docstring)."""
    from tofslam.geometry import Trajectory, quat_wxyz_from_ypr_deg
    from tofslam.io.bag import TOPIC_LIDAR_BOTTOM, TOPIC_LIDAR_TOP, DenseCloud, ImuSamples, RecordingWriter, StaticTransform
    from tofslam.world import load_world

    world = load_world("thesis-a")
    caster = world.raycaster()
    # The free point 1 m above the ground floor farthest from any wall (32 horizontal rays):
    # the circle around it keeps the flight in open space.
    lo, hi = world.bounds
    xs, ys = np.meshgrid(np.arange(lo[0] + 0.5, hi[0] - 0.5, 0.25), np.arange(lo[1] + 0.5, hi[1] - 0.5, 0.25))
    cand = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, world.floors[0].z_floor_m + 1.0)])
    cand = cand[world.is_free(cand)]
    az_h = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    ring = np.column_stack([np.cos(az_h), np.sin(az_h), np.zeros_like(az_h)])
    wall = np.array([caster.cast(c, ring, 20.0).min() for c in cand])
    centre = cand[int(np.argmax(wall))]
    rate_gt = 100.0
    t = np.arange(int(seconds * rate_gt) + 1) / rate_gt
    stamps = (1_000_000_000 + np.round(t * 1e9)).astype(np.int64)
    w = 2 * np.pi / 40.0
    pos = centre[None] + 0.5 * np.column_stack([np.cos(w * t), np.sin(w * t), np.zeros_like(t)])  # around it
    quats = np.array([quat_wxyz_from_ypr_deg(20.0 * ti, 0.0, 0.0) for ti in t])
    traj = Trajectory(stamps, pos, quats)
    az = np.radians(-180.0 + (np.arange(128) + 0.5) * 360.0 / 128)
    dirs = {}
    for sign in (1.0, -1.0):
        el = np.radians(sign * (np.arange(64) + 0.5) * 90.0 / 64)
        ce, se = np.cos(el)[:, None], np.sin(el)[:, None]
        dirs[sign] = np.stack([ce * np.cos(az)[None], ce * np.sin(az)[None], np.broadcast_to(se, (64, 128))], axis=-1).reshape(-1, 3)
    lidars = ((TOPIC_LIDAR_TOP, "lidar_top", np.array([0, 0, 0.06]), 1.0), (TOPIC_LIDAR_BOTTOM, "lidar_bottom", np.array([0, 0, -0.10]), -1.0))
    sweeps = np.arange(stamps[0], stamps[-1] + 1, 33_333_333, dtype=np.int64)
    poses = traj.interpolate(sweeps)
    rots = poses.rotations.as_matrix()
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
    with RecordingWriter(tmp / "bag") as wr:
        wr.write_tf_static(int(stamps[0]), [StaticTransform("base_link", f, off, [1, 0, 0, 0]) for _, f, off, _ in lidars])
        n = len(traj)
        wr.write_imu(ImuSamples(stamps, np.tile([0.0, 0.0, np.radians(20.0)], (n, 1)), np.tile([0.0, 0.0, 9.81], (n, 1))))
        wr.write_ground_truth(traj)
        for k, s in enumerate(sweeps):
            for topic, frame, off, sign in lidars:
                d = dirs[sign]
                r = caster.cast(rots[k] @ off + poses.positions_xyz[k], d @ rots[k].T, 4.0)
                xyz = (d * np.where(np.isfinite(r), r, 4.0)[:, None]).reshape(64, 128, 3).astype(np.float32)
                wr.write_dense_cloud(topic, DenseCloud(int(s), frame, xyz, r.reshape(64, 128)))
    world.export(tmp / "world.ply")
    if folder.exists():
        shutil.rmtree(folder)
    tmp.rename(folder)
    return folder


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recording", type=Path, default=None)
    ap.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "tofslam-bench")
    ap.add_argument("--seconds", type=float, default=144.0)
    args = ap.parse_args()

    from tofslam.emulate import EmulateConfig, emulate
    from tofslam.io.bag import open_recording

    if args.recording is None:
        args.cache.mkdir(parents=True, exist_ok=True)
        rec_dir = args.cache / f"dense-thesis-a-circle-{args.seconds:g}s"
        if not (rec_dir / "bag" / "metadata.yaml").is_file():
            t = time.perf_counter()
            synthesize(rec_dir, args.seconds)
            print(f"synthesized {rec_dir} in {time.perf_counter() - t:.1f} s (thesis-a building, same size as the thesis flight)")
        label = "synthesized"
    else:
        rec_dir = args.recording
        label = str(rec_dir)
    rec = open_recording(rec_dir)
    print(f"input: {label}: " + ", ".join(f"{k} {v[1]}" for k, v in rec.topics.items()))

    out_root = Path(tempfile.mkdtemp(prefix="bench-emulate-", dir=args.cache if args.recording is None else None))
    try:
        # Numba kernels are compiled once and cached on disk; compilation (first run after a
        # code change) is not what is measured, so every configuration runs once on 0.5 s first.
        args.cache.mkdir(parents=True, exist_ok=True)
        warm = args.cache / "warm-thesis-a-circle-0.5s"
        if not (warm / "bag" / "metadata.yaml").is_file():
            synthesize(warm, 0.5)
        runs = [
            ("recording, physical, zones", EmulateConfig(layout="sphere-43", mode="4x4-33ms-long", source="recording")),
            ("recording, thesis, thesis timing", EmulateConfig(layout="sphere-43", mode="4x4-33ms-long", source="recording", model="thesis", timing="thesis")),
            ("cast, physical, zones", EmulateConfig(layout="sphere-43", mode="4x4-33ms-long", source="cast")),
            ("cast, thesis, zones", EmulateConfig(layout="sphere-43", mode="4x4-33ms-long", source="cast", model="thesis")),
        ]
        for k, (_, cfg) in enumerate(runs):
            emulate(warm, out_root / f"warm{k}", cfg, force=True)
        rows = []
        load = os.getloadavg()[0]
        for k, (name, cfg) in enumerate(runs):
            if cfg.source == "cast" and not (rec_dir / "world.ply").is_file():
                rows.append((name, None))
                continue
            cpu0 = time.process_time()
            result = emulate(rec_dir, out_root / f"run{k}", cfg, force=True)
            rows.append((name, result, time.process_time() - cpu0))
        print(f"load average before: {load:.2f} (2 cores shared; wall times grow with other users' load)")
        print(f"{'run':36s} {'wall s':>7s} {'cpu s':>6s} {'readings':>9s} {'zone readings/s':>16s} {'cycles':>7s}  status counts")
        for name, r, cpu in rows:
            if r is None:
                print(f"{name:36s}  (no world.ply)")
                continue
            print(
                f"{name:36s} {r.elapsed_s:7.2f} {cpu:6.2f} {r.readings:9d} {r.readings / r.elapsed_s:16,.0f} {r.cycles:7d}  {r.status_counts}"
            )
        print("targets: recording source <= 5 s, cast source <= 10 s (wall time of emulate(), output written)")
    finally:
        shutil.rmtree(out_root, ignore_errors=True)


if __name__ == "__main__":
    main()
