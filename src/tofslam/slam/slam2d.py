"""The 2D SLAM core: read-out cycles in, optimized trajectory and map out (no files, no printing).

:class:`Slam2D` accumulates read-out cycles into scans, runs the local trajectory builder on
each, hands nodes and finished submaps to the pose graph (loop-closure search, periodic
optimization), and at the end renders the map from every inserted scan at its optimized pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tofslam.geometry import Trajectory, quat_wxyz_from_rotation
from tofslam.slam.config import SlamConfig
from tofslam.slam.grid import ProbabilityGrid
from tofslam.slam.imu import AttitudeTrack
from tofslam.slam.local_builder import LocalTrajectoryBuilder, Node
from tofslam.slam.pose_graph import PoseGraph
from tofslam.slam.readings import RangeRays


@dataclass(frozen=True)
class ClosureRecord:
    """A loop closure as the final graph judged it.

    Attributes:
        node: node index; submap: submap index, with its first and last inserted nodes and its
            origin (3,) in the local frame (the submap's frame is the local one moved there).
        relative_pose: (3,) the node's pose in the submap's frame, as matched.
        score: branch-and-bound score; residual_m: distance between the closure's pose of the node
            and the optimized one; accepted: residual within ``loop_closure.verified_max_residual_m``.
        weak_direction: (2,) unit vector (submap frame) its match constrained least, and
            weak_sigma_m: its translation sigma along it (``loop_closure.weak_direction_from``; None
            when the closure is isotropic). An untied node's closures were isotropic in the last
            optimization whatever these say.
        left_out: the consensus of its stretch left it out of the last optimization
            (``loop_closure.final_consensus_m``).
    """

    node: int
    submap: int
    submap_first_node: int
    submap_last_node: int
    submap_origin: np.ndarray
    relative_pose: np.ndarray
    score: float
    residual_m: float
    accepted: bool
    weak_direction: np.ndarray | None = None
    weak_sigma_m: float | None = None
    left_out: bool = False


@dataclass(frozen=True)
class SlamOutput:
    """What the core produced.

    Attributes:
        trajectory: T_map_base at every node (z = 0: a 2D SLAM; roll/pitch from the IMU filter).
        poses_xy_yaw: (N, 3) optimized node poses.
        nodes: the trajectory nodes (local poses, scores, flags).
        map_probability: (H, W) float, NaN = unknown; map_origin_xy: (2,); map_resolution_m.
        n_submaps, n_loop_closures, n_searches, n_optimizations: global SLAM statistics.
        closures: every loop closure in the final graph (:class:`ClosureRecord`).
    """

    trajectory: Trajectory
    poses_xy_yaw: np.ndarray
    nodes: list[Node]
    map_probability: np.ndarray
    map_origin_xy: np.ndarray
    map_resolution_m: float
    n_submaps: int
    n_loop_closures: int
    n_searches: int
    n_optimizations: int
    closures: tuple[ClosureRecord, ...] = ()


class Slam2D:
    """Sequential 2D SLAM over read-out cycles (see module docstring)."""

    def __init__(self, cfg: SlamConfig, track: AttitudeTrack, zones_per_side: int | None = None) -> None:
        self.cfg = cfg
        self.track = track
        self.local = LocalTrajectoryBuilder(cfg, track, zones_per_side)
        self.graph = PoseGraph(cfg, np.random.default_rng(cfg.seed))
        self._pending: list[RangeRays] = []
        self._pending_n = 0
        self._pending_first: int | None = None
        self._last_ref: int | None = None
        self._since_opt = 0
        self._left_out: frozenset[int] = frozenset()  # closures the last optimization left out

    def add_cycle(self, rays: RangeRays) -> Node | None:
        """Add one read-out cycle; returns the node when it completed a scan."""
        if len(rays) == 0:
            return None
        sc = self.cfg.scan
        node = None
        first, last = int(rays.stamps_ns.min()), int(rays.stamps_ns.max())
        if self._pending and (last - self._pending_first) * 1e-9 > sc.max_duration_s:
            node = self._flush()
        if not self._pending:
            self._pending_first = first
        self._pending.append(rays)
        self._pending_n += len(rays)
        span = (last - self._pending_first) * 1e-9
        if self._pending_n >= sc.min_readings and span >= sc.min_duration_s:
            node = self._flush()
        return node

    def _flush(self) -> Node | None:
        if not self._pending:
            return None
        rays = RangeRays.concatenate(self._pending) if len(self._pending) > 1 else self._pending[0]
        self._pending, self._pending_n, self._pending_first = [], 0, None
        t_ref = int(rays.stamps_ns.max())
        flags: list[str] = []
        if self._last_ref is not None:
            if self.track.gap_overlaps(self._last_ref, t_ref):
                flags.append("imu_gap")
            if (int(rays.stamps_ns.min()) - self._last_ref) * 1e-9 > 2.0 * self.cfg.scan.max_duration_s:
                flags.append("data_gap")
        if flags:
            self.local.mark_uncertain()
        node = self.local.add_rays(rays, flags)
        self._last_ref = t_ref
        self.graph.add_node(node, self.local.submaps)
        for k in self.local.finished_events:
            self.graph.on_submap_finished(self.local.submaps[k])
        self.local.finished_events.clear()
        self.graph.search_new_node(node)
        self._since_opt += 1
        every = self.cfg.loop_closure.optimize_every_n_nodes
        if every and self._since_opt >= every:
            self.graph.optimize(online=True)
            self._since_opt = 0
        return node

    def finish(self) -> SlamOutput:
        """Flush the last scan, optimize the whole graph, render the map."""
        self._flush()
        nodes = self.local.nodes
        if not nodes:
            from tofslam.errors import SlamError

            raise SlamError("no scan could be formed from the readings (all filtered out?)")
        self.graph.optimize()
        self.graph.judge_end_of_run()
        added = self.cfg.loop_closure.final_search_flagged and self.graph.search_flagged() > 0
        # The stretches judged untied are loosened for the last optimization (and keep their flags:
        # a pose the closures bent into place is the bend's, not its scans').
        # The untied stretches' closures are judged by their consensus whether or not those
        # stretches are loosened (loop_closure.final_consensus_m).
        judged = self.graph.untied_nodes()
        untied = judged if self.cfg.pose_graph.untied_intra_sigma_m is not None else frozenset()
        self._left_out = self.graph.consensus_outliers(judged)
        if added or untied or self._left_out:
            self.graph.optimize(loosen=untied, exclude=self._left_out)
            self.graph.judge_end_of_run(keep=untied)
        poses = np.array([self.graph.node_global[n.index] for n in nodes])
        stamps = np.array([n.stamp_ns for n in nodes], np.int64)
        # Nodes share a stamp only if two scans ended on the same reading time; keep the last.
        keep = np.append(np.diff(stamps) > 0, True)
        poses_k, stamps_k = poses[keep], stamps[keep]
        from scipy.spatial.transform import Rotation

        tilt = self.track.tilt_at(stamps_k)
        rot = Rotation.from_euler("z", poses_k[:, 2:3]) * Rotation.from_matrix(tilt)
        traj = Trajectory(stamps_k, np.column_stack([poses_k[:, :2], np.zeros(len(poses_k))]), quat_wxyz_from_rotation(rot))
        g = self.cfg.grid
        res = self.cfg.output.map_resolution_m or g.resolution_m
        grid = ProbabilityGrid(res, poses[0, :2], 5.0, g.hit_probability, g.miss_probability, g.min_probability,
                               g.max_probability, g.unknown_probability)
        for n, p in zip(nodes, poses):
            if n.inserted:
                starts, ends, is_hit = n.scan.rays_in(p)
                grid.insert(starts, ends, is_hit, g.free_ray_stop_probability, g.no_target_spares_hits)
        prob, origin = grid.crop_known()
        return SlamOutput(
            trajectory=traj, poses_xy_yaw=poses, nodes=nodes, map_probability=prob, map_origin_xy=origin,
            map_resolution_m=res, n_submaps=len(self.local.submaps), n_loop_closures=len(self.graph.closures),
            n_searches=self.graph.n_searches, n_optimizations=self.graph.n_optimizations,
            closures=self._closure_records(),
        )

    def _closure_records(self) -> tuple[ClosureRecord, ...]:
        g = self.graph
        residuals = g.closure_residuals()
        limit = self.cfg.loop_closure.verified_max_residual_m
        out = []
        for i, (c, r) in enumerate(zip(g.closures, residuals)):
            sm = self.local.submaps[c.submap]
            out.append(ClosureRecord(c.node, c.submap, min(sm.node_ids), max(sm.node_ids), sm.origin_pose.copy(),
                                     np.asarray(c.relative_pose, float).copy(), float(c.score), float(r), bool(r <= limit),
                                     c.weak_direction, c.weak_sigma_m, i in self._left_out))
        return tuple(out)
