"""A closed loop with planted drift is pulled back by loop closure (branch and bound + gtsam)."""

import math

import numpy as np
import pytest

from tofslam.slam.config import family_defaults
from tofslam.slam.grid import ProbabilityGrid
from tofslam.slam.local_builder import Node, Scan, Submap, compose, inverse, transform_xy
from tofslam.slam.pose_graph import PoseGraph
from tofslam.slam.synthetic import box_world


def _scan(rel):
    """A Scan holding the scan-frame hits ``rel`` (no misses)."""
    z = np.zeros((len(rel), 2), np.float32)
    return Scan(0, 0, rel.astype(np.float32), z, np.zeros((0, 2), np.float32), np.zeros((0, 2), np.float32),
                len(rel), 0, np.zeros(0, int), np.zeros((0, 2), np.float32), np.full(len(rel), -1), np.zeros(len(rel), np.int64))


def _node(i, pose_local, scan, submaps):
    return Node(i, i * 200_000_000, np.asarray(pose_local, float), scan, 0.8, 0.5, False, np.zeros(2), [], submaps,
                submaps[0], True, False)


def _drifted_loop(planar_scan_xy, sampling_ratio: float, ramp: tuple[int, int] = (0, 40), min_score: float = 0.55,
                  drift_end: tuple[float, float, float] = (0.30, -0.20, 3.0), linear_window_m: float = 1.0):
    """A loop around the room whose local SLAM drifted linearly to ``drift_end`` (m, m, degrees) at
    the end, over the nodes ``ramp`` (from, to); the last six nodes, back near the start, are
    searched against submap 0 (the share ``sampling_ratio`` of them). Returns (graph, truth, n)."""
    world = box_world()
    cfg = family_defaults("multizone").model_copy(deep=True)
    cfg.loop_closure.sampling_ratio = sampling_ratio
    cfg.loop_closure.min_score = min_score
    cfg.loop_closure.max_distance_m = 3.0
    cfg.loop_closure.linear_window_m = linear_window_m
    n = 40
    ph = np.linspace(0, 2 * np.pi, n)
    truth = np.column_stack([1.4 * np.sin(ph), 0.8 * (1 - np.cos(ph)) - 0.4, 0.3 * np.sin(ph)])
    share = np.clip((np.arange(n) - ramp[0]) / max(ramp[1] - 1 - ramp[0], 1), 0.0, 1.0)
    drift = np.outer(share, [drift_end[0], drift_end[1], math.radians(drift_end[2])])
    local = truth + drift
    g = cfg.grid
    submaps, nodes = [], []
    for k in range(4):
        sm = Submap(k, np.array([local[10 * k, 0], local[10 * k, 1], 0.0]),
                    ProbabilityGrid(0.05, local[10 * k, :2], 4.0, g.hit_probability, g.miss_probability,
                                    g.min_probability, g.max_probability, g.unknown_probability, g.match_floor_probability))
        submaps.append(sm)
    graph = PoseGraph(cfg, np.random.default_rng(0))
    for i in range(n):
        k = min(i // 10, 3)
        scan = _scan(planar_scan_xy(world, truth[i], n=120, reach=4.0))
        node = _node(i, local[i], scan, [k])
        sm = submaps[k]
        hits = transform_xy(local[i], scan.hits_xy.astype(float))
        sm.grid.insert(np.tile(local[i, :2], (len(hits), 1)), hits, np.ones(len(hits), bool), 0.6)
        sm.num_scans += 1
        sm.node_ids.append(i)
        nodes.append(node)
        graph.add_node(node, submaps[: k + 1])
        if i == 9:
            sm.finished = True
            graph.on_submap_finished(submaps[0])
        if i >= 34:  # back near the start: the end of the loop revisits submap 0's area
            graph.search_new_node(node)
    return graph, truth, n


def _errors_m(graph, truth, n) -> np.ndarray:
    """(n,) position error of every node in the frame of the first node (the gauge)."""
    T0 = compose(graph.node_global[0], inverse(truth[0]))
    est = np.array([compose(inverse(T0), graph.node_global[i]) for i in range(n)])
    return np.hypot(*(est[:, :2] - truth[:, :2]).T)


def _end_error_m(graph, truth, n) -> float:
    """The last node's position error in the frame of the first node."""
    return float(_errors_m(graph, truth, n)[n - 1])


def test_loop_closure_pulls_drifted_end_back_to_the_start(planar_scan_xy):
    graph, truth, n = _drifted_loop(planar_scan_xy, 1.0)
    before = np.hypot(*(graph.node_global[n - 1][:2] - truth[n - 1][:2] - (graph.node_global[0][:2] - truth[0][:2])))
    assert before > 0.3  # the planted drift is there before optimization
    closing = [c for c in graph.closures if c.node >= 34 and c.submap == 0]
    assert len(closing) >= 3
    graph.optimize()
    # Compare in the frame of the first node (the gauge).
    T0 = compose(graph.node_global[0], inverse(truth[0]))
    end_est = compose(inverse(T0), graph.node_global[n - 1])
    assert _end_error_m(graph, truth, n) < 0.08
    assert abs(end_est[2] - truth[n - 1][2]) < math.radians(1.0)
    # Without the closures the same graph keeps the drift.
    graph.closures.clear()
    graph.optimize()
    assert _end_error_m(graph, truth, n) > 0.3


def test_the_final_search_finds_the_closures_sampling_skipped_for_flagged_nodes_only(planar_scan_xy):
    graph, truth, n = _drifted_loop(planar_scan_xy, 1e-6)  # online, sampling skips every pair
    assert graph.closures == [] and graph.n_searches == 0
    assert graph.search_flagged() == 0  # nothing flagged: nothing searched
    for i in range(37, n):
        graph._nodes[i].flags.append("unmapped")
    added = graph.search_flagged()
    assert added >= 2 and {c.node for c in graph.closures} <= set(range(37, n))
    assert graph.search_flagged() == 0  # pairs searched once are not searched again
    graph.optimize()
    assert _end_error_m(graph, truth, n) < 0.1


def test_the_final_search_over_a_wider_window_reaches_nodes_drifted_beyond_the_online_one(planar_scan_xy):
    # 0.36 m of drift at the end: beyond an online search window of 0.1 m around the drifted pose.
    graph, truth, n = _drifted_loop(planar_scan_xy, 1.0, linear_window_m=0.1)
    assert not [c for c in graph.closures if c.node >= 34 and c.submap == 0]
    for i in range(34, n):
        graph._nodes[i].flags.append("unmapped")
    assert graph.search_flagged() == 0  # the same window again finds nothing
    assert _end_error_m(graph, truth, n) > 0.3
    graph.cfg.loop_closure.final_linear_window_m = 1.0
    added = graph.search_flagged()
    assert added >= 4 and all(c.node >= 34 and c.submap == 0 for c in graph.closures)
    assert graph.search_flagged() == 0  # searched once over the wide window too
    graph.optimize()
    assert _end_error_m(graph, truth, n) < 0.1
    # A pair that already gave a closure is not searched again: no node-submap pair twice.
    graph, _, _ = _drifted_loop(planar_scan_xy, 1.0)
    online = [(c.node, c.submap) for c in graph.closures]
    assert len(online) >= 3
    for i in range(34, n):
        graph._nodes[i].flags.append("unmapped")
    graph.cfg.loop_closure.final_linear_window_m = 2.0
    graph.search_flagged()
    pairs = [(c.node, c.submap) for c in graph.closures]
    assert len(pairs) == len(set(pairs)) and set(online) <= set(pairs)


def test_only_nodes_near_one_of_a_submaps_viewpoints_are_searched():
    # Submap 0 was seen from x = 0, 0.5, 1.0 (its centre: 0.5). A zone reading depends on where it
    # was seen from, so a node is searched against a submap only within max_distance_m of one of
    # its viewpoints, not of its centre.
    cfg = family_defaults("multizone").model_copy(deep=True)
    cfg.loop_closure.sampling_ratio = 1.0
    cfg.loop_closure.max_distance_m = 1.5
    cfg.loop_closure.min_hits = 3
    g = cfg.grid
    sm = Submap(0, np.zeros(3), ProbabilityGrid(0.05, np.zeros(2), 4.0, g.hit_probability, g.miss_probability,
                                                g.min_probability, g.max_probability, g.unknown_probability))
    wall = np.column_stack([np.linspace(-1, 3, 40), np.full(40, 1.0)])
    graph = PoseGraph(cfg, np.random.default_rng(0))
    for i, x in enumerate([0.0, 0.5, 1.0]):
        pose = np.array([x, 0.0, 0.0])
        node = _node(i, pose, _scan(wall - pose[:2]), [0])
        sm.grid.insert(np.tile(pose[:2], (len(wall), 1)), wall, np.ones(len(wall), bool), 0.6)
        sm.node_ids.append(i)
        graph.add_node(node, [sm])
    sm.finished = True
    graph.on_submap_finished(sm)
    assert graph.n_searches == 0  # its own nodes are never searched against it
    other = Submap(1, np.array([2.0, 0.0, 0.0]), sm.grid)
    for i, x in [(3, 2.4), (4, -1.6)]:  # 1.4 m from the viewpoint at 1.0; 1.6 m from the one at 0.0
        pose = np.array([x, 0.0, 0.0])
        node = _node(i, pose, _scan(wall - pose[:2]), [1])
        graph.add_node(node, [sm, other])
        before = graph.n_searches
        graph.search_new_node(node)
        # Both are within 2.1 m of the centre (0.5, 0); only the first is near a viewpoint.
        assert graph.n_searches - before == (1 if i == 3 else 0)


def test_loosened_untied_nodes_take_the_correction_where_the_drift_was(planar_scan_xy):
    # The local trajectory drifted only over nodes 20-33, which the end of the run judged
    # 'unverified'; the closures at the end must be absorbed there, not spread over the nodes
    # before it, which were right.
    errors = {}
    for loose in (None, 0.5):
        graph, truth, n = _drifted_loop(planar_scan_xy, 1.0, ramp=(20, 34), min_score=0.5)
        assert len(graph.closures) >= 3
        graph.cfg.pose_graph.untied_intra_sigma_m = loose
        for i in range(20, 34):
            graph._nodes[i].flags.append("unverified")
        assert graph.untied_nodes() == frozenset(range(20, 34))
        graph.optimize(loosen=graph.untied_nodes())
        errors[loose] = _errors_m(graph, truth, n)
    stiff, loose = errors[None], errors[0.5]
    assert stiff[:20].max() > 0.08 and loose[:20].max() < 0.06  # the good stretch stays put
    assert stiff[20:34].max() > 0.15 and loose[20:34].max() < 0.1
    assert loose[34:].max() < 0.05  # and the end is closed either way


def test_the_end_of_run_judgement_keeps_the_flags_of_the_nodes_it_is_told_to(planar_scan_xy):
    # Nothing in this loop is weak, so a fresh judgement flags nothing: the 'unverified' planted on
    # nodes 20-33 goes, except on the nodes kept (a stretch the last optimization bent into place).
    graph, _, n = _drifted_loop(planar_scan_xy, 1.0)
    graph.optimize()
    for i in range(20, 34):
        graph._nodes[i].flags.append("unverified")
    graph._nodes[22].flags.insert(0, "low_score")  # not an end-of-run flag: never dropped
    graph.judge_end_of_run(keep=frozenset(range(20, 26)))
    flagged = {i for i in range(n) if "unverified" in graph._nodes[i].flags}
    assert flagged == set(range(20, 26))
    assert graph._nodes[22].flags == ["low_score", "unverified"]


def test_a_closures_sigma_along_its_weak_direction_follows_the_information_ratio():
    from tofslam.slam.pose_graph import closure_weak_sigma

    assert closure_weak_sigma(1.0, 0.05, 0.5) == pytest.approx(0.05)
    assert closure_weak_sigma(0.25, 0.05, 0.5) == pytest.approx(0.10)  # sigma / sqrt(ratio)
    assert closure_weak_sigma(1e-6, 0.05, 0.5) == pytest.approx(0.5)  # capped
    assert closure_weak_sigma(0.0, 0.05, 0.5) == pytest.approx(0.5)


def test_a_loose_closure_pulls_across_its_weak_direction_and_hardly_along_it():
    # Submap fixed at the origin; the node held at (0, 0, 90 deg) by a 0.1 m prior; a closure puts
    # it at (1, 1) with its match loose along the submap's x (sigma 0.5 m, 0.05 m across). The
    # optimum is each axis's weighted mean: y = 0.01 / (0.01 + 0.0025) = 0.8, x = 0.01 / (0.01 +
    # 0.25) = 0.038. Turned by the node's heading the wrong way, x and y would swap.
    import gtsam

    from tofslam.slam.pose_graph import LoopClosure, _S, _X

    c = LoopClosure(0, 0, np.array([1.0, 1.0, math.pi / 2]), 0.8, np.array([1.0, 0.0]), 0.5)
    v = gtsam.Values()
    v.insert(_S(0), gtsam.Pose2(0, 0, 0))
    v.insert(_X(0), gtsam.Pose2(0, 0, math.pi / 2))

    def optimum(graph, closure, isotropic=False):
        g = gtsam.NonlinearFactorGraph()
        g.add(gtsam.PriorFactorPose2(_S(0), gtsam.Pose2(0, 0, 0), gtsam.noiseModel.Isotropic.Sigma(3, 1e-6)))
        g.add(gtsam.PriorFactorPose2(_X(0), gtsam.Pose2(0, 0, math.pi / 2),
                                     gtsam.noiseModel.Diagonal.Sigmas(np.array([0.1, 0.1, 1e-6]))))
        for f in graph._closure_factors(closure, isotropic):
            g.add(f)
        return gtsam.LevenbergMarquardtOptimizer(g, v, gtsam.LevenbergMarquardtParams()).optimize().atPose2(_X(0))

    # One factor, or the translation's and the yaw's apart (loop_closure.split_yaw): the same shape.
    for split in (False, True):
        cfg = family_defaults("multizone").model_copy(deep=True)
        cfg.loop_closure.huber_k = 1e3  # quadratic throughout: the closed form holds
        cfg.loop_closure.split_yaw = split
        graph = PoseGraph(cfg, np.random.default_rng(0))
        p = optimum(graph, c)
        assert p.y() == pytest.approx(0.8, abs=1e-3)
        assert p.x() == pytest.approx(0.01 / 0.26, abs=1e-3)
        # Isotropic (no weak direction, or an untied node's closure in the last optimization): both axes at 0.8.
        for p in (optimum(graph, LoopClosure(0, 0, c.relative_pose, 0.8)), optimum(graph, c, isotropic=True)):
            assert p.x() == pytest.approx(0.8, abs=1e-3) and p.y() == pytest.approx(0.8, abs=1e-3)


def test_a_split_closure_off_in_yaw_keeps_its_translations_pull():
    # Submap fixed at the origin; the node held at (0, 0) by a 0.1 m prior, its yaw fixed at 0; a
    # closure puts it at (0.05, 0.05) but 10 deg turned (sigmas 0.05 m, 1 deg, Huber at 1 sigma).
    # Split, the translation factor is inside its kernel's quadratic zone and gives the weighted
    # mean 0.05 * 0.01 / (0.01 + 0.0025) = 0.04 on each axis, while the yaw factor alone is
    # down-weighted. As one factor the 10-sigma yaw error scales the whole closure's weight down
    # about tenfold: 0.014.
    import gtsam

    from tofslam.slam.pose_graph import LoopClosure, _S, _X

    def optimum(split, yaw_sigma):
        cfg = family_defaults("multizone").model_copy(deep=True)
        cfg.loop_closure.split_yaw = split
        factors = PoseGraph(cfg, np.random.default_rng(0))._closure_factors(
            LoopClosure(0, 0, np.array([0.05, 0.05, math.radians(10.0)]), 0.8))
        g = gtsam.NonlinearFactorGraph()
        g.add(gtsam.PriorFactorPose2(_S(0), gtsam.Pose2(0, 0, 0), gtsam.noiseModel.Isotropic.Sigma(3, 1e-6)))
        g.add(gtsam.PriorFactorPose2(_X(0), gtsam.Pose2(0, 0, 0),
                                     gtsam.noiseModel.Diagonal.Sigmas(np.array([0.1, 0.1, yaw_sigma]))))
        assert len(factors) == (2 if split else 1)
        for f in factors:
            g.add(f)
        v = gtsam.Values()
        v.insert(_S(0), gtsam.Pose2(0, 0, 0))
        v.insert(_X(0), gtsam.Pose2(0, 0, 0))
        return gtsam.LevenbergMarquardtOptimizer(g, v, gtsam.LevenbergMarquardtParams()).optimize().atPose2(_X(0))

    p = optimum(True, 1e-6)
    assert p.x() == pytest.approx(0.04, abs=1e-3) and p.y() == pytest.approx(0.04, abs=1e-3)
    p = optimum(False, 1e-6)
    assert 0.01 < p.x() < 0.02 and 0.01 < p.y() < 0.02
    # With the node's yaw free (a 1 deg prior) the split yaw factor still pulls it, robustly: about
    # 1 deg of the 10, not the 5 deg of a quadratic mean.
    assert 0.5 < math.degrees(optimum(True, math.radians(1.0)).theta()) < 2.0
    # And each of the two leaves the other's part free: a metre off costs the yaw factor nothing,
    # 10 deg off costs the translation factor nothing.
    cfg = family_defaults("multizone").model_copy(deep=True)
    cfg.loop_closure.split_yaw = True
    t_factor, y_factor = PoseGraph(cfg, np.random.default_rng(0))._closure_factors(LoopClosure(0, 0, np.zeros(3), 0.8))
    v = gtsam.Values()
    v.insert(_S(0), gtsam.Pose2(0, 0, 0))
    v.insert(_X(0), gtsam.Pose2(1.0, -1.0, 0.0))
    assert y_factor.error(v) < 1e-5 < t_factor.error(v)
    v.update(_X(0), gtsam.Pose2(0, 0, math.radians(10.0)))
    assert t_factor.error(v) < 1e-5 < y_factor.error(v)


def _straight_run(planar_scan_xy, world, path, cfg):
    """Nodes 0-9 along ``path`` make submap 0 (finished), node 10 starts submap 1 and is searched
    against submap 0. Returns the graph."""
    g = cfg.grid
    poses = np.array(path)

    def submap(k, origin):
        return Submap(k, origin, ProbabilityGrid(0.05, origin[:2], 4.0, g.hit_probability, g.miss_probability,
                                                 g.min_probability, g.max_probability, g.unknown_probability,
                                                 g.match_floor_probability))

    sms = [submap(0, np.array([poses[0, 0], poses[0, 1], 0.0])), submap(1, poses[10].copy())]
    graph = PoseGraph(cfg, np.random.default_rng(0))
    for i, pose in enumerate(poses):
        scan = _scan(planar_scan_xy(world, pose, n=120, reach=2.0))
        k = 0 if i < 10 else 1
        hits = transform_xy(pose, scan.hits_xy.astype(float))
        sms[k].grid.insert(np.tile(pose[:2], (len(hits), 1)), hits, np.ones(len(hits), bool), 0.6)
        sms[k].num_scans += 1
        sms[k].node_ids.append(i)
        node = _node(i, pose, scan, [k])
        graph.add_node(node, sms[: k + 1])
        if i == 9:
            sms[0].finished = True
            graph.on_submap_finished(sms[0])
    graph.search_new_node(node)  # node 10, back over submap 0's ground
    return graph


def _shaped_cfg():
    cfg = family_defaults("multizone").model_copy(deep=True)
    cfg.loop_closure.sampling_ratio = 1.0
    cfg.loop_closure.max_distance_m = 3.0
    cfg.loop_closure.weak_direction_from = "either"
    cfg.loop_closure.max_weak_sigma_m = 0.5
    return cfg


CORRIDOR_PATH = [(2.0 + 0.1 * i, 0.1, 0.0) for i in range(11)]


def test_a_closure_in_a_corridor_is_loose_along_it_and_one_in_a_room_is_not(planar_scan_xy):
    from tofslam.slam.synthetic import corridor_world

    cfg = _shaped_cfg()
    out = {}
    for name, world, path in (("corridor", corridor_world(12.0, 1.6), CORRIDOR_PATH),
                              ("room", box_world(), [(-0.5 + 0.1 * i, 0.1, 0.0) for i in range(11)])):
        graph = _straight_run(planar_scan_xy, world, path, cfg)
        (c,) = [c for c in graph.closures if c.node == 10]
        out[name] = c
    corridor, room = out["corridor"], out["room"]
    assert abs(corridor.weak_direction[0]) > 0.99  # along the corridor (x)
    assert corridor.weak_sigma_m > 0.3
    assert room.weak_sigma_m < 0.15


def test_an_untied_nodes_closure_keeps_its_full_pull_along_the_weak_direction(planar_scan_xy):
    # The corridor closure of node 10, put 0.3 m along the corridor from its truth: shaped, it hardly moves the
    # node against its intra-submap and odometry constraints; for a node passed as untied it
    # pulls as an isotropic one (the intra constraints themselves are not loosened here).
    from dataclasses import replace

    from tofslam.slam.synthetic import corridor_world

    cfg = _shaped_cfg()
    cfg.pose_graph.untied_intra_sigma_m = None
    moved = {}
    for untied in (frozenset(), frozenset({10})):
        graph = _straight_run(planar_scan_xy, corridor_world(12.0, 1.6), CORRIDOR_PATH, cfg)
        i = next(j for j, c in enumerate(graph.closures) if c.node == 10)
        c = graph.closures[i]
        # Node 10's true pose (3.0, 0.1, 0) in submap 0's frame (origin (2.0, 0.1, 0)), 0.3 m on.
        graph.closures[i] = replace(c, relative_pose=np.array([1.0 + 0.3, 0.0, 0.0]))
        x0 = graph.node_global[10][0]
        graph.optimize(loosen=untied)
        moved[bool(untied)] = graph.node_global[10][0] - x0
    assert moved[True] > 3 * moved[False] > 0


def test_online_optimizations_stop_early_and_the_final_one_converges(planar_scan_xy, monkeypatch):
    import gtsam

    import tofslam.slam.pose_graph as pg

    tolerances = []
    real = gtsam.LevenbergMarquardtParams

    def recording_params():
        p = real()
        tolerances.append(p)
        return p

    monkeypatch.setattr(pg.gtsam, "LevenbergMarquardtParams", recording_params)
    graph, truth, n = _drifted_loop(planar_scan_xy, 1.0)
    graph.cfg.pose_graph.online_relative_error_tol = 0.5
    graph.optimize(online=True)
    online_end = _end_error_m(graph, truth, n)
    graph.optimize()
    assert [p.getRelativeErrorTol() for p in tolerances] == [0.5, real().getRelativeErrorTol()]
    # Stopped at half the error's fall per iteration, the online estimate is coarser than the
    # converged one, which the final optimization reaches from it as from the local poses.
    fresh, _, _ = _drifted_loop(planar_scan_xy, 1.0)
    fresh.optimize()
    assert _end_error_m(graph, truth, n) == pytest.approx(_end_error_m(fresh, truth, n), abs=1e-3)
    assert online_end >= _end_error_m(graph, truth, n) - 1e-6


def test_a_far_closures_pull_fades_with_the_cauchy_kernel_and_stays_with_hubers():
    # Submap fixed at the origin; the node held at 0 by a 0.1 m prior on x (y and yaw fixed); a
    # closure 1 m off along x at 0.05 m. The optimum balances the prior's x / 0.01 against the
    # kernel's influence psi(r) / 0.05 at r = (1 - x) / 0.05: Huber at k = 1 (psi = k beyond k)
    # gives x = 0.01 * 1 / 0.05 = 0.2 m whatever the closure's distance; Cauchy at k = 2 (psi = r /
    # (1 + (r / k)^2)) gives the fixed point of x = 0.2 psi(r), about 0.04 m.
    import gtsam

    from tofslam.slam.pose_graph import LoopClosure, _S, _X

    def optimum(kernel, k):
        cfg = family_defaults("multizone").model_copy(deep=True)
        cfg.loop_closure.split_yaw = False
        cfg.loop_closure.robust_kernel = kernel
        cfg.loop_closure.huber_k = k
        g = gtsam.NonlinearFactorGraph()
        g.add(gtsam.PriorFactorPose2(_S(0), gtsam.Pose2(0, 0, 0), gtsam.noiseModel.Isotropic.Sigma(3, 1e-6)))
        g.add(gtsam.PriorFactorPose2(_X(0), gtsam.Pose2(0, 0, 0), gtsam.noiseModel.Diagonal.Sigmas(np.array([0.1, 1e-6, 1e-6]))))
        for f in PoseGraph(cfg, np.random.default_rng(0))._closure_factors(LoopClosure(0, 0, np.array([1.0, 0.0, 0.0]), 0.8)):
            g.add(f)
        v = gtsam.Values()
        v.insert(_S(0), gtsam.Pose2(0, 0, 0))
        v.insert(_X(0), gtsam.Pose2(0, 0, 0))
        return gtsam.LevenbergMarquardtOptimizer(g, v, gtsam.LevenbergMarquardtParams()).optimize().atPose2(_X(0)).x()

    assert optimum("huber", 1.0) == pytest.approx(0.2, abs=1e-3)
    x = 0.0
    for _ in range(100):
        r = (1.0 - x) / 0.05
        x = 0.2 * r / (1.0 + (r / 2.0) ** 2)
    assert x == pytest.approx(0.041, abs=2e-3)
    assert optimum("cauchy", 2.0) == pytest.approx(x, abs=1e-3)
