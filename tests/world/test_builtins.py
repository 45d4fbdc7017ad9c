"""The built-in buildings keep what their YAML header comments promise the mission writer."""

from __future__ import annotations

import re

import numpy as np
import pytest

from tofslam.world import load_world
from tofslam.world.world import WORLDS_DIR


def header_route(name: str) -> np.ndarray:
    """The 'Checked route' waypoints (x, y) listed in the YAML header comment."""
    text = (WORLDS_DIR / f"{name}.yaml").read_text()
    block = text.split("Checked route", 1)[1].split("\nname:", 1)[0]
    body = block.split("\n", 2)[2]  # skip the two lines describing the route
    pairs = re.findall(r"\(([-\d.]+),([-\d.]+)\)", body)
    return np.array(pairs, dtype=float)


def header_doors(name: str) -> np.ndarray:
    text = (WORLDS_DIR / f"{name}.yaml").read_text()
    block = text.split("# Doors", 1)[1].split("# A flight", 1)[0]
    return np.array(re.findall(r"\(([-\d.]+), ([-\d.]+)\)", block), dtype=float)


def sample_legs(xy: np.ndarray, step_m: float = 0.02) -> np.ndarray:
    legs = [a + (b - a) * np.linspace(0, 1, max(2, int(np.linalg.norm(b - a) / step_m)))[:, None] for a, b in zip(xy[:-1], xy[1:])]
    return np.concatenate(legs)


@pytest.mark.parametrize("name", ["thesis-a", "thesis-b"])
def test_checked_route_keeps_half_a_metre_from_every_surface(name: str) -> None:
    world = load_world(name)
    route = header_route(name)
    assert len(route) > 20 and np.allclose(route[0], route[-1])  # back to the start
    xy = sample_legs(route)
    for z in (1.0, 1.2, 1.4):
        pts = np.column_stack([xy, np.full(len(xy), z)])
        assert world.is_free(pts).all()
        assert world.clearance_m(pts).min() >= 0.5


@pytest.mark.parametrize("name", ["thesis-a", "thesis-b"])
def test_listed_doors_are_open(name: str) -> None:
    world = load_world(name)
    doors = header_doors(name)
    assert len(doors) >= 9
    pts = np.column_stack([doors, np.full(len(doors), 1.2)])
    assert world.is_free(pts).all()
    np.testing.assert_allclose(world.clearance_m(pts), 0.6, atol=1e-9)  # 1.2 m doors, jambs nearest
