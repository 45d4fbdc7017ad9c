"""Fixtures of the flight tests: a closed-form box room with one square column.

Room: the air x 0..6, y 0..4, z 0..2.5 m (walls, floor and ceiling face inwards), column
x 4.3..4.7, y 1.8..2.2, full height. Distances to planes are exact, so rays have known ranges.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from tofslam.sim.config import SimConfig
from tofslam.world import Floor, World

ROOM_MIN = np.array([0.0, 0.0, 0.0])
ROOM_MAX = np.array([6.0, 4.0, 2.5])
COLUMN_MIN = np.array([4.3, 1.8, 0.0])
COLUMN_MAX = np.array([4.7, 2.2, 2.5])


def room_mesh() -> trimesh.Trimesh:
    room = trimesh.creation.box(bounds=np.stack([ROOM_MIN, ROOM_MAX]))
    room.invert()  # normals into the air: the room is seen from inside
    column = trimesh.creation.box(bounds=np.stack([COLUMN_MIN, COLUMN_MAX]))
    return trimesh.util.concatenate([room, column])


@pytest.fixture(scope="session")
def room_world() -> World:
    mesh = room_mesh()
    return World("room", np.asarray(mesh.vertices), np.asarray(mesh.faces), [Floor("mesh", 0.0, 2.5)], "test:room")


@pytest.fixture(scope="session")
def room_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("room") / "room.ply"
    room_mesh().export(path)
    return path


def write_csv(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture()
def quick_config() -> SimConfig:
    """Short holds so a test flight lasts a few seconds."""
    return SimConfig(world="room", planner=dict(hold_start_s=0.5, hold_end_s=0.5))
