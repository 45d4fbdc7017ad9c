"""Probability grid insertion: hits and misses land in the cells the geometry says."""

import numpy as np

from tofslam.slam.grid import ProbabilityGrid, logit


def _grid(**kw):
    args = dict(resolution_m=0.1, center_xy=np.zeros(2), half_size_m=2.0, p_hit=0.7, p_miss=0.4,
                p_min=0.1, p_max=0.9, unknown_prob=0.5)
    args.update(kw)
    return ProbabilityGrid(**args)


def test_ray_along_x_marks_free_cells_then_one_hit():
    g = _grid()
    # Sensor at (0.05, 0.05) (centre of cell col 20, row 20), wall hit at (1.05, 0.05): 10 cells on.
    g.insert(np.array([[0.05, 0.05]]), np.array([[1.05, 0.05]]), np.array([True]), stop_prob=0.6)
    row = 20
    assert np.isclose(g.origin_xy[0], -2.0) and np.isclose(g.origin_xy[1], -2.0)
    lo = g.logodds[row]
    np.testing.assert_allclose(lo[20:30], logit(0.4), rtol=1e-6)  # free cells from the sensor to before the wall
    assert np.isclose(lo[30], logit(0.7))  # the hit cell
    assert lo[31] == 0.0 and lo[19] == 0.0  # beyond the wall / behind the sensor: untouched
    assert g.known[row].sum() == 11
    assert np.isclose(g.prob[row, 30], 0.7) and np.isclose(g.prob[row, 25], 0.4)
    assert g.prob[row + 1, 25] == 0.5  # unknown neighbour keeps the unknown value


def test_diagonal_ray_visits_exactly_the_crossed_cells():
    g = _grid()
    # From (0.05, 0.05) to (0.45, 0.25): crosses cells by Amanatides-Woo; the last one is the hit.
    g.insert(np.array([[0.05, 0.05]]), np.array([[0.45, 0.25]]), np.array([True]), stop_prob=0.6)
    hit = g.cell_of(np.array([[0.45, 0.25]]))[0]
    assert np.isclose(g.logodds[hit[0], hit[1]], logit(0.7))
    free = np.argwhere(np.isclose(g.logodds, logit(0.4)))
    # Every free cell lies on the segment's swept cells: check each cell centre is within one
    # half-diagonal of the segment.
    a, b = np.array([0.05, 0.05]), np.array([0.45, 0.25])
    centres = g.origin_xy + (free[:, ::-1] + 0.5) * 0.1
    t = np.clip(((centres - a) @ (b - a)) / ((b - a) @ (b - a)), 0, 1)
    dist = np.linalg.norm(centres - (a + t[:, None] * (b - a)), axis=1)
    assert np.all(dist <= 0.0708)
    # 4 column and 2 row crossings: 7 cells from start to end, the last one the hit.
    assert len(free) == 6


def test_one_update_per_scan_and_hit_wins_over_miss():
    g = _grid()
    starts = np.array([[0.05, 0.05], [0.05, 0.05], [0.05, 0.05]])
    ends = np.array([[0.55, 0.05], [0.55, 0.05], [0.95, 0.05]])  # the third ray passes the first ray's hit cell
    g.insert(starts, ends, np.array([True, True, True]), stop_prob=0.6)
    r = 20
    assert np.isclose(g.logodds[r, 25], logit(0.7))  # hit once, not twice, and not also a miss
    assert np.isclose(g.logodds[r, 22], logit(0.4))  # missed once although three rays crossed it
    g.insert(starts, ends, np.array([True, True, True]), stop_prob=0.6)
    assert np.isclose(g.logodds[r, 25], 2 * logit(0.7))


def test_free_only_ray_adds_no_hit_and_stops_at_a_known_wall():
    g = _grid()
    for _ in range(3):  # a wall at x = 0.55 seen three times
        g.insert(np.array([[0.05, 0.05]]), np.array([[0.55, 0.05]]), np.array([True]), stop_prob=0.6)
    wall = g.logodds[20, 25]
    # A no-target reading along the same axis to a 1.5 m reach: free space stops before the wall.
    g.insert(np.array([[0.05, 0.05]]), np.array([[1.55, 0.05]]), np.array([False]), stop_prob=0.6)
    assert g.logodds[20, 25] == wall
    assert g.logodds[20, 27] == 0.0  # behind the wall: untouched
    # Without a wall the free ray runs to the reach and marks its last cell free, not hit.
    g2 = _grid()
    g2.insert(np.array([[0.05, 0.05]]), np.array([[1.55, 0.05]]), np.array([False]), stop_prob=0.6)
    assert np.isclose(g2.logodds[20, 35], logit(0.4)) and np.all(g2.logodds <= 0)


