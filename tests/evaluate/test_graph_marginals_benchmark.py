"""benchmarks/graph_marginals.py: the NEES summary of errors against their stated covariances."""

import numpy as np
import pytest


def test_errors_drawn_from_their_covariances_give_a_nees_of_two_and_95_percent_inside(bench_script):
    summary = bench_script("graph_marginals").nees_summary
    rng = np.random.default_rng(4)
    n = 20000
    # Elongated covariances at random orientations; errors drawn from each.
    th = rng.uniform(0.0, np.pi, n)
    R = np.stack([np.column_stack([np.cos(th), -np.sin(th)]), np.column_stack([np.sin(th), np.cos(th)])], axis=1)
    cov = R @ np.diag([0.3**2, 0.02**2]) @ np.transpose(R, (0, 2, 1))
    err = np.einsum("nij,nj->ni", np.linalg.cholesky(cov), rng.standard_normal((n, 2)))
    s = summary(err, cov)
    assert s["nodes"] == n
    assert s["mean_nees"] == pytest.approx(2.0, rel=0.03)
    assert s["inside_95"] == pytest.approx(0.95, abs=0.005)
    assert s["rms_sigma_m"] == pytest.approx(np.hypot(0.3, 0.02))
    assert s["rms_error_m"] == pytest.approx(np.hypot(0.3, 0.02), rel=0.02)
    # Three times the error the covariance states: NEES x 9, and far fewer inside.
    s3 = summary(3.0 * err, cov)
    assert s3["mean_nees"] == pytest.approx(18.0, rel=0.03)
    assert s3["inside_95"] == pytest.approx(1.0 - np.exp(-5.991 / 18.0), abs=0.01)
