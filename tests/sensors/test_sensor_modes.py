"""Operating modes: presets with the thesis's figures, the fitted rules, cycle and zone times."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tofslam.config import load_yaml_model
from tofslam.errors import SensorError
from tofslam.sensors.layout import load_layout
from tofslam.sensors.modes import (
    DATASHEET_REACH_M,
    THESIS_MEASUREMENTS,
    OperatingMode,
    bias_fit,
    cycle_fit,
    noise_fit,
    presets,
    reach_fit,
    resolve_mode,
)
from tofslam.sensors.readings import build_zone_table, zone_schedule

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "modes"


@pytest.mark.parametrize(
    ("name", "cycle_ms", "zones", "reach_m"),
    [
        ("4x4-33ms-long", 390.0, 16, 2.5),
        ("3x3-33ms-long", 220.0, 9, 2.5),
        ("4x4-18.5ms-short", 265.0, 16, 1.0),
        ("1x1-18.5ms-short", 1000.0 / 56.0, 1, 2.0),
    ],
)
def test_measured_presets_carry_the_thesis_figures(name: str, cycle_ms: float, zones: int, reach_m: float) -> None:
    mode = resolve_mode(name)
    fig = mode.figures()
    assert mode.zone_count == zones
    assert fig.cycle_ms == pytest.approx(cycle_ms)
    assert fig.slot_ms == pytest.approx(cycle_ms / zones)
    assert fig.reach_m == reach_m
    assert "cycle_ms" in fig.measured and "reach_m" in fig.measured


def test_thesis_sampling_time_for_4x4_is_the_400ms_it_used() -> None:
    assert resolve_mode("4x4-33ms-long").figures().thesis_sampling_ms == 400.0
    assert resolve_mode("3x3-33ms-long").figures().thesis_sampling_ms == 220.0


def test_cycle_rule_is_the_least_squares_fit_of_the_measured_cycles() -> None:
    rows = [(m.zones, m.timing_budget_ms, m.cycle_ms) for m in THESIS_MEASUREMENTS if m.cycle_ms]
    assert len(rows) == 4
    # Independent fit: minimise sum over measurements of (cycle - zones (a + b budget))^2 / zones.
    z, b, c = (np.array(v, dtype=float) for v in zip(*rows))
    A = np.column_stack([np.sqrt(z), np.sqrt(z) * b])
    (a_ref, b_ref), *_ = np.linalg.lstsq(A, c / np.sqrt(z), rcond=None)
    overhead, slope = cycle_fit()
    assert (overhead, slope) == (pytest.approx(a_ref), pytest.approx(b_ref))
    # The rule reproduces every measured cycle within 8 %, where a pure k * zones * budget fit
    # misses one by more than 15 % (why the rule has a per-zone overhead) ...
    for zones, budget, cycle in rows:
        assert zones * (overhead + slope * budget) == pytest.approx(cycle, rel=0.08)
    x = z * b
    k = (x @ c) / (x @ x)
    assert np.max(np.abs(k * x - c) / c) > 0.15
    # ... and un-measured modes follow it: proportional to the zone count.
    two = resolve_mode("2x2-70ms-long").figures().cycle_ms
    assert two == pytest.approx(4 * (overhead + slope * 70.0))
    assert resolve_mode("4x4-70ms-long").figures().cycle_ms == pytest.approx(4 * two)


def test_reach_rule_fits_and_caps() -> None:
    ref, budget, gamma = reach_fit("short")
    assert (ref, budget) == (2.0, 18.5)
    assert gamma == pytest.approx(np.log(0.5) / np.log(1 / 16))  # the one other short point: 4x4 at 1 m
    assert resolve_mode("2x2-18.5ms-short").figures().reach_m == pytest.approx(2.0 * 0.25**gamma)
    long = resolve_mode("1x1-1000ms-long").figures()
    assert long.reach_m == long.limit_m == DATASHEET_REACH_M["long"]  # capped at the preset's limit
    assert DATASHEET_REACH_M == {"short": 1.3, "medium": 3.0, "long": 4.0}
    assert resolve_mode("1x1-140ms-medium").figures().limit_m == 3.0


def test_bias_and_noise_fits_reproduce_the_measurements() -> None:
    b = bias_fit()
    for m in THESIS_MEASUREMENTS:
        if m.bias_true_m is not None:
            r = m.bias_true_m
            predicted = r - b * ((r / m.reach_m) ** 2 - 1.0) * r
            assert predicted == pytest.approx(m.bias_reported_m, abs=0.06)  # one coefficient, three points
    # 9 mm at 4 m for 1x1 / 140 ms long: sigma = c / sqrt(0.88 / 16 * 140).
    assert noise_fit("long") / np.sqrt(0.88 / 16.0 * 140.0) == pytest.approx(0.009)
    assert noise_fit("short") / np.sqrt(0.88 / 4.0 * 18.5) == pytest.approx(0.007)


def test_per_zone_times_in_the_schedule() -> None:
    layout = load_layout("ring:2", "4x4-33ms-long")
    table = build_zone_table(layout)
    sched = zone_schedule(layout, table, 0, 1_000_000_000)
    assert len(sched) == 2 * 2 * 16  # two complete 390 ms cycles per sensor in 1 s
    slot_ns = 390e6 / 16
    for g, stamp, header in zip(sched.zone_id, sched.stamps_ns, sched.header_ns):
        k = table.zone[g]
        assert stamp - header == round((k + 0.5) * slot_ns)
    assert sorted(set(sched.header_ns.tolist())) == [0, 390_000_000]
    assert np.all(np.diff(sched.stamps_ns) >= 0)


def test_patterned_names_and_errors() -> None:
    m = resolve_mode("3x3-50ms-medium")
    assert (m.zone_count, m.timing_budget_ms, m.distance_preset) == (9, 50.0, "medium")
    with pytest.raises(SensorError, match="unknown operating mode 'fast'.*4x4-33ms-long"):
        resolve_mode("fast")
    with pytest.raises(SensorError, match="below the long preset's minimum 33"):
        resolve_mode("2x2-18.5ms-long")
    with pytest.raises(SensorError, match="zoning"):
        resolve_mode({"distance_preset": "long", "timing_budget_ms": 50})


def test_shipped_mode_files_equal_the_presets() -> None:
    files = sorted(CONFIGS.glob("*.yaml"))
    assert {f.stem for f in files} == set(presets())
    for f in files:
        loaded = load_yaml_model(OperatingMode, f)
        assert loaded == presets()[f.stem]
        assert loaded.figures() == presets()[f.stem].figures()


def test_user_mode_with_a_preset_name_but_other_settings_uses_the_rules() -> None:
    m = OperatingMode(name="4x4-33ms-long", distance_preset="long", timing_budget_ms=50, zoning=4)
    assert m.figures().measured == ()
    overhead, slope = cycle_fit()
    assert m.figures().cycle_ms == pytest.approx(16 * (overhead + slope * 50))
