"""End to end: a short synthetic flight through run_slam and the CLI; a broken matcher fails the bound."""

import csv
import re

import numpy as np
import pytest

import tofslam.slam.local_builder as local_builder
from tofslam.cli import main
from tofslam.errors import SlamError
from tofslam.io.tum import read_tum
from tofslam.slam import run_slam
from tofslam.slam.matching import MatchResult
from tofslam.slam.synthetic import synthetic_loop_flight, write_recording

BOUND_M = 0.15  # RMS position error bound on the 20 s loop (the thesis's 8 x 3x3 row: 89.5 cm)


@pytest.fixture(scope="module")
def flight():
    # A MEMS IMU's turn-on biases (3 mg, 0.11 deg/s): dead reckoning alone drifts 0.5 m RMS in 20 s.
    return synthetic_loop_flight(20.0, gyro_bias_z_rad_s=0.002, accel_bias_xy_mps2=(0.03, -0.03))


def test_run_slam_tracks_a_short_flight(flight, rms_error_m):
    result = run_slam(flight)
    assert rms_error_m(result, flight) < BOUND_M
    assert result.family == "multizone"
    assert len(result.output.nodes) > 50
    assert result.low_quality_share < 0.1


def test_each_node_carries_the_navigator_state(flight):
    # The run folder's quality.csv gets these columns: the velocity must be the flown one and
    # the accelerometer biases the planted ones (the loop turns, so tilt and bias separate).
    from tofslam.slam.ins import STATE_COLUMNS

    result = run_slam(flight)
    nav = np.array([n.navigator for n in result.output.nodes])
    assert nav.shape == (len(result.output.nodes), len(STATE_COLUMNS))
    col = {c: i for i, c in enumerate(STATE_COLUMNS)}
    stamps = np.array([n.stamp_ns for n in result.output.nodes])
    gt = flight.ground_truth
    v = (gt.interpolate(stamps + 10_000_000).positions_xyz - gt.interpolate(stamps - 10_000_000).positions_xyz)[:, :2] / 0.02
    assert np.hypot(*v.T).max() > 0.8  # the flight does move
    est = nav[:, [col["vx_mps"], col["vy_mps"]]]
    assert np.sqrt(np.mean(np.sum((est - v) ** 2, axis=1))) < 0.04
    assert nav[-1, col["accel_bias_x_mps2"]] == pytest.approx(0.03, abs=0.01)
    assert nav[-1, col["accel_bias_y_mps2"]] == pytest.approx(-0.03, abs=0.01)
    assert np.all(nav[:, col["sd_vx_mps"]:col["sd_accel_bias_z_mps2"] + 1] > 0.0)
    assert np.all(nav[:, [col["wind_x_mps"], col["wind_y_mps"]]] == 0.0)  # no wind state by default
    assert np.all(np.abs(nav[:, [col["roll_deg"], col["pitch_deg"]]]) < 2.0)


def test_each_matched_node_records_what_was_fused(flight):
    # matches.csv: the match's covariance as fused (the fit's, floored at position_sigma_m) and
    # the navigator's prediction before the update, both in the local frame.
    result = run_slam(flight)
    floor = result.config.matcher.position_sigma_m
    matched = [n for n in result.output.nodes if n.match is not None]
    assert len(matched) >= len(result.output.nodes) - 3  # all but the first scans
    for n in matched:
        m = n.match
        ev = np.linalg.eigvalsh(m.covariance[:2, :2])
        assert np.allclose(m.covariance, m.covariance.T) and ev.min() >= floor**2 * (1 - 1e-9)
        assert m.covariance[2, 2] >= np.radians(result.config.matcher.yaw_sigma_deg) ** 2 * (1 - 1e-9)
        assert np.all(np.linalg.eigvalsh(m.prediction_covariance) > 0)
        assert m.n_points >= result.config.scan.min_hits
    # The navigator's posterior lies between its prediction and the match.
    d_pred = np.array([np.hypot(*(n.pose_local[:2] - n.match.prediction[:2])) for n in matched])
    d_match = np.array([np.hypot(*(n.match.pose[:2] - n.match.prediction[:2])) for n in matched])
    assert np.all(d_pred <= d_match + 1e-9) and d_match.max() > 0.0


