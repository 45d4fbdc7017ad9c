"""Global SLAM: loop-closure search against finished submaps and a sparse pose graph in gtsam.

Variables are the 2D poses of trajectory nodes and of submaps (``gtsam.Pose2``). Factors
(``gtsam.BetweenFactorPose2``):

* intra-submap constraints: node-in-submap poses from local SLAM (Cartographer's
  INTRA_SUBMAP), looser along a degenerate direction;
* odometry/IMU constraints between consecutive nodes (local relative motion, IMU yaw);
* loop closures found by branch-and-bound matching of a node against a finished submap
  (Hess et al. 2016, section V), refined by least squares, with a robust Huber kernel
  (``gtsam.noiseModel.Robust``) so a wrong closure cannot pull the map apart; with
  ``loop_closure.weak_direction_from`` a closure is looser along the direction its own match
  constrains least (a corridor's length, a long wall), by its information's eigenvalue ratio
  (:func:`closure_weak_sigma`);
* a prior on the first submap to fix the gauge.

With ``pose_graph.heading_drift_min_span_s`` the intra-submap and odometry yaw lose the drift
rate the last optimization measured (:meth:`PoseGraph._measure_heading_drift`): a z-gyro bias the
navigator missed turns the local trajectory, and only the closures can see it. With
``pose_graph.heading_drift_from_closures`` (the sparse family, whose yaw constraints are stiff) the
rate left in the accepted closures' yaw residuals is added (:meth:`PoseGraph._closure_yaw_drift`).

Optimized with gtsam's Levenberg-Marquardt on the whole graph (a few hundred nodes). At the end,
:meth:`PoseGraph.mark_map_conflicts` flags the nodes whose hits fall in space older submaps saw
as free (a drifted pose agrees with the local map built from it, not with an earlier map of the
same place), :meth:`PoseGraph.mark_open_drift` the nodes that travelled far along directions
their scans left open since the last closure against an old submap, and
:meth:`PoseGraph.mark_unverified` the nodes that follow a conflict, or a long low-quality
stretch, until a closure ties them back to the map from before it, and :meth:`PoseGraph.mark_thin`
those after a long stretch of matches on too few hits to close a loop with (a report only). All
four are hand-written:
gtsam's marginals would give an uncertainty, not a contradiction with the map, and the graph's
intra-submap constraints count one local estimate once per node as if independent, so its
marginals understate the drift. Measured by ``benchmarks/graph_marginals.py`` (gtsam's marginals of
the final graph, each node's position covariance against its error from the truth, first-pose
aligned as the thesis's metric): the mean NEES was 1.5 on thesis-2d's 8 x 3x3 at seed 1 (4.8 cm
RMS) but 7.9-1448 (2 if calibrated) on 16 multizone and sparse runs of house-e, office-c and
thesis-2d-physical at seed 0, 3-65 % of their nodes inside their 95 % ellipse; the two runs 1.4
and 2.2 m RMS off stated 9 cm.

Online, a share ``loop_closure.sampling_ratio`` of the node/submap pairs near each other is
searched (to keep the run real-time). With ``loop_closure.final_search_flagged``,
:meth:`PoseGraph.search_flagged` then searches every flagged node against every finished submap
near it, the pairs sampling skipped, and the graph is optimized and judged again: a drifted
stretch that returns to mapped ground is where the closures matter most, and the flags say which
stretches those are. In that last optimization the intra-submap constraints of the nodes judged
untied (:meth:`PoseGraph.untied_nodes`) are loosened to ``pose_graph.untied_intra_sigma_m``, so the
closures bend the stretch that drifted rather than the trusted ones around it; those nodes keep
their flags, as their poses then come from the bend, not from their own scans.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gtsam
import numba as nb
import numpy as np

from tofslam.slam.branch_and_bound import PrecomputedGrids, branch_and_bound_match
from tofslam.slam.config import SlamConfig
from tofslam.slam.diagnostics import heading_drift
from tofslam.slam.grid import logit
from tofslam.slam.local_builder import UNCERTAIN_FLAGS, Node, Submap, compose, inverse, rot2, wrap_angle
from tofslam.slam.matching import GEOMETRIC_CRITERIA, degeneracy_of, match_least_squares


CONFLICT_MARGIN_CELLS = 1
"""A hit is in free space only if the cells this far around it are free too (a wall a cell off is no conflict)."""

CONFLICT_MIN_HITS = 5
"""A node's map conflict is judged only when older submaps observed at least this many of its hits."""


def _less_yaw(rel: tuple[float, float, float], rate_rad_s: float, dt_ns: int) -> gtsam.Pose2:
    """``rel`` (x, y, yaw) with the heading drift over ``dt_ns`` taken out of its yaw, as a Pose2."""
    return gtsam.Pose2(rel[0], rel[1], rel[2] - rate_rad_s * dt_ns * 1e-9)


@nb.njit(cache=True)
def _min_sq_distance(points: np.ndarray, x: float, y: float) -> float:
    """Smallest squared distance from (x, y) to the (M, 2) ``points`` (inf when empty). Compiled:
    it runs for every node/submap pair, where numpy's per-call overhead was most of the cost."""
    best = np.inf
    for i in range(points.shape[0]):
        dx = points[i, 0] - x
        dy = points[i, 1] - y
        d = dx * dx + dy * dy
        if d < best:
            best = d
    return best


# Flags set on the optimized graph at the end of a run (judge_end_of_run), not by local SLAM.
END_OF_RUN_FLAGS = ("map_conflict", "unverified", "open_drift", "thin")
# Of them, those that loosen a node in the last optimization (untied_nodes) and have it searched
# against every submap near it (search_flagged); 'thin' only reports.
UNTYING_FLAGS = ("map_conflict", "unverified", "open_drift")
# The flags that only report: a node carrying no other is treated as unflagged.
REPORT_ONLY_FLAGS = ("thin",)


