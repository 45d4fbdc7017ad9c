"""Each loop closure against the truth (closed form: planted errors in two rigidly moved submap maps)."""

import math

import numpy as np
import pytest

from tofslam.errors import EvaluationError
from tofslam.evaluate.closures import closure_errors
from tofslam.slam.app import CLOSURE_COLUMNS, MATCH_COLUMNS

T_LOCAL = np.array([2.0, -1.0, math.radians(30.0)])  # local pose = T_LOCAL composed with the true pose
DRIFT = np.array([0.1, 0.05, math.radians(2.0)])  # submap 1's map: drawn after a slip of this much


def _compose(a, b):
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2]])


def _inverse(a):
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([-(c * a[0] + s * a[1]), s * a[0] - c * a[1], -a[2]])


def _write(tmp_path, closures):
    """Truth: 40 nodes round a 3 m circle, one every 0.5 s. Local poses: the truth in the local frame
    (T_LOCAL), nodes 20-39 after a slip (DRIFT): submap 0 holds nodes 0-19, submap 1 nodes 20-39.
    ``closures``: (node, submap, offset (3,) of the matched pose from the map's own, in the node's frame, accepted
    [, weak direction in degrees, submap frame])."""
    k = np.arange(40)
    a = k * 2 * math.pi / 40
    truth = np.column_stack([3 * np.cos(a), 3 * np.sin(a), a + math.pi / 2])
    local = np.array([_compose(T_LOCAL, p) if i < 20 else _compose(T_LOCAL, _compose(DRIFT, p)) for i, p in enumerate(truth)])
    stamps = 1_000_000_000 + k * 500_000_000
    t = [f"{s // 1_000_000_000}.{s % 1_000_000_000:09d}" for s in stamps]
    rows = [",".join(MATCH_COLUMNS)]
    for i in k:
        x, y, yaw = local[i]
        vals = {c: "0" for c in MATCH_COLUMNS}
        vals.update(t=t[i], node=str(i), local_x=f"{x:.9f}", local_y=f"{y:.9f}", local_yaw=f"{yaw:.9f}", flags="",
                    n_points="50", match_var_x="1e-4", match_var_y="1e-4", match_var_yaw="1e-4")
        rows.append(",".join(vals[c] for c in MATCH_COLUMNS))
    (tmp_path / "matches.csv").write_text("\n".join(rows) + "\n")
    tum = [f"{t[i]} {truth[i, 0]:.9f} {truth[i, 1]:.9f} 0 0 0 {math.sin(truth[i, 2] / 2):.12f} "
           f"{math.cos(truth[i, 2] / 2):.12f}" for i in k]
    (tmp_path / "ground_truth_matched.tum").write_text("# t x y z qx qy qz qw\n" + "\n".join(tum) + "\n")
    origins = {0: np.array([local[0, 0], local[0, 1], 0.0]), 1: np.array([local[20, 0], local[20, 1], 0.0])}
    spans = {0: (0, 19), 1: (20, 39)}
    rows = [",".join(CLOSURE_COLUMNS)]
    for node, sm, offset, accepted, *weak in closures:
        # Where the submap's own map puts the node (its walls were drawn with or without the slip).
        in_map = _compose(T_LOCAL, truth[node]) if sm == 0 else _compose(T_LOCAL, _compose(DRIFT, truth[node]))
        rel = _compose(_inverse(origins[sm]), _compose(in_map, offset))
        o = origins[sm]
        rows.append(",".join([t[node], str(node), str(sm), *map(str, spans[sm]), *(f"{v:.9f}" for v in o),
                              *(f"{v:.9f}" for v in rel), "0", "0", "0.8", "0.01", str(int(accepted)),
                              *((f"{weak[0]:.6f}", "0.3") if weak else ("", ""))]))
    (tmp_path / "closures.csv").write_text("\n".join(rows) + "\n")
    return truth


def test_a_closure_that_agrees_with_its_map_is_right_even_against_a_slipped_map(tmp_path):
    # Node 35 (after the slip) against submap 0 (before it), and node 5 against submap 1 (drawn
    # after the slip): each placed where its submap's own map puts it, so both are right.
    _write(tmp_path, [(35, 0, np.zeros(3), True), (5, 1, np.zeros(3), True)])
    ce = closure_errors(tmp_path)
    assert list(ce.node) == [35, 5] and list(ce.submap) == [0, 1]
    assert np.abs(ce.error_xy).max() < 1e-6 and np.abs(ce.error_yaw_rad).max() < 1e-6
    assert ce.t_s[0] == pytest.approx(17.5) and ce.accepted.all()


