"""gtsam's marginals of the final pose graph, per node in the map frame (a diagnostic)."""

import math

import numpy as np
import pytest

from tofslam.slam.config import family_defaults
from tofslam.slam.local_builder import Node, Scan, Submap
from tofslam.slam.pose_graph import PoseGraph


def _scan():
    z2 = np.zeros((0, 2), np.float32)
    return Scan(0, 0, z2, z2, z2, z2, 0, 0, np.zeros(0, int), z2, np.zeros(0, int), np.zeros(0, np.int64))


def test_a_lone_nodes_marginal_is_its_intra_constraint_turned_into_the_map_frame():
    # One submap fixed by the gauge prior and one node tied to it alone, heading 90 deg, its scan
    # degenerate along the map's x: its position covariance in the map frame is the intra
    # constraint's, sigma_i^2 I, loosened to the degenerate sigma along map x (not along y, as it
    # would come out unturned, in the node's own frame).
    cfg = family_defaults("multizone")
    pg = cfg.pose_graph
    graph = PoseGraph(cfg, np.random.default_rng(0))
    with pytest.raises(RuntimeError, match="not been optimized"):
        graph.node_position_covariances()
    submap = Submap(0, np.zeros(3), None, node_ids=[0])
    node = Node(0, 0, np.array([1.0, 2.0, math.pi / 2]), _scan(), 0.8, 0.01, True, np.array([1.0, 0.0]), [], [0], 0,
                True, False)
    graph.add_node(node, [submap])
    graph.optimize()
    cov = graph.node_position_covariances()
    assert cov.shape == (1, 2, 2)
    si, sd = pg.intra_translation_sigma_m, pg.degenerate_sigma_m
    assert cov[0] == pytest.approx(np.diag([sd**2, si**2]), abs=1e-8)
