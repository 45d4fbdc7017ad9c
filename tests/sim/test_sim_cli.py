"""``tofslam simulate`` through tofslam.cli.main: a short run, and bad input refused cleanly."""

from __future__ import annotations

import pytest

from tofslam.cli import main
from tofslam.config import load_yaml_model
from tofslam.io.bag import open_recording
from tofslam.sim import SimConfig

GOOD = "x,y,z,yaw_deg\n1.0,2.0,1.2,0\n2.5,1.5,1.1,-30\n"


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


def test_short_ros1_run(room_file, tmp_path, capsys):
    mission = tmp_path / "m.csv"
    mission.write_text(GOOD)
    out = tmp_path / "rec"
    rc = main(
        ["simulate", "--world", str(room_file), "--mission", str(mission), "--out", str(out), "--format", "ros1",
         "--seed", "5", "--duration-s", "1.0", "--no-disturbances", "--no-imu-noise"]
    )
    assert rc == 0
    rec = open_recording(out)
    assert rec.bag_path == out / "recording.bag"
    assert rec.count("/lidar/top") == 31 and rec.count("/imu") == 51
    cfg = load_yaml_model(SimConfig, out / "config.yaml")
    assert cfg.format == "ros1" and cfg.seed == 5 and not cfg.disturbances.enabled and not cfg.imu.noise
    assert (out / "trajectory.png").stat().st_size > 10_000
    printed = capsys.readouterr().out
    assert "distance flown" in printed and "/lidar/bottom" in printed


@pytest.mark.parametrize(
    ("csv", "expected"),
    [
        ("1,2,1.2\n2.5,1.5\n", "line 2: expected 3 to 5 fields"),
        ("1,2,1.2\n4.5,2.0,1.2\n", "waypoint 2 (4.50, 2.00, 1.20, line 2) is not in the building's air"),
        ("1,2,1.2\n3.5,1.55,1.2\n5.5,1.55,1.2\n", "between waypoints 2 and 3 comes within"),
        ("1,2,1.2\n2.5,1.5,1.1,0,3.5\n", "speed_mps 3.5 outside (0, 3] m/s"),
        ("1,2,1.2\n9,2,1.2\n", "waypoint 2 (9.00, 2.00, 1.20, line 2) is not in the building's air"),
    ],
)
def test_bad_missions(room_file, tmp_path, capsys, csv, expected):
    mission = tmp_path / "bad.csv"
    mission.write_text(csv)
    out = tmp_path / "rec"
    assert main(["simulate", "--world", str(room_file), "--mission", str(mission), "--out", str(out)]) == 2
    line = _one_error_line(capsys)
    assert expected in line and "bad.csv" in line
    assert list(tmp_path.iterdir()) == [mission]  # no output folder, no temporary left


def test_speed_above_3_mps_in_config(room_file, tmp_path, capsys):
    cfg = tmp_path / "sim.yaml"
    cfg.write_text("planner:\n  max_speed_mps: 3.5\n")
    assert main(["simulate", "--world", str(room_file), "--config", str(cfg), "--out", str(tmp_path / "rec")]) == 2
    line = _one_error_line(capsys)
    assert "planner.max_speed_mps" in line and "line 2" in line and "3" in line
    assert not (tmp_path / "rec").exists()


def test_existing_output_needs_force(room_file, tmp_path, capsys):
    mission = tmp_path / "m.csv"
    mission.write_text(GOOD)
    out = tmp_path / "rec"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    args = ["simulate", "--world", str(room_file), "--mission", str(mission), "--out", str(out), "--duration-s", "0.5"]
    assert main(args) == 2
    assert "output path exists" in _one_error_line(capsys)
    assert (out / "keep.txt").read_text() == "mine"
    assert main([*args, "--force"]) == 0
    assert not (out / "keep.txt").exists() and (out / "bag").is_dir()


def test_unknown_world_and_missing_mission(room_file, tmp_path, capsys):
    assert main(["simulate", "--world", "no-such-building", "--out", str(tmp_path / "rec")]) == 2
    assert "unknown world 'no-such-building'" in _one_error_line(capsys)
    assert main(["simulate", "--world", str(room_file), "--out", str(tmp_path / "rec")]) == 2
    assert "has no built-in mission" in _one_error_line(capsys)
    assert list(tmp_path.iterdir()) == []
