"""Scan matching recovers planted offsets; degeneracy is detected in a corridor."""

import math

import numpy as np
import pytest

from tofslam.slam.config import family_defaults
from tofslam.slam.grid import ProbabilityGrid
from tofslam.slam.local_builder import transform_xy
from tofslam.slam.matching import (
    MatchResult,
    analyse_degeneracy,
    degeneracy_of,
    geometric_information,
    match_correlative,
    match_least_squares,
    remap_along_degenerate,
)
from tofslam.slam.synthetic import SegmentWorld, box_world, corridor_world


def _scan(world, pose, n=720, reach=4.0):
    """Hits of a 360 degree horizontal scan from ``pose`` (scan frame), analytic ranges."""
    ang = np.linspace(-np.pi, np.pi, n, endpoint=False) + pose[2]
    o = np.tile([pose[0], pose[1], 1.0], (n, 1))
    d = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(n)])
    r = world.cast(o, d)
    ok = r < reach
    hits_map = o[ok, :2] + d[ok, :2] * r[ok, None]
    c, s = math.cos(-pose[2]), math.sin(-pose[2])
    rel = hits_map - pose[:2]
    return rel @ np.array([[c, -s], [s, c]]).T


def _map(world, poses, res=0.05, **scan_kw):
    # Cell centres on the walls' coordinates (x, y = k * 0.05): no quantisation bias in this axis-aligned world.
    g = ProbabilityGrid(res, np.array([0.025, 0.025]), 4.0, 0.65, 0.4, 0.1, 0.9, 0.5)
    for p in poses:
        hits = _scan(world, p, **scan_kw)
        g.insert(np.tile(p[:2], (len(hits), 1)), transform_xy(p, hits), np.ones(len(hits), bool), 0.6)
    return g


@pytest.fixture(scope="module")
def room():
    w = box_world()
    poses = [np.array([x, y, th]) for x, y, th in [(0, 0, 0), (0.3, 0.2, 0.2), (-0.4, 0.5, -0.3), (0.5, -0.5, 0.4)]]
    return w, _map(w, poses)


@pytest.mark.parametrize("offset", [(0.04, -0.03, 0.03), (-0.05, 0.0, -0.04), (0.0, 0.05, 0.0)])
def test_least_squares_recovers_planted_offset(room, offset):
    w, g = room
    true = np.array([0.1, 0.1, 0.1])
    pts = _scan(w, true)
    start = true + np.array(offset)
    res = match_least_squares(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, pts, start, start, 1.0, 0.0, 0.0)
    assert np.hypot(*(res.pose[:2] - true[:2])) < 0.012
    assert abs(res.pose[2] - true[2]) < math.radians(0.5)
    assert res.score > 0.6


def test_correlative_then_least_squares_recovers_a_large_offset(room):
    w, g = room
    true = np.array([-0.2, 0.3, -0.1])
    pts = _scan(w, true)
    start = true + np.array([0.17, -0.14, math.radians(6)])
    # Least squares alone from this far lands elsewhere; the windowed search gets close first.
    coarse, _ = match_correlative(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, pts, start, 0.25,
                                  math.radians(10), 0.0, 0.0)
    assert np.hypot(*(coarse[:2] - true[:2])) < 0.05
    res = match_least_squares(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, pts, coarse, coarse, 1.0, 0.0, 0.0)
    assert np.hypot(*(res.pose[:2] - true[:2])) < 0.012
    assert abs(res.pose[2] - true[2]) < math.radians(0.5)


def test_corridor_is_degenerate_along_its_axis_and_the_prior_is_kept():
    w = corridor_world(length_m=40.0)
    g = _map(w, [np.array([x, 0.0, 0.0]) for x in np.arange(13.0, 18.01, 0.25)], n=1440, reach=2.5)
    true = np.array([15.7, 0.0, 0.0])
    pts = _scan(w, true, n=1440, reach=2.5)
    prior = true + np.array([0.2, 0.05, 0.0])
    res = match_least_squares(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, pts, prior, prior, 1.0, 0.5, 5.0)
    deg = analyse_degeneracy(res.information, 0.08)
    assert deg.degenerate
    assert abs(abs(deg.direction_xy[0]) - 1.0) < 0.05  # along x, the corridor's axis
    fixed = remap_along_degenerate(res.pose, prior, deg)
    assert abs(fixed[0] - prior[0]) < 0.02  # along the corridor: the motion prior
    assert abs(fixed[1] - true[1]) < 0.015  # across it: the scan


