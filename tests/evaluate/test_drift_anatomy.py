"""Where a run drifted (closed-form fixtures: a planted drift in a turned and shifted local frame)."""

import numpy as np
import pytest

from tofslam.errors import EvaluationError
from tofslam.evaluate.drift import drift_anatomy

HEADER = ("t,node,local_x,local_y,local_yaw,match_x,match_y,match_yaw,match_var_x,match_cov_xy,match_var_y,"
          "match_var_yaw,pred_x,pred_y,pred_yaw,pred_var_x,pred_cov_xy,pred_var_y,pred_var_yaw,n_points,degenerate,flags")
TH = np.radians(30.0)
R = np.array([[np.cos(TH), -np.sin(TH)], [np.sin(TH), np.cos(TH)]])
SHIFT = np.array([2.0, -1.0])


def _to_local(xy):
    return xy @ R.T + SHIFT


def _write(tmp_path, final_drift=False, led=0.01, yaw_rate=0.0):
    """Truth: 0.5 m/s along x for 20 s, a node every 0.2 s. Local poses drift 10 cm/s along y
    from 8 to 12 s (degenerate nodes there); the matches sit ``led`` ahead of the local pose
    along the drift and the predictions ``led`` behind it. The final poses are the truth, or
    carry the same drift with ``final_drift``."""
    t = np.round(np.arange(0.0, 20.0 + 1e-9, 0.2), 6)
    truth = np.column_stack([0.5 * t, np.zeros_like(t)])
    drift = np.column_stack([np.zeros_like(t), 0.1 * np.clip(t - 8.0, 0.0, 4.0)])
    in_drift = (t > 8.0) & (t <= 12.0 + 1e-9)
    lead = np.where(in_drift[:, None], [0.0, led], 0.0)
    local, match, pred = _to_local(truth + drift), _to_local(truth + drift + lead), _to_local(truth + drift - lead)
    yaw = TH + yaw_rate * t  # the local heading turning at yaw_rate against the truth's (held at 0)
    lines = [HEADER]
    for k in range(len(t)):
        cov = "1e-4,0,1e-4,1e-4"
        lines.append(",".join([f"{t[k]:.9f}", str(k), f"{local[k, 0]:.9f}", f"{local[k, 1]:.9f}", f"{yaw[k]:.9f}",
                               f"{match[k, 0]:.9f}", f"{match[k, 1]:.9f}", f"{yaw[k]:.9f}", cov,
                               f"{pred[k, 0]:.9f}", f"{pred[k, 1]:.9f}", f"{yaw[k]:.9f}", cov,
                               "50", str(int(in_drift[k])), "low_score" if k % 4 == 0 else ""]))
    (tmp_path / "matches.csv").write_text("\n".join(lines) + "\n")
    final = _to_local(truth + drift) if final_drift else _to_local(truth)
    q = ["t,x,y,yaw,n_hits,flags"] + [f"{t[k]:.9f},{final[k, 0]:.6f},{final[k, 1]:.6f},{TH:.6f},40," for k in range(len(t))]
    (tmp_path / "quality.csv").write_text("\n".join(q) + "\n")
    rows = [f"{tk:.9f} {x:.9f} {y:.9f} 1.2 0 0 0 1" for tk, (x, y) in zip(t, truth)]
    (tmp_path / "ground_truth_matched.tum").write_text("# t x y z qx qy qz qw\n" + "\n".join(rows) + "\n")
    return tmp_path


