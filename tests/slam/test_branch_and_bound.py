"""Branch-and-bound returns the same best pose and score as brute-force search."""

import math

import numpy as np
import pytest

from tofslam.slam.branch_and_bound import PrecomputedGrids, branch_and_bound_match, brute_force_match
from tofslam.slam.grid import ProbabilityGrid
from tofslam.slam.local_builder import transform_xy
from tofslam.slam.synthetic import box_world


@pytest.fixture(scope="module")
def submap(planar_scan_xy):
    w = box_world()
    g = ProbabilityGrid(0.05, np.array([0.013, -0.021]), 4.0, 0.65, 0.4, 0.1, 0.9, 0.5)
    for p in [np.array([0.0, 0.0, 0.0]), np.array([0.4, -0.3, 0.3]), np.array([-0.5, 0.4, -0.2])]:
        hits = planar_scan_xy(w, p, n=400, reach=4.0)
        g.insert(np.tile(p[:2], (len(hits), 1)), transform_xy(p, hits), np.ones(len(hits), bool), 0.6)
    return w, g


@pytest.mark.parametrize("depth", [1, 3, 5])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_branch_and_bound_equals_brute_force(submap, depth, seed, planar_scan_xy):
    w, g = submap
    rng = np.random.default_rng(seed)
    true = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3)])
    pts = planar_scan_xy(w, true, n=90, reach=3.0)
    prior = true + np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-0.1, 0.1)])
    pyr = PrecomputedGrids(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, depth)
    bnb = branch_and_bound_match(pyr, pts, prior, 0.4, math.radians(8), min_score=0.0)
    brute = brute_force_match(pyr, pts, prior, 0.4, math.radians(8))
    assert bnb is not None
    assert bnb.score == pytest.approx(brute.score, abs=1e-12)
    np.testing.assert_allclose(bnb.pose, brute.pose, atol=1e-9)
    # And the best pose is the true one (to a cell and an angular step).
    assert np.hypot(*(bnb.pose[:2] - true[:2])) < 0.08
    assert abs(bnb.pose[2] - true[2]) < math.radians(2.0)


def test_pyramid_levels_bound_the_finer_levels(submap):
    _, g = submap
    pyr = PrecomputedGrids(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, 4)
    for d in range(1, 5):
        s = 1 << (d - 1)
        lv, prev = pyr.levels[d].astype(int), pyr.levels[d - 1].astype(int)
        # M_d(p) = max of M_{d-1} over p and p + s in both axes (where defined).
        assert np.all(lv[:-s, :-s] >= prev[:-s, :-s]) and np.all(lv[:-s, :-s] >= prev[s:, s:])
        assert np.all(lv[:-s, :-s] == np.maximum.reduce([prev[:-s, :-s], prev[s:, :-s], prev[:-s, s:], prev[s:, s:]]))


def test_min_score_rejects_a_scan_from_another_world(submap):
    _, g = submap
    pyr = PrecomputedGrids(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, 4)
    rng = np.random.default_rng(5)
    junk = rng.uniform(-2.5, 2.5, size=(60, 2))
    best = brute_force_match(pyr, junk, np.zeros(3), 0.3, math.radians(5))
    assert branch_and_bound_match(pyr, junk, np.zeros(3), 0.3, math.radians(5), min_score=best.score + 0.01) is None
