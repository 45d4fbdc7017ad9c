"""Studies: experiment matrices as data, run over the cores, tabled beside the thesis's figures.

Public API: :func:`run_study` (the app function behind ``tofslam study``), :func:`run_seeds` (``--seeds``), :func:`load_study`,
:func:`list_builtin_studies`, the matrix models (:class:`StudySpec`, :class:`StudyRow`,
:class:`ThesisFigures`, :class:`TargetRule`), the verdict (:func:`judge`) and the results
(:class:`StudyResult`, :class:`RowResult`, :class:`RowRun`).
"""

from tofslam.study.runner import RecordingInfo, RowResult, RowRun, StudyResult, run_study
from tofslam.study.seeds import SeedRow, SeedsResult, parse_seeds, run_seeds
from tofslam.study.spec import StudyRow, StudySpec, TargetRule, ThesisFigures, list_builtin_studies, load_study
from tofslam.study.targets import Check, RowFigures, Verdict, judge, ratio_to_thesis

__all__ = [
    "Check",
    "RecordingInfo",
    "RowFigures",
    "RowResult",
    "RowRun",
    "SeedRow",
    "SeedsResult",
    "StudyResult",
    "StudyRow",
    "StudySpec",
    "TargetRule",
    "ThesisFigures",
    "Verdict",
    "judge",
    "list_builtin_studies",
    "load_study",
    "parse_seeds",
    "ratio_to_thesis",
    "run_seeds",
    "run_study",
]
