"""The shipped matrices and the study-file rules."""

from __future__ import annotations

from pathlib import Path

import pytest

from tofslam.config import model_to_yaml
from tofslam.errors import ConfigError
from tofslam.study import list_builtin_studies, load_study
from tofslam.study.runner import recording_matches

# Issue 5's rows with the thesis's figures as shared/reference/thesis-results.md gives them:
# name -> (world, sensors, zoning, cycle_ms, max_range_m, outcome, rms_x_cm, rms_y_cm, cumulated_cm)
EXPECTED = {
    "a-dense": ("thesis-a", None, None, None, None, "measured", 6.3, 6.5, 12.8),
    "a-13-4x4-30hz-4m": ("thesis-a", 13, 4, 33.0, 4.0, "measured", 8.12, 10.48, 18.6),
    "a-13-3x3-30hz-4m": ("thesis-a", 13, 3, 33.0, 4.0, "measured", 4.04, 7.3, 11.34),
    "a-13-2x2-30hz-4m": ("thesis-a", 13, 2, 33.0, 4.0, "measured", 7.95, 14.17, 22.13),
    "a-13-1x1-30hz-4m": ("thesis-a", 13, 1, 33.0, 4.0, "failed", None, None, None),
    "a-13-4x4-400ms-4m": ("thesis-a", 13, 4, 400.0, 4.0, "measured", None, None, 16.49),
    "a-13-3x3-220ms-4m": ("thesis-a", 13, 3, 220.0, 4.0, "measured", 6.4, 8.2, 14.67),
    "a-13-4x4-400ms-2.75m": ("thesis-a", 13, 4, 400.0, 2.75, "measured", None, None, 49.6),
    "a-13-3x3-220ms-2.75m": ("thesis-a", 13, 3, 220.0, 2.75, "measured", None, None, 45.0),
    "a-8-4x4-400ms-2.75m": ("thesis-a", 8, 4, 400.0, 2.75, "measured", None, None, 34.1),
    "a-8-3x3-220ms-2.75m": ("thesis-a", 8, 3, 220.0, 2.75, "measured", None, None, 89.5),
    "a-7-4x4-400ms-2.75m": ("thesis-a", 7, 4, 400.0, 2.75, "failed", None, None, None),
    "a-7-3x3-220ms-2.75m": ("thesis-a", 7, 3, 220.0, 2.75, "failed", None, None, None),
    "a-6-4x4-400ms-2.75m": ("thesis-a", 6, 4, 400.0, 2.75, "failed", None, None, None),
    "a-6-3x3-220ms-2.75m": ("thesis-a", 6, 3, 220.0, 2.75, "failed", None, None, None),
    "a-6-4x4-400ms-4m": ("thesis-a", 6, 4, 400.0, 4.0, "measured", None, None, 37.32),
    "b-8-3x3-220ms-2.75m": ("thesis-b", 8, 3, 220.0, 2.75, "lost", None, None, None),
}


CONFIGS = sorted((Path(__file__).resolve().parents[2] / "configs" / "studies").glob("*.yaml"))


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_every_shipped_study_loads(path):
    spec, found = load_study(path)
    assert found == path.resolve() and spec.name == path.stem and spec.rows


def test_builtin_studies_are_listed():
    assert {"thesis-2d", "thesis-2d-physical"} <= set(list_builtin_studies())


