"""Nodes that travelled far along directions their scans left open, with no anchor since, are flagged."""

import numpy as np

from tofslam.slam.config import family_defaults
from tofslam.slam.local_builder import Node, Scan, Submap, compose, inverse
from tofslam.slam.pose_graph import LoopClosure, PoseGraph

N = 100   # nodes 0.1 m and 0.2 s apart along x; submap k holds nodes 10k .. 10k + 9


def _scan():
    z2 = np.zeros((0, 2), np.float32)
    return Scan(0, 0, z2, z2, z2, z2, 0, 0, np.zeros(0, int), z2, np.zeros(0, int), np.zeros(0, np.int64))


def _graph(open_drift_m: float, degenerate: range, direction=(1.0, 0.0)) -> PoseGraph:
    """A straight 10 m flight along x whose nodes in ``degenerate`` left ``direction`` open."""
    cfg = family_defaults("multizone")
    cfg = cfg.model_copy(update={"loop_closure": cfg.loop_closure.model_copy(update={"open_drift_m": open_drift_m})})
    graph = PoseGraph(cfg, np.random.default_rng(0))
    submaps = [Submap(k, np.array([k * 1.0, 0.0, 0.0]), None, finished=k < N // 10 - 1,
                      node_ids=list(range(10 * k, 10 * k + 10))) for k in range(N // 10)]
    for i in range(N):
        node = Node(i, i * 200_000_000, np.array([0.1 * i, 0.0, 0.0]), _scan(), 0.8, 0.5, i in degenerate,
                    np.array(direction, float), [], [i // 10], i // 10, True, False)
        graph.add_node(node, submaps[: i // 10 + 1])
    return graph


def _flagged(graph: PoseGraph) -> list[int]:
    graph.mark_open_drift()
    return [n.index for n in graph._nodes if "open_drift" in n.flags]


def _close(graph: PoseGraph, node: int, submap: int) -> None:
    rel = compose(inverse(graph.submap_global[submap]), graph.node_global[node])
    graph.closures.append(LoopClosure(node, submap, rel, 0.8))


def test_travel_along_the_open_direction_past_the_limit_is_flagged():
    # Degenerate from node 20 on (its step from node 19 counts): 0.1 m per node, so 3.1 m of open
    # travel at node 50.
    assert _flagged(_graph(3.0, range(20, N))) == list(range(50, N))


def test_travel_across_the_open_direction_does_not_count():
    # The flight is along x; a scan that leaves y open says nothing about the x travel.
    assert _flagged(_graph(3.0, range(20, N), direction=(0.0, 1.0))) == []


def test_well_constrained_nodes_do_not_add_travel():
    # Two 2 m degenerate stretches with constrained nodes between them: 4 m in all, flagged
    # once the second stretch brings the sum past 3 m.
    graph = _graph(3.0, list(range(10, 30)) + list(range(60, 80)))
    assert _flagged(graph) == list(range(70, N))


def test_a_closure_against_an_old_submap_resets_the_travel():
    graph = _graph(3.0, range(20, N))
    _close(graph, 80, 0)   # submap 0 finished at node 9, 14 s before node 80
    assert _flagged(graph) == list(range(50, 80))   # and 1.9 m since, by the last node


def test_a_closure_against_a_recent_submap_is_no_anchor():
    graph = _graph(3.0, range(20, N))
    _close(graph, 80, 7)   # submap 7 finished at node 79: moments before
    assert _flagged(graph) == list(range(50, N))


def test_zero_turns_the_flag_off():
    assert _flagged(_graph(0.0, range(N))) == []