def test_spared_hit_cells_lose_nothing_to_no_target_free_space_before_or_after():
    start = np.array([[0.05, 0.05]])
    wall, reach = np.array([[0.55, 0.05]]), np.array([[1.55, 0.05]])
    g = _grid()
    # Two no-target readings carve free space to 1.5 m, through a wall not yet seen (cell col 25).
    for _ in range(2):
        g.insert(start, reach, np.array([False]), stop_prob=0.6, spare_hits=True)
    assert np.isclose(g.logodds[20, 25], 2 * logit(0.4))
    # The wall's first hit takes that back: the cell holds one hit, as if the carving never was.
    g.insert(start, wall, np.array([True]), stop_prob=0.6, spare_hits=True)
    assert np.isclose(g.logodds[20, 25], logit(0.7))
    np.testing.assert_allclose(g.logodds[20, 20:25], 3 * logit(0.4), rtol=1e-6)  # free in front: all three rays
    np.testing.assert_allclose(g.logodds[20, 26:36], 2 * logit(0.4), rtol=1e-6)  # behind: what was carved stays
    # Later no-target rays stop at the hit cell although it is below the stop probability.
    g.insert(start, wall, np.array([False]), stop_prob=0.95, spare_hits=True)
    g.insert(start, reach, np.array([False]), stop_prob=0.95, spare_hits=True)
    assert np.isclose(g.logodds[20, 25], logit(0.7))
    assert np.isclose(g.logodds[20, 30], 2 * logit(0.4))
    # Misses of rays that found a target still lower the hit cell, as always.
    g.insert(start, np.array([[0.95, 0.05]]), np.array([True]), stop_prob=0.6, spare_hits=True)
    assert np.isclose(g.logodds[20, 25], logit(0.7) + logit(0.4))
    # Without spare_hits the same sequence leaves the wall carved.
    g2 = _grid()
    for _ in range(2):
        g2.insert(start, reach, np.array([False]), stop_prob=0.6)
    g2.insert(start, wall, np.array([True]), stop_prob=0.6)
    assert np.isclose(g2.logodds[20, 25], 2 * logit(0.4) + logit(0.7))


def test_free_space_held_at_the_clamp_stays_consistent_and_is_undone_whole():
    start = np.array([[0.05, 0.05]])
    wall, reach = np.array([[0.55, 0.05]]), np.array([[1.55, 0.05]])
    lo_min = logit(0.1)
    g = _grid()
    # Ten no-target readings: six misses of logit(0.4) reach the clamp, four more are held there.
    for _ in range(10):
        g.insert(start, reach, np.array([False]), stop_prob=0.6, spare_hits=True)
    np.testing.assert_allclose(g.logodds[20, 20:36], lo_min, rtol=1e-6)
    np.testing.assert_allclose(g.prob[20, 20:36], 0.1, rtol=1e-6)
    np.testing.assert_allclose(g.match[20, 20:36], 0.5)  # the matcher's floor (the unknown value)
    assert (g.stamp[20, 20:36] == 9).all()  # the clamped cells carry the last scan's id too
    # What the carving took is the clamped change (lo_min), not ten misses (-4.05): a first hit
    # takes all of it back, and the cell holds one hit.
    np.testing.assert_allclose(g.free_only_sum[20, 25], lo_min, rtol=1e-6)
    g.insert(start, wall, np.array([True]), stop_prob=0.6, spare_hits=True)
    np.testing.assert_allclose(g.logodds[20, 25], logit(0.7), rtol=1e-6)
    np.testing.assert_allclose(g.prob[20, 25], 0.7, rtol=1e-6)
    # Rays that found a target keep held cells in step as well (no spare_hits: the other branch).
    g2 = _grid()
    for _ in range(8):
        g2.insert(start, wall, np.array([True]), stop_prob=0.6)
    np.testing.assert_allclose(g2.logodds[20, 20:25], lo_min, rtol=1e-6)
    np.testing.assert_allclose(g2.prob[20, 20:25], 0.1, rtol=1e-6)
    assert (g2.stamp[20, 20:26] == 7).all()
    np.testing.assert_allclose(g2.logodds[20, 25], logit(0.9), rtol=1e-6)  # the hit side's clamp


def test_grid_grows_and_keeps_its_content():
    g = _grid(half_size_m=0.5)
    g.insert(np.array([[0.05, 0.05]]), np.array([[0.35, 0.05]]), np.array([True]), stop_prob=0.6)
    c0 = g.cell_of(np.array([[0.35, 0.05]]))[0]
    before = g.prob[c0[0], c0[1]]
    g.insert(np.array([[0.05, 0.05]]), np.array([[-3.05, 2.05]]), np.array([True]), stop_prob=0.6)
    c = g.cell_of(np.array([[0.35, 0.05], [-3.05, 2.05]]))
    assert np.isclose(g.prob[c[0, 0], c[0, 1]], before)
    assert np.isclose(g.prob[c[1, 0], c[1, 1]], 0.7)
    assert g.origin_xy[0] <= -3.05 and g.origin_xy[1] + g.shape[0] * 0.1 >= 2.05
