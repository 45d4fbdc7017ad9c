"""Stated against real errors of matches and predictions (closed-form fixtures, seeded noise)."""

import numpy as np
import pytest

from tofslam.errors import EvaluationError
from tofslam.evaluate.consistency import match_consistency

HEADER = ("t,node,local_x,local_y,local_yaw,match_x,match_y,match_yaw,match_var_x,match_cov_xy,match_var_y,"
          "match_var_yaw,pred_x,pred_y,pred_yaw,pred_var_x,pred_cov_xy,pred_var_y,pred_var_yaw,n_points,degenerate,flags")
C = np.array([[4e-4, 1e-4], [1e-4, 1e-4]])  # stated match covariance (2 cm, 1 cm, correlated)
VAR_YAW = 1e-4


def _truth(n, dt):
    t = 1.0 + dt * np.arange(n)
    ang = 0.2 * t
    xy = np.column_stack([3.0 * np.cos(ang), 3.0 * np.sin(ang)])
    return t, xy, ang + np.pi / 2  # flying the circle counter-clockwise, nose forward


def _write(tmp_path, t, truth_xy, truth_yaw, local_xy, local_yaw, match_scale=1.0, pred_scale=2.0,
           degenerate=None, flags=None, n_points=None, seed=0):
    rng = np.random.default_rng(seed)
    n = len(t)
    L = np.linalg.cholesky(C)
    m = local_xy + match_scale * rng.standard_normal((n, 2)) @ L.T
    p = local_xy + pred_scale * rng.standard_normal((n, 2)) @ L.T
    my = local_yaw + match_scale * np.sqrt(VAR_YAW) * rng.standard_normal(n)
    py = local_yaw + pred_scale * np.sqrt(VAR_YAW) * rng.standard_normal(n)
    degenerate = np.zeros(n, int) if degenerate is None else degenerate
    flags = [""] * n if flags is None else flags
    n_points = np.full(n, 50) if n_points is None else n_points
    lines = [HEADER]
    for k in range(n):
        lines.append(",".join([f"{t[k]:.9f}", str(k), f"{local_xy[k, 0]:.9f}", f"{local_xy[k, 1]:.9f}", f"{local_yaw[k]:.9f}",
                               f"{m[k, 0]:.9f}", f"{m[k, 1]:.9f}", f"{my[k]:.9f}", *(f"{v:.9g}" for v in (C[0, 0], C[0, 1], C[1, 1], VAR_YAW)),
                               f"{p[k, 0]:.9f}", f"{p[k, 1]:.9f}", f"{py[k]:.9f}", *(f"{v:.9g}" for v in (C[0, 0], C[0, 1], C[1, 1], VAR_YAW)),
                               str(n_points[k]), str(degenerate[k]), flags[k]]))
    (tmp_path / "matches.csv").write_text("\n".join(lines) + "\n")
    q = [(np.cos(a / 2), np.sin(a / 2)) for a in truth_yaw]  # (w, z)
    rows = [f"{tk:.9f} {x:.9f} {y:.9f} 1.2 0 0 {qz:.12f} {qw:.12f}" for tk, (x, y), (qw, qz) in zip(t, truth_xy, q)]
    (tmp_path / "ground_truth_matched.tum").write_text("# t x y z qx qy qz qw\n" + "\n".join(rows) + "\n")
    return tmp_path


def _rigid(xy, yaw, th, tr):
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    return xy @ R.T + tr, yaw + th


def _by_name(groups):
    return {g.name: g for g in groups}


def test_errors_drawn_from_the_stated_covariance_give_nees_two(tmp_path):
    # The local frame is the truth turned by 0.7 rad and moved: the window fit undoes it exactly.
    t, xy, yaw = _truth(1500, 0.2)
    lxy, lyaw = _rigid(xy, yaw, 0.7, np.array([3.0, -2.0]))
    rep = match_consistency(_write(tmp_path, t, xy, yaw, lxy, lyaw))
    m, p = _by_name(rep.matches)["all"], _by_name(rep.predictions)["all"]
    assert m.n == p.n == 1500
    # Mean of a chi^2 with 2 dof is 2 (std of a 1500-sample mean 0.05); the window fit takes a little.
    assert m.nees_mean == pytest.approx(2.0, abs=0.2)
    assert m.nees_median == pytest.approx(2 * np.log(2), abs=0.15)
    assert m.yaw_nees_mean == pytest.approx(1.0, abs=0.12)
    assert m.rms_error_m == pytest.approx(np.sqrt(np.trace(C)), rel=0.08)
    assert m.sigma_m == pytest.approx(np.sqrt(np.trace(C)))
    # Predictions twice as far off as stated: NEES four times as large.
    assert p.nees_mean == pytest.approx(8.0, abs=0.8)
    assert p.yaw_nees_mean == pytest.approx(4.0, abs=0.5)


