"""End to end: a tiny study through the CLI, a failing row, reuse, and the output-folder rules."""

from __future__ import annotations

import csv
import json
import math

import pytest

from tofslam.cli import main
from tofslam.evaluate.flags import flag_agreement
from tofslam.errors import ConfigError
from tofslam.study import run_study

ROWS = ["a-13-3x3-220ms-4m", "a-8-3x3-220ms-2.75m"]


def _csv(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return {r["row"]: r for r in csv.DictReader(fh)}


def test_tiny_study_through_the_cli(tmp_path, capsys):
    out = tmp_path / "study"
    code = main(["study", "thesis-2d", "--out", str(out), "--rows", ",".join(ROWS), "--quick", "--quick-duration", "3", "--jobs", "2"])
    assert code == 0
    for name in ("results.md", "results.csv", "results.png", "study.json", "recordings/thesis-a/summary.json"):
        assert (out / name).is_file(), name
    table = _csv(out / "results.csv")
    assert list(table) == ROWS
    thesis = {"a-13-3x3-220ms-4m": 14.67, "a-8-3x3-220ms-2.75m": 89.5}
    md = (out / "results.md").read_text(encoding="utf-8")
    for name, rec in table.items():
        assert rec["status"] == "ok", rec["error"]
        metrics = json.loads((out / "runs" / name / "metrics.json").read_text(encoding="utf-8"))
        cum = float(rec["cumulated_rms_cm"])
        assert math.isfinite(cum) and cum > 0
        assert cum == pytest.approx(metrics["thesis"]["cumulated_rms_error_m"] * 100, rel=1e-5)
        assert float(rec["rms_x_cm"]) + float(rec["rms_y_cm"]) == pytest.approx(cum, rel=1e-4)
        assert float(rec["ate_se3_rmse_cm"]) == pytest.approx(metrics["standard"]["ate_se3_m"]["rmse"] * 100, rel=1e-5)
        assert float(rec["thesis_cumulated_rms_cm"]) == thesis[name]
        assert float(rec["ratio_to_thesis"]) == pytest.approx(cum / thesis[name], rel=1e-4)
        limit = 0.5 * thesis[name] if name != "a-8-3x3-220ms-2.75m" else 10.0
        assert rec["target_met"] == ("yes" if cum <= limit else "no")
        assert (out / "runs" / name / "trajectory.png").is_file()
        flags = flag_agreement(out / "runs" / name)
        assert flags.n_nodes >= 5
        assert float(rec["on_flagged_pct"]) == pytest.approx(100 * flags.on_flagged_share, rel=1e-5)
        assert rec["off_flagged_pct"] == ("" if flags.n_off == 0 else pytest.approx(100 * flags.off_flagged_share, rel=1e-5))
        assert f"| {name} |" in md and f"{cum:.2f}" in md
    printed = capsys.readouterr().out
    assert "ours vs thesis" in printed and ROWS[0] in printed


GOOD_ROW = """  - name: good
    label: 8 sensors, 3x3, 220 ms, 2.75 m
    layout: "ring:8"
    mode: 3x3-33ms-long
    cycle_ms: 220.0
    max_range_m: 2.75
    thesis: {cumulated_rms_cm: 89.5, source: "section 4.2.4"}
"""

FAILING_STUDY = """
base: thesis-2d
name: tiny
quick_duration_s: 3.0
rows:
""" + GOOD_ROW + """  - name: blind
    label: 8 sensors that see nothing beyond 5 cm
    layout: "ring:8"
    mode: 3x3-33ms-long
    cycle_ms: 220.0
    max_range_m: 0.05
    thesis: {outcome: failed, source: "none"}
targets:
  - {name: half, max_ratio_to_thesis: 0.5}
"""


def test_a_failing_row_is_recorded_and_the_others_finish(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(FAILING_STUDY, encoding="utf-8")
    out = tmp_path / "study"
    result = run_study(path, out, jobs=1, quick=True)
    by_name = {r.row.name: r for r in result.rows}
    assert by_name["good"].ok and by_name["good"].figure("cumulated_rms_m") > 0
    blind = by_name["blind"]
    assert not blind.ok and blind.run.error.startswith("SlamError: ") and "no valid range readings" in blind.run.error
    assert result.n_failed == 1
    table = _csv(out / "results.csv")
    assert table["blind"]["status"] == "failed" and table["blind"]["cumulated_rms_cm"] == ""
    assert table["good"]["status"] == "ok"
    assert "## Failures" in (out / "results.md").read_text(encoding="utf-8")
    saved = json.loads((out / "study.json").read_text(encoding="utf-8"))
    assert "SlamError" in saved["rows"][1]["run"]["traceback"]

    # a rerun into the same folder reuses the recording and the finished run, and retries the failed row
    again = run_study(path, out, jobs=1, quick=True)
    assert again.recordings["thesis-a"].reused
    good = {r.row.name: r for r in again.rows}["good"]
    assert good.run.reused and good.figure("cumulated_rms_m") == by_name["good"].figure("cumulated_rms_m")
    assert not {r.row.name: r for r in again.rows}["blind"].ok
    # a different seed is a different recording
    third = run_study(path, out, jobs=1, quick=True, seed=1, rows=["good"])
    assert not third.recordings["thesis-a"].reused and not third.rows[0].run.reused


def test_foreign_folder_and_unknown_row_are_refused(tmp_path, capsys):
    foreign = tmp_path / "other"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine\n", encoding="utf-8")
    assert main(["study", "thesis-2d", "--out", str(foreign), "--quick"]) == 2
    assert "holds no study.yaml" in capsys.readouterr().err
    assert main(["study", "thesis-2d", "--out", str(tmp_path / "s"), "--rows", "a-dense,nope"]) == 2
    assert "no row 'nope'" in capsys.readouterr().err
    assert main(["study", "thesis-2d", "--out", str(tmp_path / "s"), "--jobs", "0"]) == 2
    assert not (tmp_path / "s" / "recordings").exists()


BOX_OBJ = "\n".join(
    [f"v {x} {y} {z}" for x in (0, 4) for y in (0, 4) for z in (0, 3)]
    + ["f 1 2 4", "f 1 4 3", "f 5 7 8", "f 5 8 6", "f 1 5 6", "f 1 6 2", "f 3 4 8", "f 3 8 7", "f 1 3 7", "f 1 7 5",
       "f 2 6 8", "f 2 8 4"]
) + "\n"


def test_a_building_that_cannot_be_flown_fails_its_rows_only(tmp_path):
    (tmp_path / "box.obj").write_text(BOX_OBJ, encoding="utf-8")
    study = FAILING_STUDY.replace("name: tiny", "name: tiny2").replace(
        "  - name: blind", "  - name: boxed\n    world: box.obj\n    label: a mesh without a mission\n"
        "    layout: \"ring:8\"\n    max_range_m: 2.75\n    thesis: {outcome: failed, source: none}\n  - name: blind"
    )
    path = tmp_path / "tiny2.yaml"
    path.write_text(study, encoding="utf-8")
    result = run_study(path, tmp_path / "out", jobs=1, quick=True, rows=["boxed"])
    assert [r.row.name for r in result.rows] == ["boxed"]
    boxed = result.rows[0]
    assert not boxed.ok and boxed.run.error.startswith("simulation of ") and "MissionError" in boxed.run.error
    assert result.recordings[str(tmp_path / "box.obj")].error is not None
    assert _csv(tmp_path / "out" / "results.csv")["boxed"]["status"] == "failed"


SLAM_STUDY = """
base: thesis-2d
name: sweep
quick_duration_s: 3.0
rows:
""" + GOOD_ROW + """targets: []
"""


def test_a_slam_block_changes_every_run_and_reuses_the_recordings(tmp_path):
    import yaml

    path = tmp_path / "sweep.yaml"
    path.write_text(SLAM_STUDY, encoding="utf-8")
    out = tmp_path / "study"
    first = run_study(path, out, jobs=1, quick=True)
    cfg = yaml.safe_load((out / "runs" / "good" / "config.yaml").read_text(encoding="utf-8"))
    assert cfg["family"] == "multizone" and cfg["matcher"]["low_score"] != 0.123 and cfg["loop_closure"]["enabled"]
    assert "with {" not in (out / "results.md").read_text(encoding="utf-8")

    path.write_text(SLAM_STUDY + "slam: {matcher: {low_score: 0.123}, loop_closure: {enabled: false}}\n", encoding="utf-8")
    second = run_study(path, out, jobs=1, quick=True)
    assert second.recordings["thesis-a"].reused and not second.rows[0].run.reused
    cfg = yaml.safe_load((out / "runs" / "good" / "config.yaml").read_text(encoding="utf-8"))
    # merged over the row's family defaults: the family's own values stay, the seed is the study's
    assert cfg["family"] == "multizone" and cfg["seed"] == first.seed
    assert cfg["matcher"]["low_score"] == 0.123 and not cfg["loop_closure"]["enabled"]
    assert cfg["matcher"]["position_sigma_m"] == 0.01
    md = (out / "results.md").read_text(encoding="utf-8")
    assert '"low_score": 0.123' in md and "for every row" in md
    assert second.rows[0].figure("cumulated_rms_m") > 0

    # the same block again: the run is reused
    third = run_study(path, out, jobs=1, quick=True)
    assert third.rows[0].run.reused
    assert third.rows[0].figure("cumulated_rms_m") == second.rows[0].figure("cumulated_rms_m")

    # an invalid block fails before any work
    path.write_text(SLAM_STUDY + "slam: {matcher: {low_scor: 0.1}}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="matcher.low_scor"):
        run_study(path, tmp_path / "other", jobs=1, quick=True)
    assert not (tmp_path / "other").exists()


def test_parse_seeds():
    from tofslam.study.seeds import parse_seeds

    assert parse_seeds("0,1,2") == [0, 1, 2]
    assert parse_seeds("3-5") == [3, 4, 5]
    assert parse_seeds("0-2, 7, 1") == [0, 1, 2, 7]
    for bad, needle in [("a", "expected non-negative"), ("5-3", "runs backwards"), ("-1", "expected non-negative"),
                        ("0-5000", "more than 1000"), ("", "expected non-negative")]:
        with pytest.raises(ConfigError, match=needle):
            parse_seeds(bad)


def test_a_study_over_seeds_tables_every_row_across_them(tmp_path, capsys):
    from tofslam.study.seeds import run_seeds

    path = tmp_path / "sweep.yaml"
    path.write_text(SLAM_STUDY.replace("targets: []", "targets:\n  - {name: lenient, rows: [good], not_lost: true}"),
                    encoding="utf-8")
    out = tmp_path / "seeds"
    result = run_seeds(path, out, [0, 1], jobs=1, quick=True)
    per_seed = [_csv(out / f"seed-{s}" / "results.csv")["good"] for s in (0, 1)]
    cums = [float(r["cumulated_rms_cm"]) for r in per_seed]
    assert cums[0] != cums[1]  # two flights, two noise draws
    row = result.rows[0]
    assert [row.cumulated_m[s] * 100 for s in (0, 1)] == pytest.approx(cums, rel=1e-5)  # the CSV's 6 digits
    assert row.median_m * 100 == pytest.approx(sum(cums) / 2, rel=1e-5)
    assert row.worst_m * 100 == pytest.approx(max(cums), rel=1e-5)
    lost = [r["lost"] == "yes" for r in per_seed]
    assert row.n_not_lost == lost.count(False) and row.n_judged == 2
    assert row.n_met == sum(r["target_met"] == "yes" for r in per_seed)
    table = _csv(out / "seeds.csv")["good"]
    assert float(table["cumulated_rms_cm_seed_1"]) == pytest.approx(cums[1], rel=1e-5)
    assert float(table["worst_cm"]) == pytest.approx(max(cums), rel=1e-5) and table["seeds"] == "2"
    md = (out / "seeds.md").read_text(encoding="utf-8")
    c0, c1 = (row.cumulated_m[s] * 100 for s in (0, 1))
    assert f"| good | 89.50 | {c0:.2f} | {c1:.2f} | {(c0 + c1) / 2:.2f} | {max(c0, c1):.2f} | {row.n_not_lost} of 2 |" in md
    assert json.loads((out / "seeds.json").read_text(encoding="utf-8"))["seeds"] == [0, 1]

    # an interrupted first run (seed folders, no seeds.json yet) resumes too
    (out / "seeds.json").unlink()
    (out / "seeds.md").unlink()
    (out / "seeds.csv").unlink()
    # again into the same folder: every seed's runs are reused
    again = run_seeds(path, out, [0, 1], jobs=1, quick=True)
    assert all(s.rows[0].run.reused for s in again.studies)
    # the CLI: one seed option at a time, and a foreign folder is refused
    assert main(["study", str(path), "--out", str(out), "--seeds", "0", "--seed", "1", "--quick"]) == 2
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("mine")
    assert main(["study", str(path), "--out", str(tmp_path / "foreign"), "--seeds", "0-1", "--quick"]) == 2
    err = capsys.readouterr().err
    assert "--seed and --seeds" in err and "holds no seeds.json" in err