@pytest.mark.parametrize("name", ["thesis-2d", "thesis-2d-physical"])
def test_shipped_matrix_has_every_row_of_issue_5(name):
    from tofslam.sensors.layout import load_layout

    spec, path = load_study(name)
    assert path.name == f"{name}.yaml"
    assert [r.name for r in spec.rows] == list(EXPECTED)
    for row in spec.rows:
        world, sensors, zoning, cycle, reach, outcome, x, y, cum = EXPECTED[row.name]
        assert row.world == world, row.name
        assert row.dense == (sensors is None), row.name
        t = row.thesis
        assert (t.outcome, t.rms_x_cm, t.rms_y_cm, t.cumulated_rms_cm) == (outcome, x, y, cum), row.name
        assert t.source, row.name
        if sensors is None:
            continue
        layout = load_layout(row.layout, row.mode)
        assert len(layout.sensors) == sensors, row.name
        assert {s.mode.zone_count for s in layout.sensors} == {zoning**2}, row.name
        cfg = spec.emulate_config(row)
        assert (cfg.cycle_ms, cfg.max_range_m) == (cycle, reach), row.name


def test_thesis_study_uses_the_thesis_emulation_and_a_clean_imu():
    spec, _ = load_study("thesis-2d")
    cfg = spec.emulate_config(spec.row("a-8-3x3-220ms-2.75m"))
    assert (cfg.model, cfg.timing, cfg.source) == ("thesis", "thesis", "recording")
    sim = spec.sim_config("thesis-a", seed=3, duration_s=5.0)
    assert (sim.world, sim.seed, sim.duration_s, sim.imu.noise) == ("thesis-a", 3, 5.0, False)
    # targets from issue 5
    rules = {t.name: t for t in spec.targets}
    assert any(t.rows == "all" and t.max_ratio_to_thesis == 0.5 for t in rules.values())
    assert [t.max_cumulated_rms_cm for t in spec.rules_for("a-8-3x3-220ms-2.75m") if t.max_cumulated_rms_cm] == [10.0]
    for name in ("a-13-1x1-30hz-4m", "a-7-4x4-400ms-2.75m", "a-7-3x3-220ms-2.75m", "a-6-4x4-400ms-2.75m", "a-6-3x3-220ms-2.75m"):
        assert any(t.not_lost and t.max_cumulated_rms_cm == 30.0 for t in spec.rules_for(name)), name
    assert any(t.max_error_m == 0.5 for t in spec.rules_for("b-8-3x3-220ms-2.75m"))


def test_physical_variant_changes_only_the_sensor_model_and_imu_noise():
    base, _ = load_study("thesis-2d")
    phys, _ = load_study("thesis-2d-physical")
    assert phys.rows == base.rows
    cfg = phys.emulate_config(phys.row("a-8-3x3-220ms-2.75m"))
    assert (cfg.model, cfg.timing, cfg.source) == ("physical", "zones", "auto")
    assert phys.sim_config("thesis-a").imu.noise is True
    assert [t.not_lost for t in phys.targets] == [True]


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "study.yaml"
    p.write_text(text, encoding="utf-8")
    return p


ROW = """
  - name: r1
    label: one
    layout: "ring:8"
    mode: 3x3-33ms-long
    max_range_m: 2.75
    thesis: {cumulated_rms_cm: 10.0, source: "x"}
"""


