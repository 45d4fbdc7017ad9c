"""Edge zones (a horizontal neighbour found no target, or a range step) weigh less in the match."""

import numpy as np
import pytest

from tofslam.slam.config import family_defaults
from tofslam.slam.grid import ProbabilityGrid
from tofslam.slam.local_builder import assemble_scan, range_edges, segment_counts, segment_samples, transform_xy
from tofslam.slam.matching import match_least_squares
from tofslam.slam.readings import RangeRays
from tofslam.slam.synthetic import box_world


def _zone_rays(ranges, n=3, sensor=0, cycle_ns=None, reach=4.0):
    """Rays of one sensor looking along +x: zone j*n+i at horizontal angle (i - 1) * 9 deg.

    ``ranges`` is (n*n,) with NaN = no target (a free ray to the reach).
    """
    ranges = np.asarray(ranges, float)
    z = np.arange(n * n)
    col = z % n
    ang = np.radians((col - (n - 1) / 2) * 9.0)
    hit = ~np.isnan(ranges)
    r = np.where(hit, ranges, reach)
    d = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(n * n)])
    o = np.tile([0.0, 0.0, 0.0], (n * n, 1))  # at the body origin: inside the z band
    cyc = np.full(n * n, 1_000_000_000 if cycle_ns is None else cycle_ns, np.int64)
    stamps = cyc + z.astype(np.int64) * 1000
    return RangeRays(stamps, cyc, o, o + d * r[:, None], hit, np.full(n * n, sensor, np.int32), z.astype(np.int32))


def test_range_edges_marks_both_sides_of_a_step_and_hits_beside_no_target():
    nan = np.nan
    # Row 0: a 0.95 m step between columns 1 and 2; row 1: the middle zone found nothing;
    # row 2: one flat wall.
    rays = _zone_rays([1.0, 1.05, 2.0, 1.0, nan, 1.0, 1.5, 1.5, 1.5])
    edge = range_edges(rays, 3, 0.3)
    np.testing.assert_array_equal(edge, [False, True, True, True, False, True, False, False, False])
    # A larger step threshold keeps the step, a smaller one adds the 5 cm difference too.
    np.testing.assert_array_equal(range_edges(rays, 3, 1.0)[:3], [False, False, False])
    np.testing.assert_array_equal(range_edges(rays, 3, 0.01)[:3], [True, True, True])


def test_range_edges_needs_the_same_sensor_and_read_out():
    nan = np.nan
    a = _zone_rays([1.0, 1.0, 1.0] * 3, cycle_ns=1_000_000_000)
    b = _zone_rays([3.0, nan, 3.0] * 3, cycle_ns=1_200_000_000)  # the next read-out: far, and gaps
    c = _zone_rays([nan, nan, nan] * 3, sensor=1, cycle_ns=1_000_000_000)  # another sensor, same read-out
    rays = RangeRays.concatenate([a, b, c])
    edge = range_edges(rays, 3, 0.3)
    assert not edge[:9].any()  # nothing beside a's zones in a's own read-out
    np.testing.assert_array_equal(edge[9:18], [True, False, True] * 3)
    assert not edge[18:].any()  # no hits
    # Single-zone sensors have no neighbours.
    assert not range_edges(rays, 1, 0.3).any()


def test_surface_samples_carry_the_lighter_weight_of_their_hits():
    cfg = family_defaults("multizone")
    cfg.matcher.edge_hit_weight = 0.25
    cfg.filter.voxel_size_m = 0.0
    rays = _zone_rays([1.0, 1.02, 2.0] + [np.nan] * 6)
    track = _LevelTrack()
    scan = assemble_scan(rays, track, 0.0, np.zeros(2), cfg, 3)
    w = scan.match_weights
    assert w is not None and len(w) == len(scan.hits_xy) + len(scan.line_xy)
    # Hits: zone 0 (no edge), zone 1 (step to zone 2), zone 2 (step).
    np.testing.assert_allclose(scan.hit_weights, [1.0, 0.25, 0.25])
    # Zones 0-1 are 16 cm apart and joined (zones 1-2 are beyond the link distance): samples at 0.25.
    assert len(scan.line_xy) > 0
    np.testing.assert_allclose(scan.line_weights, 0.25)
    # Off (weight 1): no weights at all, so the match takes the unweighted path.
    cfg.matcher.edge_hit_weight = 1.0
    assert assemble_scan(rays, track, 0.0, np.zeros(2), cfg, 3).match_weights is None


class _LevelTrack:
    """Level attitude, no rotation: the AttitudeTrack interface assemble_scan reads."""

    def tilt_at(self, stamps_ns):
        return np.tile(np.eye(3), (len(stamps_ns), 1, 1))

    def yaw_at(self, stamps_ns):
        return np.zeros(len(stamps_ns))


def test_segment_counts_match_segment_samples():
    a = np.array([[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.26, 0.0], [1.0, 1.04], [0.0, 0.5]])
    m = segment_counts(a, b, 0.05)
    np.testing.assert_array_equal(m, [5, 0, 10])
    assert len(segment_samples(a, b, 0.05)) == m.sum()


@pytest.fixture(scope="module")
def room_grid(planar_scan_xy):
    w = box_world()
    g = ProbabilityGrid(0.05, np.array([0.025, 0.025]), 4.0, 0.65, 0.4, 0.1, 0.9, 0.5)
    for p in [np.array([0.0, 0.0, 0.0]), np.array([0.3, 0.2, 0.2]), np.array([-0.4, 0.5, -0.3])]:
        hits = planar_scan_xy(w, p, 720, 4.0)
        g.insert(np.tile(p[:2], (len(hits), 1)), transform_xy(p, hits), np.ones(len(hits), bool), 0.6)
    return w, g


def test_weighted_match_discounts_blended_points(room_grid, planar_scan_xy):
    w, g = room_grid
    true = np.array([0.1, 0.1, 0.1])
    good = planar_scan_xy(w, true, 120, 4.0)
    # Half as many points again, each displaced 5 cm along +x of the scan frame (a blended edge
    # range sits between two surfaces like this): they drag the unweighted match off.
    rng = np.random.default_rng(3)
    bad = good[rng.choice(len(good), len(good) // 2, replace=False)] + np.array([0.05, 0.0])
    pts = np.concatenate([good, bad])
    args = (g.match, g.origin_xy, g.resolution_m, g.unknown_prob, pts, true, true, 1.0, 0.0, 0.0)
    plain = match_least_squares(*args)
    ones = match_least_squares(*args, weights=np.ones(len(pts)))
    np.testing.assert_array_equal(plain.pose, ones.pose)  # weight 1 is the unweighted match exactly
    wts = np.concatenate([np.ones(len(good)), np.full(len(bad), 0.05)])
    weighted = match_least_squares(*args, weights=wts)
    err_plain = np.hypot(*(plain.pose[:2] - true[:2]))
    err_weighted = np.hypot(*(weighted.pose[:2] - true[:2]))
    assert err_plain > 0.01
    assert err_weighted < 0.003
    with pytest.raises(ValueError, match="weights of shape"):
        match_least_squares(*args, weights=np.ones(3))