def test_a_broken_matcher_exceeds_the_bound(flight, monkeypatch, rms_error_m):
    # A matcher that returns its prior: dead reckoning on biases that are never corrected.
    def broken(grid, origin, res, unknown, pts, initial, prior, *args):
        return MatchResult(np.asarray(prior, float), 0.9, np.eye(3), 0.0, geometric_information=np.eye(2))

    monkeypatch.setattr(local_builder, "match_least_squares", broken)
    result = run_slam(flight)
    assert rms_error_m(result, flight) > BOUND_M


def test_cli_writes_a_complete_run_folder(flight, tmp_path):
    rec = write_recording(flight, tmp_path / "rec")
    out = tmp_path / "run"
    assert main(["slam", str(rec), "--dim", "2d", "--out", str(out)]) == 0
    for name in ("trajectory.tum", "map.pgm", "map.yaml", "map.png", "config.yaml", "recording.txt", "log.txt", "quality.csv"):
        assert (out / name).is_file(), name
    traj = read_tum(out / "trajectory.tum")
    rows = (out / "quality.csv").read_text().strip().splitlines()
    assert len(rows) == len(traj) + 1 and rows[0].startswith("t,x,y,yaw,score")
    assert rows[0].endswith(",n_free,map_conflict,vx_mps,vy_mps,roll_deg,pitch_deg,gyro_bias_x_rad_s,gyro_bias_y_rad_s,"
                            "gyro_bias_z_rad_s,accel_bias_x_mps2,accel_bias_y_mps2,accel_bias_z_mps2,sd_vx_mps,"
                            "sd_vy_mps,sd_tilt_x_deg,sd_tilt_y_deg,sd_gyro_bias_x_rad_s,sd_gyro_bias_y_rad_s,"
                            "sd_gyro_bias_z_rad_s,sd_accel_bias_x_mps2,sd_accel_bias_y_mps2,sd_accel_bias_z_mps2,"
                            "wind_x_mps,wind_y_mps")
    assert all(len(r.split(",")) == 35 for r in rows)
    from tofslam.slam.app import MATCH_COLUMNS

    matches = (out / "matches.csv").read_text().strip().splitlines()
    assert matches[0] == ",".join(MATCH_COLUMNS) and len(rows) - 4 <= len(matches) - 1 <= len(rows) - 1
    assert all(len(r.split(",")) == len(MATCH_COLUMNS) for r in matches)
    from tofslam.slam.app import CLOSURE_COLUMNS

    assert (out / "closures.csv").read_text().splitlines()[0] == ",".join(CLOSURE_COLUMNS)
    assert (out / "recording.txt").read_text().strip() == str(rec.resolve())
    assert "config family: multizone" in (out / "log.txt").read_text()
    assert "family: multizone" in (out / "config.yaml").read_text()
    # Existing output: refused without --force, replaced with it.
    assert main(["slam", str(rec), "--out", str(out)]) == 2
    assert main(["slam", str(rec), "--out", str(out), "--force", "--no-eval"]) == 0


def test_the_run_folder_lists_the_loop_closures(tmp_path):
    # Twice round the loop: the second lap closes against the first lap's submaps.
    flight = synthetic_loop_flight(40.0, gyro_bias_z_rad_s=0.002, accel_bias_xy_mps2=(0.03, -0.03))
    out = tmp_path / "run"
    result = run_slam(flight, out_dir=out)
    from tofslam.slam.app import CLOSURE_COLUMNS

    closures = list(csv.DictReader((out / "closures.csv").open()))
    assert (out / "closures.csv").read_text().splitlines()[0] == ",".join(CLOSURE_COLUMNS)
    assert len(closures) == len(result.output.closures) == result.output.n_loop_closures
    n_closures = int(re.search(r"(\d+) loop closures", (out / "log.txt").read_text()).group(1))
    assert len(closures) == n_closures > 0
    local = {int(r["node"]): np.array([float(r["local_x"]), float(r["local_y"])])
             for r in csv.DictReader((out / "matches.csv").open())}
    limit = float(re.search(r"verified_max_residual_m: ([0-9.]+)", (out / "config.yaml").read_text()).group(1))
    cap = float(re.search(r"max_weak_sigma_m: ([0-9.]+)", (out / "config.yaml").read_text()).group(1))
    assert re.search(r"weak_direction_from: either", (out / "config.yaml").read_text())
    for r in closures:
        # The correction is the closure's local-frame pose of the node (the submap's origin
        # composed with the matched relative pose) against the node's local pose.
        o = [float(r[k]) for k in ("origin_x", "origin_y", "origin_yaw")]
        rel = [float(r[k]) for k in ("rel_x", "rel_y", "rel_yaw")]
        implied = np.array([o[0] + np.cos(o[2]) * rel[0] - np.sin(o[2]) * rel[1],
                            o[1] + np.sin(o[2]) * rel[0] + np.cos(o[2]) * rel[1]])
        assert float(r["correction_m"]) == pytest.approx(np.hypot(*(implied - local[int(r["node"])])), abs=2e-4)
        first, last, node = int(r["submap_first_node"]), int(r["submap_last_node"]), int(r["node"])
        assert first <= last and not first <= node <= last  # a node closes against a submap it is not in
        assert int(r["accepted"]) == int(float(r["residual_m"]) <= limit)
        # The multizone family shapes its closures: sigma along the weak direction between the
        # closure's translation sigma and the cap in config.yaml.
        assert 0.05 - 1e-9 <= float(r["weak_sigma_m"]) <= cap + 1e-9 and -180.0 <= float(r["weak_dir_deg"]) <= 180.0
    # Against the truth the flight carries: the closures are right within a few cm and degrees (the
    # local heading drifts 2 deg with the planted gyro bias, and a submap frame is fitted rigidly).
    from tofslam.evaluate.closures import closure_errors

    ce = closure_errors(out)
    assert len(ce.t_s) == len(closures) and ce.accepted.all()
    assert ce.error_m.max() < 0.06 and np.degrees(np.abs(ce.error_yaw_rad)).max() < 3.0


