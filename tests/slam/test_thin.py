"""Nodes after a stretch of matches on few hits are flagged 'thin' (a report: the poses do not change)."""

import numpy as np

from tofslam.slam.config import family_defaults
from tofslam.slam.local_builder import MatchRecord, Node, Scan, Submap, compose, inverse
from tofslam.slam.pose_graph import LoopClosure, PoseGraph

N = 40   # nodes 0.1 m and 0.2 s apart along x; submap k holds nodes 10k .. 10k + 9
RICH, THIN = 40, 10   # hits per scan; the multizone closures need 20
STRETCH = range(5, 27)   # 4.4 s of thin matches from the last good node (4)


def _scan(hits: int) -> Scan:
    z2 = np.zeros((0, 2), np.float32)
    h2 = np.zeros((hits, 2), np.float32)
    return Scan(0, 0, h2, h2, z2, z2, hits, 0, np.zeros(0, int), z2, np.zeros(hits, np.int64), np.zeros(hits, np.int64))


def _graph(hits: dict[int, int], flags: dict[int, str] | None = None) -> PoseGraph:
    """A straight flight, every node matched on RICH hits except those in ``hits``."""
    flags = flags or {}
    graph = PoseGraph(family_defaults("multizone"), np.random.default_rng(0))
    submaps = [Submap(k, np.array([k * 1.0, 0.0, 0.0]), None, node_ids=list(range(10 * k, 10 * k + 10)))
               for k in range(4)]
    record = MatchRecord(np.zeros(3), np.eye(3), RICH)
    for i in range(N):
        node = Node(i, i * 200_000_000, np.array([0.1 * i, 0.0, 0.0]), _scan(hits.get(i, RICH)), 0.8, 0.5, False,
                    np.zeros(2), [flags[i]] if i in flags else [], [i // 10], i // 10, True, False, match=record)
        graph.add_node(node, submaps[: i // 10 + 1])
    return graph


def _thin(graph: PoseGraph) -> list[int]:
    graph.mark_thin()
    return [n.index for n in graph._nodes if "thin" in n.flags]


def test_a_long_thin_stretch_flags_itself_and_everything_after_it_without_a_closure():
    graph = _graph({i: THIN for i in STRETCH})
    assert _thin(graph) == list(range(5, N))


def test_a_closure_to_a_submap_from_before_the_stretch_ends_it_at_its_node():
    graph = _graph({i: THIN for i in STRETCH})
    rel = compose(inverse(graph.submap_global[0]), graph.node_global[35])
    graph.closures.append(LoopClosure(35, 0, rel, 0.8))
    assert _thin(graph) == list(range(5, 35))


def test_a_shorter_thin_stretch_flags_nothing_unless_the_config_says_so():
    graph = _graph({i: THIN for i in range(5, 20)})   # 3 s
    assert _thin(graph) == []
    graph.cfg.loop_closure.thin_after_s = 2.0
    assert _thin(graph) == list(range(5, N))


def test_the_threshold_is_the_closures_min_hits_unless_set():
    graph = _graph({i: THIN for i in STRETCH})
    graph.cfg.loop_closure.min_hits = THIN   # 10 hits are enough to close a loop with now
    assert _thin(graph) == []
    graph.cfg.loop_closure.thin_below_hits = THIN + 1
    assert _thin(graph) == list(range(5, N))


def test_zero_turns_it_off():
    graph = _graph({i: THIN for i in STRETCH})
    graph.cfg.loop_closure.thin_below_hits = 0
    assert _thin(graph) == []


def test_unmatched_nodes_are_not_thin_matches_and_flagged_nodes_keep_their_flags():
    graph = _graph({i: THIN for i in STRETCH}, flags={12: "low_score"})
    for i in STRETCH:
        graph._nodes[i].match = None   # no match: the prediction (few_hits would say so)
    assert _thin(graph) == []
    graph = _graph({i: THIN for i in STRETCH}, flags={12: "low_score"})
    got = _thin(graph)
    assert 12 not in got and graph._nodes[12].flags == ["low_score"]
    assert got == [i for i in range(5, N) if i != 12]


def test_thin_nodes_are_neither_untied_nor_searched_again(monkeypatch):
    graph = _graph({i: THIN for i in STRETCH})
    assert 30 in _thin(graph)
    assert graph.untied_nodes() == frozenset()
    graph.pyramids = {0: None}
    searched = []
    monkeypatch.setattr(graph, "_try_closure", lambda node, k, sample=True: searched.append(node.index))
    assert graph.search_flagged() == 0 and searched == []


def test_the_flag_does_not_move_a_pose():
    """Every node of the synthetic loop is thin at 1000 hits; the trajectory is the one without the flag."""
    from tofslam.slam import run_slam
    from tofslam.slam.synthetic import synthetic_loop_flight

    fl = synthetic_loop_flight(30.0)
    on = run_slam(fl, config={"loop_closure": {"thin_below_hits": 1000}}, evaluate_ground_truth=False)
    off = run_slam(fl, config={"loop_closure": {"thin_below_hits": 0}}, evaluate_ground_truth=False)
    assert sum("thin" in n.flags for n in on.output.nodes) > len(on.output.nodes) // 2
    assert not any("thin" in n.flags for n in off.output.nodes)
    np.testing.assert_array_equal(on.trajectory.positions_xyz, off.trajectory.positions_xyz)
