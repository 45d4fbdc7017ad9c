"""The node keeps the matched position (default) or the motion filter's fused one."""

import numpy as np
import pytest

import tofslam.slam.local_builder as local_builder
from tofslam.slam import run_slam
from tofslam.slam.synthetic import synthetic_loop_flight


@pytest.fixture(scope="module")
def flight():
    return synthetic_loop_flight(6.0)


def _run(flight, monkeypatch, keep: bool):
    matched = []
    real = local_builder.match_least_squares

    def recording(*args, **kwargs):
        res = real(*args, **kwargs)
        matched.append(res.pose.copy())
        return res

    monkeypatch.setattr(local_builder, "match_least_squares", recording)
    cfg = {"matcher": {"keep_matched_position": keep}, "loop_closure": {"enabled": False}}
    nodes = run_slam(flight, config=cfg).output.nodes
    used = [n for n in nodes if n.matched_submap >= 0]
    assert len(used) == len(matched) > 20
    return used, np.array(matched)


def test_default_node_position_is_the_matched_one(flight, monkeypatch):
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
