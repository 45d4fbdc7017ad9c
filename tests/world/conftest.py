"""Shared fixtures of the world tests: tiny buildings written as YAML text."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

BOX_ROOM = """\
name: box-room
footprint_xy: [[0, 0], [4, 0], [4, 4], [0, 4]]
floors:
  - name: ground
    elevation_m: 0.0
    storey_height_m: 3.0
    slab_thickness_m: 0.2
    has_ceiling: true
    walls:
      - {points_xy: [[0.1, 0.1], [3.9, 0.1], [3.9, 3.9], [0.1, 3.9]], closed: true, thickness_m: 0.2}
"""
# inner faces at x, y = 0.2 and 3.8; floor surface z = 0, ceiling underside z = 2.8


def write(tmp_path: Path, text: str, name: str = "building.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture
def box_room(tmp_path: Path) -> Path:
    return write(tmp_path, BOX_ROOM, "box-room.yaml")


@pytest.fixture
def write_yaml(tmp_path: Path):
    """write_yaml(text, name="building.yaml") -> path of the dedented text in tmp_path."""

    def _write(text: str, name: str = "building.yaml") -> Path:
        return write(tmp_path, text, name)

    return _write
