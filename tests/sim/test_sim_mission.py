"""Mission CSV parsing: formats accepted, and malformed input named by line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tofslam.errors import MissionError
from tofslam.sim.mission import load_mission, parse_mission_text


def test_plain_rows_with_optional_columns_and_yaw_carry_over():
    m = parse_mission_text("1, 2, 1.2\n3,2,1.2,90\n# comment\n\n3,3,1,,0.5\n", "m.csv")
    np.testing.assert_array_equal(m.positions_xyz, [[1, 2, 1.2], [3, 2, 1.2], [3, 3, 1.0]])
    # a missing yaw keeps the previous waypoint's; the first defaults to 0
    np.testing.assert_array_equal(m.yaw_deg, [0.0, 90.0, 90.0])
    assert math.isnan(m.speed_mps[0]) and math.isnan(m.speed_mps[1]) and m.speed_mps[2] == 0.5
    np.testing.assert_array_equal(m.lines, [1, 2, 5])


def test_header_defines_column_order():
    m = parse_mission_text("yaw_deg,z,x,y\n45,1.0,2,3\n-45,1.1,4,3\n", "m.csv")
    np.testing.assert_array_equal(m.positions_xyz, [[2, 3, 1.0], [4, 3, 1.1]])
    np.testing.assert_array_equal(m.yaw_deg, [45, -45])


def test_csv_round_trip(tmp_path):
    m = parse_mission_text("x,y,z,yaw_deg,speed_mps\n1,2,1.2,10,\n3,2,1.2,20,0.8\n", "m.csv")
    path = tmp_path / "again.csv"
    path.write_text(m.to_csv())
    again = load_mission(path)
    np.testing.assert_array_equal(again.positions_xyz, m.positions_xyz)
    np.testing.assert_array_equal(again.yaw_deg, m.yaw_deg)
    np.testing.assert_array_equal(np.isnan(again.speed_mps), np.isnan(m.speed_mps))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("1,2,1\n1,2\n", "line 2: expected 3 to 5 fields"),
        ("1,2,1\n1,2,abc\n", "line 2: z 'abc' is not a number"),
        ("x,y,z\n1,2,1\n1,2,1,5\n", "line 3: expected 3 fields"),
        ("x,y,height\n1,2,1\n", "line 1: unknown column 'height'"),
        ("x,y,yaw_deg\n1,2,1\n", "line 1: header lacks required column 'z'"),
        ("1,2,1\n", "at least 2 waypoints, found 1"),
        ("1,2,1\n3,2,1,0,3.5\n", "speed_mps 3.5 outside (0, 3]"),
        ("1,2,1\n3,2,nan\n", "not a finite number"),
    ],
)
def test_malformed_rows_name_the_line(text, expected):
    with pytest.raises(MissionError) as err:
        parse_mission_text(text, "bad.csv")
    msg = str(err.value)
    assert "bad.csv" in msg and expected in msg and "\n" not in msg


def test_unreadable_file(tmp_path):
    with pytest.raises(MissionError, match="cannot read mission file"):
        load_mission(tmp_path / "missing.csv")


def test_csv_with_byte_order_mark_reads(tmp_path) -> None:
    """Excel's "CSV UTF-8" starts with a BOM; the header must still be recognised."""
    p = tmp_path / "wp.csv"
    p.write_bytes("x,y,z,yaw_deg\n1,2,1.2,90\n3,2,1.2,0\n".encode("utf-8-sig"))
    mission = load_mission(p)
    assert len(mission) == 2
    np.testing.assert_allclose(mission.positions_xyz[1], [3.0, 2.0, 1.2])
