"""VL53L1X time-of-flight sensors: geometry and zones, operating modes, layouts, zone readings.

Public API:
    * :mod:`tofslam.sensors.vl53l1x` - FoV, SPAD array, :func:`thesis_zones`, :class:`Roi`.
    * :mod:`tofslam.sensors.modes` - :class:`OperatingMode`, :func:`presets`, :func:`resolve_mode`.
    * :mod:`tofslam.sensors.layout` - :func:`load_layout`, :class:`Layout`, generators.
    * :mod:`tofslam.sensors.readings` - zone tables, schedules, the dense and cast ray sources.
"""

from tofslam.sensors.layout import Layout, MountedSensor, load_layout
from tofslam.sensors.modes import OperatingMode, presets, resolve_mode
from tofslam.sensors.vl53l1x import FOV_DEG, SPAD_PITCH_DEG, SPADS_PER_SIDE, Roi, Zone, roi_zone, thesis_zones

__all__ = [
    "FOV_DEG",
    "SPADS_PER_SIDE",
    "SPAD_PITCH_DEG",
    "Layout",
    "MountedSensor",
    "OperatingMode",
    "Roi",
    "Zone",
    "load_layout",
    "presets",
    "resolve_mode",
    "roi_zone",
    "thesis_zones",
]
