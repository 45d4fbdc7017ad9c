"""Compile the SLAM's numba kernels in a child process when their on-disk cache is cold.

The kernels are compiled on their first call and cached on disk (``cache=True``), so only the
first run on a machine, or the first after the package changed, compiles them. A process that
compiles keeps what LLVM built for every kernel: the dense recording's run peaked at 512 MB
with a cold cache against 366 MB with a warm one (the 8 x 3x3 row 458 against 302 MB), over
the issue's 500 MB. So a command that runs the SLAM first asks :func:`ensure_compiled`: when a
family's kernels are not all cached for this machine, a spawned child flies a short synthetic
flight of that family (:mod:`tofslam.slam.synthetic`), whose compiled kernels land in the
cache, and exits; the run itself then loads them from disk.

What a family's run compiled is listed, after the child's flight, in a small JSON file beside
numba's cache files (``tofslam-kernels-<family>.json``); a family is warm when every kernel
listed there has a cache entry for this CPU whose source stamp is current (numba's own index).
numba has no public API for that check, so it reads the cache index through numba's cache
classes and, if they change shape, treats the cache as warm (the run then compiles in place, as
before) rather than fail.
"""

from __future__ import annotations

import importlib
import json
import multiprocessing
import os
from pathlib import Path

from tofslam.slam.config import FAMILY_OVERRIDES

# The modules whose kernels a SLAM run calls (the sensor emulation's and the simulator's are
# compiled by those stages).
SLAM_KERNEL_MODULES = (
    "tofslam.slam.matching",
    "tofslam.slam.grid",
    "tofslam.slam.ins",
    "tofslam.slam.imu",
    "tofslam.slam.branch_and_bound",
    "tofslam.slam.pose_graph",
)
FAMILIES = tuple(FAMILY_OVERRIDES)  # the sensor-mode families, each with its warm flight below
WARM_FLIGHT_S = 30.0  # long enough to finish submaps and close loops, so those kernels compile too
# Every scan starts with the correlative search and every node is searched against the finished
# submaps, so the kernels a clean synthetic flight would not need compile too.
WARM_CONFIG = {"correlative": {"mode": "always"}, "loop_closure": {"sampling_ratio": 1.0}}


def slam_kernels() -> dict[str, object]:
    """The cached numba dispatchers of the SLAM's modules, by ``module.name``."""
    from numba.core.registry import CPUDispatcher

    out = {}
    for mod_name in SLAM_KERNEL_MODULES:
        mod = importlib.import_module(mod_name)
        for name, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and getattr(obj, "_cache", None) is not None:
                out[f"{mod_name}.{name}"] = obj
    return out


def _cached_here(dispatcher) -> bool:
    """Whether numba's on-disk index holds a current entry for this CPU (numba's own test of freshness)."""
    magic = dispatcher.targetctx.codegen().magic_tuple()
    index = dispatcher._cache._cache_file._load_index()  # empty when missing, stale or of another numba
    return any(key[1] == magic for key in index)


def _record_path(family: str, kernels: dict[str, object]) -> Path:
    first = kernels[sorted(kernels)[0]]
    return Path(first._cache._cache_path) / f"tofslam-kernels-{family}.json"


def is_warm(family: str) -> bool:
    """True when every kernel a run of ``family`` compiled last time is cached for this CPU."""
    try:
        kernels = slam_kernels()
        path = _record_path(family, kernels)
        if not path.is_file():
            return False
        names = json.loads(path.read_text())
        return all(name in kernels and _cached_here(kernels[name]) for name in names)
    except (OSError, ValueError, AttributeError, TypeError, IndexError, KeyError):
        # numba's cache classes changed shape, or the record is unreadable: compile in place.
        return True


def warm_flight(family: str):
    """A short synthetic flight of ``family``'s sensors (8 x 3x3 ring, 13 x 2x2 ring, dense LIDAR pair)."""
    from tofslam.slam.synthetic import box_world, loop_path, make_dense_flight, synthetic_loop_flight

    if family == "multizone":
        return synthetic_loop_flight(WARM_FLIGHT_S)
    if family == "sparse":
        return synthetic_loop_flight(WARM_FLIGHT_S, n_sensors=13, zones_per_side=2, cycle_s=1.0 / 30.0, reach_m=4.0)
    if family == "dense":
        # Three laps, so its submaps (60 inserted sweeps) finish; a coarse ray pattern, so the
        # flight stays small (the kernels do not depend on the ray count).
        t, xyz, yaw = loop_path(WARM_FLIGHT_S, 100.0, laps=3.0)
        return make_dense_flight(box_world(), t, xyz, yaw, rings=16, azimuths=64)
    raise ValueError(f"family '{family}': expected one of {FAMILIES}")


def _compile_family(family: str) -> None:
    """Child process: run the SLAM on the family's warm flight, then list the kernels it compiled."""
    from tofslam.threads import one_blas_thread

    one_blas_thread()
    from tofslam.config import atomic_write_text
    from tofslam.slam import run_slam

    run_slam(warm_flight(family), config={"family": family, **WARM_CONFIG}, evaluate_ground_truth=False)
    kernels = slam_kernels()
    used = sorted(name for name, d in kernels.items() if d.signatures)
    atomic_write_text(_record_path(family, kernels), json.dumps(used))


def ensure_compiled(family: str) -> bool:
    """Compile ``family``'s kernels in a spawned child if the cache is cold; True if it did.

    Set ``TOFSLAM_COMPILE_IN_PLACE=1`` to skip the child (the run compiles what it needs itself).
    """
    if family not in FAMILIES:
        raise ValueError(f"family '{family}': expected one of {FAMILIES}")
    if os.environ.get("TOFSLAM_COMPILE_IN_PLACE") == "1" or os.environ.get("NUMBA_DISABLE_JIT") == "1" or is_warm(family):
        return False
    proc = multiprocessing.get_context("spawn").Process(target=_compile_family, args=(family,), name=f"tofslam-compile-{family}")
    proc.start()
    proc.join()
    # A failed child leaves the cache as it was: the run compiles in place, as without the child.
    return proc.exitcode == 0
