"""VL53L1X geometry: thesis zoning (section 3.1.1), ROIs on the SPAD array, cone membership."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from tofslam.sensors.vl53l1x import SPAD_PITCH_DEG, Roi, roi_zone, sample_zone, thesis_zones, zone_contains, zone_rotation


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_thesis_zone_axes_and_half_angles(n: int) -> None:
    zones = thesis_zones(n)
    assert len(zones) == n * n
    for z in zones:
        i, j = z.index % n, z.index // n  # row by row from the bottom: zone = j * n + i
        assert z.h_angle_deg == pytest.approx(((i + 0.5) / n - 0.5) * 27.0)
        assert z.v_angle_deg == pytest.approx(((j + 0.5) / n - 0.5) * 27.0)
        assert z.half_angle_h_deg == z.half_angle_v_deg == pytest.approx(13.5 / n)
        assert z.area_fraction == pytest.approx(1.0 / n**2)


def test_4x4_corner_values() -> None:
    z = thesis_zones(4)
    assert (z[0].h_angle_deg, z[0].v_angle_deg) == (-10.125, -10.125)
    assert (z[15].h_angle_deg, z[15].v_angle_deg) == (10.125, 10.125)
    assert (z[1].h_angle_deg, z[1].v_angle_deg) == (-3.375, -10.125)  # next column along +y first
    assert z[0].half_angle_h_deg == 3.375


def test_zone_direction_convention() -> None:
    """Horizontal angle turns toward +y (left), vertical toward +z (up)."""
    a = zone_rotation(10.0, 0.0)[:, 0]
    assert a == pytest.approx([np.cos(np.radians(10)), np.sin(np.radians(10)), 0.0])
    b = zone_rotation(0.0, 10.0)[:, 0]
    assert b == pytest.approx([np.cos(np.radians(10)), 0.0, np.sin(np.radians(10))])
    r = zone_rotation(7.0, -4.0)
    assert r @ r.T == pytest.approx(np.eye(3))
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_roi_zones_match_the_thesis_zoning_on_whole_spads() -> None:
    assert SPAD_PITCH_DEG == 27.0 / 16
    full = roi_zone(Roi(width_spads=16, height_spads=16, first_col_spad=0, first_row_spad=0), 0)
    assert (full.h_angle_deg, full.v_angle_deg, full.half_angle_h_deg, full.area_fraction) == (0.0, 0.0, 13.5, 1.0)
    # 4x4 SPADs in the last column block, bottom row block = thesis 4x4 zone (i=3, j=0).
    z = roi_zone(Roi(width_spads=4, height_spads=4, first_col_spad=12, first_row_spad=0), 3)
    t = thesis_zones(4)[3]
    assert (z.h_angle_deg, z.v_angle_deg, z.half_angle_h_deg) == (t.h_angle_deg, t.v_angle_deg, t.half_angle_h_deg)
    # Any optical centre: a 6 x 8 ROI whose centre sits at column 5, row 10.
    z = roi_zone(Roi(width_spads=6, height_spads=8, first_col_spad=2, first_row_spad=6), 0)
    assert z.h_angle_deg == pytest.approx((5 - 8) * 27 / 16)
    assert z.v_angle_deg == pytest.approx((10 - 8) * 27 / 16)
    assert (z.half_angle_h_deg, z.half_angle_v_deg) == (pytest.approx(6 * 27 / 32), pytest.approx(8 * 27 / 32))
    assert z.area_fraction == pytest.approx(48 / 256)


@pytest.mark.parametrize(
    "kw",
    [
        dict(width_spads=3, height_spads=4, first_col_spad=0, first_row_spad=0),  # below the 4-SPAD minimum
        dict(width_spads=8, height_spads=4, first_col_spad=10, first_row_spad=0),  # columns 10..17
        dict(width_spads=4, height_spads=4, first_col_spad=0, first_row_spad=13),
    ],
)
def test_rois_the_sensor_refuses(kw: dict) -> None:
    with pytest.raises(ValidationError):
        Roi(**kw)


def test_cone_membership_is_the_angle_test() -> None:
    """Strictly below the half-angle is inside (thesis eq. 3.3)."""
    half = 13.5
    angles = np.radians([0.0, 13.49, 13.51, 90.0, 170.0])
    for phi in (0.0, 1.0, 2.5):
        v = np.column_stack([np.cos(angles), np.sin(angles) * np.cos(phi), np.sin(angles) * np.sin(phi)])
        assert zone_contains(v * 2.7, half, half).tolist() == [True, True, False, False, False]


def test_elliptical_roi_cone() -> None:
    """A wide ROI: 10 degrees off-axis is inside horizontally but not vertically."""
    h, v = 12.0, 5.0
    d = np.radians(10.0)
    pts = np.array([[np.cos(d), np.sin(d), 0.0], [np.cos(d), 0.0, np.sin(d)]])
    assert zone_contains(pts, h, v).tolist() == [True, False]


@pytest.mark.parametrize("half", [3.375, 13.5])
def test_sub_zone_sampling_covers_the_cone(half: float) -> None:
    s = sample_zone(half, half, spacing_deg=0.1)
    cone = 2 * np.pi * (1 - np.cos(np.radians(half)))
    assert s.solid_angle_sr.sum() == pytest.approx(cone, rel=5e-3)  # grid edge cells
    assert np.all(zone_contains(s.dirs_zone, half, half))
    assert np.allclose(np.linalg.norm(s.dirs_zone, axis=1), 1.0)
    # Neighbours are symmetric: my right neighbour's left neighbour is me.
    k = np.nonzero(s.neighbours[:, 1] >= 0)[0]
    assert np.all(s.neighbours[s.neighbours[k, 1], 0] == k)
