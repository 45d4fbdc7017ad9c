"""Exact distance from points to the nearest triangle of a mesh.

trimesh.proximity needs rtree (not a dependency) and loops in Python per point; here the exact
point-triangle distance (Ericson, Real-Time Collision Detection, 5.1.5) runs in numba over a
short candidate list per point. Candidates come from a KD-tree of triangle centroids of a
finely subdivided copy of the mesh (same surface, so the same distances): a point whose nearest
vertex is ``u`` away can only be nearer to triangles whose centroid lies within
``u + r_max`` (``r_max`` the largest centroid-to-corner radius), so the search is exact.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.spatial import cKDTree

SUBDIVIDE_EDGE_M = 0.5  # edge length of the search copy: short edges keep candidate lists short


@numba.njit(cache=True, inline="always")
def _dist2_point_triangle(px, py, pz, tri):
    ax, ay, az = tri[0, 0], tri[0, 1], tri[0, 2]
    bx, by, bz = tri[1, 0], tri[1, 1], tri[1, 2]
    cx, cy, cz = tri[2, 0], tri[2, 1], tri[2, 2]
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        qx, qy, qz = ax, ay, az
    else:
        bpx, bpy, bpz = px - bx, py - by, pz - bz
        d3 = abx * bpx + aby * bpy + abz * bpz
        d4 = acx * bpx + acy * bpy + acz * bpz
        if d3 >= 0.0 and d4 <= d3:
            qx, qy, qz = bx, by, bz
        else:
            vc = d1 * d4 - d3 * d2
            if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
                v = d1 / (d1 - d3)
                qx, qy, qz = ax + v * abx, ay + v * aby, az + v * abz
            else:
                cpx, cpy, cpz = px - cx, py - cy, pz - cz
                d5 = abx * cpx + aby * cpy + abz * cpz
                d6 = acx * cpx + acy * cpy + acz * cpz
                if d6 >= 0.0 and d5 <= d6:
                    qx, qy, qz = cx, cy, cz
                else:
                    vb = d5 * d2 - d1 * d6
                    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
                        w = d2 / (d2 - d6)
                        qx, qy, qz = ax + w * acx, ay + w * acy, az + w * acz
                    else:
                        va = d3 * d6 - d5 * d4
                        if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
                            w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
                            qx, qy, qz = bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz)
                        else:
                            denom = 1.0 / (va + vb + vc)
                            v = vb * denom
                            w = vc * denom
                            qx = ax + abx * v + acx * w
                            qy = ay + aby * v + acy * w
                            qz = az + abz * v + acz * w
    dx, dy, dz = px - qx, py - qy, pz - qz
    return dx * dx + dy * dy + dz * dz


@numba.njit(cache=True)
def _min_distance(points, triangles, ptr, idx, upper2):
    n = points.shape[0]
    out = np.empty(n)
    for i in range(n):
        best = upper2[i]
        for j in range(ptr[i], ptr[i + 1]):
            d2 = _dist2_point_triangle(points[i, 0], points[i, 1], points[i, 2], triangles[idx[j]])
            if d2 < best:
                best = d2
        out[i] = np.sqrt(best)
    return out


def dist_point_triangles(points_xyz: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Brute force: (N,) distance from each point to the nearest of (F, 3, 3) triangles."""
    points = np.ascontiguousarray(points_xyz, dtype=np.float64).reshape(-1, 3)
    tris = np.ascontiguousarray(triangles, dtype=np.float64)
    n = len(points)
    ptr = np.arange(n + 1, dtype=np.int64) * len(tris)
    idx = np.tile(np.arange(len(tris), dtype=np.int64), n)
    return _min_distance(points, tris, ptr, idx, np.full(n, np.inf))


class SurfaceDistance:
    """Nearest-surface distance queries against a fixed mesh.

    Args:
        vertices: (V, 3) float64, metres.
        faces: (F, 3) int vertex indices.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        import trimesh

        v, f = trimesh.remesh.subdivide_to_size(np.asarray(vertices, float), np.asarray(faces, np.int64), SUBDIVIDE_EDGE_M, max_iter=20)
        self._triangles = np.ascontiguousarray(v[f], dtype=np.float64)  # (F, 3, 3)
        centroids = self._triangles.mean(axis=1)
        self._r_max = float(np.linalg.norm(self._triangles - centroids[:, None, :], axis=2).max())
        self._centroids = cKDTree(centroids)
        self._vertices = cKDTree(v)

    def __call__(self, points_xyz: np.ndarray) -> np.ndarray:
        """(N,) float64 distance in metres from each of (N, 3) points to the nearest surface."""
        points = np.ascontiguousarray(points_xyz, dtype=np.float64).reshape(-1, 3)
        if len(points) == 0:
            return np.zeros(0)
        upper, _ = self._vertices.query(points)  # a vertex lies on the surface: an upper bound
        lists = self._centroids.query_ball_point(points, upper + self._r_max + 1e-9, return_sorted=False)
        counts = np.fromiter((len(c) for c in lists), dtype=np.int64, count=len(points))
        ptr = np.concatenate([[0], np.cumsum(counts)])
        idx = np.fromiter((j for c in lists for j in c), dtype=np.int64, count=int(ptr[-1]))
        return _min_distance(points, self._triangles, ptr, idx, upper**2)
