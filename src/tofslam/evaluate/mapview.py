"""Reading a run's map for display under the trajectories.

2D maps are ROS map_server / nav2 files (``map.yaml`` + PGM), read with
:func:`tofslam.io.maps.read_occupancy_map`; 3D maps are PLY point clouds, read through trimesh.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tofslam.errors import EvaluationError


def occupancy_display(probability: np.ndarray) -> np.ndarray:
    """(H, W) occupancy probability (NaN unknown) -> grey levels in [0, 1]: free white, occupied
    black, unknown light grey (map_server's 205/255)."""
    p = np.asarray(probability, dtype=np.float64)
    return np.where(np.isnan(p), 205.0 / 255.0, 1.0 - p)


def read_point_map(ply_path: Path, max_points: int = 200_000) -> np.ndarray:
    """(N, 3) float64 points of a PLY map, thinned by a fixed stride to at most ``max_points``.

    Raises:
        EvaluationError: the file cannot be read as a point cloud or mesh.
    """
    import trimesh

    ply_path = Path(ply_path)
    try:
        geom = trimesh.load(ply_path, process=False)
    except Exception as exc:  # noqa: BLE001 - trimesh raises assorted errors on bad files
        raise EvaluationError(f"{ply_path}: cannot read PLY map ({type(exc).__name__}: {exc})") from None
    pts = np.asarray(getattr(geom, "vertices", np.zeros((0, 3))), dtype=np.float64).reshape(-1, 3)
    stride = max(1, int(np.ceil(len(pts) / max_points)))
    return pts[::stride]
