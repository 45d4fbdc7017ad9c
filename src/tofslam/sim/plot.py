"""Top view of a flight on the world's plan (trajectory.png in the recording folder)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tofslam.io.output import save_figure
from tofslam.sim.flight import FlightLog
from tofslam.sim.mission import Mission


def plan_segments(vertices: np.ndarray, faces: np.ndarray, z_m: float) -> np.ndarray:
    """(K, 2, 2) line segments where the mesh crosses the horizontal plane at ``z_m``."""
    import trimesh

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    lines = trimesh.intersections.mesh_plane(mesh, plane_normal=[0, 0, 1], plane_origin=[0, 0, z_m])
    return np.asarray(lines)[:, :, :2] if len(lines) else np.zeros((0, 2, 2))


def plot_trajectory(path: Path, world, log: FlightLog, mission: Mission, title: str = "") -> None:
    """Write a PNG: walls cut at the median flight height, the flown path coloured by speed,
    and the numbered waypoints. Written under a temporary name and renamed."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure  # no pyplot: no global state, safe off the main thread

    pos = log.positions_xyz
    z_cut = float(np.median(pos[:, 2]))
    segs = plan_segments(world.vertices, world.faces, z_cut)
    speed = np.linalg.norm(log.velocities_xyz, axis=1)
    step = max(1, len(pos) // 5000)
    fig = Figure(figsize=(9, 7), dpi=110)
    ax = fig.subplots()
    if len(segs):
        ax.add_collection(LineCollection(segs, colors="0.25", linewidths=0.8))
    pts = pos[::step, :2]
    track = LineCollection(np.stack([pts[:-1], pts[1:]], axis=1), cmap="viridis", linewidths=1.6)
    track.set_array(speed[::step][:-1])
    ax.add_collection(track)
    fig.colorbar(track, ax=ax, label="speed [m/s]", shrink=0.8)
    wp = mission.positions_xyz
    ax.plot(wp[:, 0], wp[:, 1], "o", ms=3, color="tab:red", label="waypoints")
    for i, (x, y) in enumerate(wp[:, :2]):
        ax.annotate(str(i + 1), (x, y), fontsize=6, color="tab:red", xytext=(2, 2), textcoords="offset points")
    ax.plot(*pos[0, :2], "s", color="tab:orange", ms=7, label="start")
    lo, hi = world.bounds[0], world.bounds[1]
    ax.set_xlim(lo[0] - 0.5, hi[0] + 0.5)
    ax.set_ylim(lo[1] - 0.5, hi[1] + 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{title}\nwalls cut at z = {z_cut:.2f} m", fontsize=9)
    ax.legend(loc="upper left", fontsize=7)
    ax.grid(alpha=0.2)
    save_figure(fig, Path(path), bbox_inches="tight")