def test_cli_3d_is_a_clear_error(flight, tmp_path, capsys):
    rec = write_recording(flight, tmp_path / "rec")
    assert main(["slam", str(rec), "--dim", "3d", "--out", str(tmp_path / "run")]) == 2
    assert "3D SLAM is not implemented yet" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_no_imu_is_a_clear_error(flight, tmp_path):
    rec = write_recording(flight, tmp_path / "rec", include_imu=False)
    with pytest.raises(SlamError, match="no IMU data on /imu"):
        run_slam(rec)


def test_no_valid_reading_is_a_clear_error(flight):
    from dataclasses import replace

    tof = replace(flight.tof, status=np.full(len(flight.tof), 2, np.uint8))
    with pytest.raises(SlamError, match="no valid range readings"):
        run_slam(replace(flight, tof=tof))


def test_a_runaway_navigator_is_restarted_and_flagged(flight, monkeypatch):
    # Every update pushes the navigator's velocity up by 0.3 m/s and the matcher confirms every
    # prediction (a filter running away with the map it builds): past
    # imu.max_speed_mps it is restarted at zero and the node is flagged, so the speed stays bounded.
    import tofslam.slam.ins as ins

    real = ins.InertialNavigator.update_pose

    def runaway(self, stamp_ns, z, R, *drag):
        d2 = real(self, stamp_ns, z, R, *drag)
        self.x[7] += 0.3
        return d2

    def broken(grid, origin, res, unknown, pts, initial, prior, *args):
        return MatchResult(np.asarray(prior, float), 0.9, np.eye(3), 0.0, geometric_information=np.eye(2))

    monkeypatch.setattr(ins.InertialNavigator, "update_pose", runaway)
    monkeypatch.setattr(local_builder, "match_least_squares", broken)  # nothing pulls it back
    result = run_slam(flight, config={"imu": {"max_speed_mps": 3.0}, "loop_closure": {"enabled": False}})
    nodes = result.output.nodes
    flagged = [n for n in nodes if "diverged" in n.flags]
    assert len(flagged) >= 2
    p = result.output.poses_xy_yaw
    t = np.array([n.stamp_ns for n in nodes]) * 1e-9
    speed = np.hypot(*np.diff(p[:, :2], axis=0).T) / np.diff(t)
    assert speed.max() < 3.0 + 0.5  # restarted before it got far past the limit
    assert result.low_quality_share >= len(flagged) / len(nodes)


