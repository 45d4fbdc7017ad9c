"""Trajectory evaluation: the thesis's metric (section 3.6), ATE/RPE through evo, tracking health,
plots and run reports.

Public API: :func:`evaluate` (one run -> :class:`EvaluationResult`, files in the run folder) and
:func:`compare` (several evaluated runs -> one table and one overlay plot).
"""

from tofslam.evaluate.app import (
    ComparisonResult,
    EvaluationConfig,
    EvaluationResult,
    compare,
    evaluate,
    load_metrics,
    summary_rows,
)
from tofslam.evaluate.health import HealthConfig, TrackingHealth, tracking_health
from tofslam.evaluate.standard import StandardMetrics, standard_metrics
from tofslam.evaluate.thesis import OffsetCompensation, ThesisMetric, thesis_metric

__all__ = [
    "ComparisonResult",
    "EvaluationConfig",
    "EvaluationResult",
    "HealthConfig",
    "OffsetCompensation",
    "StandardMetrics",
    "ThesisMetric",
    "TrackingHealth",
    "compare",
    "evaluate",
    "load_metrics",
    "standard_metrics",
    "summary_rows",
    "thesis_metric",
    "tracking_health",
]
