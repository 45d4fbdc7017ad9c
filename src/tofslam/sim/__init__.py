"""Simulated flights: quadrotor dynamics (MuJoCo) + PX4-like control, missions, IMU, dense LIDAR.

Public API:
    simulate(config, out, force=False, ...) -> SimResult   the stage's app function
    SimConfig and its parts                                 (tofslam.sim.config)
    load_mission, parse_mission_text, Mission               (tofslam.sim.mission)
    plan_reference, check_mission_clearance                 (tofslam.sim.planner)
    fly, FlightLog                                          (tofslam.sim.flight)
    hemisphere_directions, DenseLidar                       (tofslam.sim.lidar)
"""

from tofslam.sim.app import SimResult, prepare, simulate
from tofslam.sim.config import (
    ControllerConfig,
    DisturbanceConfig,
    ImuConfig,
    LidarConfig,
    PlannerConfig,
    SimConfig,
    VehicleConfig,
)
from tofslam.sim.mission import Mission, load_mission, mission_from_arrays, parse_mission_text

__all__ = [
    "ControllerConfig",
    "DisturbanceConfig",
    "ImuConfig",
    "LidarConfig",
    "Mission",
    "PlannerConfig",
    "SimConfig",
    "SimResult",
    "VehicleConfig",
    "load_mission",
    "mission_from_arrays",
    "parse_mission_text",
    "prepare",
    "simulate",
]