def test_the_navigator_fades_only_at_the_second_inconsistent_match_in_a_row(flight, monkeypatch):
    # Every third match is made to read as inconsistent (chi^2 100): with imu.fade_after_inconsistent
    # on, the fade is asked for at the match after each of them, and only there; off (the default), never.
    import tofslam.slam.ins as ins

    real = ins.InertialNavigator.update_pose

    def run(config):
        calls = []

        def every_third(self, stamp_ns, z, R, use_drag=True, direction=None, fade_beyond_chi2=None, max_fade=1.0):
            real(self, stamp_ns, z, R, use_drag, direction)
            calls.append((fade_beyond_chi2, max_fade))
            return 100.0 if len(calls) % 3 == 1 else 0.0

        monkeypatch.setattr(ins.InertialNavigator, "update_pose", every_third)
        nodes = run_slam(flight, config=config).output.nodes
        return calls, sum("inconsistent" in n.flags for n in nodes)

    calls, n_flagged = run({"loop_closure": {"enabled": False}, "imu": {"fade_after_inconsistent": 10.0}})
    assert len(calls) > 30 and n_flagged == (len(calls) + 2) // 3
    for i, (gate, cap) in enumerate(calls):
        assert (gate, cap) == ((13.8, 10.0) if i % 3 == 1 else (None, 10.0)), i
    calls, _ = run({"loop_closure": {"enabled": False}})
    assert all(gate is None for gate, _ in calls)


def test_a_navigator_the_rotor_drag_contradicts_for_seconds_is_restarted_and_flagged(flight):
    # The synthetic IMU has no rotor drag in its specific force: given a drag coefficient, the
    # drag says the drone hovers while it flies its loop at about 1 m/s. The navigator, held by
    # the matches, keeps the flown velocity, so the gap persists and the check fires; with the
    # check off, or a threshold above the flight's speed, it does not.
    base = {"imu": {"rotor_drag_per_s": 0.15, "rotor_drag_when": "weak_match"}, "loop_closure": {"enabled": False}}
    def diverged(limit):
        cfg = {"imu": {**base["imu"], "drag_divergence_mps": limit}, "loop_closure": base["loop_closure"]}
        return sum("diverged" in n.flags for n in run_slam(flight, config=cfg).output.nodes)

    assert diverged(0.5) >= 2
    assert diverged(5.0) == 0 and diverged(None) == 0
    # The default run has no drag coefficient: the check cannot fire there.
    assert not any("diverged" in n.flags for n in run_slam(flight).output.nodes)


def test_layout_beside_the_recording_sets_the_mode_reach_cut(flight, tmp_path):
    from tofslam.sensors.layout import load_layout

    rec = write_recording(flight, tmp_path / "rec")
    layout = load_layout("ring:8", "3x3-33ms-long")
    (rec / "layout.yaml").write_text(
        "name: ring8\nmode: 3x3-33ms-long\nsensors:\n"
        + "".join(f"- {{name: s{s.index}, position_m: [0.0, 0.0, 0.0], yaw_deg: {s.yaw_deg}}}\n" for s in layout.sensors)
    )
    def longest_hit(result):
        return max(float(np.max(np.hypot(*(n.scan.hits_xy - n.scan.hit_origins_xy).T))) for n in result.output.nodes
                   if len(n.scan.hits_xy))

    cut = run_slam(rec, out_dir=tmp_path / "run", evaluate_ground_truth=False)
    log = (tmp_path / "run" / "log.txt").read_text()
    assert "valid readings at or beyond 0.93 of the mode's reach (2.33 m, layout.yaml) count as no target" in log
    # The cut reaches the scans: no hit at 0.93 x 2.5 m or more (the flight's sensors range to 2.75 m),
    # and with the whole reach the hits go past that, up to 2.5 m.
    whole = run_slam(rec, config={"filter": {"mode_reach_hit_share": 1.0}}, evaluate_ground_truth=False)
    assert longest_hit(cut) < 2.325 < longest_hit(whole) < 2.5 < longest_hit(run_slam(flight))
    # The thesis reading model is exact up to its max range: with its emulation settings beside
    # the recording nothing is cut; another stage's config.yaml changes nothing.
    (rec / "config.yaml").write_text("layout: ring:8\nmodel: thesis\nmax_range_m: 2.75\n")
    kept = run_slam(rec, out_dir=tmp_path / "run-thesis", evaluate_ground_truth=False)
    assert "exact up to their max range" in (tmp_path / "run-thesis" / "log.txt").read_text()
    assert longest_hit(kept) > 2.5
    (rec / "config.yaml").write_text("world: thesis-a\n")
    assert longest_hit(run_slam(rec, evaluate_ground_truth=False)) < 2.5
    # A layout that does not load is reported and not used; the run goes on.
    (rec / "layout.yaml").write_text("sensors: 3\n")
    run_slam(rec, out_dir=tmp_path / "run2", evaluate_ground_truth=False)
    log = (tmp_path / "run2" / "log.txt").read_text()
    assert "layout.yaml: not used" in log
    assert "no usable layout.yaml beside the recording: readings beyond the modes' reach are kept as hits" in log