@pytest.mark.parametrize(
    "body, needle",
    [
        ("name: s\nrows:" + ROW + "colour: red\n", "key 'colour' (line 9): unknown key"),
        ("name: s\nrows:" + ROW + ROW, "duplicate row names: r1"),
        ("name: s\nrows:" + ROW + "targets:\n  - {name: t, rows: [r9], not_lost: true}\n", "unknown rows r9"),
        ("name: s\nrows:" + ROW + "targets:\n  - {name: t}\n", "has no criterion"),
        ("name: s\nrows:" + ROW.replace("cumulated_rms_cm: 10.0", "rms_x_cm: 3, rms_y_cm: 4, cumulated_rms_cm: 9.0"),
         "rms_x_cm + rms_y_cm = 7.00 cm differs"),
        ("name: s\nrows:" + ROW.replace("cumulated_rms_cm: 10.0, ", "outcome: failed, cumulated_rms_cm: 3, "), "takes no RMS"),
        ("name: s\nrows:" + ROW.replace('layout: "ring:8"', 'layout: "ring:8"\n    dense: true'), "a dense row takes no"),
        ("name: s\nrows:" + ROW.replace("3x3-33ms-long", "5x5-33ms-long"), "row 'r1'"),
        ("name: s\nsimulation: {seed: 4}\nrows:" + ROW, "set by the study"),
        ("name: s\nsimulation: {imu: {nois: false}}\nrows:" + ROW, "imu.nois"),
        ("name: s\nemulate: {max_range_m: 3}\nrows:" + ROW, "set per row"),
        ("name: s\nemulate: {model: exact}\nrows:" + ROW, "model"),
        ("name: s\nslam: {seed: 3}\nrows:" + ROW, "set by the study (--seed) and each row's sensor family"),
        ("name: s\nslam: {family: dense}\nrows:" + ROW, "set by the study (--seed) and each row's sensor family"),
        ("name: s\nslam: {matcher: {bogus: 1}}\nrows:" + ROW, "slam: key 'matcher.bogus'"),
        ("name: s\nslam: {grid: {resolution_m: -1}}\nrows:" + ROW, "grid.resolution_m"),
        ("name: s\nrows:" + ROW.replace("name: r1", "name: r/1"), "key 'rows.0.name'"),
    ],
)
def test_invalid_study_files_name_the_problem(tmp_path, body, needle):
    with pytest.raises(ConfigError, match=None) as info:
        load_study(_write(tmp_path, body))
    assert needle in str(info.value)


