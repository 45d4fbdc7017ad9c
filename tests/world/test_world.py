"""World loading, free space, clearance, export round trip and error messages."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tofslam.errors import WorldError
from tofslam.world import list_builtin_worlds, load_world
from tofslam.world.distance import dist_point_triangles

# points in the box room of conftest (inner faces 0.2 / 3.8, floor 0, ceiling underside 2.8)
INSIDE = np.array([[2.0, 2.0, 1.4], [1.0, 2.0, 1.0], [0.5, 3.0, 0.3], [3.5, 3.5, 2.5]])
INSIDE_CLEARANCE = [1.4, 0.8, 0.3, 0.3]
NOT_FREE = np.array(
    [
        [0.1, 2.0, 1.0],  # inside the west wall
        [5.0, 2.0, 1.0],  # outside the building
        [2.0, 2.0, 2.9],  # inside the ceiling slab
        [2.0, 2.0, -0.1],  # inside the floor slab
        [2.0, 2.0, 3.5],  # above the roof
    ]
)


def test_box_room_clearance_and_free_space_closed_form(box_room: Path) -> None:
    world = load_world(box_room)
    assert world.name == "box-room" and world.builtin_mission is None
    np.testing.assert_allclose(world.clearance_m(INSIDE), INSIDE_CLEARANCE, atol=1e-9)
    assert world.is_free(INSIDE).all()
    assert not world.is_free(NOT_FREE).any()
    # a point in the wall is 0.1 from both of its faces; one outside is 1 m from the outer face
    np.testing.assert_allclose(world.clearance_m(NOT_FREE[:2]), [0.1, 1.0], atol=1e-9)


def test_bare_mesh_free_space_by_rays_matches_the_building(box_room: Path, tmp_path: Path) -> None:
    building = load_world(box_room)
    path = tmp_path / "room.ply"
    building.export(path)
    mesh = load_world(path)
    assert mesh.building is None and mesh.name == "room"
    assert [(f.z_floor_m, f.height_m) for f in mesh.floors] == [(pytest.approx(-0.2), pytest.approx(3.2))]
    points = np.concatenate([INSIDE, NOT_FREE])
    np.testing.assert_array_equal(mesh.is_free(points), building.is_free(points))
    np.testing.assert_allclose(mesh.clearance_m(INSIDE), INSIDE_CLEARANCE, atol=1e-6)  # PLY stores float32


def test_clearance_is_exact_against_brute_force() -> None:
    world = load_world("thesis-b")
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-1, 18, 400), rng.uniform(-1, 17, 400), rng.uniform(-0.5, 3.5, 400)])
    brute = dist_point_triangles(pts, world.vertices[world.faces])
    np.testing.assert_allclose(world.clearance_m(pts), brute, atol=1e-12)


def test_point_triangle_distance_regions() -> None:
    tri = np.array([[[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]]])
    pts = np.array([[0.5, 0.5, 3.0], [-1.0, -1.0, 0.0], [3.0, 0.0, 1.0], [1.0, -2.0, 0.0], [2.0, 2.0, 0.0]])
    expected = [3.0, np.sqrt(2.0), np.sqrt(2.0), 2.0, np.sqrt(2.0)]
    np.testing.assert_allclose(dist_point_triangles(pts, tri), expected, atol=1e-12)


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply"])
def test_export_round_trip(tmp_path: Path, suffix: str) -> None:
    world = load_world("thesis-a")
    out = tmp_path / f"thesis-a{suffix}"
    world.export(out)
    again = load_world(out)
    assert len(again.faces) == len(world.faces)
    np.testing.assert_allclose(again.bounds, world.bounds, atol=1e-5)
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind
    d = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(again.raycaster().cast([5.0, 3.9, 1.2], d, 10.0), world.raycaster().cast([5.0, 3.9, 1.2], d, 10.0), atol=1e-5)


def test_export_rejects_unknown_suffix(tmp_path: Path) -> None:
    with pytest.raises(WorldError, match=r"unsupported mesh format '\.dae'"):
        load_world("thesis-b").export(tmp_path / "x.dae")


def test_builtins_load_with_floors_and_missions() -> None:
    assert list_builtin_worlds() == ["thesis-a", "thesis-b"]
    a = load_world("thesis-a")
    assert [f.name for f in a.floors] == ["ground", "first"] and a.floors[1].z_floor_m == 3.0
    assert a.source == "builtin:thesis-a"
    expected = Path(__file__).resolve().parents[2] / "src/tofslam/data/missions/thesis-a.csv"
    assert a.builtin_mission == (expected if expected.is_file() else None)
    # thesis-a: the big room's three windows are open at flight height on the ground floor only
    east = np.array([[1.0, 0.0, 0.0]])
    for y in (6.0, 7.8, 9.6):
        assert np.isinf(a.raycaster().cast([13.5, y, 1.2], east, 10.0))[0]
        assert a.raycaster().cast([13.5, y, 4.2], east, 10.0)[0] == pytest.approx(15.9 - 13.5, abs=1e-5)
    b = load_world("thesis-b")
    assert b.bounds[1, 0] - b.bounds[0, 0] > 11.0  # the big open room is far wider than 5.5 m


def test_unknown_name_lists_builtins() -> None:
    with pytest.raises(WorldError) as exc:
        load_world("thesis-c")
    assert "unknown world 'thesis-c'" in str(exc.value) and "thesis-a, thesis-b" in str(exc.value)


def test_missing_file_and_bad_meshes(tmp_path: Path) -> None:
    with pytest.raises(WorldError, match="world file not found"):
        load_world(tmp_path / "nothere.obj")
    garbage = tmp_path / "garbage.ply"
    garbage.write_bytes(b"this is not a ply file\x00\x01\x02")
    with pytest.raises(WorldError, match=r"garbage\.ply: cannot load mesh"):
        load_world(garbage)
    points_only = tmp_path / "points.obj"
    points_only.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    with pytest.raises(WorldError, match=r"points\.obj: mesh has no triangles"):
        load_world(points_only)
    other = tmp_path / "world.txt"
    other.write_text("x")
    with pytest.raises(WorldError, match="unsupported world file type '.txt'"):
        load_world(other)
