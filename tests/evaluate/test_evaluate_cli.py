"""evaluate / compare end to end: files written, metrics consistent, bad input -> one line, exit 2."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from tofslam.cli import main
from tofslam.errors import EvaluationError
from tofslam.evaluate import evaluate
from tofslam.geometry import Trajectory
from tofslam.io.tum import read_tum, write_tum

EVAL_FILES = {
    "metrics.json",
    "report.md",
    "trajectory.png",
    "errors.png",
    "map_trajectories.png",
    "ground_truth_matched.tum",
    "trajectory_compensated.tum",
}


def _estimate(synth, gt: Trajectory, excursion_m: float = 0.0) -> Trajectory:
    """The truth at 10 Hz, in another frame, with an optional 3 s excursion in y at 8..11 s."""
    sub = Trajectory(gt.stamps_ns[3::5], gt.positions_xyz[3::5], gt.quats_wxyz[3::5])
    t = (sub.stamps_ns - gt.stamps_ns[0]) * 1e-9
    off = np.zeros((len(sub), 3))
    off[(t >= 8.0) & (t < 11.0), 1] = excursion_m
    return synth.in_other_frame(sub, yaw_rad=0.6, start_xyz=[0.0, 0.0, 0.0], positions_offset=off)


def _run(tmp_path: Path, name: str, est: Trajectory, with_map: bool = False) -> Path:
    run = tmp_path / name
    run.mkdir()
    write_tum(run / "trajectory.tum", est)
    if with_map:
        from tofslam.io.maps import write_occupancy_map

        prob = np.full((120, 160), np.nan)
        prob[10:110, 10:150] = 0.0
        prob[10, 10:150] = prob[109, 10:150] = prob[10:110, 10] = prob[10:110, 149] = 1.0
        write_occupancy_map(run / "map", prob, 0.05, np.array([-4.0, -3.0]))
    (run / "config.yaml").write_text("mode: 2d\nsubmap:\n  resolution_m: 0.05\n")
    (run / "layout.yaml").write_text("name: ring13\nsensors:\n" + "".join(f"  - {{azimuth_deg: {i * 27.69:.2f}}}\n" for i in range(13)))
    return run


@pytest.fixture()
def gt_tum(synth, tmp_path: Path) -> tuple[Trajectory, Path]:
    gt = synth.lissajous(duration_s=20.0)
    path = tmp_path / "gt.tum"
    write_tum(path, gt)
    return gt, path


def test_evaluate_writes_files_and_consistent_metrics(synth, tmp_path: Path, gt_tum) -> None:
    gt, gt_path = gt_tum
    run = _run(tmp_path, "run_a", _estimate(synth, gt, excursion_m=1.5), with_map=True)
    res = evaluate(run, gt_path)
    assert EVAL_FILES <= {p.name for p in run.iterdir()}
    assert set(res.files.values()) == EVAL_FILES  # relative names, valid wherever the folder goes
    assert not [p for p in run.iterdir() if p.name.startswith(".")]  # no temporary leftovers
    assert res.dim == "2d" and "map.yaml" in res.dim_reason
    data = json.loads((run / "metrics.json").read_text())
    assert data["thesis"]["cumulated_rms_error_m"] == pytest.approx(res.thesis.cumulated_rms_error_m)
    assert data["thesis"]["rms_error_z_m"] is None
    # the planted 1.5 m excursion over 8..11 s: 30 poses at 10 Hz, thesis-compensated error basis
    assert abs(res.health.longest_stretch_above_s - 3.0) <= 0.1
    assert res.health.lost is True
    assert "thesis-compensated" in data["health"]["error_basis"]
    # RMS of a 1.5 m y-error on 30 of N poses, nothing else
    n = res.n_poses_compared
    assert res.thesis.rms_error_y_m == pytest.approx(1.5 * np.sqrt(30 / n), rel=1e-6)
    assert res.thesis.rms_error_x_m < 1e-8
    assert any("interpolated" in note and "down-sampled" in note for note in data["notes"])
    report = (run / "report.md").read_text()
    for needle in ("Cumulated RMS error", "ring13", "sensors", "13 entries", "![map with trajectories](map_trajectories.png)", "Lost stretches"):
        assert needle in report
    # the matched pair files are what evo's CLI would compare
    est_c, gt_m = read_tum(run / "trajectory_compensated.tum"), read_tum(run / "ground_truth_matched.tum")
    np.testing.assert_array_equal(est_c.stamps_ns, gt_m.stamps_ns)
    rms_y = np.sqrt(np.mean((est_c.positions_xyz[:, 1] - gt_m.positions_xyz[:, 1]) ** 2))
    assert rms_y == pytest.approx(res.thesis.rms_error_y_m, rel=1e-6)


def test_cli_evaluate_and_compare(synth, tmp_path: Path, gt_tum, capsys) -> None:
    gt, gt_path = gt_tum
    run_a = _run(tmp_path, "run_a", _estimate(synth, gt))
    run_b = _run(tmp_path, "run_b", _estimate(synth, gt, excursion_m=0.4))
    assert main(["evaluate", str(run_a), "--ground-truth", str(gt_path), "--dim", "3d"]) == 0
    assert main(["evaluate", str(run_b), "-g", str(gt_path), "--dim", "3d"]) == 0
    out = capsys.readouterr().out
    assert "Cumulated RMS error [cm]" in out and "ATE RMSE" in out
    a = json.loads((run_a / "metrics.json").read_text())
    assert a["dim"] == "3d" and a["thesis"]["cumulated_rms_error_m"] < 1e-8

    cmp_dir = tmp_path / "cmp"
    assert main(["compare", str(run_a), str(run_b), "--out", str(cmp_dir)]) == 0
    assert {p.name for p in cmp_dir.iterdir()} == {"comparison.md", "comparison.csv", "comparison.png"}
    md = (cmp_dir / "comparison.md").read_text()
    assert "| metric | run_a | run_b |" in md and "Cumulated RMS error [cm]" in md
    rows = list(csv.DictReader((cmp_dir / "comparison.csv").open()))
    assert [r["run"] for r in rows] == ["run_a", "run_b"]
    b = json.loads((run_b / "metrics.json").read_text())
    assert float(rows[1]["cumulated_rms_error_m"]) == pytest.approx(b["thesis"]["cumulated_rms_error_m"])
    assert float(rows[1]["rms_error_y_m"]) > 0.1 > float(rows[0]["rms_error_y_m"])
    # the output exists now: refused without --force, replaced with it
    assert main(["compare", str(run_a), "--out", str(cmp_dir)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["compare", str(run_a), "--out", str(cmp_dir), "--force"]) == 0
    assert len(list(csv.DictReader((cmp_dir / "comparison.csv").open()))) == 1


def test_ground_truth_from_a_recording(synth, tmp_path: Path) -> None:
    from tofslam.io.bag import RecordingWriter

    gt = synth.lissajous(duration_s=6.0, rate_hz=100.0)
    rec = tmp_path / "rec"
    with RecordingWriter(rec / "bag") as w:
        w.write_ground_truth(gt)
    (rec / "config.yaml").write_text("sensor_mode: 4x4_33ms_long\n")
    run = _run(tmp_path, "run", _estimate(synth, gt))
    (run / "recording.txt").write_text(str(rec) + "\n")
    res = evaluate(run)  # ground truth from the recording named in recording.txt
    assert res.ground_truth_source == str(rec)
    assert res.thesis.cumulated_rms_error_m < 1e-6
    report = (run / "report.md").read_text()
    assert str(rec) in report and "`sensor_mode` = 4x4_33ms_long" in report


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err
    return err


def test_recording_without_pose_topic(synth, tmp_path: Path, capsys) -> None:
    from tofslam.io.bag import ImuSamples, RecordingWriter

    rec = tmp_path / "rec"
    n = 20
    with RecordingWriter(rec / "bag") as w:
        w.write_imu(ImuSamples(np.arange(n, dtype=np.int64) * 10_000_000, np.zeros((n, 3)), np.tile([0, 0, 9.81], (n, 1))))
    run = _run(tmp_path, "run", _estimate(synth, synth.lissajous(duration_s=3.0)))
    with pytest.raises(EvaluationError, match="no ground-truth pose topic /ground_truth/pose"):
        evaluate(run, rec)
    assert main(["evaluate", str(run), "--ground-truth", str(rec)]) == 2
    assert "/imu" in _one_line_error(capsys)
    assert not (run / "metrics.json").exists()


def test_no_time_overlap_prints_both_ranges(synth, tmp_path: Path, gt_tum, capsys) -> None:
    gt, gt_path = gt_tum
    est = _estimate(synth, gt)
    late = Trajectory(est.stamps_ns + 100_000_000_000, est.positions_xyz, est.quats_wxyz)
    run = _run(tmp_path, "run", late)
    assert main(["evaluate", str(run), "--ground-truth", str(gt_path)]) == 2
    err = _one_line_error(capsys)
    assert "no time overlap" in err
    assert "[1700000000.000000000, 1700000020.000000000] s" in err  # the ground truth's range
    assert "[1700000100.060000000, 1700000119.960000000] s" in err  # the estimate's range


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("", "no poses"),
        ("1.0 0 0 0 0 0 1\n", "line 1: 7 columns, expected 8"),
        ("1.0 0 0 0 0 0 0 one\n", "line 1: qw 'one' is not a number"),
        ("2.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n", "line 2: timestamp 1.0 s not after"),
    ],
)
def test_bad_estimate_files(tmp_path: Path, gt_tum, capsys, content: str, expected: str) -> None:
    _, gt_path = gt_tum
    run = tmp_path / "run"
    run.mkdir()
    (run / "trajectory.tum").write_text(content)
    assert main(["evaluate", str(run), "--ground-truth", str(gt_path)]) == 2
    err = _one_line_error(capsys)
    assert expected in err and "trajectory.tum" in err


def test_bad_ground_truth_tum_and_missing_paths(synth, tmp_path: Path, gt_tum, capsys) -> None:
    gt, _ = gt_tum
    run = _run(tmp_path, "run", _estimate(synth, gt))
    bad = tmp_path / "bad_gt.tum"
    bad.write_text("0.0 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1 7\n")
    assert main(["evaluate", str(run), "--ground-truth", str(bad)]) == 2
    assert "bad_gt.tum: line 2: 9 columns" in _one_line_error(capsys)
    assert main(["evaluate", str(tmp_path / "nope"), "--ground-truth", str(bad)]) == 2
    assert "run folder not found" in _one_line_error(capsys)
    assert main(["evaluate", str(run)]) == 2  # no --ground-truth and no recording.txt
    assert "recording.txt" in _one_line_error(capsys)
    assert main(["compare", str(run), "--out", str(tmp_path / "c")]) == 2  # not evaluated yet
    assert "metrics.json: missing" in _one_line_error(capsys)
    assert not (tmp_path / "c").exists()


def test_dim_auto_from_the_estimate(synth, tmp_path: Path, gt_tum) -> None:
    gt, gt_path = gt_tum
    run = _run(tmp_path, "run", _estimate(synth, gt))  # no map; the estimate's z varies -> 3D
    res = evaluate(run, gt_path, write=False)
    assert res.dim == "3d" and res.thesis.rms_error_z_m is not None
    assert not (run / "metrics.json").exists()
    flat = Trajectory(res.series.estimate.stamps_ns, res.series.estimate.positions_xyz * [1, 1, 0], res.series.estimate.quats_wxyz)
    write_tum(run / "trajectory.tum", flat)
    assert evaluate(run, gt_path, write=False).dim == "2d"


def test_3d_run_with_point_map(synth, tmp_path: Path, gt_tum) -> None:
    import trimesh

    gt, gt_path = gt_tum
    run = _run(tmp_path, "run3d", _estimate(synth, gt, excursion_m=0.2))
    rng = np.random.default_rng(2)
    trimesh.PointCloud(rng.uniform([-4, -4, 0], [6, 4, 3], (2000, 3))).export(run / "map.ply")
    res = evaluate(run, gt_path)
    assert res.dim == "3d" and "map.ply" in res.dim_reason
    # 3D: the cumulated RMS error is the sum over x, y and z
    t = res.thesis
    assert t.cumulated_rms_error_m == pytest.approx(t.rms_error_x_m + t.rms_error_y_m + t.rms_error_z_m)
    assert "RMS error on z axis [cm]" in (run / "report.md").read_text()
    assert "map_trajectories.png" in res.files["map_plot"]


def test_ground_truth_gap_is_not_bridged(synth, tmp_path: Path) -> None:
    from tofslam.evaluate.ground_truth import pair_with_ground_truth

    gt = synth.lissajous(duration_s=10.0, rate_hz=50.0)
    t = (gt.stamps_ns - gt.stamps_ns[0]) * 1e-9
    hole = (t > 4.0) & (t < 6.0)  # 2 s without ground truth
    gt_holed = Trajectory(gt.stamps_ns[~hole], gt.positions_xyz[~hole], gt.quats_wxyz[~hole])
    est = _estimate(synth, gt)  # 10 Hz, stamps at 0.06 + k * 0.1 s
    pairs = pair_with_ground_truth(est, gt_holed, max_diff_s=0.1)
    t_est = (est.stamps_ns - gt.stamps_ns[0]) * 1e-9
    expected_dropped = int(np.count_nonzero((t_est > 4.1) & (t_est < 5.9)))
    assert pairs.n_in_ground_truth_gaps == expected_dropped == 18
    assert pairs.n_outside == 0
    assert len(pairs.estimate) == len(est) - expected_dropped


def test_cli_config_file(synth, tmp_path: Path, gt_tum, capsys) -> None:
    gt, gt_path = gt_tum
    run = _run(tmp_path, "run", _estimate(synth, gt, excursion_m=0.4))
    cfg = tmp_path / "eval.yaml"
    cfg.write_text("health:\n  lost_error_m: 0.3\n  lost_duration_s: 1.0\n")
    assert main(["evaluate", str(run), "-g", str(gt_path), "--config", str(cfg)]) == 0
    data = json.loads((run / "metrics.json").read_text())
    assert data["health"]["lost"] is True and data["config"]["health"]["lost_error_m"] == 0.3
    assert "Lost (> 0.3 m for > 1 s)" in capsys.readouterr().out
    cfg.write_text("health:\n  lost_eror_m: 0.3\n")
    assert main(["evaluate", str(run), "-g", str(gt_path), "--config", str(cfg)]) == 2
    assert "health.lost_eror_m" in _one_line_error(capsys)


def test_trajectory_ground_truth_and_label(synth, tmp_path: Path) -> None:
    """How slam calls it: inside a staged folder, ground truth already in memory."""
    gt = synth.lissajous(duration_s=5.0)
    run = _run(tmp_path, ".run.abc.partial", _estimate(synth, gt))
    res = evaluate(run, gt, dim="2d", label="run_final", ground_truth_label="/data/rec")
    assert res.ground_truth_source == "/data/rec" and res.label == "run_final"
    assert (run / "report.md").read_text().startswith("# Run report: run_final")
    assert json.loads((run / "metrics.json").read_text())["label"] == "run_final"
