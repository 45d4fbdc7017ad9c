"""The last optimization keeps, per stretch of untied nodes, the closures that agree with each other."""

import numpy as np
import pytest

from tofslam.slam.config import family_defaults
from tofslam.slam.local_builder import Node, Scan, Submap, compose, inverse
from tofslam.slam.pose_graph import LoopClosure, PoseGraph

N = 60   # nodes 0.1 m and 0.2 s apart along x; submap k holds nodes 10k .. 10k + 9


def _scan():
    z2 = np.zeros((0, 2), np.float32)
    return Scan(0, 0, z2, z2, z2, z2, 0, 0, np.zeros(0, int), z2, np.zeros(0, int), np.zeros(0, np.int64))


def _graph(untied: range, tau: float | None = 0.3, x0: float = 0.0) -> PoseGraph:
    """A straight flight (from ``x0`` along x) whose nodes ``untied`` carry 'unverified'."""
    cfg = family_defaults("multizone").model_copy(deep=True)
    cfg.loop_closure.final_consensus_m = tau
    cfg.loop_closure.final_consensus_window_s = 2.0
    graph = PoseGraph(cfg, np.random.default_rng(0))
    submaps = [Submap(k, np.array([x0 + k * 1.0, 0.0, 0.0]), None, node_ids=list(range(10 * k, 10 * k + 10)))
               for k in range(N // 10)]
    for i in range(N):
        node = Node(i, i * 200_000_000, np.array([x0 + 0.1 * i, 0.0, 0.0]), _scan(), 0.8, 0.5, False, np.zeros(2),
                    ["unverified"] if i in untied else [], [i // 10], i // 10, True, False)
        graph.add_node(node, submaps[: i // 10 + 1])
    return graph


def _close(graph: PoseGraph, node: int, submap: int, shift_xy: tuple[float, float], yaw: float = 0.0) -> int:
    """A closure that puts ``node`` ``shift_xy`` away from its current pose (and turns it by ``yaw``
    rad); returns its index."""
    at = graph.node_global[node] + np.array([shift_xy[0], shift_xy[1], yaw])
    graph.closures.append(LoopClosure(node, submap, compose(inverse(graph.submap_global[submap]), at), 0.8))
    return len(graph.closures) - 1


def test_the_correction_a_closure_implies_is_its_pose_against_the_local_one():
    graph = _graph(range(0))
    i = _close(graph, 35, 0, (0.2, -0.7))
    corr = graph.closure_correction(graph.closures[i])
    # The local and global poses coincide here (no optimization yet), so the correction is the shift.
    assert corr == pytest.approx([0.2, -0.7, 0.0], abs=1e-9)


def test_closures_that_disagree_with_their_stretchs_majority_are_left_out():
    graph = _graph(range(30, 50))
    agree = [_close(graph, n, 0, (0.0, 0.6 + 0.05 * (n % 3))) for n in (40, 41, 42, 43, 44)]
    wrong = [_close(graph, n, 1, (1.1, 0.7)) for n in (42, 45)]     # agree with each other, not the rest
    lone = _close(graph, 46, 2, (0.0, -0.4))
    tied = _close(graph, 20, 0, (2.0, 2.0))                           # not an untied node: never judged
    out = graph.consensus_outliers(graph.untied_nodes())
    assert out == frozenset(wrong + [lone])
    assert not out & set(agree) and tied not in out


def test_closures_agree_by_where_they_put_each_others_nodes_not_by_their_yaw_far_from_the_origin():
    # 20 m from the map's origin the closures' yaw differs by +-1 deg, which turns their corrections
    # by 0.35 m there; at their nodes, 0.1-0.4 m apart, it is millimetres.
    graph = _graph(range(30, 50), x0=20.0)
    agree = [_close(graph, n, 0, (0.0, 0.6), np.radians(1.0 if n % 2 else -1.0)) for n in (40, 41, 42, 43)]
    wrong = _close(graph, 44, 0, (0.0, 0.1))
    assert graph.consensus_outliers(graph.untied_nodes()) == frozenset({wrong})
    off = graph.closure_correction(graph.closures[agree[0]])[:2] - graph.closure_correction(graph.closures[agree[1]])[:2]
    assert np.hypot(*off) > 0.6  # the corrections themselves, compared at the origin, disagree


def test_a_tie_or_a_stretch_of_two_decides_nothing():
    graph = _graph(range(30, 50))
    for n in (40, 41):
        _close(graph, n, 0, (0.0, 0.6))
    for n in (42, 43):
        _close(graph, n, 0, (0.0, -0.6))
    assert graph.consensus_outliers(graph.untied_nodes()) == frozenset()
    graph = _graph(range(30, 50))
    _close(graph, 40, 0, (0.0, 0.6))
    _close(graph, 41, 0, (0.0, -0.6))
    assert graph.consensus_outliers(graph.untied_nodes()) == frozenset()


def test_stretches_further_apart_than_the_window_are_judged_apart():
    # Nodes 31-33 and 45-47 are 2.4 s apart, beyond the 2 s window: each stretch has its own
    # consensus, though the two disagree with each other.
    graph = _graph(range(30, 50))
    first = [_close(graph, n, 0, (0.0, 0.6)) for n in (31, 32, 33)]
    second = [_close(graph, n, 0, (0.0, -0.6)) for n in (45, 46, 47)]
    assert graph.consensus_outliers(graph.untied_nodes()) == frozenset()
    graph.cfg.loop_closure.final_consensus_window_s = 3.0  # one stretch of six: a tie, nothing decided
    assert graph.consensus_outliers(graph.untied_nodes()) == frozenset()
    _close(graph, 48, 0, (0.02, -0.6))  # now the second set outnumbers the first
    assert graph.consensus_outliers(graph.untied_nodes()) == frozenset(first)
    assert not set(second) & graph.consensus_outliers(graph.untied_nodes())


def test_off_without_a_radius_and_when_nothing_is_untied():
    graph = _graph(range(30, 50), tau=None)
    for n, dy in ((40, 0.6), (41, 0.6), (42, 0.6), (43, -0.9)):
        _close(graph, n, 0, (0.0, dy))
    assert graph.consensus_outliers(graph.untied_nodes()) == frozenset()
    graph.cfg.loop_closure.final_consensus_m = 0.3
    assert graph.consensus_outliers(graph.untied_nodes()) == frozenset({3})
    assert graph.consensus_outliers(frozenset()) == frozenset()


def test_the_left_out_closures_do_not_pull_the_last_optimization():
    # Nodes 40-59 drifted nowhere, but two wrong closures (1 m off, agreeing with each other)
    # against five right ones: left out, the end stays where the right ones put it.
    ends = {}
    for tau in (None, 0.3):
        graph = _graph(range(40, 60), tau=tau)
        graph.cfg.pose_graph.untied_intra_sigma_m = 100.0
        for n in (50, 52, 54, 56, 58):
            _close(graph, n, 1, (0.0, 0.0))
        for n in (51, 53):
            _close(graph, n, 1, (0.0, 1.0))
        untied = graph.untied_nodes()
        graph.optimize(loosen=untied, exclude=graph.consensus_outliers(untied))
        ends[tau] = np.array([graph.node_global[n][1] for n in range(50, 60)])
    assert np.abs(ends[0.3]).max() < 0.01
    assert np.abs(ends[None]).max() > 0.1


def test_closures_against_a_submap_built_along_the_drift_carry_little_weight():
    # Submap 4 holds nodes 40-49, all untied: its four closures agree with each other and outnumber
    # the three against submap 0, whose nodes are all tied, but weigh nothing.
    graph = _graph(range(40, 60))
    drifted = [_close(graph, n, 4, (0.0, 0.0)) for n in (52, 53, 54, 55)]
    mapped = [_close(graph, n, 0, (0.0, 0.8)) for n in (52, 54, 56)]
    assert graph.consensus_outliers(graph.untied_nodes()) == frozenset(drifted)
    # Half of submap 4 tied (nodes 40-44 trusted): 4 x 0.5 = 2 against 3, still outweighed.
    graph = _graph(range(45, 60))
    drifted = [_close(graph, n, 4, (0.0, 0.0)) for n in (52, 53, 54, 55)]
    mapped = [_close(graph, n, 0, (0.0, 0.8)) for n in (52, 54, 56)]
    assert graph.consensus_outliers(graph.untied_nodes()) == frozenset(drifted)
    _close(graph, 57, 4, (0.0, 0.0))  # 5 x 0.5 = 2.5, and one more: 3 x 0.5 = 3 ties 3
    _close(graph, 58, 4, (0.0, 0.0))
    assert graph.consensus_outliers(graph.untied_nodes()) == frozenset()
    assert mapped


def test_the_kept_set_agrees_within_itself_not_only_with_one_closure():
    from tofslam.slam.pose_graph import _greedy_clique

    # 0 agrees with 1 and 2, which disagree with each other (a star, not a clique); 3 and 4 agree
    # with each other and with 1.
    agree = np.eye(5, dtype=bool)
    for a, b in ((0, 1), (0, 2), (1, 3), (1, 4), (3, 4)):
        agree[a, b] = agree[b, a] = True
    taken = _greedy_clique(agree, np.ones(5, bool), np.ones(5))
    assert np.flatnonzero(taken).tolist() == [1, 3, 4]
    among = np.array([True, False, True, False, True])
    assert np.flatnonzero(_greedy_clique(agree, among, np.ones(5))).tolist() == [0, 2]
    # Weighed: 0 and 2 weigh nothing, so 4 alone outweighs them and is taken first.
    assert np.flatnonzero(_greedy_clique(agree, among, np.array([0.0, 1, 0, 1, 1]))).tolist() == [4]


def _scan_with_hits(n: int):
    hits = np.zeros((n, 2), np.float32)
    z2 = np.zeros((0, 2), np.float32)
    return Scan(0, 0, hits, hits, z2, z2, n, 0, np.zeros(0, int), z2, np.full(n, -1), np.zeros(n, np.int64))


def _pulled_stretch(matched: bool) -> np.ndarray:
    """y of nodes 30-39 (submap 3, all untied) after a closure pulls node 35 0.5 m sideways in the
    last optimization (and others hold nodes 45-55 in place); their scans hold them (``matched``:
    40 hits, not degenerate) or not."""
    cfg = family_defaults("multizone").model_copy(deep=True)
    cfg.pose_graph.untied_intra_sigma_m = 100.0
    cfg.pose_graph.untied_matched_intra_sigma_m = 0.05
    graph = PoseGraph(cfg, np.random.default_rng(0))
    submaps = [Submap(k, np.array([k * 1.0, 0.0, 0.0]), None, node_ids=list(range(10 * k, 10 * k + 10))) for k in range(6)]
    for i in range(N):
        untied = 30 <= i < 40
        node = Node(i, i * 200_000_000, np.array([0.1 * i, 0.0, 0.0]),
                    _scan_with_hits(40) if (matched or not untied) else _scan(), 0.8, 0.5, False, np.zeros(2),
                    ["unverified"] if untied else [], [i // 10], i // 10, True, False)
        graph.add_node(node, submaps[: i // 10 + 1])
    _close(graph, 35, 1, (0.0, 0.5))
    for n in (45, 50, 55):  # the flight after the stretch is held where it is
        _close(graph, n, 1, (0.0, 0.0))
    graph.optimize(loosen=graph.untied_nodes())
    return np.array([graph.node_global[i][1] for i in range(30, 40)])


def test_an_untied_stretch_its_scans_hold_moves_with_its_submap_and_one_they_do_not_bends():
    held, free = _pulled_stretch(True), _pulled_stretch(False)
    # Held to submap 3, the stretch moves as one block: its ends nearly as far as node 35.
    assert held.min() > 0.7 * held[5]
    # Free, it bends where it is pulled: node 35 goes furthest, the ends less than half as far.
    assert free[5] > 0.4 and max(free[0], free[9]) < 0.45 * free[5]
