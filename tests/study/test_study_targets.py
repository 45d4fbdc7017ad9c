"""Issue 5's target rules on synthetic figures."""

from __future__ import annotations

import pytest

from tofslam.study import RowFigures, judge, load_study, ratio_to_thesis


@pytest.fixture(scope="module")
def spec():
    return load_study("thesis-2d")[0]


def verdict(spec, row_name, **figures):
    row = spec.row(row_name)
    return judge(row, RowFigures(**figures), spec.rules_for(row_name))


def test_half_of_the_thesis(spec):
    # 8 sensors 4x4 400 ms 2.75 m: thesis 34.1 cm -> at most 17.05 cm
    assert verdict(spec, "a-8-4x4-400ms-2.75m", ok=True, cumulated_rms_m=0.17, lost=False, max_error_m=0.3).met is True
    v = verdict(spec, "a-8-4x4-400ms-2.75m", ok=True, cumulated_rms_m=0.171, lost=False, max_error_m=0.3)
    assert v.met is False
    assert v.criteria_text == "<= 17.05 cm (0.5 x thesis)"


def test_ten_centimetre_row(spec):
    # thesis 89.5 cm: 44 cm is under half of it, but this row's own target is 10 cm
    v = verdict(spec, "a-8-3x3-220ms-2.75m", ok=True, cumulated_rms_m=0.44, lost=False, max_error_m=0.8)
    assert [c.met for c in v.checks] == [True, False]
    assert v.met is False
    assert verdict(spec, "a-8-3x3-220ms-2.75m", ok=True, cumulated_rms_m=0.11, lost=False).met is False
    assert verdict(spec, "a-8-3x3-220ms-2.75m", ok=True, cumulated_rms_m=0.0999, lost=False).met is True


def test_half_rule_alone_on_a_row_without_own_target(spec):
    # A study row whose only target is the general one: 44 cm vs thesis 89.5 -> met
    from tofslam.study import StudyRow, TargetRule

    row = spec.row("a-8-3x3-220ms-2.75m").model_copy(update={"name": "x"})
    rules = [TargetRule(name="half", max_ratio_to_thesis=0.5)]
    assert judge(row, RowFigures(ok=True, cumulated_rms_m=0.44), rules).met is True
    assert judge(row, RowFigures(ok=True, cumulated_rms_m=0.45), rules).met is False
    assert ratio_to_thesis(row, 0.44) == pytest.approx(44 / 89.5)
    assert isinstance(row, StudyRow)


def test_rows_the_thesis_could_not_do(spec):
    # thesis failed: no ratio criterion, but tracked (not lost) with <= 30 cm
    ok = verdict(spec, "a-7-3x3-220ms-2.75m", ok=True, cumulated_rms_m=0.29, lost=False)
    assert ok.met is True and [c.criterion for c in ok.checks] == ["<= 30 cm", "not lost"]
    assert verdict(spec, "a-7-3x3-220ms-2.75m", ok=True, cumulated_rms_m=0.29, lost=True).met is False
    assert verdict(spec, "a-13-1x1-30hz-4m", ok=True, cumulated_rms_m=0.31, lost=False).met is False
    assert ratio_to_thesis(spec.row("a-13-1x1-30hz-4m"), 0.2) is None


def test_second_building_slip(spec):
    assert verdict(spec, "b-8-3x3-220ms-2.75m", ok=True, cumulated_rms_m=0.4, lost=False, max_error_m=0.49).met is True
    assert verdict(spec, "b-8-3x3-220ms-2.75m", ok=True, cumulated_rms_m=0.2, lost=False, max_error_m=0.51).met is False


def test_a_failed_row_meets_nothing(spec):
    v = verdict(spec, "a-dense", ok=False)
    assert v.met is False and v.checks and not any(c.met for c in v.checks)


def test_no_target_means_no_verdict(spec):
    row = spec.row("a-dense")
    v = judge(row, RowFigures(ok=True, cumulated_rms_m=0.01), [])
    assert v.met is None and v.met_text == "-" and v.criteria_text == "-"


def test_physical_variant_asks_for_tracking_everywhere():
    spec = load_study("thesis-2d-physical")[0]
    assert verdict(spec, "a-dense", ok=True, cumulated_rms_m=0.5, lost=False).met is True
    assert verdict(spec, "a-6-3x3-220ms-2.75m", ok=True, cumulated_rms_m=0.1, lost=True).met is False