@pytest.mark.parametrize("x", [2.0, 2.5, 3.0])
def test_a_room_whose_far_ends_are_in_reach_keeps_the_match_along_its_length(x):
    # A room 7 m x 3.4 m seen by a 4 m dense scan from inside, its end walls 3-4 m away: the match
    # recovers a 4 cm offset, yet one direction's information is a tenth of the other's (at the
    # optimum a point on a wall's crest adds little). The dense family's threshold (0.2 once) must
    # not call that degenerate and put the prediction back (office-c's rooms: a dense run drifted
    # 2 m that way).
    m = family_defaults("dense").matcher
    w = corridor_world(length_m=6.0, width_m=3.4)
    g = _map(w, [np.array([x0, 0.3, 0.0]) for x0 in np.arange(1.5, 4.51, 0.25)], n=1440, reach=4.0)
    true = np.array([x, 0.3, 0.05])
    prior = true + np.array([0.04, 0.02, 0.0])
    pts = _scan(w, true, n=1440, reach=4.0)
    res = match_least_squares(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, pts, prior, prior,
                              m.occupied_space_weight, m.translation_weight, m.rotation_weight, m.max_iterations,
                              wall_window=m.wall_window_cells)
    assert np.hypot(*(res.pose[:2] - true[:2])) < 0.01
    deg = analyse_degeneracy(res.information, m.degeneracy_ratio)
    assert m.degeneracy_ratio < deg.ratio < 0.2 and not deg.degenerate
    assert np.hypot(*(remap_along_degenerate(res.pose, prior, deg)[:2] - true[:2])) < 0.01


def test_geometric_information_counts_the_points_on_each_wall_by_its_normal():
    # Two straight walls, x = 1.025 (normal along x) and y = 1.025 (normal along y), mapped from
    # two poses; 10 scan points on the first, 3 on the second, 2 in free space: the translation
    # information is diag(10, 3), so the weak direction is y at a ratio of 0.3.
    w = SegmentWorld(np.array([[(1.025, -2.0), (1.025, 2.0)], [(-2.0, 1.025), (1.025, 1.025)]]))
    g = _map(w, [np.array([0.0, 0.0, 0.0]), np.array([-0.3, -0.2, 0.3])], reach=4.0)
    pts = np.vstack([np.column_stack([np.full(10, 1.025), np.linspace(-1.5, -0.5, 10)]),
                     np.column_stack([np.linspace(-1.5, -1.0, 3), np.full(3, 1.025)]),
                     [[0.0, 0.0], [-0.5, 0.3]]])
    H = geometric_information(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, pts, np.zeros(3), 2, g.known)
    np.testing.assert_allclose(H, [[10.0, 0.0], [0.0, 3.0]], atol=0.2)
    deg = analyse_degeneracy(H, 0.2)
    assert abs(deg.ratio - 0.3) < 0.03 and not deg.degenerate
    assert abs(abs(deg.direction_xy[1]) - 1.0) < 0.01
    # Turned by 90 degrees, the same points see the walls the other way round.
    turned = geometric_information(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, pts @ np.array([[0, -1], [1, 0]]),
                                   np.array([0.0, 0.0, math.pi / 2]), 2, g.known)
    np.testing.assert_allclose(turned, H, atol=0.2)


def test_geometric_degeneracy_follows_the_walls_a_scan_touches():
    # A corridor with no end in reach: nothing along it; a 7 m x 3.4 m room whose end walls are
    # in reach: its length is the weaker direction but well constrained.
    w = corridor_world(length_m=40.0)
    g = _map(w, [np.array([x, 0.0, 0.0]) for x in np.arange(13.0, 18.01, 0.25)], n=1440, reach=2.5)
    pose = np.array([15.7, 0.0, 0.0])
    deg = analyse_degeneracy(geometric_information(g.match, g.origin_xy, g.resolution_m, g.unknown_prob,
                                                   _scan(w, pose, n=1440, reach=2.5), pose, 2, g.known), 0.1)
    assert deg.degenerate and deg.ratio < 0.02 and abs(abs(deg.direction_xy[0]) - 1.0) < 0.01
    w = corridor_world(length_m=6.0, width_m=3.4)
    g = _map(w, [np.array([x0, 0.3, 0.0]) for x0 in np.arange(1.5, 4.51, 0.25)], n=1440, reach=4.0)
    for x in (2.0, 2.5, 3.0):
        pose = np.array([x, 0.3, 0.05])
        deg = analyse_degeneracy(geometric_information(g.match, g.origin_xy, g.resolution_m, g.unknown_prob,
                                                       _scan(w, pose, n=1440, reach=4.0), pose, 2, g.known), 0.1)
        assert 0.2 < deg.ratio < 0.5 and abs(abs(deg.direction_xy[0]) - 1.0) < 0.01


