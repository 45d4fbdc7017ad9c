"""A node whose hits fall in space an older submap saw as free is flagged 'map_conflict'."""

import numpy as np
import pytest

from tofslam.slam.config import family_defaults
from tofslam.slam.grid import ProbabilityGrid
from tofslam.slam.local_builder import Node, Scan, Submap
from tofslam.slam.pose_graph import PoseGraph, _free_with_neighbourhood

WALL_X = 2.0
YS = np.linspace(-1.0, 1.0, 81)  # rays 2.5 cm apart: every cell in front of the wall is seen


def _scan(hits_xy):
    z2 = np.zeros((0, 2), np.float32)
    h = np.asarray(hits_xy, np.float32)
    return Scan(0, 0, h, np.zeros_like(h), z2, z2, len(h), 0, np.zeros(0, int), z2, np.zeros(len(h), int),
                np.zeros(len(h), np.int64))


def _grid(cfg, origin_xy, hits_xy, times=3):
    """A submap grid that saw ``hits_xy`` from ``origin_xy`` ``times`` times (free in front of them)."""
    g = cfg.grid
    grid = ProbabilityGrid(g.resolution_m, np.zeros(2), 4.0, g.hit_probability, g.miss_probability, g.min_probability,
                           g.max_probability, g.unknown_probability)
    hits = np.asarray(hits_xy, float)
    for _ in range(times):
        grid.insert(np.tile(origin_xy, (len(hits), 1)), hits, np.ones(len(hits), bool), g.free_ray_stop_probability)
    return grid


def _graph(node_pose, node_hits, t_node_s=20.0, own_strays=None):
    """Submap 0 (node 0 at t = 0, at the origin) mapped the wall x = 2; node 1 sits alone in submap 1, built
    from its own hits at ``node_pose``."""
    cfg = family_defaults("multizone")
    graph = PoseGraph(cfg, np.random.default_rng(0))
    wall = np.column_stack([np.full(len(YS), WALL_X), YS])
    sm0 = Submap(0, np.zeros(3), _grid(cfg, np.zeros(2), wall), 1, True, [0])
    n0 = Node(0, 0, np.zeros(3), _scan(wall), 0.8, 0.5, False, np.zeros(2), [], [0], 0, True, False)
    graph.add_node(n0, [sm0])
    pose = np.asarray(node_pose, float)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    hits_global = np.asarray(node_hits, float) @ np.array([[c, -s], [s, c]]).T + pose[:2]
    seen = hits_global if own_strays is None else np.concatenate([hits_global, own_strays])
    sm1 = Submap(1, np.zeros(3), _grid(cfg, pose[:2], seen), 1, True, [1])
    n1 = Node(1, int(t_node_s * 1e9), pose, _scan(node_hits), 0.8, 0.5, False, np.zeros(2), [], [1], 1, True, False)
    graph.add_node(n1, [sm0, sm1])
    return graph, n1


def test_a_node_where_the_old_map_saw_its_wall_does_not_conflict():
    wall = np.column_stack([np.full(len(YS), WALL_X), YS])
    graph, node = _graph([0.0, 0.0, 0.0], wall)
    assert graph.mark_map_conflicts() == 0
    assert node.map_conflict == pytest.approx(0.0, abs=1e-9) and "map_conflict" not in node.flags


def test_a_node_drifted_half_a_metre_puts_the_wall_in_old_free_space():
    # The drone sees the wall 2 m ahead but believes it is 0.5 m back: its hits land at x = 1.5,
    # which submap 0 saw as free. Its own submap, built from the same pose, agrees with it.
    wall = np.column_stack([np.full(len(YS), WALL_X), YS])
    graph, node = _graph([-0.5, 0.0, 0.0], wall)
    assert graph.mark_map_conflicts() == 1
    assert node.map_conflict > 0.9 and "map_conflict" in node.flags


def test_a_shift_within_the_margin_cell_is_no_conflict():
    wall = np.column_stack([np.full(len(YS), WALL_X), YS])
    graph, node = _graph([-0.04, 0.0, 0.0], wall)   # less than a 5 cm cell
    graph.mark_map_conflicts()
    assert node.map_conflict < 0.2 and "map_conflict" not in node.flags


def test_hits_no_map_explains_count_against_both_maps_alike():
    # A quarter of the hits are stray (a mixed zone's average in mid-air at x = 1.2): free in the
    # old map, and in the node's own map, seen through by other rays, too.
    wall = np.column_stack([np.full(len(YS), WALL_X), YS])
    strays = np.column_stack([np.full(30, 1.2), np.linspace(-0.9, 0.9, 30)])
    graph, node = _graph([0.0, 0.0, 0.0], np.concatenate([wall, strays]))
    sm1 = graph._submaps[1]
    g = graph.cfg.grid
    for _ in range(8):  # the own submap's other views see through the strays' cells
        sm1.grid.insert(np.zeros((len(YS), 2)), np.column_stack([np.full(len(YS), WALL_X), YS]), np.ones(len(YS), bool),
                        g.free_ray_stop_probability)
    graph.mark_map_conflicts()
    assert node.map_conflict < 0.1 and "map_conflict" not in node.flags


def test_a_submap_finished_moments_before_is_not_an_older_map():
    wall = np.column_stack([np.full(len(YS), WALL_X), YS])
    graph, node = _graph([-0.5, 0.0, 0.0], wall, t_node_s=3.0)   # conflict_min_age_s is 10 s
    assert graph.mark_map_conflicts() == 0
    assert np.isnan(node.map_conflict)


def test_the_flag_can_be_switched_off():
    wall = np.column_stack([np.full(len(YS), WALL_X), YS])
    graph, node = _graph([-0.5, 0.0, 0.0], wall)
    graph.cfg = graph.cfg.model_copy(update={"loop_closure": graph.cfg.loop_closure.model_copy(update={"conflict_share": 0.0})})
    assert graph.mark_map_conflicts() == 0
    assert node.map_conflict > 0.9  # still measured, only not flagged


def test_free_with_neighbourhood_is_the_free_mask_eroded_by_the_margin():
    # 6 x 7 grid, all known and free but one occupied cell at (2, 4) and one unknown cell at (4, 1):
    # a cell is free with its neighbourhood only if no such cell, and no grid edge, is within 1 cell.
    known = np.ones((6, 7), np.uint8)
    prob = np.full((6, 7), 0.2)
    prob[2, 4] = 0.9
    known[4, 1] = 0
    got = _free_with_neighbourhood(known, prob, 0.3, 1)
    want = np.zeros((6, 7), bool)
    want[1:5, 1:6] = True  # one cell in from every edge
    want[1:4, 3:6] = False  # around the occupied cell
    want[3:5, 1:3] = False  # around the unknown one
    assert np.array_equal(got, want)
    # A margin of 0 is the free mask itself.
    assert np.array_equal(_free_with_neighbourhood(known, prob, 0.3, 0), (known > 0) & (prob < 0.3))
