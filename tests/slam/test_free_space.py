"""Free-space evidence in scan matching: no-target cones constrain what hits alone cannot."""

import numpy as np
import pytest

from tofslam.slam.grid import ProbabilityGrid
from tofslam.slam.matching import bicubic, free_space_samples, match_least_squares

REACH = 2.85


def test_free_space_samples_are_spaced_along_rays_and_stop_short_of_hits():
    o = np.zeros((1, 2))
    free = free_space_samples(np.zeros((0, 2)), np.zeros((0, 2)), o, np.array([[1.0, 0.0]]), 0.1, 0.2, 0.2, 10)
    # A no-target ray: from 0.2 m to its end, 0.1 m apart.
    assert np.allclose(free[:, 0], np.arange(0.2, 1.0001, 0.1)) and np.allclose(free[:, 1], 0.0)
    hit = free_space_samples(o, np.array([[0.0, 1.0]]), np.zeros((0, 2)), np.zeros((0, 2)), 0.1, 0.2, 0.2, 10)
    # A hit ray: stops 0.2 m before the hit.
    assert np.allclose(hit[:, 1], np.arange(0.2, 0.8001, 0.1)) and np.allclose(hit[:, 0], 0.0)
    assert len(free_space_samples(o, np.array([[0.0, 1.0]]), o, np.array([[1.0, 0.0]]), 0.1, 0.2, 0.2, 0)) == 0


@pytest.fixture(scope="module")
def closed_corridor():
    """A corridor 2 m wide along x, closed by end walls at x = +-2.95 m (just beyond the reach from x = 0)."""
    g = ProbabilityGrid(0.1, np.zeros(2), 4.0, 0.65, 0.4, 0.1, 0.9, 0.5, 0.1)
    xs = np.arange(-2.85, 2.851, 0.05)
    ys = np.arange(-0.95, 0.951, 0.05)
    for _ in range(4):
        for y_wall in (-1.05, 1.05):
            ends = np.column_stack([xs, np.full(len(xs), y_wall)])
            starts = np.column_stack([xs, np.zeros(len(xs))])
            g.insert(starts, ends, np.ones(len(xs), bool), 0.6)
    for _ in range(4):
        for x_wall in (-2.95, 2.95):
            ends = np.column_stack([np.full(len(ys), x_wall), ys])
            g.insert(np.zeros_like(ends), ends, np.ones(len(ys), bool), 0.6)
    return g


def _corridor_scan():
    """From (0, 0): side-wall hits within 1.5 m, and no-target cones along the corridor (both ways)."""
    xs = np.arange(-1.5, 1.501, 0.1)
    hits = np.concatenate([np.column_stack([xs, np.full(len(xs), y)]) for y in (-1.05, 1.05)])
    ang = np.radians(np.array([-4.0, 0.0, 4.0]))
    ends = np.concatenate([REACH * np.column_stack([np.cos(ang), np.sin(ang)]),
                           REACH * np.column_stack([-np.cos(ang), np.sin(ang)])])
    return hits, np.zeros_like(hits), np.zeros_like(ends), ends


@pytest.mark.parametrize("offset_x", [0.09, -0.09])
def test_free_cones_recover_an_along_corridor_offset_that_hits_alone_cannot(closed_corridor, offset_x):
    g = closed_corridor
    hits, hit_o, free_o, free_e = _corridor_scan()
    samples = free_space_samples(hit_o, hits, free_o, free_e, 0.1, 0.2, 0.2, 100)
    start = np.array([offset_x, 0.03, 0.0])
    only_hits = match_least_squares(g.match, g.origin_xy, 0.1, g.unknown_prob, hits, start, start, 1.0, 0.0, 0.0)
    # Side walls are uniform along x: the hits leave the planted offset in place.
    assert abs(only_hits.pose[0] - offset_x) < 0.01
    assert abs(only_hits.pose[1]) < 0.02
    both = match_least_squares(g.match, g.origin_xy, 0.1, g.unknown_prob, hits, start, start, 1.0, 0.0, 0.0,
                               free_points_xy=samples, free_space_weight=1.0)
    # A cone reaching into an end wall says "too close": the pose comes back at least until the
    # central cone's end sits where the smooth grid crosses the unknown value (0.5) at the wall's
    # edge (the bound x* found by bisection below); past it the term is flat (one-sided evidence).
    sign = np.sign(offset_x)
    lo, hi = 0.0, abs(offset_x)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        x_end = sign * (REACH + mid)
        val, _, _ = bicubic(g.match, (x_end - g.origin_xy[0]) / 0.1, (0.0 - g.origin_xy[1]) / 0.1, g.unknown_prob)
        lo, hi = (mid, hi) if val < g.unknown_prob else (lo, mid)
    assert 0.02 < lo < abs(offset_x) - 0.02
    assert -0.01 <= sign * both.pose[0] <= lo + 0.003
    assert abs(both.pose[1]) < 0.02


def test_free_samples_on_unknown_or_free_cells_change_nothing(closed_corridor):
    g = closed_corridor
    hits, hit_o, free_o, free_e = _corridor_scan()
    start = np.array([0.0, 0.04, 0.0])
    # Short cones (1 m) never reach an end wall; cones sideways into the unknown beyond the walls' far side.
    far = np.array([[0.0, 3.8], [0.0, -3.8]])
    samples = free_space_samples(hit_o, hits, np.zeros((2, 2)), far, 0.1, 1.3, 1.3, 100)
    samples = samples[np.abs(samples[:, 1]) > 1.3]
    a = match_least_squares(g.match, g.origin_xy, 0.1, g.unknown_prob, hits, start, start, 1.0, 0.0, 0.0)
    b = match_least_squares(g.match, g.origin_xy, 0.1, g.unknown_prob, hits, start, start, 1.0, 0.0, 0.0,
                            free_points_xy=samples, free_space_weight=1.0)
    assert np.allclose(a.pose, b.pose, atol=1e-9)