_FREE = 1e3
"""Sigma of a component a factor leaves free (m or rad)."""


_NODE_CHAR = ord("x")


def _X(i: int) -> int:
    return gtsam.symbol(chr(_NODE_CHAR), i)


def _S(k: int) -> int:
    return gtsam.symbol("s", k)


def _p2(p: np.ndarray) -> gtsam.Pose2:
    return gtsam.Pose2(float(p[0]), float(p[1]), float(p[2]))


@dataclass(frozen=True)
class LoopClosure:
    """A node-to-submap constraint found by the search (the final graph may overrule it).

    Attributes:
        node: node index; submap: submap index.
        relative_pose: (3,) node pose in the submap frame.
        score: branch-and-bound score (0..1).
        weak_direction: (2,) unit vector (submap frame) the closure's match constrained least, and
            weak_sigma_m: its translation sigma along it (:func:`closure_weak_sigma`); both None for
            an isotropic closure (``loop_closure.weak_direction_from: none``).
    """

    node: int
    submap: int
    relative_pose: np.ndarray
    score: float
    weak_direction: np.ndarray | None = None
    weak_sigma_m: float | None = None


def closure_weak_sigma(ratio: float, sigma_m: float, max_sigma_m: float) -> float:
    """A closure's translation sigma along its match's least-constrained direction: ``sigma_m`` (the
    best-constrained direction's) over the square root of the information's eigenvalue ``ratio``
    (smallest / largest), so both directions carry the match's own proportion; at most
    ``max_sigma_m`` (and never below ``sigma_m``).

    Why: in office-c's 24 m corridor 60-65 % of the closures were more than 15 cm off the truth,
    nearly all of it along the weak direction (those were 142 cm RMS off along it, 13 cm across);
    an isotropic 5 cm closure pulls as hard along a corridor as across it.
    """
    return float(min(max(sigma_m / math.sqrt(max(ratio, 1e-12)), sigma_m), max(max_sigma_m, sigma_m)))


def _free_with_neighbourhood(known: np.ndarray, prob: np.ndarray, free_prob: float, margin: int) -> np.ndarray:
    """(H, W) bool: the cell and every cell within ``margin`` of it known and below ``free_prob``
    (cells off the grid are not free): the free mask eroded by a (2 margin + 1)^2 square, once per
    grid rather than once per hit."""
    h, w = known.shape
    padded = np.zeros((h + 2 * margin, w + 2 * margin), bool)
    padded[margin:margin + h, margin:margin + w] = (known > 0) & (prob < free_prob)
    out = np.ones((h, w), bool)
    for dr in range(2 * margin + 1):
        for dc in range(2 * margin + 1):
            out &= padded[dr:dr + h, dc:dc + w]
    return out