def test_the_window_removes_slow_drift_of_the_local_frame(tmp_path):
    # The local frame rotates by 0.01 rad/s and slides 5 cm/s away from the truth: over +-3 s
    # that is rigid enough, over the whole flight it is metres.
    t, xy, yaw = _truth(1500, 0.2)
    th = 0.01 * (t - t[0])
    c, s = np.cos(th), np.sin(th)
    lxy = np.column_stack([c * xy[:, 0] - s * xy[:, 1], s * xy[:, 0] + c * xy[:, 1]]) + np.outer(t - t[0], [0.05, 0.0])
    run = _write(tmp_path, t, xy, yaw, lxy, yaw + th, pred_scale=1.0)
    m = _by_name(match_consistency(run).matches)["all"]
    assert m.nees_mean == pytest.approx(2.0, abs=0.3)
    whole = _by_name(match_consistency(run, window_s=1e4).matches)["all"]
    assert whole.nees_mean > 50.0


def test_groups_split_degenerate_flagged_and_point_counts(tmp_path):
    t, xy, yaw = _truth(400, 0.2)
    deg = (np.arange(400) % 4 == 0).astype(int)
    flags = ["few_hits" if k % 5 == 0 else "" for k in range(400)]
    pts = np.where(np.arange(400) % 2 == 0, 20, 250)
    g = _by_name(match_consistency(_write(tmp_path, t, xy, yaw, xy, yaw, degenerate=deg, flags=flags, n_points=pts)).matches)
    clean = (deg == 0) & (np.arange(400) % 5 != 0)
    assert g["all"].n == 400 and g["degenerate"].n == 100 and g["flagged"].n == 80
    assert g["clean"].n == clean.sum()
    assert g["clean, 0-29 points"].n == (clean & (pts == 20)).sum()
    assert g["clean, 200+ points"].n == (clean & (pts == 250)).sum()
    assert "clean, 30-79 points" not in g


def test_a_run_without_matches_or_truth_is_a_clear_error(tmp_path):
    with pytest.raises(EvaluationError, match="matches.csv: missing"):
        match_consistency(tmp_path)
    t, xy, yaw = _truth(10, 0.2)
    run = _write(tmp_path, t, xy, yaw, xy, yaw)
    text = (run / "matches.csv").read_text()
    (run / "matches.csv").write_text(text.replace(",50,0,", ",fifty,0,", 1))
    with pytest.raises(EvaluationError, match="matches.csv: line 2: n_points 'fifty' is not a number"):
        match_consistency(run)
    (run / "ground_truth_matched.tum").unlink()
    with pytest.raises(EvaluationError, match="ground_truth_matched.tum: missing"):
        match_consistency(run)


def test_gated_matches_say_whether_the_match_or_the_prediction_was_right(tmp_path):
    # Nodes 0, 10, 20, ... are flagged inconsistent. Without noise (scales 0) the matches sit on the
    # truth and the predictions too; moving the predictions 10 cm off on those nodes makes the match
    # the right one (share 1); moving the matches instead makes the prediction right (share 0), and
    # a match half-way to a prediction 10 cm off leaves the truth beyond it (share 2).
    t, xy, yaw = _truth(300, 0.2)
    flags = ["inconsistent|unmapped" if k % 10 == 0 else "" for k in range(300)]
    _write(tmp_path, t, xy, yaw, xy, yaw, match_scale=0.0, pred_scale=0.0, flags=flags)
    lines = (tmp_path / "matches.csv").read_text().splitlines()

    def shifted(col, dx):
        out = [lines[0]]
        i = lines[0].split(",").index(col)
        for k, line in enumerate(lines[1:]):
            v = line.split(",")
            if k % 10 == 0:
                v[i] = f"{float(v[i]) + dx:.9f}"
            out.append(",".join(v))
        return out

    for col, dx, share, nearer in (("pred_x", 0.1, 1.0, 30), ("match_x", 0.1, 0.0, 0)):
        (tmp_path / "matches.csv").write_text("\n".join(shifted(col, dx)) + "\n")
        g = match_consistency(tmp_path).gated
        assert g.n == 30 and g.match_nearer == nearer
        assert np.allclose(g.shares, share, atol=0.02)
    half = shifted("pred_x", 0.1)
    i = lines[0].split(",").index("match_x")
    half = [half[0]] + [",".join(v[:i] + [f"{float(v[i]) + 0.05:.9f}"] + v[i + 1:]) if k % 10 == 0 else ",".join(v)
                        for k, v in enumerate(line.split(",") for line in half[1:])]
    (tmp_path / "matches.csv").write_text("\n".join(half) + "\n")
    g = match_consistency(tmp_path).gated
    assert g.match_nearer == 30 and np.allclose(g.shares, 2.0, atol=0.05)
