"""tofslam: drone localization with a few fixed time-of-flight range sensors plus an IMU."""

__version__ = "0.1.0"
