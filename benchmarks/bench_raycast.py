"""Ray casting throughput on thesis-a with the dense LIDAR pattern.

Casts sweeps of 8192 rays (one 64 x 128 hemisphere of docs/dev/INTERFACES.md, 4 m max range)
from interior points of thesis-a, and prints rays/s for: one thread, the RayCaster's default
(thread pool; embreex releases the GIL), and a process pool of pickled RayCasters. It also
checks that embreex releases the GIL (a Python thread keeps counting during a long cast).

Run: .venv/bin/python benchmarks/bench_raycast.py [--sweeps N]
"""

from __future__ import annotations

import argparse
import os
import threading
import time
from concurrent.futures import ProcessPoolExecutor

from tofslam.threads import one_blas_thread

one_blas_thread()  # as the tofslam command does, before numpy loads

import numpy as np  # noqa: E402

from tofslam.world import RayCaster, load_world

# Interior points of thesis-a at flight height (rooms and corridors, see thesis-a.yaml)
POINTS_XYZ = np.array(
    [
        [1.0, 3.9, 1.2],  # C1 near the entrance
        [5.0, 3.9, 1.2],  # C1 middle
        [1.3, 1.5, 1.1],  # S1
        [6.5, 1.5, 1.3],  # S3
        [2.5, 6.8, 1.2],  # M1
        [6.9, 6.2, 1.2],  # M2
        [10.1, 7.5, 1.2],  # C2
        [13.5, 8.2, 1.2],  # B, between the columns, facing the windows
        [13.5, 3.5, 1.2],  # E1
    ]
)


def hemisphere_directions(top: bool) -> np.ndarray:
    """(8192, 3) unit directions: 64 rings x 128 azimuths (INTERFACES.md dense LIDAR)."""
    az = np.radians(-180.0 + (np.arange(128) + 0.5) * 360.0 / 128)
    el = np.radians((np.arange(64) + 0.5) * 90.0 / 64) * (1 if top else -1)
    el_g, az_g = np.meshgrid(el, az, indexing="ij")
    d = np.stack([np.cos(el_g) * np.cos(az_g), np.cos(el_g) * np.sin(az_g), np.sin(el_g)], axis=-1)
    return d.reshape(-1, 3)


_WORKER_CASTER: RayCaster | None = None


def _init_worker(vertices: np.ndarray, faces: np.ndarray) -> None:
    global _WORKER_CASTER
    _WORKER_CASTER = RayCaster(vertices, faces, threads=1)  # built once per worker process


def _cast_batch(args):
    origins, directions = args
    return _WORKER_CASTER.cast(origins, directions, 4.0)


