"""2D SLAM for sparse time-of-flight arrays (and dense LIDAR): local builder, submaps, pose graph.

Public API: :func:`run_slam` (recording -> run folder), :class:`SlamConfig` and
:func:`family_defaults`, and the core :class:`Slam2D` for notebooks and studies.
"""

from tofslam.slam.app import SlamResult, run_slam
from tofslam.slam.config import SlamConfig, family_defaults, resolve_config
from tofslam.slam.slam2d import Slam2D, SlamOutput

__all__ = ["Slam2D", "SlamConfig", "SlamOutput", "SlamResult", "family_defaults", "resolve_config", "run_slam"]