def test_base_merges_blocks_and_detects_loops(tmp_path):
    (tmp_path / "a.yaml").write_text("name: a\nemulate: {model: thesis, timing: thesis}\nrows:" + ROW, encoding="utf-8")
    (tmp_path / "b.yaml").write_text("base: a.yaml\nname: b\nemulate: {timing: zones}\n", encoding="utf-8")
    spec, _ = load_study(tmp_path / "b.yaml")
    assert spec.name == "b" and [r.name for r in spec.rows] == ["r1"]
    assert spec.emulate == {"model": "thesis", "timing": "zones"}
    (tmp_path / "s1.yaml").write_text("name: s1\nslam: {matcher: {low_score: 0.4, degeneracy_ratio: 0.2}}\nrows:" + ROW,
                                      encoding="utf-8")
    (tmp_path / "s2.yaml").write_text("base: s1.yaml\nname: s2\nslam: {matcher: {low_score: 0.3}, grid: {resolution_m: 0.05}}\n",
                                      encoding="utf-8")
    spec, _ = load_study(tmp_path / "s2.yaml")
    assert spec.slam == {"matcher": {"low_score": 0.3, "degeneracy_ratio": 0.2}, "grid": {"resolution_m": 0.05}}
    assert spec.slam_config(7) == {**spec.slam, "seed": 7} and spec.slam_config()["seed"] == spec.seed
    (tmp_path / "c.yaml").write_text("base: d.yaml\nname: c\n", encoding="utf-8")
    (tmp_path / "d.yaml").write_text("base: c.yaml\nname: d\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="'base' chain loops"):
        load_study(tmp_path / "c.yaml")


def test_inherited_rows_keep_their_relative_paths(tmp_path):
    import shutil

    sub = tmp_path / "sub"
    sub.mkdir()
    shutil.copyfile(Path(__file__).resolve().parents[2] / "configs" / "layouts" / "ring-8.yaml", sub / "eight.yaml")
    (sub / "a.yaml").write_text("name: a\nrows:" + ROW.replace('"ring:8"', "eight.yaml"), encoding="utf-8")
    (tmp_path / "b.yaml").write_text("base: sub/a.yaml\nname: b\n", encoding="utf-8")
    spec, _ = load_study(tmp_path / "b.yaml")
    assert spec.rows[0].layout == str((sub / "eight.yaml").resolve())


@pytest.mark.parametrize("name", ["office-c", "warehouse-d", "house-e"])
def test_an_unseen_building_study_resolves_its_mission_and_needs_no_thesis_figures(name):
    bench = Path(__file__).resolve().parents[2] / "benchmarks"
    spec, _ = load_study(bench / "studies" / f"{name}.yaml")
    assert spec.simulation["mission"] == str((bench / "worlds" / f"{name}.csv").resolve())
    assert all(r.world == str((bench / "worlds" / f"{name}.yaml").resolve()) for r in spec.rows)
    assert {r.thesis.outcome for r in spec.rows} == {"not run"} and spec.rows[0].thesis.cell() == "not run"
    assert spec.sim_config(spec.rows[0].world).mission == spec.simulation["mission"]
    # Its mission is flyable in its building (the planner's clearance check raises otherwise).
    from tofslam.sim.app import resolve_mission
    from tofslam.sim.planner import check_mission_clearance, plan_reference
    from tofslam.world import load_world

    cfg = spec.sim_config(spec.rows[0].world)
    world = load_world(spec.rows[0].world)
    mission = resolve_mission(cfg, world)
    assert check_mission_clearance(mission, plan_reference(mission, cfg.planner), world, cfg.planner) >= 0.3


def test_unknown_study_and_row_are_named():
    with pytest.raises(ConfigError, match="built-in: .*thesis-2d"):
        load_study("thesis-9d")
    spec, _ = load_study("thesis-2d")
    with pytest.raises(ConfigError, match="no row 'a-99'.*a-dense"):
        spec.select(["a-dense", "a-99"])
    assert [r.name for r in spec.select(["b-8-3x3-220ms-2.75m", "a-dense"])] == ["a-dense", "b-8-3x3-220ms-2.75m"]


def test_recording_cache_matches_only_the_same_config(tmp_path):
    spec, _ = load_study("thesis-2d")
    cfg = spec.sim_config("thesis-a", seed=0, duration_s=5.0)
    folder = tmp_path / "rec"
    folder.mkdir()
    (folder / "config.yaml").write_text(model_to_yaml(cfg), encoding="utf-8")
    assert not recording_matches(folder, cfg)  # no summary.json: not a finished recording
    (folder / "summary.json").write_text("{}\n", encoding="utf-8")
    assert recording_matches(folder, cfg)
    assert not recording_matches(folder, cfg, code="abc")  # no stamp of the simulator code that made it
    (folder / "study-stamp.json").write_text('{"code": "abc"}\n', encoding="utf-8")
    assert recording_matches(folder, cfg, code="abc") and not recording_matches(folder, cfg, code="abd")
    assert not recording_matches(folder, spec.sim_config("thesis-a", seed=1, duration_s=5.0))
    assert not recording_matches(folder, spec.sim_config("thesis-a", seed=0, duration_s=None))


def test_still_air_study_is_thesis_2d_thesis_b_row_without_wind():
    bench = Path(__file__).resolve().parents[2] / "benchmarks"
    still, _ = load_study(bench / "studies" / "thesis-b-still-air.yaml")
    base, _ = load_study("thesis-2d")
    (row,) = still.rows
    ref = base.select([row.name])[0]
    assert (row.world, row.layout, row.mode, row.cycle_ms, row.max_range_m) == (
        ref.world, ref.layout, ref.mode, ref.cycle_ms, ref.max_range_m)
    assert still.emulate_config(row).model_dump() == base.emulate_config(ref).model_dump()
    calm, windy = still.sim_config(row.world), base.sim_config(ref.world)
    assert calm.disturbances.wind_std_mps == 0.0 and windy.disturbances.wind_std_mps > 0.0
    assert calm.model_dump(exclude={"disturbances"}) == windy.model_dump(exclude={"disturbances"})
    assert calm.disturbances.model_dump(exclude={"wind_std_mps"}) == windy.disturbances.model_dump(exclude={"wind_std_mps"})
    assert [t.max_error_m for t in still.rules_for(row.name)] == [0.5]


def test_warehouse_still_air_study_is_warehouse_d_without_wind():
    studies = Path(__file__).resolve().parents[2] / "benchmarks" / "studies"
    still, _ = load_study(studies / "warehouse-d-still-air.yaml")
    base, _ = load_study(studies / "warehouse-d.yaml")
    assert still.name == "warehouse-d-still-air" and [r.model_dump() for r in still.rows] == [r.model_dump() for r in base.rows]
    for row in still.rows[1:]:  # the first is the dense row
        assert still.emulate_config(row).model_dump() == base.emulate_config(row).model_dump()
    calm, windy = still.sim_config(row.world), base.sim_config(row.world)
    assert calm.disturbances.wind_std_mps == 0.0 and windy.disturbances.wind_std_mps > 0.0
    assert calm.model_dump(exclude={"disturbances"}) == windy.model_dump(exclude={"disturbances"})
    assert calm.disturbances.model_dump(exclude={"wind_std_mps"}) == windy.disturbances.model_dump(exclude={"wind_std_mps"})


def test_office_c_sparse_study_flies_office_c_with_thesis_2d_physicals_sparse_rows():
    studies = Path(__file__).resolve().parents[2] / "benchmarks" / "studies"
    sparse, _ = load_study(studies / "office-c-sparse.yaml")
    office, _ = load_study(studies / "office-c.yaml")
    ref, _ = load_study("thesis-2d-physical")
    refs = ref.select(["a-13-2x2-30hz-4m", "a-13-1x1-30hz-4m"])
    assert [r.name for r in sparse.rows] == ["c-13-2x2-30hz-4m", "c-13-1x1-30hz-4m"]
    for row, r in zip(sparse.rows, refs):
        assert row.world == office.rows[0].world
        assert (row.layout, row.mode, row.cycle_ms, row.max_range_m) == (r.layout, r.mode, r.cycle_ms, r.max_range_m)
        assert sparse.emulate_config(row).model_dump() == ref.emulate_config(r).model_dump()
    assert sparse.sim_config(sparse.rows[0].world).model_dump() == office.sim_config(office.rows[0].world).model_dump()


def test_sparse_held_out_study_is_thesis_2d_physical_with_other_sparse_rows():
    studies = Path(__file__).resolve().parents[2] / "benchmarks" / "studies"
    held, _ = load_study(studies / "sparse-held-out.yaml")
    ref, _ = load_study("thesis-2d-physical")
    assert held.name == "sparse-held-out" and held.emulate == ref.emulate and held.simulation == ref.simulation
    assert [(r.world, r.layout, r.mode) for r in held.rows] == [
        ("thesis-a", "ring:10", "2x2-33ms-long"), ("thesis-a", "ring:10", "1x1-33ms-long"),
        ("thesis-b", "ring:13", "1x1-33ms-long"), ("thesis-b", "ring:13", "2x2-33ms-long")]
    assert not {r.name for r in held.rows} & {r.name for r in ref.rows}


def test_few_sensors_study_is_thesis_2d_physical_with_four_and_five_sensors():
    studies = Path(__file__).resolve().parents[2] / "benchmarks" / "studies"
    few, _ = load_study(studies / "few-sensors.yaml")
    ref, _ = load_study("thesis-2d-physical")
    assert few.name == "few-sensors" and few.emulate == ref.emulate and few.simulation == ref.simulation
    multiranger = Path(few.rows[0].layout)
    assert multiranger.is_file() and multiranger.name == "multiranger.yaml"
    assert [(r.world, r.layout, r.mode) for r in few.rows[1:]] == [
        ("thesis-a", "ring:4", "4x4-33ms-long"), ("thesis-a", "ring:4", "3x3-33ms-long"), ("thesis-a", "ring:5", "3x3-33ms-long")]
    assert not {r.name for r in few.rows} & {r.name for r in ref.rows}
