"""Live view of a SLAM run in rerun (https://rerun.io): scans, trajectory, submaps, quality.

``tofslam slam REC --out RUN --live spawn`` opens the rerun viewer and streams the run into it;
``--live FILE.rrd`` saves the same stream to a file (open it later with ``rerun FILE.rrd``);
``--live rerun+http://HOST:PORT/proxy`` sends it to a viewer already running elsewhere.

Entities (all in the SLAM's map frame, metres, on the ``time`` timeline = seconds since the
first node):

* ``map/scan``: the hits of the newest scan at its global pose (red when the node is flagged
  low quality, green otherwise);
* ``map/pose``: the drone's position and heading (an arrow);
* ``map/trajectory``: the global trajectory so far (re-drawn after every pose-graph optimization);
* ``map/submap``: occupied cells of the active submap, every ``submap_every`` nodes;
* ``map/final``: the final map's occupied cells and trajectory at the end;
* ``quality/score``, ``quality/degeneracy``: per-node match score and min/max information ratio;
* ``log``: one text line per low-quality node with its flags.

rerun-sdk is an optional dependency (``pip install 'tofslam[live]'``); without it, asking for a
live view is a clear error before any work is done.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from tofslam.errors import SlamError

if TYPE_CHECKING:
    from tofslam.slam.local_builder import Node
    from tofslam.slam.slam2d import Slam2D, SlamOutput

OCCUPIED = 0.65
"""Cells above this probability are drawn as occupied."""


def _import_rerun():
    try:
        import rerun as rr
    except ImportError:
        raise SlamError("--live needs the rerun SDK: pip install 'tofslam[live]' (or pip install rerun-sdk)") from None
    return rr


def _occupied_cells(prob: np.ndarray, origin_xy: np.ndarray, resolution_m: float) -> np.ndarray:
    """(K, 2) centres of the cells above :data:`OCCUPIED` (grid convention of :mod:`tofslam.slam.grid`)."""
    r, c = np.nonzero(prob > OCCUPIED)
    return origin_xy + (np.column_stack([c, r]) + 0.5) * resolution_m


def check_live_target(target: str) -> None:
    """Raise a one-line SlamError for a target that is neither spawn, a .rrd path nor a rerun URL."""
    if target == "spawn" or target.startswith(("rerun://", "rerun+http://", "rerun+https://")):
        return
    p = Path(target)
    if p.suffix != ".rrd":
        raise SlamError(f"--live {target}: expected 'spawn', a FILE.rrd to save, or a rerun+http:// viewer URL")
    if not p.parent.exists():
        raise SlamError(f"--live {target}: folder {p.parent} does not exist")


class RerunLive:
    """Streams nodes of a :class:`tofslam.slam.slam2d.Slam2D` run to rerun.

    Args:
        target: ``spawn``, a ``.rrd`` path, or a rerun viewer URL (see module docstring).
        submap_every: draw the active submap's occupied cells every this many nodes.
    """

    def __init__(self, target: str, submap_every: int = 20) -> None:
        check_live_target(target)
        self.rr = _import_rerun()
        self.target = target
        self.rec = None
        self.submap_every = max(1, int(submap_every))
        self._t0: int | None = None
        self._optimizations = -1
        self._tmp: Path | None = None

    def start(self) -> None:
        """Open the stream (a .rrd file is written under a temporary name until :meth:`finish`)."""
        self.rec = self.rr.RecordingStream("tofslam")
        if self.target == "spawn":
            self.rec.spawn()
        elif self.target.endswith(".rrd"):
            final = Path(self.target)
            self._tmp = final.with_name(f".{final.name}.part")
            self.rec.save(str(self._tmp))
        else:
            self.rec.connect_grpc(self.target)

    def abort(self) -> None:
        """Close the stream after a failed run; a partial .rrd file is removed."""
        if self.rec is not None:
            self.rec.disconnect()
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)

    def _time(self, stamp_ns: int) -> None:
        if self._t0 is None:
            self._t0 = int(stamp_ns)
        self.rec.set_time("time", duration=(int(stamp_ns) - self._t0) * 1e-9)

    def on_node(self, slam: Slam2D, node: Node) -> None:
        """Log one new node (its scan, pose, quality) and, when due, the trajectory and submap."""
        from tofslam.slam.local_builder import compose, inverse, transform_xy

        rr = self.rr
        self._time(node.stamp_ns)
        graph = slam.graph
        pose = graph.node_global[node.index]
        hits = transform_xy(pose, node.scan.hits_xy.astype(np.float64))
        color = [230, 60, 60] if node.low_quality else [60, 200, 90]
        self.rec.log("map/scan", rr.Points2D(hits, radii=0.03, colors=color))
        heading = 0.3 * np.array([np.cos(pose[2]), np.sin(pose[2])])
        self.rec.log("map/pose", rr.Arrows2D(origins=[pose[:2]], vectors=[heading], colors=[40, 120, 230]))
        if np.isfinite(node.score):
            self.rec.log("quality/score", rr.Scalars(float(node.score)))
        if np.isfinite(node.degeneracy_ratio):
            self.rec.log("quality/degeneracy", rr.Scalars(float(node.degeneracy_ratio)))
        if node.low_quality:
            self.rec.log("log", rr.TextLog(f"node {node.index}: {', '.join(node.flags)}", level="WARN"))
        if graph.n_optimizations != self._optimizations or node.index % 10 == 0:
            self._optimizations = graph.n_optimizations
            xy = np.array([graph.node_global[n.index][:2] for n in slam.local.nodes])
            self.rec.log("map/trajectory", rr.LineStrips2D([xy], radii=0.02, colors=[230, 150, 40]))
        if node.index % self.submap_every == 0 and slam.local.active:
            sm = slam.local.active[-1]
            local = _occupied_cells(sm.grid.prob, sm.grid.origin_xy, sm.grid.resolution_m)
            cells = transform_xy(compose(graph.submap_global[sm.index], inverse(sm.origin_pose)), local)
            self.rec.log("map/submap", rr.Points2D(cells, radii=sm.grid.resolution_m / 2, colors=[90, 90, 90]))

    def finish(self, out: SlamOutput) -> None:
        """Log the optimized trajectory and the final map, then flush the stream."""
        rr = self.rr
        if out.nodes:
            self._time(out.nodes[-1].stamp_ns)
        cells = _occupied_cells(np.nan_to_num(out.map_probability, nan=0.0), out.map_origin_xy, out.map_resolution_m)
        self.rec.log("map/final/cells", rr.Points2D(cells, radii=out.map_resolution_m / 2, colors=[20, 20, 20]))
        self.rec.log("map/final/trajectory", rr.LineStrips2D([out.poses_xy_yaw[:, :2]], radii=0.02, colors=[200, 40, 40]))
        self.rec.flush()
        self.rec.disconnect()
        if self._tmp is not None:
            self._tmp.replace(self.target)