def test_a_thick_walled_corridor_keeps_a_fifth_of_its_information_along_it():
    # Two walls along x, one cell thick or three (as noisy ranges map them), 100 points on each:
    # a 5 x 5 window over a three-cell-thick wall has second moments 2/3 across and 2 along, so
    # its straightness is 2/3 and the isotropic rest 1/6 per axis: a ratio of exactly 0.2.
    res = 0.05
    for thickness, along, across in ((1, 0.0, 200.0), (3, 200.0 / 6, 200.0 * (2 / 3 + 1 / 6))):
        prob = np.full((60, 400), 0.2, np.float32)
        prob[10:10 + thickness] = 0.9
        prob[50:50 + thickness] = 0.9
        ys = [(10 + thickness / 2) * res, (50 + thickness / 2) * res]
        pts = np.array([[x, y] for x in np.arange(5.0, 14.95, 0.1) for y in ys])
        H = geometric_information(prob, np.zeros(2), res, 0.5, pts, np.zeros(3), 2)
        np.testing.assert_allclose(H, [[along, 0.0], [0.0, across]], atol=1e-6)
        deg = analyse_degeneracy(H, 0.1)
        assert abs(deg.ratio - along / across) < 1e-9 and abs(abs(deg.direction_xy[0]) - 1.0) < 1e-9


def test_either_criterion_takes_the_weaker_of_the_two():
    # Gradient information weak along y (ratio 0.05), the wall normals weak along x (ratio 0.5).
    res = MatchResult(np.zeros(3), 0.8, np.diag([1.0, 0.05, 0.0]), 0.0, geometric_information=np.diag([0.5, 1.0]))
    grad, geo, either = (degeneracy_of(res, c, 0.1) for c in ("gradient", "geometric", "either"))
    assert grad.degenerate and abs(grad.ratio - 0.05) < 1e-9 and abs(abs(grad.direction_xy[1]) - 1.0) < 1e-9
    assert not geo.degenerate and abs(geo.ratio - 0.5) < 1e-9 and abs(abs(geo.direction_xy[0]) - 1.0) < 1e-9
    assert either.ratio == grad.ratio and np.array_equal(either.direction_xy, grad.direction_xy) and either.degenerate
    res = MatchResult(np.zeros(3), 0.8, np.diag([1.0, 0.5, 0.0]), 0.0, geometric_information=np.diag([0.02, 1.0]))
    assert degeneracy_of(res, "either", 0.1).degenerate and abs(abs(degeneracy_of(res, "either", 0.1).direction_xy[0]) - 1) < 1e-9
    with pytest.raises(ValueError, match="geometric information"):
        degeneracy_of(MatchResult(np.zeros(3), 0.8, np.eye(3), 0.0), "either", 0.1)


def test_room_is_not_degenerate(room):
    w, g = room
    true = np.array([0.1, 0.1, 0.1])
    res = match_least_squares(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, _scan(w, true), true, true, 1.0, 0.0, 0.0)
    deg = analyse_degeneracy(res.information, 0.08)
    assert not deg.degenerate and deg.ratio > 0.2


def test_points_past_a_walls_observed_end_do_not_pull_the_match_back():
    # A wall along y = 1.025 observed (hits and the free space before them) for x in [-2, 0]; a new
    # scan sees it from -1 to +0.6 m: its points past x = 0 fall in never-observed cells. The true
    # pose is the prior (0, 0, 0). On the smooth grid the wall's observed end pulls those points
    # back along the wall (against the motion that revealed them); with the known mask they get
    # no gradient.
    g = ProbabilityGrid(0.05, np.array([0.0, 0.0]), 4.0, 0.62, 0.4, 0.1, 0.9, 0.5, 0.1)
    x = np.arange(-2.0, 0.0, 0.01)
    for _ in range(3):
        g.insert(np.column_stack([x - 0.5, np.full_like(x, -0.5)]), np.column_stack([x, np.full_like(x, 1.025)]),
                 np.ones(len(x), bool), 0.6)
    xs = np.arange(-1.0, 0.6, 0.02)
    pts = np.column_stack([xs, np.full_like(xs, 1.025)])
    args = (g.match, g.origin_xy, g.resolution_m, g.unknown_prob, pts, np.zeros(3), np.zeros(3), 1.0, 0.75, 20.0)
    pulled = match_least_squares(*args)
    masked = match_least_squares(*args, known=g.known)
    assert pulled.pose[0] < -0.01
    assert abs(masked.pose[0]) < 0.006
    assert abs(masked.pose[1]) < 0.005
    # The masked points still count as misfits: same points, so the residual scale sees them.
    assert masked.n_points == pulled.n_points == len(pts)
    assert masked.points_cost > 0.25 * len(xs[xs > 0.05]) / len(pts) * 0.9


