"""The local heading's drift the loop closures measure is taken out of the pose graph's yaw constraints."""

import math

import numpy as np
import pytest

from tofslam.slam.config import family_defaults
from tofslam.slam.local_builder import Node, Scan, Submap
from tofslam.slam.pose_graph import LoopClosure, PoseGraph

N = 300            # nodes 0.2 s apart: a 60 s flight along x at 0.25 m/s
DRIFT = 0.001      # rad/s: the local heading turns at this rate (a z-gyro bias the navigator missed)


def _scan():
    z2 = np.zeros((0, 2), np.float32)
    return Scan(0, 0, z2, z2, z2, z2, 0, 0, np.zeros(0, int), z2, np.zeros(0, int), np.zeros(0, np.int64))


def _graph(min_span_s: float | None, closures_to_old_submap: bool = True, **pose_graph) -> PoseGraph:
    """Truth: heading 0, x = 0.05 m per node. Local poses: the same positions, the heading e t.
    Submap k (origin yaw 0, as the local builder makes them) holds nodes 10k .. 10k + 9; every
    50th node from node 100 on closes against submap 0 at its true pose, or against the submap
    finished just before it (no anchor) when ``closures_to_old_submap`` is False."""
    cfg = family_defaults("multizone")
    cfg = cfg.model_copy(update={"pose_graph": cfg.pose_graph.model_copy(update={"heading_drift_min_span_s": min_span_s,
                                                                                 **pose_graph})})
    graph = PoseGraph(cfg, np.random.default_rng(0))
    submaps = [Submap(k, np.array([0.5 * k, 0.0, 0.0]), None, finished=k < N // 10 - 1,
                      node_ids=list(range(10 * k, 10 * k + 10))) for k in range(N // 10)]
    for i in range(N):
        node = Node(i, i * 200_000_000, np.array([0.05 * i, 0.0, DRIFT * 0.2 * i]), _scan(), 0.8, 0.5, False,
                    np.zeros(2), [], [i // 10], i // 10, True, False)
        graph.add_node(node, submaps[: i // 10 + 1])
    for i in range(100, N, 50):
        k = 0 if closures_to_old_submap else i // 10 - 1
        graph.closures.append(LoopClosure(i, k, np.array([0.05 * i - 0.5 * k, 0.0, 0.0]), 0.9))
    return graph


def _heading_rms_deg(graph: PoseGraph) -> float:
    return math.degrees(float(np.sqrt(np.mean([graph.node_global[i][2] ** 2 for i in range(N)]))))


def test_the_closures_measure_the_drift_and_the_factors_lose_it():
    off = _graph(None)
    off.optimize()
    off.optimize()
    on = _graph(30.0)
    on.optimize()   # measures the drift on the graph as it is
    assert on.heading_drift_rad_s == pytest.approx(DRIFT, rel=0.25)
    on.optimize()   # with the drift out of the factors the closures no longer fight the intra yaw
    on.optimize()
    assert off.heading_drift_rad_s == 0.0
    assert on.heading_drift_rad_s == pytest.approx(DRIFT, rel=0.05)
    assert _heading_rms_deg(on) < 0.35 * _heading_rms_deg(off)   # 0.05 against 0.20 deg
    assert _heading_rms_deg(on) < 0.08


@pytest.mark.parametrize("min_span_s, old", [(90.0, True), (30.0, False)])
def test_no_drift_is_taken_out_before_the_span_or_without_a_closure_to_an_older_map(min_span_s, old):
    graph = _graph(min_span_s, closures_to_old_submap=old)
    graph.optimize()
    graph.optimize()
    assert graph.heading_drift_rad_s == 0.0


def test_with_stiff_yaw_constraints_the_closure_residuals_give_the_rest_of_the_drift():
    # Intra-submap yaw 0.3 deg and odometry 0.05 deg: the graph keeps the local heading's shape, so
    # the slope of optimized minus local yaw sees a third of the drift per optimization; the closures'
    # yaw residuals hold the rest.
    stiff = {"intra_rotation_sigma_deg": 0.3, "odometry_rotation_sigma_deg": 0.05}
    slope_only = _graph(30.0, **stiff)
    both = _graph(30.0, heading_drift_from_closures=True, **stiff)
    for _ in range(3):
        slope_only.optimize()
        both.optimize()
    assert slope_only.heading_drift_rad_s < 0.85 * DRIFT      # 0.81 mrad/s after three
    assert both.heading_drift_rad_s == pytest.approx(DRIFT, rel=0.01)
    assert _heading_rms_deg(both) < 0.03                        # 0.026 against 0.35 deg
    assert _heading_rms_deg(slope_only) > 0.3