def test_a_planted_drift_is_found_where_and_as_it_was_made(tmp_path):
    a = drift_anatomy(_write(tmp_path), window_s=4.0, top=3)
    # the local frame is turned by 30 degrees and moved: the first-pose compensation undoes it
    assert np.abs(a.error_xy[a.t_s < 8.0]).max() < 1e-6
    assert a.error_xy[-1] == pytest.approx([0.0, 0.4], abs=1e-6)
    assert np.abs(a.final_error_xy).max() < 1e-5
    assert len(a.stretches) == 1  # every other window either overlaps it or saw no drift
    s = a.stretches[0]
    assert (s.start_s, s.end_s) == pytest.approx((8.0, 12.0))
    assert s.drift_m == pytest.approx(0.4, abs=1e-6)
    assert (s.error_start_m, s.error_end_m) == pytest.approx((0.0, 0.4), abs=1e-6)
    assert (s.final_error_start_m, s.final_error_end_m) == pytest.approx((0.0, 0.0), abs=1e-5)
    assert s.direction_xy == pytest.approx([0.0, 1.0], abs=1e-6)
    assert s.degenerate_share == pytest.approx(1.0)
    # 20 of the stretch's 21 matched nodes lead by 2 cm (match 1 cm ahead, prediction 1 cm behind)
    assert s.match_led_m == pytest.approx(0.02 * 20 / 21, abs=1e-6)
    assert s.mean_points == 50 and s.n_nodes == 21
    assert s.flagged_share == pytest.approx(np.mean(np.arange(40, 61) % 4 == 0))
    assert a.match_error_xy[-1] == pytest.approx([0.0, 0.4], abs=1e-6)


def test_matches_that_pull_back_are_not_match_led_and_the_graph_keeps_the_drift(tmp_path):
    a = drift_anatomy(_write(tmp_path, final_drift=True, led=-0.03), window_s=4.0, top=3)
    assert len(a.stretches) == 1
    s = a.stretches[0]
    assert s.drift_m == pytest.approx(0.4, abs=1e-6)
    assert s.match_led_m == pytest.approx(-0.06 * 20 / 21, abs=1e-6)  # 6 cm against the drift
    assert (s.final_error_start_m, s.final_error_end_m) == pytest.approx((0.0, 0.4), abs=1e-5)
    # a longer window than the drift still finds all of it, once
    b = drift_anatomy(tmp_path, window_s=6.0, top=3)
    assert len(b.stretches) == 1 and b.stretches[0].drift_m == pytest.approx(0.4, abs=1e-6)


def test_the_heading_error_is_the_turn_made_since_the_first_pose(tmp_path):
    # The local heading turns at 0.5 deg/s against the truth (10 deg over the 20 s); the final one
    # holds the 30 deg offset of its frame, which the first-pose compensation takes out.
    rate = np.radians(0.5)
    a = drift_anatomy(_write(tmp_path, yaw_rate=rate), window_s=4.0, top=3)
    assert a.yaw_error_rad == pytest.approx(rate * a.t_s, abs=1e-6)
    assert np.abs(a.final_yaw_error_rad).max() < 1e-5
    assert a.yaw_error_rad[-1] == pytest.approx(np.radians(10.0), abs=1e-6)


def test_bad_input_names_the_file(tmp_path):
    with pytest.raises(EvaluationError, match="quality.csv: missing"):
        drift_anatomy(tmp_path)
    run = _write(tmp_path)
    with pytest.raises(EvaluationError, match="window 0"):
        drift_anatomy(run, window_s=0.0)
    text = (run / "quality.csv").read_text().splitlines()
    text[3] = text[3].split(",", 1)[0] + ",x,0,0,40,"
    (run / "quality.csv").write_text("\n".join(text) + "\n")
    with pytest.raises(EvaluationError, match=r"quality.csv: line 4: x, y, yaw"):
        drift_anatomy(run)


def test_the_benchmark_prints_the_stretch_and_draws_it(tmp_path, capsys, bench_script):
    mod = bench_script("drift_anatomy")
    run = _write(tmp_path)
    assert mod.main([str(run), "--window", "4", "--nodes", "11.5:12", "--png"]) == 0
    out = capsys.readouterr().out
    assert "     8.0-  12.0     40.0    0.0-> 40.0    0.0->  0.0     100" in out
    assert "    12.00     0.0    40.0     0.0    41.0       0.0      39.0" in out
    assert "heading against the truth since the start: local RMS 0.00 deg (worst 0.00), final RMS 0.00 deg" in out
    assert (run / "drift.png").is_file()
    assert mod.main([str(run), "--window", "0"]) == 2
    assert mod.main([str(tmp_path / "nothing")]) == 2
