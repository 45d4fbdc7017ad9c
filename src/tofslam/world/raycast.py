"""Ray casting into a triangle mesh with Embree (through embreex, no trimesh wrapper in between).

Measured on this machine (benchmarks/bench_raycast.py): embreex releases the GIL inside
``EmbreeScene.run`` (a pure-Python thread keeps running at full speed during a cast and two
threads cast close to twice as many rays per second as one), so :class:`RayCaster` splits a
large batch over a small thread pool. A RayCaster pickles as its vertices and faces and is
rebuilt in the receiving process (the scene build takes milliseconds), so process pools work
too.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

# Below this many rays a batch is cast on the calling thread: the pool's hand-off costs more.
MIN_RAYS_PER_THREAD = 4096


def default_threads() -> int:
    """Threads a caster uses by default: the CPUs this process may run on, at most 2."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - non-Linux
        n = os.cpu_count() or 1
    return max(1, min(2, n))


class RayCaster:
    """First-hit ranges of rays against a static triangle mesh (Embree BVH).

    Args:
        vertices: (V, 3) float, metres.
        faces: (F, 3) int vertex indices.
        threads: threads a large batch is split over; default :func:`default_threads`.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, threads: int | None = None):
        from embreex import mesh_construction, rtcore_scene

        self._vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        self._faces = np.ascontiguousarray(faces, dtype=np.int32)
        if self._vertices.ndim != 2 or self._vertices.shape[1] != 3 or self._faces.ndim != 2 or self._faces.shape[1] != 3:
            raise ValueError("vertices must be (V, 3) and faces (F, 3)")
        if len(self._faces) == 0:
            raise ValueError("the mesh has no triangles")
        self.threads = default_threads() if threads is None else max(1, int(threads))
        self._scene = rtcore_scene.EmbreeScene()
        mesh_construction.TriangleMesh(self._scene, self._vertices.astype(np.float32), self._faces)
        # Commit (build the BVH) now rather than inside the first timed cast.
        probe = np.zeros((1, 3), dtype=np.float32)
        self._scene.run(probe, np.array([[0.0, 0.0, 1.0]], dtype=np.float32), dists=1.0, query="DISTANCE")
        self._pool: ThreadPoolExecutor | None = None
        self._lock = threading.Lock()

    @property
    def vertices(self) -> np.ndarray:
        return self._vertices

    @property
    def faces(self) -> np.ndarray:
        return self._faces

    def __reduce__(self):
        return (RayCaster, (self._vertices, self._faces, self.threads))

    def __del__(self):
        pool = getattr(self, "_pool", None)
        if pool is not None:
            pool.shutdown(wait=False)

    def _executor(self) -> ThreadPoolExecutor:
        with self._lock:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(max_workers=self.threads - 1, thread_name_prefix="raycast")
            return self._pool

    def cast(self, origins_xyz: np.ndarray, directions_xyz: np.ndarray, max_range_m: float) -> np.ndarray:
        """Range to the first surface along each ray.

        Args:
            origins_xyz: (N, 3) or (3,) ray origins, metres (one origin for all rays).
            directions_xyz: (N, 3) unit directions (not normalised here; a non-unit direction
                scales the returned value, which is then in units of that direction's length).
            max_range_m: hits at this range or farther count as no return.

        Returns:
            (N,) float32 ranges in metres, +inf where nothing is hit within ``max_range_m``.
        """
        directions = np.ascontiguousarray(directions_xyz, dtype=np.float32)
        if directions.ndim == 1:
            directions = directions[None, :]
        n = len(directions)
        origins = np.asarray(origins_xyz, dtype=np.float32)
        if origins.ndim == 1:
            origins = np.broadcast_to(origins, (n, 3))
        origins = np.ascontiguousarray(origins)
        if origins.shape != (n, 3) or directions.shape[1] != 3:
            raise ValueError(f"origins {origins.shape} and directions {directions.shape} must be (N, 3)")
        limit = np.float32(max_range_m)
        if not limit > 0:
            raise ValueError(f"max_range_m must be positive, got {max_range_m}")
        ranges = np.full(n, limit, dtype=np.float32)  # embreex writes hit distances into it in place
        chunks = min(self.threads, n // MIN_RAYS_PER_THREAD)
        if chunks <= 1:
            self._scene.run(origins, directions, dists=ranges, query="DISTANCE")
        else:
            bounds = np.linspace(0, n, chunks + 1).astype(int)

            def work(i: int) -> None:
                s = slice(bounds[i], bounds[i + 1])
                # slices of C-contiguous (N,3)/(N,) arrays are contiguous views: written in place
                self._scene.run(origins[s], directions[s], dists=ranges[s], query="DISTANCE")

            # the calling thread casts the first chunk itself: one hand-off fewer per call
            futures = [self._executor().submit(work, i) for i in range(1, chunks)]
            work(0)
            for future in futures:
                future.result()
        ranges[ranges >= limit] = np.inf
        return ranges

    def hits(self, origins_xyz: np.ndarray, directions_xyz: np.ndarray, max_range_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Range and triangle index of the first hit (single thread).

        Returns:
            ranges (N,) float32 (+inf: no hit) and face index (N,) int64 (-1: no hit).
        """
        directions = np.ascontiguousarray(np.atleast_2d(directions_xyz), dtype=np.float32)
        n = len(directions)
        origins = np.ascontiguousarray(np.broadcast_to(np.asarray(origins_xyz, dtype=np.float32), (n, 3)))
        limit = np.float32(max_range_m)
        out = self._scene.run(origins, directions, dists=np.full(n, limit, dtype=np.float32), query="DISTANCE", output=1)
        prim = out["primID"].astype(np.int64)
        miss = (prim < 0) | (prim >= len(self._faces))
        prim[miss] = -1
        ranges = out["tfar"].astype(np.float32)
        ranges[miss] = np.inf
        return ranges, prim