def gil_released(caster: RayCaster, origins: np.ndarray, directions: np.ndarray) -> tuple[bool, float]:
    """Count Python loop iterations in another thread during a single-threaded cast."""
    count = [0]
    stop = [False]

    def spin():
        while not stop[0]:
            count[0] += 1

    thread = threading.Thread(target=spin)
    thread.start()
    time.sleep(0.05)
    c0 = count[0]
    t0 = time.perf_counter()
    caster.cast(origins, directions, 4.0)
    during = time.perf_counter() - t0
    c1 = count[0]
    time.sleep(during)
    c2 = count[0]
    stop[0] = True
    thread.join()
    # ~1: the spinner ran freely during the cast; a cast holding the GIL would starve it (~0).
    # On a busy machine the spinner also competes with other processes, hence the low threshold.
    ratio = (c1 - c0) / max(1, c2 - c1)
    return ratio > 0.1, ratio


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweeps", type=int, default=240, help="sweeps of 8192 rays per measurement")
    parser.add_argument("--rounds", type=int, default=5, help="measurement rounds (median and best are printed)")
    args = parser.parse_args()

    world = load_world("thesis-a")
    dirs = np.concatenate([hemisphere_directions(True), hemisphere_directions(False)])
    # sweeps alternate top/bottom hemispheres from the interior points, with a small yaw/roll
    rng = np.random.default_rng(0)
    batches = []
    for i in range(args.sweeps):
        p = POINTS_XYZ[i % len(POINTS_XYZ)] + rng.normal(0, 0.05, 3)
        d = dirs[(i % 2) * 8192 : (i % 2 + 1) * 8192]
        a = rng.normal(0, 0.05)
        c, s = np.cos(a), np.sin(a)
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        batches.append((p, np.ascontiguousarray(d @ rot.T)))
    n_rays = 8192 * len(batches)
    print(f"thesis-a: {len(world.faces)} triangles; {len(batches)} sweeps x 8192 rays = {n_rays / 1e6:.2f} M rays, 4 m max")
    with open("/proc/loadavg") as fh:  # the 2 cores are shared: a busy machine lowers the thread gain
        print(f"load average at start: {fh.read().split()[0]} (cores: {os.cpu_count()})")
    t0 = time.perf_counter()
    RayCaster(world.vertices, world.faces, threads=1)
    print(f"RayCaster build (BVH commit) : {1e3 * (time.perf_counter() - t0):.1f} ms")

    single = RayCaster(world.vertices, world.faces, threads=1)
    pooled = RayCaster(world.vertices, world.faces)
    hits = sum(int(np.isfinite(single.cast(p, d, 4.0)).sum()) for p, d in batches)
    # a sweep pair (16384 rays: top + bottom hemisphere at one instant) per call, as the simulator casts
    origins = [np.repeat(np.stack([batches[i][0], batches[i + 1][0]]), 8192, axis=0) for i in range(0, len(batches) - 1, 2)]
    directions = [np.concatenate([batches[i][1], batches[i + 1][1]]) for i in range(0, len(batches) - 1, 2)]
    n_pair = 16384 * len(origins)

    def per_sweep() -> float:
        t0 = time.perf_counter()
        for p, d in batches:
            single.cast(p, d, 4.0)
        return n_rays / (time.perf_counter() - t0)

    def pairs(caster: RayCaster) -> float:
        t0 = time.perf_counter()
        for o, d in zip(origins, directions):
            caster.cast(o, d, 4.0)
        return n_pair / (time.perf_counter() - t0)

    # the machine is shared: interleave the configurations over several rounds, report median and best
    group = 8  # 8 sweep pairs (131072 rays) per call: the thread hand-off is paid once per call
    big_origins = [np.concatenate(origins[i : i + group]) for i in range(0, len(origins), group)]
    big_directions = [np.concatenate(directions[i : i + group]) for i in range(0, len(directions), group)]

    def grouped(caster: RayCaster) -> float:
        t0 = time.perf_counter()
        for o, d in zip(big_origins, big_directions):
            caster.cast(o, d, 4.0)
        return sum(len(o) for o in big_origins) / (time.perf_counter() - t0)

    rates: dict[str, list[float]] = {"sweep": [], "one": [], "pool": [], "one8": [], "pool8": []}
    for _ in range(args.rounds):
        rates["sweep"].append(per_sweep())
        rates["one"].append(pairs(single))
        rates["pool"].append(pairs(pooled))
        rates["one8"].append(grouped(single))
        rates["pool8"].append(grouped(pooled))

    def fmt(key: str) -> str:
        r = np.array(rates[key]) / 1e6
        return f"median {np.median(r):6.2f}, best {r.max():6.2f} M rays/s"

    print(f"({hits / n_rays:.0%} of rays hit; {args.rounds} rounds)")
    print(f"one thread, 8192-ray calls   : {fmt('sweep')}")
    print(f"one thread, 16384-ray calls  : {fmt('one')}")
    ratio = np.median(np.array(rates["pool"]) / np.array(rates["one"]))
    print(f"{pooled.threads} threads (RayCaster default): {fmt('pool')}  (x{ratio:.2f} of one thread, median per round)")
    ratio8 = np.median(np.array(rates["pool8"]) / np.array(rates["one8"]))
    print(f"one thread, 131072-ray calls : {fmt('one8')}")
    print(f"{pooled.threads} threads, 131072-ray calls  : {fmt('pool8')}  (x{ratio8:.2f})")
    t_pool = n_pair / np.median(rates["pool"])

    big_o = np.concatenate(origins)
    big_d = np.concatenate(directions)
    released, ratio = gil_released(single, big_o, big_d)
    print(f"embreex releases the GIL     : {'yes' if released else 'no'} (Python thread ran at {ratio:.0%} of its free speed during a cast)")

    with ProcessPoolExecutor(max_workers=pooled.threads, initializer=_init_worker, initargs=(world.vertices, world.faces)) as ex:
        list(ex.map(_cast_batch, [(origins[0], directions[0])] * pooled.threads))  # warm-up
        t0 = time.perf_counter()
        list(ex.map(_cast_batch, zip(origins, directions), chunksize=4))
        t_proc = time.perf_counter() - t0
    print(f"{pooled.threads} processes, 16384-ray tasks: {n_pair / t_proc / 1e6:6.2f} M rays/s  (rays and ranges pickled both ways)")

    flight = 71e6
    print(f"71 M rays of the 144 s flight: {flight / (n_pair / t_pool):.1f} s of casting at the default median rate")


if __name__ == "__main__":
    main()
