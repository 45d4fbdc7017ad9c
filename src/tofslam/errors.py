"""Exceptions of tofslam.

Every error a user can cause (bad file, bad key, bad value) is raised as a subclass of
:class:`TofslamError` with a one-line message that names the offending file, key or value and
what was expected. The CLI turns these into ``error: <message>`` and a non-zero exit.
"""


class TofslamError(Exception):
    """Base class of every user-facing error in tofslam."""


class ConfigError(TofslamError):
    """A configuration file or value is invalid."""


class WorldError(TofslamError):
    """A world (building description or mesh) cannot be loaded or is invalid."""


class MissionError(TofslamError):
    """A mission (waypoints) is malformed or unsafe to fly."""


class BagError(TofslamError):
    """A recording cannot be read or written."""


class LayoutError(TofslamError):
    """A sensor layout is invalid."""


class SensorError(TofslamError):
    """A sensor mode or model is invalid."""


class TrajectoryError(TofslamError):
    """A trajectory file is malformed or unusable."""


class EvaluationError(TofslamError):
    """A trajectory cannot be evaluated against its ground truth."""


class SlamError(TofslamError):
    """A SLAM run cannot proceed (e.g. no IMU, no valid readings)."""


class OutputExistsError(TofslamError):
    """The output path exists and overwriting was not requested."""