def test_a_planted_closure_error_comes_out_in_the_truth_frame(tmp_path):
    # 6 cm forward and 1 deg in the node's own frame: in the truth frame that is 6 cm along the
    # node's true heading.
    truth = _write(tmp_path, [(36, 0, np.array([0.06, 0.0, math.radians(1.0)]), False),
                              (8, 1, np.array([0.0, -0.04, 0.0]), True)])
    ce = closure_errors(tmp_path)
    h = truth[36, 2]
    assert ce.error_xy[0] == pytest.approx([0.06 * math.cos(h), 0.06 * math.sin(h)], abs=1e-6)
    assert math.degrees(ce.error_yaw_rad[0]) == pytest.approx(1.0, abs=1e-5)
    h = truth[8, 2]
    assert ce.error_xy[1] == pytest.approx([0.04 * math.sin(h), -0.04 * math.cos(h)], abs=1e-6)
    assert ce.error_m == pytest.approx([0.06, 0.04], abs=1e-6)
    assert list(ce.accepted) == [False, True] and ce.residual_m == pytest.approx([0.01, 0.01])


def test_a_missing_or_malformed_closures_file_is_a_clear_error(tmp_path):
    _write(tmp_path, [(35, 0, np.zeros(3), True)])
    text = (tmp_path / "closures.csv").read_text()
    (tmp_path / "closures.csv").write_text(text.replace(",0.01,", ",small,", 1))
    with pytest.raises(EvaluationError, match=r"closures.csv: line 2: residual_m 'small' is not a number"):
        closure_errors(tmp_path)
    (tmp_path / "closures.csv").write_text(text)
    (tmp_path / "ground_truth_matched.tum").write_text("# t x y z qx qy qz qw\n0.25 0 0 0 0 0 0 1\n")
    with pytest.raises(EvaluationError, match="matches.csv: 0 matched nodes have a truth in ground_truth_matched.tum"):
        closure_errors(tmp_path)
    (tmp_path / "closures.csv").unlink()
    with pytest.raises(EvaluationError, match="closures.csv: missing"):
        closure_errors(tmp_path)


def test_a_closures_error_splits_along_and_across_its_weak_direction(tmp_path):
    # 6 cm along node 36's true heading; its weak direction given in the submap's frame, which is
    # the local one (turned 30 deg from the truth's): all of the error is along it. Node 8's 4 cm
    # to its right, with the same weak direction as node 36's, is across it by |cos| of the angle
    # between the two headings. Node 5 is isotropic (NaN).
    truth = _write(tmp_path, [(36, 0, np.array([0.06, 0.0, 0.0]), True, math.degrees(truth_heading(36) + T_LOCAL[2])),
                              (8, 1, np.array([0.0, -0.04, 0.0]), True, math.degrees(truth_heading(36) + T_LOCAL[2])),
                              (5, 1, np.zeros(3), True)])
    ce = closure_errors(tmp_path)
    assert ce.error_along_weak_m[0] == pytest.approx(0.06, abs=1e-6)
    assert ce.error_across_weak_m[0] == pytest.approx(0.0, abs=1e-6)
    assert ce.weak_sigma_m[0] == pytest.approx(0.3)
    # Node 8's error is 4 cm at its heading - 90 deg; submap 1's frame (after the slip) turns the
    # given direction by the slip too.
    d = truth[36, 2] - DRIFT[2]
    e = truth[8, 2] - math.pi / 2
    assert ce.error_along_weak_m[1] == pytest.approx(0.04 * abs(math.cos(e - d)), abs=1e-6)
    assert ce.error_across_weak_m[1] == pytest.approx(0.04 * abs(math.sin(e - d)), abs=1e-6)
    assert np.isnan(ce.weak_sigma_m[2]) and np.isnan(ce.error_along_weak_m[2])


def test_a_malformed_weak_sigma_is_a_one_line_error_naming_the_file_and_line(tmp_path):
    _write(tmp_path, [(36, 0, np.zeros(3), True, 10.0)])
    path = tmp_path / "closures.csv"
    path.write_text(path.read_text().replace(",0.3\n", ",wide\n"))
    with pytest.raises(EvaluationError, match=r"closures.csv: line 2: weak_sigma_m 'wide' is not a number"):
        closure_errors(tmp_path)


def truth_heading(node):
    """The fixture's true heading of ``node`` (40 nodes round the circle, tangent to it)."""
    return node * 2 * math.pi / 40 + math.pi / 2
