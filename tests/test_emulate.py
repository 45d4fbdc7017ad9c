"""End to end: ``tofslam emulate`` on tiny dense recordings (box room), output contract, bad input."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent / "sensors"))
from dense_fixtures import (  # noqa: E402
    box_room,
    hover_trajectory,
    write_dense_recording,
    write_gazebo_bag,
    write_raw_recording,
)

from tofslam.cli import main  # noqa: E402
from tofslam.emulate import EmulateConfig, emulate  # noqa: E402
from tofslam.io.bag import TOPIC_GROUND_TRUTH, TOPIC_IMU, TOPIC_LIDAR_BOTTOM, TOPIC_TOF, open_recording  # noqa: E402
from tofslam.sensors.layout import load_layout  # noqa: E402


@pytest.fixture(scope="module")
def dense(tmp_path_factory) -> Path:
    """1.2 s of a slowly turning, drifting hover in a 4 x 6 x 3 m box (30 Hz dense, world.ply)."""
    root = tmp_path_factory.mktemp("dense")
    traj = hover_trajectory(1.2, yaw_rate_deg_s=30.0, velocity=(0.3, 0.1, 0.0))
    return write_dense_recording(root / "rec", box_room(), traj)


@pytest.fixture(scope="module")
def dense_no_world(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("dense_nw")
    return write_dense_recording(root / "rec", box_room(), hover_trajectory(1.0, yaw_rate_deg_s=10.0), with_world=False)


def test_cli_writes_a_sparse_recording(dense: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "sparse"
    code = main(["emulate", str(dense), "--layout", "ring:13", "--mode", "4x4-33ms-long", "--max-range", "2.75", "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "read-out cycles" in printed and "status 0" in printed
    assert sorted(p.name for p in out.iterdir()) == ["bag", "config.yaml", "layout.yaml", "summary.json", "world.ply"]
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert (cfg["source"], cfg["model"], cfg["timing"], cfg["max_range_m"]) == ("cast", "physical", "zones", 2.75)
    assert len(load_layout(out / "layout.yaml").sensors) == 13

    src, rec = open_recording(dense), open_recording(out)
    assert rec.count(TOPIC_IMU) == src.count(TOPIC_IMU)
    assert np.array_equal(rec.ground_truth().stamps_ns, src.ground_truth().stamps_ns)
    tf = rec.tf_static()
    assert {f"tof_{k:02d}" for k in range(13)} | {"lidar_top", "lidar_bottom", "imu"} <= set(tf)
    layout = load_layout("ring:13")
    assert np.allclose(tf["tof_03"].translation_xyz, layout.sensors[3].position_base)
    assert np.allclose(np.abs(tf["tof_03"].quat_wxyz), np.abs(layout.sensors[3].quat_wxyz))

    tp = rec.tof_points()
    # 1.2 s holds three complete 390 ms cycles of 13 sensors x 16 zones.
    assert len(tp) == 3 * 13 * 16 == json.loads((out / "summary.json").read_text())["readings"]
    assert set(np.unique(tp.sensor)) == set(range(13)) and set(np.unique(tp.zone)) == set(range(16))
    assert set(np.unique(tp.status)) <= {0, 1, 2, 4, 7}
    valid = tp.status == 0
    assert valid.mean() > 0.5
    # Only a sigma fail (status 1) keeps the range it measured (as the sensor reports it) when that
    # lies within the max distance.
    sigma_fail = tp.ranges_m[tp.status == 1]
    assert len(sigma_fail) and np.isfinite(sigma_fail).mean() > 0.5
    ranged = valid | ((tp.status == 1) & np.isfinite(tp.ranges_m))
    assert np.all(tp.ranges_m[ranged] <= 2.75) and np.all(np.isnan(tp.ranges_m[~ranged]))
    # The reported point lies on its zone axis at the reported range (base_link).
    d = np.linalg.norm(tp.points_base[ranged] - np.array([s.position_base for s in layout.sensors])[tp.sensor[ranged]], axis=1)
    assert np.allclose(d, tp.ranges_m[ranged], atol=1e-4)


def test_each_zone_has_its_own_time_in_the_cycle(dense: Path, tmp_path: Path) -> None:
    r = emulate(dense, tmp_path / "o", EmulateConfig(layout="ring:3", mode="4x4-33ms-long"))
    tp = open_recording(r.out_dir).tof_points()
    t = (tp.stamps_ns - tp.header_stamps_ns) * 1e-9
    slot = 0.390 / 16
    assert np.allclose(t, (tp.zone + 0.5) * slot, atol=1e-6)
    assert np.array_equal(np.unique(np.diff(np.unique(tp.header_stamps_ns))), [390_000_000])
    assert np.all(np.diff(tp.stamps_ns) >= 0)
    assert r.cycles == 3 * 3 and r.messages == 3  # one message per cycle start, all sensors in it


def test_thesis_timing_keeps_one_sweep_per_sampling_time(dense: Path, tmp_path: Path) -> None:
    r = emulate(dense, tmp_path / "o", EmulateConfig(layout="ring:4", mode="3x3-33ms-long", source="recording", model="thesis", timing="thesis"))
    tp = open_recording(r.out_dir).tof_points()
    assert np.all(tp.stamps_ns == tp.header_stamps_ns)  # t = 0: every zone from the sweep's instant
    kept = np.unique(tp.header_stamps_ns)
    sweep = 33_333_333
    assert np.all((kept - kept[0]) % sweep < 5)  # kept instants are sweep stamps
    assert np.all(np.diff(kept) >= 220_000_000) and np.all(np.diff(kept) < 220_000_000 + sweep)  # section 3.4.1
    assert set(np.unique(tp.status)) <= {0, 2}
    assert np.all(tp.ranges_m[tp.status == 0] <= 4.0 + 1e-6)


def test_recording_source_is_the_default_without_a_world(dense_no_world: Path, tmp_path: Path) -> None:
    r = emulate(dense_no_world, tmp_path / "o", EmulateConfig(layout="multiranger", model="thesis", max_range_m=2.75))
    assert r.source == "recording"
    tp = open_recording(r.out_dir).tof_points()
    assert len(tp) == 5 * 16 * 2  # multiranger at the default 4x4-33ms-long: two cycles in 1 s
    assert not (r.out_dir / "world.ply").exists()
    # The box is 4 m long and 6 m wide around the drone: front/back/left/right clamp at 2.75 m.
    front = (tp.sensor == 0) & (tp.status == 0)
    assert np.all(tp.ranges_m[front] <= 2.75 + 1e-5) and np.any(np.isclose(tp.ranges_m[front], 2.0, atol=0.2))


def test_same_seed_same_bytes_other_seed_other_noise(dense: Path, tmp_path: Path) -> None:
    def run(seed, name):
        r = emulate(dense, tmp_path / name, EmulateConfig(layout="ring:6", mode="2x2-70ms-long", seed=seed))
        return open_recording(r.out_dir).tof_points()

    a, b, c = run(3, "a"), run(3, "b"), run(4, "c")
    assert np.array_equal(a.ranges_m, b.ranges_m, equal_nan=True) and np.array_equal(a.points_base, b.points_base, equal_nan=True)
    ok = (a.status == 0) & (c.status == 0)
    assert np.any(a.ranges_m[ok] != c.ranges_m[ok])
    assert np.max(np.abs(a.ranges_m[ok] - c.ranges_m[ok])) < 0.2  # noise, not a different scene


def test_recording_and_cast_sources_see_the_same_room(dense: Path, tmp_path: Path) -> None:
    cfg = dict(layout="ring:4", mode="1x1-140ms-long", model="physical")  # facing the four walls
    a = open_recording(emulate(dense, tmp_path / "a", EmulateConfig(source="recording", **cfg)).out_dir).tof_points()
    b = open_recording(emulate(dense, tmp_path / "b", EmulateConfig(source="cast", **cfg)).out_dir).tof_points()
    assert np.array_equal(a.stamps_ns, b.stamps_ns)
    assert np.mean(a.status == b.status) > 0.8  # the yawing drone turns some sensors onto corners (sigma fail)
    ok = (a.status == 0) & (b.status == 0)
    assert ok.sum() >= 16
    assert np.median(np.abs(a.ranges_m[ok] - b.ranges_m[ok])) < 0.03


def test_gazebo_bag_is_converted_then_emulated(tmp_path: Path) -> None:
    bag = tmp_path / "flight.bag"
    settings = write_gazebo_bag(bag, box_room(), hover_trajectory(0.9, rate_hz=50.0, yaw_rate_deg_s=10.0), rows=24, columns=48)
    cfg = EmulateConfig(layout="ring:6", mode="2x2-70ms-long", model="thesis", max_range_m=2.75, gazebo=settings)
    r = emulate(bag, tmp_path / "o", cfg)
    assert r.source == "recording"
    assert any("Gazebo" in w for w in r.warnings)
    tp = open_recording(r.out_dir).tof_points()
    cycle_ns = round(load_layout("ring:1", "2x2-70ms-long").sensors[0].mode.figures().cycle_ms * 1e6)
    assert len(tp) == 6 * 4 * (900_000_000 // cycle_ns)
    assert np.all(tp.status == 0)
    # Sensor 0 looks forward at the wall 2 m ahead (box x from -2 to 2): clamped or about 2 m.
    front = tp.ranges_m[tp.sensor == 0]
    assert np.all((front > 1.7) & (front <= 2.75 + 1e-5))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flight.bag", "o"]  # the temporary dense recording is gone


# ---------------------------------------------------------------------------------------------
# Bad input: one line, exit 2, no output folder.
# ---------------------------------------------------------------------------------------------


def fails(capsys, argv, *needles) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize(
    ("extra", "needles"),
    [
        (["--mode", "9x9-33ms-long"], ["unknown operating mode '9x9-33ms-long'", "4x4-33ms-long"]),
        (["--layout", "octagon"], ["unknown layout 'octagon'", "ring:N"]),
        (["--model", "fancy"], ["model"]),
        (["--source", "cast"], ["world.ply"]),
    ],
)
def test_bad_options(dense_no_world: Path, tmp_path: Path, capsys, extra, needles) -> None:
    out = tmp_path / "o"
    fails(capsys, ["emulate", str(dense_no_world), "--out", str(out), *extra], *needles)
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == []


def test_layout_yaml_error_names_sensor_and_key(dense: Path, tmp_path: Path, capsys) -> None:
    lay = tmp_path / "l.yaml"
    lay.write_text("sensors:\n  - {name: nose, position_m: [0.05, 0, 0], yaw_deg: 0, mode: 4x4-33ms-long}\n  - {name: tail, position_m: [-0.05, 0, 0], yow_deg: 180}\n")
    fails(capsys, ["emulate", str(dense), "--layout", str(lay), "--out", str(tmp_path / "o")], "sensor 'tail'", "'yow_deg'", "line 3")
    assert not (tmp_path / "o").exists()


def test_missing_topics_are_listed_with_the_existing_ones(tmp_path: Path, capsys) -> None:
    rec = write_dense_recording(tmp_path / "rec", box_room(), hover_trajectory(0.5), with_world=False, topics=("/lidar/top",))
    line = fails(capsys, ["emulate", str(rec), "--out", str(tmp_path / "o")], "missing topic", TOPIC_LIDAR_BOTTOM, "bag has:", "/lidar/top", TOPIC_GROUND_TRUTH)
    assert "/tf_static" in line
    assert not (tmp_path / "o").exists()


def test_missing_pointcloud_field(tmp_path: Path, capsys) -> None:
    rec = write_raw_recording(tmp_path / "rec", box_room(), hover_trajectory(0.5), fields=("x", "y", "z"))
    fails(capsys, ["emulate", str(rec), "--out", str(tmp_path / "o")], "range")
    assert not (tmp_path / "o").exists()


def test_nan_point_in_a_cloud(tmp_path: Path, capsys) -> None:
    rec = write_raw_recording(tmp_path / "rec", box_room(), hover_trajectory(0.5), nan_in_cloud=5)
    fails(capsys, ["emulate", str(rec), "--out", str(tmp_path / "o")], "NaN")
    assert not (tmp_path / "o").exists()


def test_cloud_timestamps_out_of_order(tmp_path: Path, capsys) -> None:
    rec = write_raw_recording(tmp_path / "rec", box_room(), hover_trajectory(0.5), swap_cloud_stamps=4)
    fails(capsys, ["emulate", str(rec), "--out", str(tmp_path / "o")], "out of order")
    assert not (tmp_path / "o").exists()


def test_existing_output_needs_force(dense: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    fails(capsys, ["emulate", str(dense), "--layout", "ring:2", "--out", str(out)], "exists")
    assert (out / "keep.txt").exists()
    assert main(["emulate", str(dense), "--layout", "ring:2", "--out", str(out), "--force"]) == 0
    assert not (out / "keep.txt").exists() and open_recording(out).count(TOPIC_TOF) > 0


def test_config_file_ros1_output_and_option_precedence(dense: Path, tmp_path: Path) -> None:
    cfg = tmp_path / "emulate.yaml"
    cfg.write_text("layout: ring:5\nmode: 3x3-33ms-long\nmodel: thesis\nbag_format: ros1\nmax_range_m: 2.0\n")
    out = tmp_path / "o"
    assert main(["emulate", str(dense), "--config", str(cfg), "--max-range", "2.5", "--out", str(out)]) == 0
    assert (out / "recording.bag").is_file() and not (out / "bag").exists()
    written = yaml.safe_load((out / "config.yaml").read_text())
    assert (written["layout"], written["max_range_m"], written["bag_format"]) == ("ring:5", 2.5, "ros1")
    tp = open_recording(out).tof_points()
    assert set(np.unique(tp.zone)) == set(range(9)) and tp.ranges_m.max() <= 2.5 + 1e-5
    bad = tmp_path / "bad.yaml"
    bad.write_text("layout: ring:5\nmodle: thesis\n")
    assert main(["emulate", str(dense), "--config", str(bad), "--out", str(tmp_path / "o2")]) == 2
    assert not (tmp_path / "o2").exists()


def test_mixed_modes_and_cycle_override(dense: Path, tmp_path: Path) -> None:
    lay = tmp_path / "mixed.yaml"
    lay.write_text(
        "mode: 4x4-33ms-long\nsensors:\n"
        "  - {name: slow, position_m: [0.05, 0, 0]}\n"
        "  - {name: fast, position_m: [-0.05, 0, 0], yaw_deg: 180, mode: 1x1-18.5ms-short}\n"
    )
    r = emulate(dense, tmp_path / "o", EmulateConfig(layout=str(lay)))
    tp = open_recording(r.out_dir).tof_points()
    slow, fast = tp.sensor == 0, tp.sensor == 1
    assert np.unique(np.diff(np.unique(tp.header_stamps_ns[slow]))).tolist() == [390_000_000]
    fast_cycle = round(1e9 / 56)
    assert np.all(np.abs(np.diff(np.unique(tp.header_stamps_ns[fast])) - fast_cycle) <= 1)
    assert r.messages == len(np.unique(tp.header_stamps_ns))  # the t = 0 cycle start holds both sensors
    assert set(np.unique(tp.zone[fast])) == {0} and len(np.unique(tp.zone[slow])) == 16
    r2 = emulate(dense, tmp_path / "o2", EmulateConfig(layout="ring:2", mode="2x2-70ms-long", cycle_ms=100.0))
    tp2 = open_recording(r2.out_dir).tof_points()
    assert np.unique(np.diff(np.unique(tp2.header_stamps_ns))).tolist() == [100_000_000]
    assert np.allclose((tp2.stamps_ns - tp2.header_stamps_ns) * 1e-9, (tp2.zone + 0.5) * 0.025, atol=1e-6)


def test_lidars_of_different_sizes(tmp_path: Path) -> None:
    """A Gazebo bag whose bottom lidar has fewer rings than the top one."""
    bag = tmp_path / "flight.bag"
    settings = write_gazebo_bag(bag, box_room(), hover_trajectory(0.5, rate_hz=50.0), rows=24, columns=48, bottom_rows=12)
    r = emulate(bag, tmp_path / "o", EmulateConfig(layout="ring:4", mode="1x1-140ms-long", model="thesis", gazebo=settings))
    tp = open_recording(r.out_dir).tof_points()
    assert len(tp) > 0 and np.all(tp.status == 0)
    # Facing the +x wall 2 m away (box x from -2 to 2; the cone mean point lies a little beyond).
    front = tp.ranges_m[tp.sensor == 0]
    assert np.all((front > 1.95) & (front < 2.3))


@pytest.mark.parametrize("timing", ["thesis", "zones"])
def test_background_kernels_never_see_a_reused_buffer(dense_no_world: Path, tmp_path: Path, monkeypatch, timing: str) -> None:
    """The sweep kernels run on a worker thread while the next sweeps are decoded into reused
    buffers: a slow kernel must still see its own sweep (same readings as a fast one)."""
    import time

    import tofslam.sensors.readings as readings

    cfg = EmulateConfig(layout="ring:5", mode="2x2-70ms-long", model="thesis", timing=timing)
    fast = open_recording(emulate(dense_no_world, tmp_path / "fast", cfg).out_dir).tof_points()
    original = readings.read_dense_sweep

    def slow(*args, **kw):
        time.sleep(0.01)  # longer than decoding a few sweeps
        return original(*args, **kw)

    monkeypatch.setattr(readings, "read_dense_sweep", slow)
    slowed = open_recording(emulate(dense_no_world, tmp_path / "slow", cfg).out_dir).tof_points()
    assert len(fast) == len(slowed) > 0
    assert np.array_equal(fast.points_base, slowed.points_base, equal_nan=True)


@pytest.mark.parametrize("key, value", [("seed", -1), ("cycle_ms", 0.001)])
def test_emulate_config_refuses_out_of_range(key, value) -> None:
    from tofslam.config import validate_model
    from tofslam.emulate import EmulateConfig
    from tofslam.errors import ConfigError

    with pytest.raises(ConfigError, match=f"key '{key}'"):
        validate_model(EmulateConfig, {key: value}, "cfg")


def test_emulate_config_checks_gazebo_keys() -> None:
    from tofslam.config import validate_model
    from tofslam.emulate import EmulateConfig
    from tofslam.errors import ConfigError

    with pytest.raises(ConfigError, match=r"gazebo\.bogus_key.*unknown key"):
        validate_model(EmulateConfig, {"gazebo": {"bogus_key": 1}}, "cfg")


def test_sigma_fail_readings_keep_their_range_and_the_accuracy_benchmark_measures_them(dense: Path, tmp_path: Path,
                                                                                      capsys, bench_script) -> None:
    # 1x1 zones (27 deg cones) in a 4 x 6 m box: zones across a corner or an oblique wall fail
    # the sigma check, and like the sensor still report the blend of their returns.
    out = tmp_path / "sparse"
    emulate(dense, out, EmulateConfig(layout="ring:13", mode="1x1-33ms-long", max_range_m=4.0, model="physical"))
    tp = open_recording(out).tof_points()
    sigma_fail = tp.status == 1
    assert sigma_fail.sum() > 10 and np.all(np.isfinite(tp.ranges_m[sigma_fail]))
    bench = bench_script("reading_accuracy")
    reported, cast = bench.reading_errors(out, None, 0)
    assert len(reported) == int(np.sum(tp.status == 0))
    ok = np.isfinite(cast)
    assert abs(float(np.median(reported[ok] - cast[ok]))) < 0.05  # on the walls (the blend of a 27 deg cone: +3 cm)
    reported1, cast1 = bench.reading_errors(out, None, 1)
    assert len(reported1) == int(sigma_fail.sum())
    np.testing.assert_allclose(np.sort(reported1), np.sort(tp.ranges_m[sigma_fail]), atol=1e-4)
    with pytest.raises(ValueError, match="status 2"):
        bench.reading_errors(out, None, 2)
    # The table bands the readings by their true range, or with --by reported by the reported one.
    for by, band_of in (("true", cast), ("reported", reported)):
        capsys.readouterr()
        assert bench.main([str(out), "--bands", "0,1,2,3,4", "--by", by]) == 0
        rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.startswith("  ")]
        counts = {r[0]: int(r[2]) for r in rows}
        hist, _ = np.histogram(band_of[ok], [0, 1, 2, 3, 4])
        assert counts == {f"{lo}-{lo + 1}": int(h) for lo, h in enumerate(hist) if h}
    # (the two bandings differ here: some readings land in another band than their surface)
    assert not np.array_equal(np.histogram(cast[ok], [0, 1, 2, 3, 4])[0], np.histogram(reported[ok], [0, 1, 2, 3, 4])[0])


def test_the_timing_benchmark_finds_a_planted_stamp_offset(dense: Path, tmp_path: Path, bench_script) -> None:
    # The fixture turns at 30 deg/s; readings cast at their own stamps (thesis model, no noise)
    # sit on the walls with the pose at their stamp, and a stamp planted 20 ms late is found.
    out = tmp_path / "sparse"
    emulate(dense, out, EmulateConfig(layout="ring:8", mode="3x3-33ms-long", max_range_m=4.0, model="thesis",
                                      source="cast", timing="zones"))
    bench = bench_script("reading_timing")
    shifts = [-30.0, -20.0, -10.0, 0.0, 10.0, 20.0]
    n, rows = bench.shift_profile(out, None, shifts, 0.3)
    assert n > 50
    means = [m for _, m, _ in rows]
    assert shifts[int(np.argmin(means))] == 0.0 and means[3] < 0.005
    _, late = bench.shift_profile(out, None, shifts, 0.3, stamp_offset_ns=20_000_000)
    assert shifts[int(np.argmin([m for _, m, _ in late]))] == -20.0
    with pytest.raises(ValueError, match="never yaws faster than 5 rad/s"):
        bench.shift_profile(out, None, shifts, 5.0)
