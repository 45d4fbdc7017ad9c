"""Top-down plan drawings of a world: a horizontal section per floor at flight height."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tofslam.world.world import World


def section_segments(world: World, z_m: float) -> np.ndarray:
    """Line segments where the plane z = ``z_m`` cuts the mesh: (K, 2, 2) xy, metres."""
    import trimesh

    mesh = trimesh.Trimesh(world.vertices, world.faces, process=False)
    lines = trimesh.intersections.mesh_plane(mesh, plane_normal=[0.0, 0.0, 1.0], plane_origin=[0.0, 0.0, z_m])
    return np.asarray(lines, dtype=float).reshape(-1, 2, 3)[:, :, :2]


def draw_plan(world: World, out: Path, height_m: float = 1.2) -> list[float]:
    """Write a PNG with one top-down subplot per floor, cut at ``height_m`` above each floor.

    Solids cut by the plane are filled dark, the mesh section is drawn on top (so bare meshes
    show their walls too); windows open at that height are drawn light blue, doors orange,
    stairs as their step outlines with the step number, on a 1 m grid.

    Args:
        world: the world to draw.
        out: PNG path (written under a temporary name, then renamed).
        height_m: section height above each floor surface, metres.

    Returns:
        The section heights (map z, metres), one per floor.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Polygon as PolygonPatch
    from matplotlib.ticker import MultipleLocator

    floors = world.floors
    n = len(floors)
    lo, hi = world.bounds
    span = hi[:2] - lo[:2]
    width = 7.0 if n == 1 else 6.0
    fig_h = width * max(span[1], 1e-3) / max(span[0], 1e-3) + 1.0
    fig, axes = plt.subplots(1, n, figsize=(width * n, min(max(fig_h, 3.0), 12.0)), squeeze=False)
    heights = []
    b = world.building
    for k, (ax, floor) in enumerate(zip(axes[0], floors)):
        z = floor.z_floor_m + height_m
        heights.append(z)
        if b is not None:
            for solid in b.solids:
                if solid.z_min_m <= z <= solid.z_max_m and solid.kind != "slab":
                    rings = [solid.outline.exterior] + list(solid.outline.interiors)
                    for ring in rings[:1]:
                        ax.add_patch(PolygonPatch(np.asarray(ring.coords), closed=True, facecolor="0.25", edgecolor="none", zorder=2))
            for solid in b.solids:
                if solid.kind == "slab" and solid.floor == k:
                    for hole in solid.outline.interiors:  # stairwells and other slab openings
                        ax.plot(*np.asarray(hole.coords).T, color="#7a5c1e", lw=1.0, ls="--", zorder=3)
            for fk, outlines in b.stairs:
                if fk != k:
                    continue
                for s, outline in enumerate(outlines):
                    xy = np.asarray(outline.exterior.coords)
                    ax.add_patch(PolygonPatch(xy, closed=True, facecolor="#d9c9a3", edgecolor="#7a5c1e", lw=0.6, zorder=3))
                    if s % 5 == 0 or s == len(outlines) - 1:
                        c = outline.centroid
                        ax.text(c.x, c.y, str(s + 1), fontsize=5, ha="center", va="center", color="#4a3810", zorder=4)
            for op in b.openings:
                if op.floor != k:
                    continue
                seg = [op.p0_xy, op.p1_xy]
                if op.kind == "window":
                    open_here = op.z_min_m <= z <= op.z_max_m
                    ax.plot(*np.transpose(seg), color="#3b9be0" if open_here else "#a9cfee", lw=3, solid_capstyle="butt", zorder=5)
                else:
                    ax.plot(*np.transpose(seg), color="#f08c00", lw=2, ls=(0, (2, 1)), zorder=5)
        segs = section_segments(world, z)
        ax.add_collection(LineCollection(segs, colors="black", linewidths=0.8, zorder=6))
        ax.set_xlim(lo[0] - 0.5, hi[0] + 0.5)
        ax.set_ylim(lo[1] - 0.5, hi[1] + 0.5)
        ax.set_aspect("equal")
        ax.xaxis.set_major_locator(MultipleLocator(2.0))
        ax.yaxis.set_major_locator(MultipleLocator(2.0))
        ax.xaxis.set_minor_locator(MultipleLocator(1.0))
        ax.yaxis.set_minor_locator(MultipleLocator(1.0))
        ax.grid(which="major", color="0.75", lw=0.6)
        ax.grid(which="minor", color="0.9", lw=0.4)
        ax.set_axisbelow(True)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{world.name}: floor '{floor.name}' cut at z = {z:.2f} m")
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Patch(facecolor="0.25", label="solid cut at this height"), Line2D([], [], color="black", lw=0.8, label="mesh section")]
    if b is not None:
        kinds = {op.kind for op in b.openings}
        if "window" in kinds:
            handles.append(Line2D([], [], color="#3b9be0", lw=3, label="window (pale: closed at this height)"))
        if "door" in kinds:
            handles.append(Line2D([], [], color="#f08c00", lw=2, ls=(0, (2, 1)), label="door"))
        if b.stairs:
            handles.append(Patch(facecolor="#d9c9a3", edgecolor="#7a5c1e", label="stairs (step numbers)"))
        if any(s.kind == "slab" and s.outline.interiors for s in b.solids):
            handles.append(Line2D([], [], color="#7a5c1e", lw=1, ls="--", label="slab opening"))
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 3 * n), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.04 * (1 + (len(handles) > 3 * n)), 1, 1))
    from tofslam.io.output import save_figure

    save_figure(fig, Path(out), dpi=150)
    return heights
