"""Building YAML -> mesh: extents, doors and windows as real holes, columns and arcs, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tofslam.errors import ConfigError, WorldError
from tofslam.world import load_world

ONE_WALL = """\
name: one-wall
footprint_xy: [[-5, -5], [9, -5], [9, 5], [-5, 5]]
floors:
  - name: ground
    elevation_m: 0.0
    storey_height_m: 2.5
    has_slab: false
    has_ceiling: false
    walls:
      - points_xy: [[0, 0], [4, 0]]
        thickness_m: 0.2
        doors: [{at_m: 2.0, width_m: 1.0, height_m: 2.1}]
"""


def test_one_wall_bounds_and_door_is_a_hole(write_yaml) -> None:
    world = load_world(write_yaml(ONE_WALL))
    # segment extended by half its thickness at both ends; full storey height under an open top
    np.testing.assert_allclose(world.bounds, [[-0.1, -0.1, 0.0], [4.1, 0.1, 2.5]], atol=1e-12)
    assert world.floors[0].z_floor_m == 0.0 and world.floors[0].height_m == pytest.approx(2.5)
    rc = world.raycaster()
    north = np.array([[0.0, 1.0, 0.0]])
    assert np.isinf(rc.cast([2.0, -3.0, 1.0], north, 10.0))[0]  # through the door centre
    assert np.isinf(rc.cast([1.55, -3.0, 2.0], north, 10.0))[0]  # inside the door, near its jamb and head
    assert rc.cast([1.4, -3.0, 1.0], north, 10.0)[0] == pytest.approx(2.9, abs=1e-5)  # beside it: wall face
    assert rc.cast([2.0, -3.0, 2.3], north, 10.0)[0] == pytest.approx(2.9, abs=1e-5)  # above it: lintel
    assert np.isinf(rc.cast([2.0, -3.0, 2.6], north, 10.0))[0]  # above the wall


WINDOW = """\
name: window-wall
footprint_xy: [[-5, -5], [9, -5], [9, 5], [-5, 5]]
floors:
  - name: ground
    elevation_m: 0.0
    storey_height_m: 3.0
    has_slab: false
    has_ceiling: false
    walls:
      - points_xy: [[0, 0], [4, 0]]
        thickness_m: 0.25
        windows: [{at_m: 2.5, width_m: 1.2, sill_m: 0.8, head_m: 2.2}]
"""


def test_window_sill_and_head(write_yaml) -> None:
    rc = load_world(write_yaml(WINDOW)).raycaster()
    north = np.array([[0.0, 1.0, 0.0]])
    face = 2.0 - 0.125
    assert rc.cast([2.5, -2.0, 0.5], north, 10.0)[0] == pytest.approx(face, abs=1e-5)  # below the sill
    assert np.isinf(rc.cast([2.5, -2.0, 1.4], north, 10.0))[0]  # through the window
    assert np.isinf(rc.cast([2.0, -2.0, 0.85], north, 10.0))[0]  # just above the sill
    assert rc.cast([2.5, -2.0, 2.5], north, 10.0)[0] == pytest.approx(face, abs=1e-5)  # above the head
    assert rc.cast([1.8, -2.0, 1.4], north, 10.0)[0] == pytest.approx(face, abs=1e-5)  # beside the window


COLUMNS = """\
name: columns
footprint_xy: [[-10, -10], [10, -10], [10, 10], [-10, 10]]
floors:
  - name: ground
    elevation_m: 0.0
    storey_height_m: 3.0
    has_slab: false
    has_ceiling: false
    round_columns:
      - {centre_xy: [0, 0], radius_m: 1.0, facets: 8}
      - {centre_xy: [0, 6], radius_m: 0.3}
    square_columns:
      - {centre_xy: [6, 0], width_m: 0.4, depth_m: 0.8, rotation_deg: 90}
    arc_walls:
      - {centre_xy: [-6, -6], radius_m: 2.0, start_deg: 0, end_deg: 90, thickness_m: 0.2, facets: 90}
