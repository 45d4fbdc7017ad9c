"""The thesis-style figures (Figs. 4.13-4.47): estimate over ground truth, error over time, map.

Every figure is drawn with matplotlib's Agg backend and written under a temporary name, then
renamed into place.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from tofslam.evaluate.mapview import occupancy_display
from tofslam.io.output import save_figure

if TYPE_CHECKING:
    from tofslam.io.maps import OccupancyMap

_GT_STYLE = dict(color="0.2", lw=1.6, label="ground truth")
_EST_STYLE = dict(color="tab:red", lw=1.1, label="estimate")


def _figure(nrows: int = 1, ncols: int = 1, size=(8.0, 6.0)):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, ncols, figsize=size, squeeze=False)
    return fig, axes


def save_png(fig, path: Path, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path`` atomically and close it."""
    return save_figure(fig, path, dpi=dpi, bbox_inches="tight")


def _mark_start(ax, xy: np.ndarray) -> None:
    ax.plot(xy[0, 0], xy[0, 1], "o", color="tab:green", ms=6, label="start", zorder=5)


def plot_trajectories(path: Path, gt_xyz: np.ndarray, est_xyz: np.ndarray, dim: str, title: str) -> Path:
    """Top view (and in 3D a side view, x-z) of the compensated estimate over the ground truth.

    Args:
        gt_xyz: (N, 3) ground truth at the estimate's stamps, metres.
        est_xyz: (N, 3) offset-compensated estimate, metres (same frame).
    """
    ncols = 2 if dim == "3d" else 1
    fig, axes = _figure(1, ncols, size=(7.5 * ncols, 6.5))
    ax = axes[0, 0]
    ax.plot(gt_xyz[:, 0], gt_xyz[:, 1], **_GT_STYLE)
    ax.plot(est_xyz[:, 0], est_xyz[:, 1], **_EST_STYLE)
    _mark_start(ax, gt_xyz)
    ax.set(xlabel="x [m]", ylabel="y [m]", title=f"{title}: top view")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    if dim == "3d":
        ax = axes[0, 1]
        ax.plot(gt_xyz[:, 0], gt_xyz[:, 2], **_GT_STYLE)
        ax.plot(est_xyz[:, 0], est_xyz[:, 2], **_EST_STYLE)
        ax.set(xlabel="x [m]", ylabel="z [m]", title=f"{title}: side view")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    return save_png(fig, path)


@dataclass(frozen=True)
class ErrorBands:
    """Horizontal threshold lines and shaded stretches for the error plot."""

    thresholds_m: dict[str, float]
    shaded_s: Sequence[tuple[float, float]]


