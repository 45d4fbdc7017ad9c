"""The flags-against-truth counts of a run folder (closed-form fixture)."""

import numpy as np
import pytest

from tofslam.evaluate.flags import FlagAgreement, flag_agreement


def _tum(path, xy):
    rows = [f"{1.0 + 0.2 * i:.6f} {x} {y} 1.2 0 0 0 1" for i, (x, y) in enumerate(xy)]
    path.write_text("# t x y z qx qy qz qw\n" + "\n".join(rows) + "\n")


@pytest.fixture
def run(tmp_path):
    # Errors 0, 0.1, 0.6, 0.8 and 0.4 m; flags none, few_hits, unverified, none, low_score.
    truth = np.zeros((5, 2))
    est = np.array([[0, 0], [0.1, 0], [0, 0.6], [0.8, 0], [0, 0.4]])
    _tum(tmp_path / "trajectory_compensated.tum", est)
    _tum(tmp_path / "ground_truth_matched.tum", truth)
    flags = ["", "few_hits", "unverified", "", "low_score"]
    lines = ["t,x,y,flags"] + [f"{1.0 + 0.2 * i:.9f},0,0,{f}" for i, f in enumerate(flags)]
    # A node the trajectory dropped (shared stamp) has no match and is not counted.
    lines.append("9.000000000,0,0,few_hits")
    (tmp_path / "quality.csv").write_text("\n".join(lines) + "\n")
    return tmp_path


def test_counts_off_and_on_track_nodes_and_their_flags(run):
    a = flag_agreement(run)
    assert a == FlagAgreement(n_nodes=5, n_off=2, off_flagged=1, off_flagged_other=0, n_on=2, on_flagged=1,
                              on_flagged_other=1)
    assert a.off_flagged_share == pytest.approx(0.5) and a.on_flagged_share == pytest.approx(0.5)


def test_thresholds_move_nodes_between_the_classes(run):
    a = flag_agreement(run, off_m=0.3, on_m=0.05)
    assert (a.n_off, a.off_flagged, a.n_on, a.on_flagged) == (3, 2, 1, 0)


def test_counts_add_up_and_a_run_without_evaluation_gives_none(run, tmp_path_factory):
    a = flag_agreement(run)
    assert (a + a).n_off == 4 and (a + a).off_flagged_share == pytest.approx(0.5)
    assert flag_agreement(tmp_path_factory.mktemp("empty")) is None


def test_thin_is_a_stretch_flag_like_unverified(run):
    before = flag_agreement(run)
    q = run / "quality.csv"
    q.write_text(q.read_text().replace("unverified", "thin"))
    assert flag_agreement(run) == before   # flagged, not by the node's own scan
    q.write_text(q.read_text().replace(",thin", ",thin|low_score"))
    assert flag_agreement(run).off_flagged_other == before.off_flagged_other + 1
