"""Nodes after a long low-quality stretch are flagged 'unverified' until a closure re-anchors them."""

import numpy as np
import pytest

from tofslam.slam.config import family_defaults
from tofslam.slam.local_builder import Node, Scan, Submap, compose, inverse
from tofslam.slam.pose_graph import LoopClosure, PoseGraph

N = 40   # nodes 0.1 m and 0.2 s apart along x; submap k holds nodes 10k .. 10k + 9


def _scan():
    z2 = np.zeros((0, 2), np.float32)
    return Scan(0, 0, z2, z2, z2, z2, 0, 0, np.zeros(0, int), z2, np.zeros(0, int), np.zeros(0, np.int64))


def _graph(weak: dict[int, str]) -> PoseGraph:
    """A straight flight whose nodes ``weak`` carry the given flag."""
    graph = PoseGraph(family_defaults("multizone"), np.random.default_rng(0))
    submaps = [Submap(k, np.array([k * 1.0, 0.0, 0.0]), None, node_ids=list(range(10 * k, 10 * k + 10)))
               for k in range(4)]
    for i in range(N):
        flags = [weak[i]] if i in weak else []
        node = Node(i, i * 200_000_000, np.array([0.1 * i, 0.0, 0.0]), _scan(), 0.8, 0.5, False, np.zeros(2), flags,
                    [i // 10], i // 10, True, False)
        graph.add_node(node, submaps[: i // 10 + 1])
    return graph


def _close(graph: PoseGraph, node: int, submap: int, offset_m: float = 0.0) -> None:
    """A closure that agrees with the graph (or is ``offset_m`` off along y)."""
    rel = compose(inverse(graph.submap_global[submap]), graph.node_global[node]) + np.array([0.0, offset_m, 0.0])
    graph.closures.append(LoopClosure(node, submap, rel, 0.8))


def _unverified(graph: PoseGraph) -> list[int]:
    graph.mark_unverified()
    return [n.index for n in graph._nodes if "unverified" in n.flags]


def test_a_long_stretch_leaves_everything_after_it_unverified_without_a_closure():
    # Nodes 10..21: 2.2 s of dead reckoning.
    graph = _graph({i: "few_hits" for i in range(10, 22)})
    assert _unverified(graph) == list(range(22, N))


def test_a_closure_to_a_submap_from_before_the_stretch_verifies_from_its_node_on():
    graph = _graph({i: "few_hits" for i in range(10, 22)})
    _close(graph, 30, 0)
    assert _unverified(graph) == list(range(22, 30))


def test_a_closure_from_before_the_stretch_to_a_later_submap_verifies_from_that_submap_on():
    graph = _graph({i: "few_hits" for i in range(10, 22)})
    _close(graph, 5, 3)   # submap 3 starts at node 30
    assert _unverified(graph) == list(range(22, 30))


def test_a_closure_the_optimized_graph_overruled_verifies_nothing():
    graph = _graph({i: "few_hits" for i in range(10, 22)})
    _close(graph, 30, 0, offset_m=0.5)
    assert _unverified(graph) == list(range(22, N))


def test_a_closure_within_the_stretch_submaps_verifies_nothing():
    graph = _graph({i: "few_hits" for i in range(10, 22)})
    _close(graph, 35, 2)   # submap 2 began at node 20, inside the stretch
    assert _unverified(graph) == list(range(22, N))


def test_a_short_stretch_is_only_its_own_flags():
    graph = _graph({i: "low_score" for i in range(10, 15)})   # 0.8 s
    assert _unverified(graph) == []


def test_good_nodes_inside_a_stretch_join_it():
    weak = {i: "few_hits" for i in list(range(10, 16)) + list(range(18, 22))}   # 16, 17 are good
    graph = _graph(weak)
    _close(graph, 30, 0)
    assert _unverified(graph) == [16, 17] + list(range(22, 30))


def test_new_ground_alone_does_not_start_a_stretch():
    graph = _graph({i: "unmapped" for i in range(10, 22)})
    assert _unverified(graph) == []


@pytest.mark.parametrize("after_s", [0.0, 3.0])
def test_the_threshold_is_the_config_s(after_s):
    graph = _graph({i: "few_hits" for i in range(10, 22)})   # 2.2 s
    graph.cfg.loop_closure.unverified_after_s = after_s
    assert _unverified(graph) == []


def test_a_data_gap_counts_from_the_last_good_node():
    # No data for 2.2 s between node 0 (at 0 s) and node 1 (at 2.2 s); 0.2 s apart after that.
    graph = _graph({})
    for k, n in enumerate(graph._nodes[1:], start=1):
        n.stamp_ns = (k + 10) * 200_000_000
    graph._nodes[1].flags.append("data_gap")
    assert _unverified(graph) == list(range(2, N))


@pytest.fixture(scope="module")
def outage_runs():
    """The synthetic loop flown with all its readings, and with none for 3 s from 10 s on."""
    from dataclasses import replace

    from tofslam.slam import run_slam
    from tofslam.slam.synthetic import synthetic_loop_flight

    fl = synthetic_loop_flight(30.0)
    tof = fl.tof
    t0 = int(tof.stamps_ns[0])
    out = tof.stamps_ns > t0 + 10_000_000_000
    out &= tof.stamps_ns < t0 + 13_000_000_000
    cut = replace(tof, **{f: getattr(tof, f)[~out] for f in
                          ("stamps_ns", "header_stamps_ns", "points_base", "ranges_m", "sensor", "zone", "status")})
    return t0, run_slam(fl), run_slam(replace(fl, tof=cut))


def test_a_clean_flight_has_no_unverified_node(outage_runs):
    _, clean, _ = outage_runs
    assert not [n for n in clean.output.nodes if "unverified" in n.flags]


def test_after_a_three_second_outage_the_nodes_are_unverified(outage_runs):
    t0, _, cut = outage_runs
    t = {n.index: (n.stamp_ns - t0) * 1e-9 for n in cut.output.nodes}
    unverified = [t[n.index] for n in cut.output.nodes if "unverified" in n.flags]
    gap_node = [t[n.index] for n in cut.output.nodes if "data_gap" in n.flags]
    assert len(gap_node) == 1 and 13.0 <= gap_node[0] < 13.5
    assert unverified and min(unverified) > gap_node[0]
    # Every node of the first 2 s after the outage is flagged one way or the other.
    after = [n for n in cut.output.nodes if gap_node[0] <= t[n.index] <= gap_node[0] + 2.0]
    assert len(after) >= 5 and all(n.flags for n in after)


def test_a_single_map_conflict_starts_a_stretch_however_short():
    # One node whose hits an older submap saw as free: the pose is off already, no duration needed.
    graph = _graph({15: "map_conflict"})
    assert _unverified(graph) == list(range(16, N))
    graph = _graph({15: "map_conflict"})
    _close(graph, 30, 0)
    assert _unverified(graph) == list(range(16, 30))
    graph = _graph({15: "low_score"})   # the same single node with a low score stays alone
    assert _unverified(graph) == []
