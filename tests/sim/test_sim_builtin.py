"""Built-in missions and shipped configs: they load, and the missions are safe to fly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tofslam.config import load_yaml_model
from tofslam.sim import SimConfig
from tofslam.sim.app import resolve_mission
from tofslam.sim.config import PlannerConfig
from tofslam.sim.planner import check_mission_clearance, plan_reference
from tofslam.world import list_builtin_worlds, load_world

CONFIGS = sorted((Path(__file__).resolve().parents[2] / "configs" / "sim").glob("*.yaml"))


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_shipped_configs_load(path):
    cfg = load_yaml_model(SimConfig, path)
    assert cfg.planner.max_speed_mps <= 3.0


def test_default_config_file_is_the_default():
    default = [p for p in CONFIGS if p.name == "default.yaml"][0]
    assert load_yaml_model(SimConfig, default) == SimConfig()


@pytest.mark.parametrize("name", ["thesis-a", "thesis-b"])
def test_builtin_mission_is_the_thesis_flight(name):
    assert name in list_builtin_worlds()
    world = load_world(name)
    mission = resolve_mission(SimConfig(world=name), world)
    cfg = PlannerConfig()
    ref = plan_reference(mission, cfg)
    clearance = check_mission_clearance(mission, ref, world, cfg)  # raises if unsafe
    assert clearance >= 0.45
    # about 144 s for thesis-a (section 4.2), 150-200 s for thesis-b; back to the start
    lo, hi = {"thesis-a": (135.0, 155.0), "thesis-b": (145.0, 200.0)}[name]
    assert lo <= ref.duration_s <= hi
    np.testing.assert_allclose(mission.positions_xyz[0], mission.positions_xyz[-1], atol=1e-9)
    z = mission.positions_xyz[:, 2]
    assert 1.0 <= z.min() and z.max() <= 1.4 and z.max() < world.floors[0].z_floor_m + world.floors[0].height_m
    # yaw turns: the heading sweeps through more than a full turn over the flight
    s = ref.sample(np.arange(0, ref.duration_s, 0.05))
    assert np.ptp(s.yaw) > 2 * np.pi
    assert np.linalg.norm(s.vel, axis=1).max() <= cfg.max_speed_mps