def _greedy_clique(agree: np.ndarray, among: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """(n,) bool: a set of mutually agreeing items among ``among`` (``agree``: (n, n) bool, symmetric,
    true on the diagonal), grown greedily: each step takes, of the items that agree with all taken
    so far, the one whose agreeing items among them weigh most (the first such on a tie). A
    heuristic for the maximum-weight clique (exact search is exponential; a stretch's closures are
    a few dozen at most)."""
    taken = np.zeros(len(among), bool)
    open_ = among.copy()
    while open_.any():
        score = np.where(open_, (agree & open_[None, :]).astype(float) @ weight, -np.inf)
        k = int(np.argmax(score))
        taken[k] = True
        open_ &= agree[k]
        open_[k] = False
    return taken


class PoseGraph:
    """Global poses of nodes and submaps, loop-closure search and optimization."""

    def __init__(self, cfg: SlamConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.rng = rng
        self.node_global: dict[int, np.ndarray] = {}
        self.submap_global: dict[int, np.ndarray] = {}
        self.pyramids: dict[int, PrecomputedGrids] = {}
        self.closures: list[LoopClosure] = []
        # Each closure's factors, built once (its pose and noise never change):
        # (node, submap, isotropic) -> (closure, factors).
        self._closure_factor_cache: dict[tuple[int, int, bool], tuple[LoopClosure, list]] = {}
        self.n_searches = 0
        self.n_optimizations = 0
        self._nodes: list[Node] = []
        # Each node's factors to its submaps and to the node before it depend only on poses that
        # never change once made (local poses, submap origins) and on the heading drift taken out:
        # built once, rebuilt only when that rate changed (the graph is rebuilt 20-odd times a flight).
        self._intra_factors: dict[int, tuple] = {}
        self._odometry_factors: dict[tuple[int, int], tuple] = {}
        self._submaps: list[Submap] = []
        self._viewpoint_cache: dict[int, tuple[tuple[int, int], np.ndarray]] = {}
        self._searched: set[tuple] = set()  # (node, submap) pairs searched already (+ window when wider)
        # The local heading's drift rate the closures measured (pose_graph.heading_drift_min_span_s),
        # taken out of the intra-submap and odometry yaw; 0 until measured.
        self.heading_drift_rad_s = 0.0
        # The last optimization's result (the start of the next one).
        self._values = gtsam.Values()
        self._last_graph: gtsam.NonlinearFactorGraph | None = None  # what the last optimization solved
        self._value_keys: set[int] = set()  # the keys in _values (a Python set: no call into gtsam per node)

    # -- bookkeeping --------------------------------------------------------------------------
    def _local_to_global(self, submap_index: int) -> np.ndarray:
        sm = self._submaps[submap_index]
        return compose(self.submap_global[submap_index], inverse(sm.origin_pose))

    def add_node(self, node: Node, submaps: list[Submap]) -> None:
        """Register a new node (and any new submaps) with a global pose estimate."""
        self._nodes.append(node)
        self._submaps = submaps
        ref = node.matched_submap if node.matched_submap >= 0 else (node.submaps[0] if node.submaps else 0)
        for sm in submaps:
            if sm.index not in self.submap_global:
                # A new submap inherits the correction of the one before it.
                prev = sm.index - 1
                corr = self._local_to_global(prev) if prev in self.submap_global else np.zeros(3)
                self.submap_global[sm.index] = compose(corr, sm.origin_pose)
        corr = self._local_to_global(ref) if ref in self.submap_global else np.zeros(3)
        self.node_global[node.index] = compose(corr, node.pose_local)

    # -- loop closure -------------------------------------------------------------------------
    def on_submap_finished(self, sm: Submap) -> None:
        lc = self.cfg.loop_closure
        if not lc.enabled:
            return
        self.pyramids[sm.index] = PrecomputedGrids(
            sm.grid.match, sm.grid.origin_xy - sm.origin_pose[:2], sm.grid.resolution_m, sm.grid.unknown_prob,
            lc.branch_and_bound_depth,
        )
        # Older nodes against the newly finished submap.
        for node in self._nodes:
            self._try_closure(node, sm.index)

    def search_flagged(self) -> int:
        """Search every flagged node against every finished submap it is near, unsampled, skipping
        the pairs searched before ('thin' alone does not count). Returns the number of closures added.

        With ``loop_closure.final_linear_window_m`` wider than the online window, the pairs searched
        before are searched again over the wider window (those that gave a closure are not): a
        flagged node may have drifted further than the online search allows for.
        """
        lc = self.cfg.loop_closure
        wide = lc.final_linear_window_m if lc.final_linear_window_m is not None and \
            lc.final_linear_window_m > lc.linear_window_m else None
        closed = {(c.node, c.submap) for c in self.closures} if wide else set()
        before = len(self.closures)
        for node in self._nodes:
            if any(f not in REPORT_ONLY_FLAGS for f in node.flags):
                for k in self.pyramids:
                    if (node.index, k) not in closed:
                        self._try_closure(node, k, sample=False, window_m=wide)
        return len(self.closures) - before

    def search_new_node(self, node: Node) -> None:
        if not self.cfg.loop_closure.enabled:
            return
        for k in self.pyramids:
            self._try_closure(node, k)

    def _eligible(self, node: Node, k: int) -> bool:
        lc = self.cfg.loop_closure
        if k in node.submaps or len(node.scan.hits_xy) < lc.min_hits:
            return False
        if lc.skip_degenerate and node.degenerate:
            return False
        sm = self._submaps[k]
        if not sm.node_ids:
            return False
        # Distance to the submap's nearest viewpoint, not to its centre: a zone reading depends on
        # where it was seen from (the cone's footprint on a corner or an oblique wall), so a scan
        # matched against a submap seen from far away is pulled toward that submap's viewpoints.
        p = self.node_global[node.index]
        return _min_sq_distance(self._viewpoints(k), float(p[0]), float(p[1])) <= lc.max_distance_m**2

    def _viewpoints(self, k: int) -> np.ndarray:
        """(M, 2) global positions of the nodes inserted into submap ``k`` (cached per optimization)."""
        key = (k, self.n_optimizations)
        hit = self._viewpoint_cache.get(k)
        if hit is None or hit[0] != key:
            sm = self._submaps[k]
            hit = (key, np.array([self.node_global[i][:2] for i in sm.node_ids]))
            self._viewpoint_cache[k] = hit
        return hit[1]

    def _try_closure(self, node: Node, k: int, sample: bool = True, window_m: float | None = None) -> None:
        """Search node against finished submap k (``window_m``: a linear window other than the online one)."""
        lc = self.cfg.loop_closure
        key = (node.index, k) if window_m is None else (node.index, k, window_m)
        if key in self._searched or not self._eligible(node, k):
            return
        if sample and self.rng.random() > lc.sampling_ratio:
            return
        self._searched.add(key)
        self.n_searches += 1
        prior = compose(inverse(self.submap_global[k]), self.node_global[node.index])
        pyr = self.pyramids[k]
        pts = node.scan.match_points
        found = branch_and_bound_match(
            pyr, pts, prior, lc.linear_window_m if window_m is None else window_m, math.radians(lc.angular_window_deg),
            lc.min_score,
        )
        if found is None:
            return
        sm = self._submaps[k]
        m = self.cfg.matcher
        shape = lc.weak_direction_from
        refined = match_least_squares(
            sm.grid.match, sm.grid.origin_xy - sm.origin_pose[:2], sm.grid.resolution_m, sm.grid.unknown_prob,
            pts, found.pose, found.pose, m.occupied_space_weight, m.translation_weight, m.rotation_weight,
            m.max_iterations, known=sm.grid.known if m.skip_unknown else None, wall_window=m.wall_window_cells,
            geometric_window=max(m.wall_window_cells, 2) if shape in GEOMETRIC_CRITERIA else 0,
            weights=node.scan.match_weights,
        )
        rel = refined.pose.copy()
        rel[2] = wrap_angle(rel[2])
        weak_dir = weak_sigma = None
        if shape != "none":
            deg = degeneracy_of(refined, shape, m.degeneracy_ratio)
            weak_dir = deg.direction_xy
            weak_sigma = closure_weak_sigma(deg.ratio, lc.translation_sigma_m, lc.max_weak_sigma_m)
        self.closures.append(LoopClosure(node.index, k, rel, float(found.score), weak_dir, weak_sigma))

    def _finished_ns(self, k: int) -> int:
        """Stamp of submap ``k``'s last node (node indices are their positions in the list)."""
        return int(self._nodes[max(self._submaps[k].node_ids)].stamp_ns)

    def _started_ns(self, k: int) -> int | None:
        """Stamp of submap ``k``'s first node (None while it has none)."""
        ids = self._submaps[k].node_ids
        return int(self._nodes[ids[0]].stamp_ns) if ids else None

    def _age_s(self, node: int, k: int) -> float | None:
        """Seconds from submap ``k``'s last node to node ``node`` (None while ``k`` is not finished)."""
        sm = self._submaps[k]
        if not sm.finished or not sm.node_ids:
            return None
        return (self._nodes[node].stamp_ns - self._finished_ns(k)) * 1e-9

    def closure_residuals(self) -> np.ndarray:
        """(C,) distance between each closure's node pose and the optimized one, metres."""
        out = np.zeros(len(self.closures))
        for i, c in enumerate(self.closures):
            matched = compose(self.submap_global[c.submap], c.relative_pose)
            out[i] = math.hypot(*(matched[:2] - self.node_global[c.node][:2]))
        return out

    def accepted_closures(self) -> list[LoopClosure]:
        """The closures the optimized graph agrees with (within ``loop_closure.verified_max_residual_m``;
        the robust kernel overruled the others)."""
        ok = self.closure_residuals() <= self.cfg.loop_closure.verified_max_residual_m
        return [c for c, good in zip(self.closures, ok) if good]

    def anchors(self, accepted: list[LoopClosure] | None = None) -> set[int]:
        """Nodes with an accepted closure against a submap finished at least
        ``loop_closure.conflict_min_age_s`` before them: tied to the map from before, not to their
        own recent past. ``accepted``: :meth:`accepted_closures` when the caller has it already."""
        age = self.cfg.loop_closure.conflict_min_age_s
        accepted = self.accepted_closures() if accepted is None else accepted
        return {c.node for c in accepted if (self._age_s(c.node, c.submap) or 0.0) >= age}

    def mark_unverified(self) -> int:
        """Flag 'unverified' the nodes after long low-quality stretches until a closure re-anchors them.

        A stretch of low-quality nodes (dead reckoning, few hits, a diverged filter, a gap in the
        data), timed from the last good node before it, can leave the pose metres off while the
        local map built meanwhile still matches well: the nodes after it look confident. They are
        verified again at the first node (after the stretch) tied by an accepted closure (one the
        optimized graph agrees with) to a submap begun before the stretch, or at the first submap
        (after it) that a node from before the stretch closed against. Only
        the flags that make the local builder distrust its prediction start a stretch
        (``UNCERTAIN_FLAGS``), not 'unmapped' (new ground) or 'inconsistent' alone; a
        'map_conflict' (:meth:`mark_map_conflicts`, run before) starts one however short.
        Runs on the final graph, so it knows every closure. Returns the number of nodes flagged.
        """
        nodes = self._nodes
        if self.cfg.loop_closure.unverified_after_s <= 0 or not nodes:
            return 0
        conflict = np.array(["map_conflict" in n.flags for n in nodes])
        return self._mark_stretches(self._uncertain() | conflict, conflict, self.cfg.loop_closure.unverified_after_s,
                                    "unverified")

    def mark_thin(self) -> int:
        """Flag 'thin' the nodes after a stretch of matches on fewer than ``loop_closure.thin_below_hits``
        hits (by default the closures' ``min_hits``: scans too thin to close a loop with) or of
        low-quality nodes (as :meth:`mark_unverified` takes them), at least ``loop_closure.thin_after_s``
        long, until a closure re-anchors them; nodes flagged already are left as they are.

        A match on a handful of readings (a room wider than the reach) is not flagged by itself,
        and its pose is not distrusted (the next scan is not searched wide), but a few seconds of
        them is dead reckoning in all but name: thesis-b's open room, with the physical model, at
        seed 0 left 0.6-0.7 m of offset over 104-126 s on nodes none of the other flags caught,
        matched on 7-44 hits. 'thin' only reports: it does not loosen the node in the last
        optimization or have it searched against every submap (:data:`UNTYING_FLAGS`). Returns
        the number of nodes flagged.
        """
        lc = self.cfg.loop_closure
        nodes = self._nodes
        below = lc.min_hits if lc.thin_below_hits is None else lc.thin_below_hits
        if below <= 0 or lc.thin_after_s <= 0 or not nodes:
            return 0
        thin = np.array([n.match is not None and len(n.scan.hits_xy) < below for n in nodes])
        return self._mark_stretches(self._uncertain() | thin, np.zeros(len(nodes), bool), lc.thin_after_s, "thin")

    def _uncertain(self) -> np.ndarray:
        """(N,) whether each node carries a flag that makes the local builder distrust its prediction."""
        return np.array([any(f in UNCERTAIN_FLAGS for f in n.flags) for n in self._nodes])

    def _mark_stretches(self, weak: np.ndarray, conflict: np.ndarray, after_s: float, flag: str) -> int:
        """Flag ``flag`` the unflagged nodes from each stretch of ``weak`` nodes at least ``after_s``
        long (or holding a ``conflict``) until a closure re-anchors them (see :meth:`mark_unverified`)."""
        lc = self.cfg.loop_closure
        nodes = self._nodes
        stamps = np.array([n.stamp_ns for n in nodes], np.int64)
        first_node = {k: min(sm.node_ids) for k, sm in enumerate(self._submaps) if sm.node_ids}
        # (closing node, first node of the submap it closed against) of every accepted closure.
        bridges = [(c.node, first_node[c.submap]) for c in self.accepted_closures() if c.submap in first_node]
        n_flagged = 0
        i, n = 0, len(nodes)
        while i < n:
            if not weak[i]:
                i += 1
                continue
            a = b = i
            j = i + 1
            while j < n and j - b - 1 <= lc.unverified_gap_nodes:
                if weak[j]:
                    b = j
                j += 1
            i = b + 1
            # From the last trusted node before the stretch: a data gap is dead reckoning too. A
            # map conflict needs no time: the pose is already off.
            if (stamps[b] - stamps[max(a - 1, 0)]) * 1e-9 < after_s and not conflict[a:b + 1].any():
                continue
            after = [node for node, first in bridges if node > b and first < a]
            after += [first for node, first in bridges if node < a and first > b]
            until = min(after) if after else n
            # Good nodes inside the stretch are flagged too.
            for k in range(a, until):
                if not nodes[k].flags:
                    nodes[k].flags.append(flag)
                    n_flagged += 1
        return n_flagged

    def map_conflicts(self) -> tuple[np.ndarray, np.ndarray]:
        """Per node: how much more of its hits older submaps saw as free space than its own submaps did.

        A hit counts as in free space when its cell and the 8 around it are known and at least two
        misses more free than unknown (a wall one cell off is no conflict). Older submaps are the
        finished ones the node is not in, finished ``conflict_min_age_s`` before it. Runs on the
        current global poses, one vectorized pass per submap over all nodes' hits.

        Returns:
            (excess share (N,): older submaps' free share minus the own submaps'), (hits the older
            submaps observed (N,)).
        """
        lc = self.cfg.loop_closure
        nodes = self._nodes
        n = len(nodes)
        lens = np.array([len(nd.scan.hits_xy) for nd in nodes], np.int64)
        if n == 0 or lens.sum() == 0:
            return np.zeros(n), np.zeros(n, np.int64)
        owner = np.repeat(np.arange(n, dtype=np.int32), lens)
        # Every hit in the map frame, float32 (a dense run has half a million).
        gxy = np.empty((int(lens.sum()), 2), np.float32)
        start = 0
        for nd, ln in zip(nodes, lens):
            p = self.node_global[nd.index]
            gxy[start:start + ln] = nd.scan.hits_xy @ rot2(p[2]).T.astype(np.float32) + p[:2].astype(np.float32)
            start += ln
        stamps = np.array([nd.stamp_ns for nd in nodes], np.int64)
        members: dict[int, list[int]] = {}
        for i, nd in enumerate(nodes):
            for k in nd.submaps:
                members.setdefault(k, []).append(i)
        g = self.cfg.grid
        free_prob = 1.0 / (1.0 + math.exp(-2.0 * logit(g.miss_probability)))  # two misses from unknown
        old_free, old_seen = np.zeros(n), np.zeros(n)
        own_free, own_seen = np.zeros(n), np.zeros(n)
        m = CONFLICT_MARGIN_CELLS
        for k, sm in enumerate(self._submaps):
            if not sm.node_ids or k not in self.submap_global:
                continue
            own = np.zeros(n, bool)
            own[members.get(k, [])] = True
            old = np.zeros(n, bool)
            if sm.finished:
                last = self._finished_ns(k)
                old = ~own & ((stamps - last) * 1e-9 >= lc.conflict_min_age_s)
            grid = sm.grid
            l2g = self._local_to_global(k)
            # Only the hits inside the grid's bounding box in the map frame (bounds the temporaries).
            h, w = grid.known.shape
            corners = grid.origin_xy + np.array([[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]) * grid.resolution_m
            cg = corners @ rot2(l2g[2]).T + l2g[:2]
            lo, hi = cg.min(axis=0), cg.max(axis=0)
            use = (own | old)[owner] & np.all((gxy >= lo) & (gxy <= hi), axis=1)
            if not use.any():
                continue
            g2l = inverse(l2g)
            q = gxy[use]
            cc, ss = math.cos(g2l[2]), math.sin(g2l[2])
            col = np.floor((cc * q[:, 0] - ss * q[:, 1] + g2l[0] - grid.origin_xy[0]) / grid.resolution_m).astype(np.int64)
            row = np.floor((ss * q[:, 0] + cc * q[:, 1] + g2l[1] - grid.origin_xy[1]) / grid.resolution_m).astype(np.int64)
            inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
            if not inside.any():
                continue
            who = owner[use][inside]
            row, col = row[inside], col[inside]
            kn = grid.known[row, col] > 0
            fr = _free_with_neighbourhood(grid.known, grid.prob, free_prob, m)[row, col]
            n_seen = np.bincount(who, weights=kn, minlength=n)
            n_free = np.bincount(who, weights=fr, minlength=n)
            old_seen += np.where(old, n_seen, 0.0)
            old_free += np.where(old, n_free, 0.0)
            own_seen += np.where(own, n_seen, 0.0)
            own_free += np.where(own, n_free, 0.0)
        share = old_free / np.maximum(old_seen, 1.0) - own_free / np.maximum(own_seen, 1.0)
        return share, old_seen.astype(np.int64)

    def mark_map_conflicts(self) -> int:
        """Set each node's ``map_conflict`` (:meth:`map_conflicts`) and flag it 'map_conflict' above
        ``loop_closure.conflict_share``. Returns the number flagged."""
        lc = self.cfg.loop_closure
        share, seen = self.map_conflicts()
        n_flagged = 0
        for nd, sh, se in zip(self._nodes, share, seen):
            judged = se >= CONFLICT_MIN_HITS
            nd.map_conflict = float(sh) if judged else float("nan")
            if judged and lc.conflict_share > 0 and sh >= lc.conflict_share:
                nd.flags.append("map_conflict")
                n_flagged += 1
        return n_flagged

    def judge_end_of_run(self, keep: frozenset[int] = frozenset()) -> None:
        """Set the end-of-run flags afresh on the current poses: drop those of an earlier judgement
        (except on the nodes ``keep``), then :meth:`mark_map_conflicts`, :meth:`mark_unverified`
        (which reads the conflicts), :meth:`mark_open_drift` and :meth:`mark_thin` (on the nodes
        still unflagged)."""
        kept = {nd.index: [f for f in nd.flags if f in END_OF_RUN_FLAGS] for nd in self._nodes if nd.index in keep}
        for nd in self._nodes:
            nd.flags[:] = [f for f in nd.flags if f not in END_OF_RUN_FLAGS]
        self.mark_map_conflicts()
        self.mark_unverified()
        self.mark_open_drift()
        self.mark_thin()
        for nd in self._nodes:
            nd.flags.extend(f for f in kept.get(nd.index, ()) if f not in nd.flags)

    def mark_open_drift(self) -> int:
        """Flag 'open_drift' the nodes after more than ``loop_closure.open_drift_m`` of travel along
        degenerate directions since the last anchor (an accepted closure against a submap finished
        at least ``conflict_min_age_s`` before). Returns the number flagged."""
        lc = self.cfg.loop_closure
        nodes = self._nodes
        if lc.open_drift_m <= 0 or not nodes:
            return 0
        anchors = self.anchors()
        travel = 0.0
        n_flagged = 0
        for prev, nd in zip([None] + nodes[:-1], nodes):
            if nd.index in anchors:
                travel = 0.0
            elif prev is not None and nd.degenerate:
                travel += abs(float((nd.pose_local[:2] - prev.pose_local[:2]) @ nd.degenerate_dir))
            if travel > lc.open_drift_m:
                nd.flags.append("open_drift")
                n_flagged += 1
        return n_flagged

    def closure_correction(self, c: LoopClosure) -> np.ndarray:
        """(3,) the correction closure ``c`` implies for the local trajectory at its node: the node's
        global pose the closure gives (the submap's current pose composed with the closure) composed
        with the node's local pose's inverse. Closures of nearby nodes that agree imply much the same
        one, since the local trajectory barely drifts between them."""
        implied = compose(self.submap_global[c.submap], c.relative_pose)
        return compose(implied, inverse(self._nodes[c.node].pose_local))

    def consensus_outliers(self, untied: frozenset[int]) -> frozenset[int]:
        """Indices (into :attr:`closures`) of the untied nodes' closures that disagree with their
        stretch's consensus (``loop_closure.final_consensus_m``; empty when off).

        The closures of untied nodes are sorted by their node's time and chained into groups where
        consecutive ones are at most ``final_consensus_window_s`` apart. Two closures agree when each
        one's correction (:meth:`closure_correction`) puts the other's node within ``final_consensus_m``
        of where the other closure puts it. Each closure votes with the share of its submap's nodes
        that are not untied. In a group of three or more, the kept set is the heaviest one whose
        closures all agree with each other (:func:`_greedy_clique`); the rest are outliers when the
        kept set outweighs the heaviest such set among the rest (a tie decides nothing). Pairwise
        consistency in the manner of PCM (Mangelson et al. 2018), reduced to one stretch's closures
        against a local trajectory that barely drifts over a few seconds; hand-written, as gtsam has
        no such selection.
        """
        lc = self.cfg.loop_closure
        if lc.final_consensus_m is None or not untied:
            return frozenset()
        # Node indices are their positions in the list.
        cand = sorted((i for i, c in enumerate(self.closures) if c.node in untied),
                      key=lambda i: self._nodes[self.closures[i].node].stamp_ns)
        groups: list[list[int]] = []
        last_ns = None
        for i in cand:
            t = self._nodes[self.closures[i].node].stamp_ns
            if last_ns is None or (t - last_ns) * 1e-9 > lc.final_consensus_window_s:
                groups.append([])
            groups[-1].append(i)
            last_ns = t
        # A closure's vote: the share of its submap's nodes not untied. A submap built along the drift
        # holds a drifted copy of the place it ends in, and the nodes back from the drift close
        # against it as readily as against the map from before.
        tied = {k: sum(i not in untied for i in sm.node_ids) / len(sm.node_ids)
                for k, sm in enumerate(self._submaps) if sm.node_ids}
        out: set[int] = set()
        for g in groups:
            if len(g) < 3:
                continue
            # Closure a's correction applied to closure b's node, against where b puts it (both ways):
            # compared at the nodes, a yaw difference counts by the distance between them, not by
            # their distance from the map's origin.
            cs = [self.closures[i] for i in g]
            corr = np.array([self.closure_correction(c) for c in cs])
            local = np.array([self._nodes[c.node].pose_local[:2] for c in cs])
            implied = np.array([compose(self.submap_global[c.submap], c.relative_pose)[:2] for c in cs])
            cos, sin = np.cos(corr[:, 2])[:, None], np.sin(corr[:, 2])[:, None]
            px = corr[:, 0:1] + cos * local[None, :, 0] - sin * local[None, :, 1]   # (a, b)
            py = corr[:, 1:2] + sin * local[None, :, 0] + cos * local[None, :, 1]
            off = np.hypot(px - implied[None, :, 0], py - implied[None, :, 1])
            near = np.maximum(off, off.T) <= lc.final_consensus_m
            w = np.array([tied.get(c.submap, 0.0) for c in cs])
            kept = _greedy_clique(near, np.ones(len(g), bool), w)
            rest = ~kept
            rival = _greedy_clique(near, rest, w) if rest.any() else rest
            if w[kept].sum() > w[rival].sum():
                out.update(g[k] for k in np.flatnonzero(rest))
        return frozenset(out)

    # -- optimization -------------------------------------------------------------------------
    def untied_nodes(self) -> frozenset[int]:
        """Indices of the nodes carrying an end-of-run flag that unties them (:data:`UNTYING_FLAGS`)."""
        return frozenset(nd.index for nd in self._nodes if any(f in UNTYING_FLAGS for f in nd.flags))

    def _intra_parts(self, n: Node, translation_sigma_m: float) -> tuple[object, list[tuple[int, int, tuple, int]]]:
        """The noise of the node's factors to its submaps and, per submap, (the submap's key, the
        node's key, the node's pose in its frame from local SLAM as (x, y, yaw), nanoseconds since
        the submap's first node)."""
        pg = self.cfg.pose_graph
        r_i = math.radians(pg.intra_rotation_sigma_deg)
        cov = np.diag([translation_sigma_m**2, translation_sigma_m**2, r_i**2])
        if n.degenerate:
            d = rot2(-n.pose_local[2]) @ n.degenerate_dir
            cov[:2, :2] += max(pg.degenerate_sigma_m**2 - translation_sigma_m**2, 0.0) * np.outer(d, d)
        parts = []
        for k in n.submaps:
            start_ns = self._started_ns(k)
            dt_ns = n.stamp_ns - start_ns if start_ns is not None else 0
            rel = compose(inverse(self._submaps[k].origin_pose), n.pose_local)
            parts.append((_S(k), _X(n.index), (float(rel[0]), float(rel[1]), float(rel[2])), dt_ns))
        return gtsam.noiseModel.Gaussian.Covariance(cov), parts

    def _intra(self, parts: tuple[object, list[tuple[int, int, tuple, int]]]) -> list:
        """The node's factors to its submaps. The submap's frame is the local one moved to its origin
        (yaw 0): a node's heading in it carries the drift since the start, the submap's own variable
        the part up to its first node; the drift after that comes out here."""
        noise, rels = parts
        rate = self.heading_drift_rad_s
        return [gtsam.BetweenFactorPose2(s_key, x_key, _less_yaw(rel, rate, dt_ns), noise) for s_key, x_key, rel, dt_ns in rels]

    def _closure_factors(self, c: LoopClosure, isotropic: bool = False) -> list:
        """The closure's robust between factor (``loop_closure.robust_kernel``), submap to node
        (``isotropic``: without its weak direction); with ``loop_closure.split_yaw`` its
        translation's and its yaw's."""
        lc = self.cfg.loop_closure
        s, r = lc.translation_sigma_m, math.radians(lc.rotation_sigma_deg)
        shaped = not isotropic and c.weak_direction is not None and c.weak_sigma_m is not None
        cov = np.diag([s**2, s**2, r**2])
        if shaped:
            # The factor's error is in the node's frame (Pose2's local coordinates): the weak
            # direction, found in the submap's frame, turned by the node's heading in it.
            d = rot2(-float(c.relative_pose[2])) @ c.weak_direction
            cov[:2, :2] += (c.weak_sigma_m**2 - s**2) * np.outer(d, d)
        if lc.split_yaw:
            # Two factors, each robust on its own: the translation's (the yaw left free) and the yaw's
            # (the translation left free), so that a closure off in yaw keeps its translation's pull.
            t_cov, y_cov = cov.copy(), np.diag([_FREE**2, _FREE**2, r**2])
            t_cov[2, 2] = _FREE**2
            models = [gtsam.noiseModel.Gaussian.Covariance(k) for k in (t_cov, y_cov)]
        else:
            models = [gtsam.noiseModel.Gaussian.Covariance(cov) if shaped else gtsam.noiseModel.Diagonal.Sigmas(np.array([s, s, r]))]
        estimator = gtsam.noiseModel.mEstimator
        kernel = (estimator.Cauchy if lc.robust_kernel == "cauchy" else estimator.Huber).Create(lc.huber_k)
        return [gtsam.BetweenFactorPose2(_S(c.submap), _X(c.node), _p2(c.relative_pose), gtsam.noiseModel.Robust.Create(kernel, m))
                for m in models]

    def optimize(self, loosen: frozenset[int] = frozenset(), online: bool = False,
                 exclude: frozenset[int] = frozenset()) -> None:
        """Build the factor graph from all constraints and optimize it (updates global poses).

        Args:
            loosen: nodes whose intra-submap constraints are at least ``pose_graph.untied_intra_sigma_m``
                loose (none when that is null), and whose closures are isotropic (no weak direction).
            online: an optimization during the run: it stops at ``pose_graph.online_relative_error_tol``.
            exclude: indices into :attr:`closures` left out of this optimization (:meth:`consensus_outliers`).
        """
        cfg = self.cfg
        pg = cfg.pose_graph
        nodes = self._nodes
        if not nodes:
            return
        graph = gtsam.NonlinearFactorGraph()
        used_submaps = sorted({k for n in nodes for k in n.submaps} | {c.submap for c in self.closures})
        # The last optimization's result is where this one starts (the global poses were read from
        # it and only new ones were added since); only those are inserted (into it: the result
        # replaces it). With the poses read out at once below, 9 % less time in optimize (cProfile,
        # thesis-a physical 8 x 3x3).
        values, have = self._values, self._value_keys
        for key, pose in [(_S(k), self.submap_global[k]) for k in used_submaps] + \
                         [(_X(n.index), self.node_global[n.index]) for n in nodes]:
            if key not in have:
                values.insert(key, _p2(pose))
                have.add(key)
        first = used_submaps[0] if used_submaps else None
        if first is not None:
            graph.add(gtsam.PriorFactorPose2(_S(first), _p2(self.submap_global[first]),
                                             gtsam.noiseModel.Isotropic.Sigma(3, 1e-6)))
        else:
            graph.add(gtsam.PriorFactorPose2(_X(nodes[0].index), _p2(self.node_global[nodes[0].index]),
                                             gtsam.noiseModel.Isotropic.Sigma(3, 1e-6)))
        s_i = pg.intra_translation_sigma_m
        loose = max(s_i, pg.untied_intra_sigma_m) if pg.untied_intra_sigma_m is not None else None
        held = loose if pg.untied_matched_intra_sigma_m is None or loose is None else max(s_i, pg.untied_matched_intra_sigma_m)
        min_hits = cfg.loop_closure.min_hits
        rate = self.heading_drift_rad_s
        for n in nodes:
            if loose is not None and n.index in loosen:
                # An untied node its own scan holds (not degenerate, enough hits) keeps its stretch's
                # shape in its submap (pose_graph.untied_matched_intra_sigma_m).
                matched = not n.degenerate and len(n.scan.hits_xy) >= min_hits
                factors = self._intra(self._intra_parts(n, held if matched else loose))
            else:
                # (submaps, parts, drift rate, factors): the parts never change once the node is
                # made; the factors are rebuilt only when the drift rate taken out changed.
                cached = self._intra_factors.get(n.index)
                if cached is None or cached[0] != tuple(n.submaps):
                    parts = self._intra_parts(n, s_i)
                    cached = self._intra_factors[n.index] = (tuple(n.submaps), parts, rate, self._intra(parts))
                elif cached[2] != rate:
                    cached = self._intra_factors[n.index] = (cached[0], cached[1], rate, self._intra(cached[1]))
                factors = cached[3]
            for f in factors:
                graph.add(f)
        odo = gtsam.noiseModel.Diagonal.Sigmas(
            np.array([pg.odometry_translation_sigma_m, pg.odometry_translation_sigma_m,
                      math.radians(pg.odometry_rotation_sigma_deg)])
        )
        for a, b in zip(nodes[:-1], nodes[1:]):
            cached = self._odometry_factors.get((a.index, b.index))  # (relative (x, y, yaw), ns, rate, factor)
            if cached is None or cached[2] != rate:
                if cached:
                    rel, dt_ns = cached[0], cached[1]
                else:
                    r = compose(inverse(a.pose_local), b.pose_local)
                    rel, dt_ns = (float(r[0]), float(r[1]), float(r[2])), b.stamp_ns - a.stamp_ns
                f = gtsam.BetweenFactorPose2(_X(a.index), _X(b.index), _less_yaw(rel, rate, dt_ns), odo)
                cached = self._odometry_factors[(a.index, b.index)] = (rel, dt_ns, rate, f)
            graph.add(cached[3])
        for ci, c in enumerate(self.closures):
            if ci in exclude:
                continue
            # An untied node's closures keep their full pull: its stretch drifted (along the
            # direction its scans left open, mostly), and they are what can bring it back.
            key = (c.node, c.submap, c.node in loosen)
            cached = self._closure_factor_cache.get(key)
            if cached is None or cached[0] is not c:
                cached = self._closure_factor_cache[key] = (c, self._closure_factors(c, isotropic=key[2]))
            for f in cached[1]:
                graph.add(f)
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(pg.max_iterations)
        if online:
            params.setRelativeErrorTol(pg.online_relative_error_tol)
        result = gtsam.LevenbergMarquardtOptimizer(graph, values, params).optimize()
        self._values = result
        self._last_graph = graph
        # All poses at once, in the result's key order; a key's character and index from its bits
        # (gtsam.Symbol's layout: the character in the top 8 of 64), not a Symbol per key.
        poses = gtsam.utilities.extractPose2(result)
        keys = np.asarray(result.keys(), np.uint64)
        chars = (keys >> np.uint64(56)).tolist()
        indices = (keys & np.uint64((1 << 56) - 1)).tolist()
        for c, i, pose in zip(chars, indices, poses):
            (self.node_global if c == _NODE_CHAR else self.submap_global)[i] = pose.copy()
        self.n_optimizations += 1
        self._measure_heading_drift()

    def node_position_covariances(self) -> np.ndarray:
        """(N, 2, 2) each node's position covariance in the map frame, from gtsam's marginals of the
        last optimized graph (its robust factors at their final weights). A diagnostic, not a
        quality measure: the module docstring gives how far it understates the error
        (``benchmarks/graph_marginals.py`` measures it)."""
        if self._last_graph is None:
            raise RuntimeError("the graph has not been optimized yet")
        marginals = gtsam.Marginals(self._last_graph, self._values)
        out = np.empty((len(self._nodes), 2, 2))
        for i, n in enumerate(self._nodes):
            # gtsam's Pose2 covariance is in the pose's own frame: turned by its heading.
            c = marginals.marginalCovariance(_X(n.index))[:2, :2]
            R = rot2(float(self.node_global[n.index][2]))
            out[i] = R @ c @ R.T
        return out

    def _measure_heading_drift(self) -> None:
        """Refit :attr:`heading_drift_rad_s` on the optimized graph (see ``pose_graph.heading_drift_min_span_s``).

        The optimized heading minus the local one falls at the local drift's rate where closures hold
        the graph to the map; the factors already carry the last estimate taken out, so the slope is
        measured against the local poses themselves and replaces it (a fixed point, not a sum).
        """
        span = self.cfg.pose_graph.heading_drift_min_span_s
        nodes = self._nodes
        if span is None or len(nodes) < 3 or (nodes[-1].stamp_ns - nodes[0].stamp_ns) * 1e-9 < span:
            return
        accepted = self.accepted_closures()
        if not self.anchors(accepted):
            return
        d = heading_drift(np.array([n.stamp_ns for n in nodes], np.int64), np.array([n.pose_local[2] for n in nodes]),
                          np.array([self.node_global[n.index][2] for n in nodes]))
        if d is None:
            return
        rate = -d.rate_rad_s
        if self.cfg.pose_graph.heading_drift_from_closures:
            rate += self._closure_yaw_drift(accepted)
        self.heading_drift_rad_s = rate  # the cached factors with the old rate are rebuilt

    def _closure_yaw_drift(self, accepted: list[LoopClosure]) -> float:
        """The drift rate (rad/s) the optimized graph still owes its accepted closures.

        Where the intra-submap and odometry yaw are stiff, the graph keeps the local heading's shape
        and the slope of optimized minus local yaw holds only the part of the drift the closures
        could bend out. The rest stays in the closures' yaw residuals, in proportion to the time
        from the submap's first node to the closing node: a least-squares slope through the origin.
        """
        num = den = 0.0
        for c in accepted:
            start_ns = self._started_ns(c.submap)
            if start_ns is None:
                continue
            dt = (self._nodes[c.node].stamp_ns - start_ns) * 1e-9
            residual = wrap_angle(float(c.relative_pose[2]) - (self.node_global[c.node][2] - self.submap_global[c.submap][2]))
            num += residual * dt
            den += dt * dt
        return -num / den if den > 0 else 0.0