"""


def test_column_and_arc_hit_distances(write_yaml) -> None:
    rc = load_world(write_yaml(COLUMNS)).raycaster()
    west = np.array([[-1.0, 0.0, 0.0]])
    # octagon with a vertex at angle 0: a ray along -x meets that vertex at x = 1
    assert rc.cast([5.0, 0.0, 1.0], west, 10.0)[0] == pytest.approx(4.0, abs=1e-5)
    # a ray towards the centre through an edge midpoint (22.5 deg) meets r cos(pi/8)
    a = math.radians(22.5)
    d = np.array([[-math.cos(a), -math.sin(a), 0.0]])
    assert rc.cast([3 * math.cos(a), 3 * math.sin(a), 1.0], d, 10.0)[0] == pytest.approx(3 - math.cos(math.pi / 8), abs=1e-5)
    # default facets keep a round column within 5 mm of its radius
    r = rc.cast([0.0, 6.0 + 2.0, 1.0], np.array([[0.0, -1.0, 0.0]]), 10.0)[0]
    assert 2.0 - 0.3 - 1e-6 <= r <= 2.0 - 0.3 + 0.005
    # square column 0.4 x 0.8 rotated by 90 deg: 0.8 along x, 0.4 along y
    assert rc.cast([3.0, 0.0, 1.0], np.array([[1.0, 0.0, 0.0]]), 10.0)[0] == pytest.approx(3.0 - 0.4, abs=1e-5)
    assert rc.cast([6.0, 3.0, 1.0], np.array([[0.0, -1.0, 0.0]]), 10.0)[0] == pytest.approx(3.0 - 0.2, abs=1e-5)
    # arc: 90 facets of 1 deg; inner face radius 1.9; a vertex at 45 deg, a facet middle at 0.5 deg
    centre = np.array([-6.0, -6.0, 1.0])
    for deg, expected in [(45.0, 1.9), (0.5, 1.9 * math.cos(math.radians(0.5)))]:
        d = np.array([[math.cos(math.radians(deg)), math.sin(math.radians(deg)), 0.0]])
        assert rc.cast(centre, d, 10.0)[0] == pytest.approx(expected, abs=1e-5)
    # outside the arc's sweep nothing is hit; from outside, the outer face is at 2.1
    assert np.isinf(rc.cast(centre, np.array([[-1.0, 0.0, 0.0]]), 3.0))[0]
    d = np.array([[-math.cos(math.radians(45)), -math.sin(math.radians(45)), 0.0]])
    start = centre[:2] + 4.0 * np.array([math.cos(math.radians(45)), math.sin(math.radians(45))])
    assert rc.cast([*start, 1.0], d, 10.0)[0] == pytest.approx(4.0 - 2.1, abs=1e-5)


def test_stairs_step_heights_and_stacked_floors(write_yaml) -> None:
    text = """\
    name: stairs
    footprint_xy: [[0, 0], [6, 0], [6, 4], [0, 4]]
    floors:
      - name: ground
        elevation_m: 0.0
        storey_height_m: 3.0
        walls: [{points_xy: [[0.1, 0.1], [5.9, 0.1], [5.9, 3.9], [0.1, 3.9]], closed: true, thickness_m: 0.2}]
        stairs: [{start_xy: [1.0, 2.0], direction_deg: 0, width_m: 1.0, steps: 10, rise_m: 0.3, run_m: 0.3}]
      - name: first
        elevation_m: 3.0
        storey_height_m: 2.5
        slab_thickness_m: 0.25
        has_ceiling: false
        slab_holes_xy: [[[1.0, 1.5], [4.0, 1.5], [4.0, 2.5], [1.0, 2.5]]]
    """
    world = load_world(write_yaml(text))
    assert [(f.name, f.z_floor_m, f.height_m) for f in world.floors] == [("ground", 0.0, 2.75), ("first", 3.0, 2.5)]
    rc = world.raycaster()
    down = np.array([[0.0, 0.0, -1.0]])
    for k in range(10):  # step k spans x 1.0 + 0.3 k .. 1.0 + 0.3 (k+1), top 0.3 (k+1); under the hole
        x = 1.0 + 0.3 * k + 0.15
        assert rc.cast([x, 2.0, 5.0], down, 6.0)[0] == pytest.approx(5.0 - 0.3 * (k + 1), abs=1e-5)
    assert rc.cast([5.0, 2.0, 2.7], down, 5.0)[0] == pytest.approx(2.7, abs=1e-5)  # floor beside the flight
    up = np.array([[0.0, 0.0, 1.0]])
    assert rc.cast([5.0, 2.0, 1.0], up, 5.0)[0] == pytest.approx(1.75, abs=1e-5)  # first floor's slab underside
    assert np.isinf(rc.cast([2.0, 2.0, 2.0], up, 5.0))[0]  # through the stairwell, open top
    assert world.is_free([[2.0, 2.0, 2.9]])[0] and not world.is_free([[5.0, 2.0, 2.9]])[0]


def test_yaml_errors_name_key_and_line(write_yaml) -> None:
    bad_key = ONE_WALL.replace("thickness_m: 0.2", "thicknes_m: 0.2")
    with pytest.raises(ConfigError) as exc:
        load_world(write_yaml(bad_key, "a.yaml"))
    msg = str(exc.value)
    assert "floors.0.walls.0.thicknes_m" in msg and "line 11" in msg and "unknown key" in msg and "\n" not in msg

    bad_value = ONE_WALL.replace("width_m: 1.0", "width_m: -1.0")
    with pytest.raises(ConfigError) as exc:
        load_world(write_yaml(bad_value, "b.yaml"))
    assert "floors.0.walls.0.doors.0.width_m" in str(exc.value) and "line 12" in str(exc.value)

    with pytest.raises(ConfigError) as exc:
        load_world(write_yaml("name: x\nfloors: [\n", "c.yaml"))
    assert "malformed YAML" in str(exc.value) and "line" in str(exc.value)


def test_geometry_errors_name_key_and_line(write_yaml) -> None:
    outside = ONE_WALL.replace("at_m: 2.0", "at_m: 3.8")
    with pytest.raises(WorldError) as exc:
        load_world(write_yaml(outside, "a.yaml"))
    msg = str(exc.value)
    assert "floors.0.walls.0.doors.0.at_m" in msg and "line 12" in msg and "segment" in msg

    too_tall = ONE_WALL.replace("height_m: 2.1", "height_m: 2.7")
    with pytest.raises(WorldError) as exc:
        load_world(write_yaml(too_tall, "b.yaml"))
    assert "above the wall height" in str(exc.value) and "floors.0.walls.0.doors.0" in str(exc.value)

    overlap = ONE_WALL.replace("doors: [{at_m: 2.0, width_m: 1.0, height_m: 2.1}]", "doors: [{at_m: 1.0}, {at_m: 1.5}]")
    with pytest.raises(WorldError) as exc:
        load_world(write_yaml(overlap, "c.yaml"))
    assert "overlaps" in str(exc.value) and "doors.1" in str(exc.value)

    gap = ONE_WALL + "  - {name: up, elevation_m: 3.0}\n"
    with pytest.raises(WorldError) as exc:
        load_world(write_yaml(gap, "d.yaml"))
    assert "key 'floors.1.elevation_m' (line 13): elevation 3 m, expected 2.5 m" in str(exc.value)

    no_ceiling = ONE_WALL + "  - {name: up, elevation_m: 2.5}\n"
    with pytest.raises(WorldError) as exc:
        load_world(write_yaml(no_ceiling, "e.yaml"))
    assert "key 'floors.0.has_ceiling' (line 8): false, but floor 'up'" in str(exc.value)


def test_extruded_prisms_are_closed_and_face_outwards() -> None:
    import trimesh
    from shapely.geometry import Polygon

    from tofslam.world.compile import extrude

    # an L-shaped outline with a square hole, given clockwise to check the orientation fix
    outline = Polygon([(0, 0), (0, 3), (1, 3), (1, 1), (4, 1), (4, 0)][::-1], [[(0.2, 0.2), (0.6, 0.2), (0.6, 0.6), (0.2, 0.6)]])
    v, f = extrude(outline, 0.5, 2.0)
    mesh = trimesh.Trimesh(v, f, process=True)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume == pytest.approx(outline.area * 1.5, rel=1e-12)  # positive: normals point out


def test_every_thesis_solid_is_a_closed_outward_prism() -> None:
    import trimesh

    from tofslam.world.compile import extrude

    world = load_world("thesis-a")
    for solid in world.building.solids:
        v, f = extrude(solid.outline, solid.z_min_m, solid.z_max_m)
        mesh = trimesh.Trimesh(v, f, process=True)
        assert mesh.is_watertight, solid.key
        assert mesh.volume == pytest.approx(solid.outline.area * (solid.z_max_m - solid.z_min_m), rel=1e-9), solid.key
