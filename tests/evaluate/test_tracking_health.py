"""Tracking health on planted excursions and gaps, exact to the sample spacing."""

import numpy as np
import pytest

from tofslam.evaluate.health import HealthConfig, owned_durations_s, tracking_health

DT_S = 0.1
T0_NS = 1_700_000_000_000_000_000


def _series(duration_s: float = 20.0, dt_s: float = DT_S):
    t = np.round(np.arange(0.0, duration_s + 1e-9, dt_s), 9)
    return t, T0_NS + np.round(t * 1e9).astype(np.int64)


def _span(stamps):
    return int(stamps[0]), int(stamps[-1])


def test_planted_3s_1m5_excursion() -> None:
    t, stamps = _series()
    err = np.full(len(t), 0.05)
    excursion = (t >= 8.0) & (t < 11.0)  # 30 poses, 3 s at 10 Hz
    err[excursion] = 1.5
    h = tracking_health(stamps, err, _span(stamps))
    assert abs(h.longest_stretch_above_s - 3.0) <= DT_S
    assert h.longest_stretch.start_s == pytest.approx(8.0)
    assert h.longest_stretch.end_s == pytest.approx(10.9)
    assert h.longest_stretch.peak_error_m == pytest.approx(1.5)
    assert abs(h.tracked_share - 17.0 / 20.0) <= DT_S / 20.0
    assert h.lost is True
    assert len(h.lost_stretches) == 1
    assert h.max_error_m == pytest.approx(1.5)
    assert h.gaps == [] and h.longest_gap_s == 0.0
    assert h.median_spacing_s == pytest.approx(DT_S)


@pytest.mark.parametrize(("duration_s", "lost"), [(1.9, False), (2.3, True)])
def test_lost_needs_more_than_2s_above_1m(duration_s: float, lost: bool) -> None:
    t, stamps = _series()
    err = np.zeros(len(t))
    err[(t >= 5.0) & (t < 5.0 + duration_s - 1e-9)] = 1.2
    h = tracking_health(stamps, err, _span(stamps))
    assert h.lost is lost
    assert abs(h.longest_stretch_above_s - duration_s) <= DT_S


def test_excursion_below_lost_threshold_is_a_stretch_not_lost() -> None:
    t, stamps = _series()
    err = np.zeros(len(t))
    err[(t >= 2.0) & (t < 7.0)] = 0.8  # 5 s above 0.5 m but below 1 m
    h = tracking_health(stamps, err, _span(stamps))
    assert abs(h.longest_stretch_above_s - 5.0) <= DT_S
    assert h.lost is False
    assert abs(h.tracked_share - 15.0 / 20.0) <= DT_S / 20.0


def test_gap_and_late_start_reduce_tracked_share() -> None:
    t, stamps = _series()
    keep = ~((t > 4.95) & (t < 6.05))  # poses at 5.0 .. 6.0 missing: a 4.9 -> 6.1 s hole
    keep &= t >= 1.0  # estimate starts 1 s late
    h = tracking_health(stamps[keep], np.zeros(keep.sum()), _span(stamps))
    assert len(h.gaps) == 1
    assert h.gaps[0].start_s == pytest.approx(4.9) and h.gaps[0].end_s == pytest.approx(6.1)
    assert h.longest_gap_s == pytest.approx(1.2)
    assert h.start_delay_s == pytest.approx(1.0)
    # tracked: 19 s of estimate span minus the untracked 1.2 - 0.1 s of the hole, over 20 s of flight
    assert h.tracked_share == pytest.approx((19.0 - 1.1) / 20.0)


def test_owned_durations_sum_to_span() -> None:
    stamps = T0_NS + np.array([0, 100, 200, 300, 1300, 1400], dtype=np.int64) * 1_000_000
    owned, is_gap, median = owned_durations_s(stamps, gap_factor=3.0)
    np.testing.assert_array_equal(is_gap, [False, False, False, True, False])
    assert median == pytest.approx(0.1)
    np.testing.assert_allclose(owned, [0.05, 0.1, 0.1, 0.1, 0.1, 0.05])


def test_thresholds_come_from_config() -> None:
    t, stamps = _series()
    err = np.zeros(len(t))
    err[(t >= 3.0) & (t < 4.0)] = 0.6
    h = tracking_health(stamps, err, _span(stamps), HealthConfig(stretch_error_m=0.7, lost_error_m=0.5, lost_duration_s=0.5))
    assert h.longest_stretch_above_s == 0.0
    assert h.lost is True
    assert h.thresholds["stretch_error_m"] == 0.7


def test_config_rejects_unknown_and_bad_values() -> None:
    from pydantic import ValidationError

    with pytest.raises(ValidationError):
        HealthConfig(stretch_m=0.5)
    with pytest.raises(ValidationError):
        HealthConfig(tracked_error_m=-0.1)
