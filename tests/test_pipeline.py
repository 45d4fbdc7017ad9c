"""End to end: one command from a built-in building to evaluated SLAM results."""

import json
from pathlib import Path

import numpy as np

from tofslam.cli import main
from tofslam.io.bag import open_recording
from tofslam.io.tum import read_tum


def test_pipeline_short_flight_end_to_end(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    rc = main(["pipeline", "--world", "thesis-a", "--duration-s", "12", "--out", str(out), "--seed", "3"])
    assert rc == 0
    for name in ("pipeline.yaml", "recording/bag", "sparse/bag", "sparse/layout.yaml", "run/trajectory.tum",
                 "run/map.pgm", "run/metrics.json", "run/report.md"):
        assert (out / name).exists(), name
    # the estimate covers the flight and stays in the building's frame near the true path
    gt = open_recording(out / "recording").ground_truth()
    est = read_tum(out / "run" / "trajectory.tum")
    assert est.duration_s > 0.8 * gt.duration_s
    metrics = json.loads((out / "run" / "metrics.json").read_text())
    # Measured at about 24 cm cumulated / 9 cm ATE / 97 % tracked on this 12 s stretch (rooms
    # S1-S2 of thesis-a, physical model, IMU noise on); the bounds leave room for other seeds
    # and would be far exceeded by IMU dead reckoning or a matcher that does not match.
    assert metrics["thesis"]["cumulated_rms_error_m"] < 0.6
    assert metrics["standard"]["ate_se3_m"]["rmse"] < 0.25
    assert metrics["health"]["tracked_share"] > 0.8 and not metrics["health"]["lost"]
    # the 8-sensor ring at 3x3 zones is what the sparse recording holds
    tof = open_recording(out / "sparse").tof_points()
    assert set(np.unique(tof.sensor)) == set(range(8)) and set(np.unique(tof.zone)) == set(range(9))


def test_pipeline_refuses_existing_output(tmp_path: Path, capsys) -> None:
    out = tmp_path / "demo"
    out.mkdir()
    rc = main(["pipeline", "--out", str(out), "--duration-s", "2"])
    err = capsys.readouterr().err
    assert rc == 2 and "--force" in err and err.strip().count("\n") == 0
    assert list(out.iterdir()) == []


def test_pipeline_bad_layout_is_one_line(tmp_path: Path, capsys) -> None:
    rc = main(["pipeline", "--out", str(tmp_path / "x"), "--layout", "ring:0", "--duration-s", "2"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("error:") and "ring:0" in err and err.count("\n") == 0
    assert not (tmp_path / "x").exists()  # refused before any stage ran


def test_pipeline_bad_slam_key_refused_before_simulating(tmp_path: Path, capsys) -> None:
    cfg = tmp_path / "p.yaml"
    cfg.write_text("slam:\n  not_a_key: 1\n")
    rc = main(["pipeline", "--out", str(tmp_path / "x"), "--config", str(cfg), "--duration-s", "2"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "not_a_key" in err and err.count("\n") == 0
    assert not (tmp_path / "x").exists()


def test_pipeline_failure_leaves_no_output(tmp_path: Path, capsys) -> None:
    """A stage failing late (no valid reading at a 1 cm max range) removes what was written."""
    out = tmp_path / "fail"
    rc = main(["pipeline", "--out", str(out), "--duration-s", "2", "--max-range", "0.01"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("error:") and "valid" in err
    assert not out.exists()