def plot_errors(
    path: Path, t_s: np.ndarray, errors_xyz: np.ndarray, error_norm: np.ndarray, dim: str, bands: ErrorBands, title: str
) -> Path:
    """Error per axis over time (top) and the position error norm with the health thresholds (bottom).

    Args:
        t_s: (N,) seconds since the ground truth's start.
        errors_xyz: (N, 3) compensated estimate minus ground truth, metres.
        error_norm: (N,) the health error series, metres.
    """
    axes_names = ("x", "y", "z")[: 3 if dim == "3d" else 2]
    fig, axes = _figure(2, 1, size=(9.0, 6.5))
    ax = axes[0, 0]
    for k, name in enumerate(axes_names):
        ax.plot(t_s, errors_xyz[:, k], lw=1.0, label=f"error {name}")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set(ylabel="error [m]", title=f"{title}: error per axis (after offset compensation)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8, ncol=3)
    ax = axes[1, 0]
    ax.plot(t_s, error_norm, color="k", lw=1.0, label="position error")
    for (label, value), color in zip(bands.thresholds_m.items(), ("tab:green", "tab:orange", "tab:red")):
        ax.axhline(value, color=color, ls="--", lw=0.8, label=f"{label} {value:g} m")
    for a, b in bands.shaded_s:
        ax.axvspan(a, b, color="tab:red", alpha=0.15)
    ax.set(xlabel="time [s]", ylabel="error [m]")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return save_png(fig, path)


def plot_map(
    path: Path,
    est_xyz: np.ndarray,
    gt_xyz_est_frame: np.ndarray,
    map_image: OccupancyMap | None,
    map_points: np.ndarray | None,
    title: str,
) -> Path:
    """The SLAM map with the estimated and true trajectories on it, in the SLAM map frame.

    Args:
        est_xyz: (N, 3) estimate as SLAM reported it (its map's frame).
        gt_xyz_est_frame: (N, 3) ground truth carried into that frame by the inverse offset compensation.
        map_image: a 2D occupancy map, or None.
        map_points: (M, 3) a 3D point map (drawn from above, coloured by height), or None.
    """
    fig, axes = _figure(1, 1, size=(8.0, 7.0))
    ax = axes[0, 0]
    if map_image is not None:
        ax.imshow(
            occupancy_display(map_image.probability), cmap="gray", vmin=0.0, vmax=1.0,
            extent=map_image.extent_xy, origin="lower", interpolation="nearest",
        )
    if map_points is not None and len(map_points):
        size = float(np.clip(2.0e4 / len(map_points), 0.3, 4.0))  # sparse maps need bigger dots to show
        sc = ax.scatter(map_points[:, 0], map_points[:, 1], c=map_points[:, 2], s=size, cmap="viridis", alpha=0.6, linewidths=0)
        fig.colorbar(sc, ax=ax, label="map point z [m]", shrink=0.7)
    ax.plot(gt_xyz_est_frame[:, 0], gt_xyz_est_frame[:, 1], color="tab:blue", lw=1.4, label="ground truth")
    ax.plot(est_xyz[:, 0], est_xyz[:, 1], color="tab:red", lw=1.1, label="estimate")
    _mark_start(ax, est_xyz)
    has_map = map_image is not None or (map_points is not None and len(map_points) > 0)
    what = "map with trajectories" if has_map else "trajectories (no map in the run folder)"
    ax.set(xlabel="x [m]", ylabel="y [m]", title=f"{title}: {what}, SLAM frame")
    ax.set_aspect("equal", adjustable="datalim")
    if not has_map:
        ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return save_png(fig, path)


@dataclass(frozen=True)
class OverlayRun:
    """One run in the comparison overlay."""

    name: str
    t_s: np.ndarray
    estimate_xyz: np.ndarray
    ground_truth_xyz: np.ndarray
    error_m: np.ndarray


def plot_overlay(path: Path, runs: Sequence[OverlayRun], title: str = "comparison") -> Path:
    """All runs' compensated estimates over the ground truth (top view) and their errors over time."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import colormaps

    fig, axes = _figure(1, 2, size=(15.0, 6.5))
    ax_top, ax_err = axes[0, 0], axes[0, 1]
    colors = colormaps["tab10"]
    drawn_gt: list[np.ndarray] = []
    for run in runs:
        if not any(g.shape == run.ground_truth_xyz.shape and np.allclose(g, run.ground_truth_xyz) for g in drawn_gt):
            ax_top.plot(run.ground_truth_xyz[:, 0], run.ground_truth_xyz[:, 1], color="0.2", lw=1.8,
                        label="ground truth" if not drawn_gt else None)
            drawn_gt.append(run.ground_truth_xyz)
    for i, run in enumerate(runs):
        c = colors(i % 10)
        ax_top.plot(run.estimate_xyz[:, 0], run.estimate_xyz[:, 1], color=c, lw=1.0, label=run.name)
        ax_err.plot(run.t_s, run.error_m, color=c, lw=1.0, label=run.name)
    ax_top.set(xlabel="x [m]", ylabel="y [m]", title=f"{title}: top view (offset-compensated)")
    ax_top.set_aspect("equal", adjustable="datalim")
    ax_top.grid(alpha=0.3)
    ax_top.legend(loc="best", fontsize=8)
    ax_err.set(xlabel="time [s]", ylabel="position error [m]", title="position error over time")
    ax_err.set_ylim(bottom=0.0)
    ax_err.grid(alpha=0.3)
    ax_err.legend(loc="best", fontsize=8)
    return save_png(fig, path)