def test_pull_along_a_straight_wall_is_scaled_down_at_its_half_seen_end():
    # The wall along y = 1.025 is well observed for x in [-2, 0] and seen once for x in [0, 0.6]:
    # every cell on it is known, but the new stretch is less certain, so the smooth grid slopes
    # along the wall there. The true pose is (0, 0, 0).
    g = ProbabilityGrid(0.05, np.array([0.0, 0.0]), 4.0, 0.62, 0.4, 0.1, 0.9, 0.5, 0.1)

    def see(x0, x1, times):
        x = np.arange(x0, x1, 0.01)
        for _ in range(times):
            g.insert(np.column_stack([x - 0.5, np.full_like(x, -0.5)]), np.column_stack([x, np.full_like(x, 1.025)]),
                     np.ones(len(x), bool), 0.6)

    see(-2.0, 0.0, 5)
    see(0.0, 0.6, 1)
    xs = np.arange(-1.0, 0.6, 0.02)
    pts = np.column_stack([xs, np.full_like(xs, 1.025)])

    def match(start, window, w_t):
        start = np.asarray(start, float)
        return match_least_squares(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, pts, start, start, 1.0, w_t,
                                   20.0, known=g.known, wall_window=window)

    # From the true pose: the slope pulls the scan back toward the certain part; without it, it stays.
    pulled, kept = match([0, 0, 0], 0, 0.75), match([0, 0, 0], 2, 0.75)
    assert pulled.pose[0] < -0.005
    assert abs(kept.pose[0]) < 0.001
    # The scan says nothing along a straight wall: the slope claimed more there than across it.
    assert pulled.information[0, 0] > 10 * pulled.information[1, 1]
    assert kept.information[0, 0] < 0.01 * kept.information[1, 1]
    # Started 3 cm off the wall, on its free side, with no prior: the slope slides the scan 8 cm
    # along the wall; with the pull along it scaled down, only the across error is corrected.
    slid = match([0, -0.03, 0], 0, 0.0)
    across = match([0, -0.03, 0], 2, 0.0)
    assert slid.pose[0] > 0.05
    assert abs(across.pose[0]) < 0.002 and abs(across.pose[1]) < 0.006


@pytest.mark.parametrize("offset", [(0.04, -0.03, 0.03), (-0.05, 0.0, -0.04)])
def test_room_offsets_are_recovered_with_the_wall_projection(room, offset):
    # Corners and crossing walls keep both directions: the planted offsets still come out.
    w, g = room
    true = np.array([0.1, 0.1, 0.1])
    start = true + np.array(offset)
    res = match_least_squares(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, _scan(w, true), start, start, 1.0,
                              0.0, 0.0, wall_window=2)
    assert np.hypot(*(res.pose[:2] - true[:2])) < 0.012
    assert abs(res.pose[2] - true[2]) < math.radians(0.5)


def test_a_wall_end_seen_free_keeps_its_pull_along_the_wall():
    # A wall along y = 1.025 for x in [-2, 0]. Seen end: the line beyond x = 0 was observed as
    # free (a door opening, by rays across it), so the jamb fixes x and a scan started 6 cm off
    # along the wall comes back. Unseen end: the same scan is not pulled along the wall.
    def grid(end_seen):
        g = ProbabilityGrid(0.05, np.array([0.0, 0.0]), 4.0, 0.62, 0.4, 0.1, 0.9, 0.5, 0.1)
        x = np.arange(-2.0, 0.0, 0.01)
        for _ in range(5):
            g.insert(np.column_stack([x - 0.5, np.full_like(x, -0.5)]), np.column_stack([x, np.full_like(x, 1.025)]),
                     np.ones(len(x), bool), 0.6)
        if end_seen:
            xf = np.arange(0.05, 1.2, 0.02)  # free rays crossing the opening, beyond the wall's line
            for _ in range(3):
                g.insert(np.column_stack([xf, np.full_like(xf, -0.5)]), np.column_stack([xf, np.full_like(xf, 1.6)]),
                         np.zeros(len(xf), bool), 0.6)
        return g

    xs = np.arange(-1.5, 0.0, 0.02)
    pts = np.column_stack([xs, np.full_like(xs, 1.025)])
    start = np.array([0.06, 0.0, 0.0])

    def match(g):
        return match_least_squares(g.match, g.origin_xy, g.resolution_m, g.unknown_prob, pts, start, start, 1.0, 0.0,
                                   20.0, known=g.known, wall_window=2).pose

    seen, unseen = match(grid(True)), match(grid(False))
    assert abs(seen[0]) < 0.02
    assert abs(unseen[0] - start[0]) < 0.01
