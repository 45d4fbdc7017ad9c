"""Layout drawings: top and 3D views of the sensors with their field-of-view cones."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from tofslam.io.output import atomic_write_bytes
from tofslam.sensors.layout import Layout
from tofslam.sensors.vl53l1x import FOV_DEG


def cone_outline_base(sensor, length_m: float, half_angle_deg: float = FOV_DEG / 2, samples: int = 48) -> np.ndarray:
    """(samples, 3) rim of a sensor's cone of ``half_angle_deg`` at ``length_m`` along its axis (base_link)."""
    phi = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    t = np.tan(np.radians(half_angle_deg))
    rim_sensor = np.column_stack([np.ones_like(phi), t * np.cos(phi), t * np.sin(phi)])
    rim_sensor *= length_m / np.linalg.norm(rim_sensor, axis=1, keepdims=True)
    return rim_sensor @ sensor.rotation_base_sensor.T + sensor.position_base


def draw_layout(layout: Layout, path: Path, cone_length_m: float = 0.35, dpi: int = 110) -> None:
    """Write a PNG with a top view (x forward to the right, y left up the page) and a 3D view.

    Cones are drawn with the full 27 degree field of view; zone axes as thin lines.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=(12, 6))
    ax_top = fig.add_subplot(1, 2, 1)
    ax_3d = fig.add_subplot(1, 2, 2, projection="3d")
    cmap = plt.get_cmap("coolwarm")
    body = layout.body
    ax_top.add_patch(Circle((0, 0), body.radius_m, fill=False, ls="--", color="0.5", label="body envelope"))
    for s in layout.sensors:
        axis = s.axis_base
        elev = np.degrees(np.arcsin(np.clip(axis[2], -1, 1)))
        color = cmap(0.5 + elev / 180.0)
        rim = cone_outline_base(s, cone_length_m)
        apex = s.position_base
        # Top view: the convex outline of apex + rim projected on x-y.
        from scipy.spatial import ConvexHull

        pts2 = np.vstack([apex[None, :2], rim[:, :2]])
        try:
            hull = ConvexHull(pts2)
            ax_top.add_patch(Polygon(pts2[hull.vertices], closed=True, alpha=0.18, color=color, lw=0))
        except Exception:  # noqa: BLE001 - a cone seen end-on (straight up/down) is a circle
            ax_top.add_patch(Circle(apex[:2], np.linalg.norm(rim[:, :2] - apex[:2], axis=1).max(), alpha=0.12, color=color))
        ax_top.plot(*apex[:2], "o", color=color, ms=4)
        for z in s.mode.zones:
            d = s.rotation_base_sensor @ z.axis_sensor
            end = apex + cone_length_m * d
            ax_top.plot([apex[0], end[0]], [apex[1], end[1]], color=color, lw=0.4, alpha=0.6)
        tip = apex + (cone_length_m + 0.05) * axis
        ax_top.text(tip[0], tip[1], s.frame.removeprefix("tof_"), fontsize=6, ha="center", va="center")
        tris = [[apex, rim[i], rim[(i + 1) % len(rim)]] for i in range(len(rim))]
        ax_3d.add_collection3d(Poly3DCollection(tris, alpha=0.15, facecolor=color, edgecolor="none"))
        ax_3d.scatter(*apex, color=color, s=8)
    lim = body.radius_m + cone_length_m + 0.1
    ax_top.set_xlim(-lim, lim)
    ax_top.set_ylim(-lim, lim)
    ax_top.set_aspect("equal")
    ax_top.set_xlabel("x forward [m]")
    ax_top.set_ylabel("y left [m]")
    ax_top.grid(True, lw=0.3)
    ax_top.set_title("top view (colour: elevation, blue down / red up)")
    ax_3d.set_xlim(-lim, lim)
    ax_3d.set_ylim(-lim, lim)
    ax_3d.set_zlim(-lim, lim)
    ax_3d.set_box_aspect((1, 1, 1))
    ax_3d.set_xlabel("x [m]")
    ax_3d.set_ylabel("y [m]")
    ax_3d.set_zlabel("z [m]")
    ax_3d.set_title("3D view, 27 degree fields of view")
    modes = sorted({s.mode.name or "custom" for s in layout.sensors})
    fig.suptitle(
        f"{layout.name}: {len(layout.sensors)} sensors, {layout.zone_count} zones, mode {', '.join(modes)}"
        + (f"  ({len(layout.warnings)} overlap warnings)" if layout.warnings else "")
    )
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    atomic_write_bytes(Path(path), buf.getvalue())
