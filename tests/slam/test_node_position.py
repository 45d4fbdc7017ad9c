"""Node positions: the navigator's posterior (default), or with the complementary estimator the matched or fused one."""

import numpy as np
import pytest

import tofslam.slam.local_builder as local_builder
from tofslam.slam import run_slam
from tofslam.slam.synthetic import synthetic_loop_flight


@pytest.fixture(scope="module")
def flight():
    return synthetic_loop_flight(6.0)


def _run(flight, monkeypatch, keep: bool, estimator: str = "complementary"):
    matched = []
    real = local_builder.match_least_squares

    def recording(*args, **kwargs):
        res = real(*args, **kwargs)
        matched.append(res.pose.copy())
        return res

    monkeypatch.setattr(local_builder, "match_least_squares", recording)
    cfg = {"matcher": {"keep_matched_position": keep}, "loop_closure": {"enabled": False}, "imu": {"estimator": estimator}}
    nodes = run_slam(flight, config=cfg).output.nodes
    used = [n for n in nodes if n.matched_submap >= 0]
    assert len(used) == len(matched) > 20
    return used, np.array(matched)


def test_complementary_node_position_is_the_matched_one(flight, monkeypatch):
    used, matched = _run(flight, monkeypatch, True)
    for node, m in zip(used, matched):
        if not node.degenerate:  # a degenerate match is remapped onto the prior along one direction
            assert np.allclose(node.pose_local[:2], m[:2], atol=1e-12)


def test_fused_node_position_differs_from_the_match(flight, monkeypatch):
    used, matched = _run(flight, monkeypatch, False)
    gaps = [float(np.hypot(*(n.pose_local[:2] - m[:2]))) for n, m in zip(used, matched) if not n.degenerate]
    # The Kalman update blends prediction and match: never further than the match's own step, but not equal.
    assert np.median(gaps) > 1e-5
    assert max(gaps) < 0.2


def test_ins_node_position_lies_between_prediction_and_match(flight, monkeypatch):
    import tofslam.slam.ins as ins

    preds = []
    real = ins.InertialNavigator.update_pose

    def recording(self, stamp_ns, z, R, *drag):
        preds.append(self.predict_pose(stamp_ns).copy())
        return real(self, stamp_ns, z, R, *drag)

    monkeypatch.setattr(ins.InertialNavigator, "update_pose", recording)
    used, matched = _run(flight, monkeypatch, True, estimator="ins")
    assert len(preds) == len(used)
    moved = 0
    for node, m, p in zip(used, matched, preds):
        if node.degenerate:
            continue
        to_match = np.hypot(*(m[:2] - p[:2]))
        # The update moves the pose from the prediction toward the match, never past it.
        assert np.hypot(*(node.pose_local[:2] - p[:2])) <= to_match + 1e-9
        assert np.hypot(*(node.pose_local[:2] - m[:2])) <= to_match + 1e-9
        moved += np.hypot(*(node.pose_local[:2] - p[:2])) > 1e-6
    assert moved > len(used) // 2
