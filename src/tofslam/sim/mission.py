"""Waypoint missions: the CSV format and its parser.

A mission file has one waypoint per line: ``x, y, z`` in metres (map frame), then optionally
``yaw_deg`` (heading to reach at this waypoint; taken literally, so 0 -> 360 is a full turn
counter-clockwise) and ``speed_mps`` (speed limit of the segment that starts at this waypoint).
A header row naming the columns (``x,y,z,yaw_deg,speed_mps``, any order, optional columns may be
left out) is allowed; blank lines and lines starting with ``#`` are ignored; an empty optional
field means "not given". A missing yaw keeps the previous waypoint's (the first defaults to 0);
a missing speed uses the planner's ``max_speed_mps``. A waypoint that repeats the previous one's
position is a stop: the vehicle comes to rest there and turns on the spot to the new yaw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tofslam.errors import MissionError
from tofslam.sim.config import MAX_ALLOWED_SPEED_MPS

COLUMNS = ("x", "y", "z", "yaw_deg", "speed_mps")
_REQUIRED = ("x", "y", "z")
#: Two waypoints closer than this are the same point (a stop).
SAME_POINT_M = 1e-6


@dataclass(frozen=True)
class Mission:
    """Waypoints of a mission.

    Attributes:
        positions_xyz: (N, 3) float64, metres, map frame.
        yaw_deg: (N,) float64, heading to reach at each waypoint (unwrapped, degrees).
        speed_mps: (N,) float64, speed limit of the segment starting at each waypoint, NaN =
            the planner default.
        lines: (N,) int, the line number of each waypoint in its file (1-based; 0 if built in code).
        source: file name (or a description) used in error messages.
    """

    positions_xyz: np.ndarray
    yaw_deg: np.ndarray
    speed_mps: np.ndarray
    lines: np.ndarray
    source: str

    def __len__(self) -> int:
        return len(self.positions_xyz)

    def describe(self, i: int) -> str:
        """'waypoint 3 (x, y, z) [line 5]' for error messages (1-based numbering)."""
        x, y, z = self.positions_xyz[i]
        line = f", line {int(self.lines[i])}" if self.lines[i] else ""
        return f"waypoint {i + 1} ({x:.2f}, {y:.2f}, {z:.2f}{line})"

    def to_csv(self) -> str:
        """The mission as CSV text with a header (what was flown, written beside the bag)."""
        rows = ["x,y,z,yaw_deg,speed_mps"]
        for p, yaw, v in zip(self.positions_xyz, self.yaw_deg, self.speed_mps, strict=True):
            speed = "" if math.isnan(v) else f"{v:.6g}"
            rows.append(f"{p[0]:.6g},{p[1]:.6g},{p[2]:.6g},{yaw:.6g},{speed}")
        return "\n".join(rows) + "\n"


def mission_from_arrays(
    positions_xyz: np.ndarray,
    yaw_deg: np.ndarray | None = None,
    speed_mps: np.ndarray | None = None,
    source: str = "mission",
) -> Mission:
    """A mission built in code (tests, notebooks); same checks as a file."""
    pos = np.asarray(positions_xyz, dtype=np.float64).reshape(-1, 3)
    n = len(pos)
    yaw = np.zeros(n) if yaw_deg is None else np.asarray(yaw_deg, dtype=np.float64).reshape(n)
    speed = np.full(n, np.nan) if speed_mps is None else np.asarray(speed_mps, dtype=np.float64).reshape(n)
    mission = Mission(pos, yaw, speed, np.zeros(n, dtype=int), source)
    _check(mission)
    return mission


def parse_mission_text(text: str, source: str) -> Mission:
    """Parse mission CSV text (see the module docstring for the format).

    Raises:
        MissionError: malformed row (naming the line), bad header, too few waypoints, speed out
            of range.
    """
    columns: tuple[str, ...] | None = None
    rows: list[tuple[int, dict[str, float]]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in line.split(",")]
        if columns is None and not rows and _looks_like_header(fields):
            columns = _parse_header(fields, source, lineno)
            continue
        cols = columns if columns is not None else COLUMNS[: len(fields)]
        bad_count = len(fields) != len(cols) if columns is not None else not 3 <= len(fields) <= 5
        if bad_count:
            if columns is not None:
                want = f"{len(cols)} fields ({', '.join(cols)})"
            else:
                want = "3 to 5 fields (x, y, z[, yaw_deg[, speed_mps]])"
            raise MissionError(f"{source} line {lineno}: expected {want}, got {len(fields)}: '{line}'")
        values: dict[str, float] = {}
        for name, field in zip(cols, fields, strict=True):
            if field == "" and name not in _REQUIRED:
                continue
            try:
                value = float(field)
            except ValueError:
                raise MissionError(f"{source} line {lineno}: {name} '{field}' is not a number") from None
            if not math.isfinite(value):
                raise MissionError(f"{source} line {lineno}: {name} '{field}' is not a finite number")
            values[name] = value
        rows.append((lineno, values))
    if len(rows) < 2:
        raise MissionError(f"{source}: a mission needs at least 2 waypoints, found {len(rows)}")
    n = len(rows)
    pos = np.array([[v["x"], v["y"], v["z"]] for _, v in rows])
    yaw = np.empty(n)
    prev = 0.0
    for i, (_, v) in enumerate(rows):
        prev = v.get("yaw_deg", prev)
        yaw[i] = prev
    speed = np.array([v.get("speed_mps", np.nan) for _, v in rows])
    mission = Mission(pos, yaw, speed, np.array([ln for ln, _ in rows]), source)
    _check(mission)
    return mission


def load_mission(path: Path) -> Mission:
    """Read a mission CSV file.

    Raises:
        MissionError: unreadable file or malformed content (naming the line).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # Excel writes a byte-order mark
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else "not UTF-8 text"
        raise MissionError(f"{path}: cannot read mission file ({reason})") from None
    return parse_mission_text(text, str(path))


def _looks_like_header(fields: list[str]) -> bool:
    def is_number(s: str) -> bool:
        try:
            float(s)
        except ValueError:
            return False
        return True

    return any(f and not is_number(f) for f in fields) and all(not is_number(f) for f in fields if f)


def _parse_header(fields: list[str], source: str, lineno: int) -> tuple[str, ...]:
    names = tuple(f.lower() for f in fields)
    unknown = [n for n in names if n not in COLUMNS]
    if unknown:
        raise MissionError(
            f"{source} line {lineno}: unknown column '{unknown[0]}' in header (expected {', '.join(COLUMNS)})"
        )
    if len(set(names)) != len(names):
        raise MissionError(f"{source} line {lineno}: repeated column in header '{','.join(fields)}'")
    missing = [c for c in _REQUIRED if c not in names]
    if missing:
        raise MissionError(f"{source} line {lineno}: header lacks required column '{missing[0]}'")
    return names


def _check(mission: Mission) -> None:
    if len(mission) < 2:
        raise MissionError(f"{mission.source}: a mission needs at least 2 waypoints, found {len(mission)}")
    if not np.all(np.isfinite(mission.positions_xyz)) or not np.all(np.isfinite(mission.yaw_deg)):
        raise MissionError(f"{mission.source}: waypoint coordinates and yaws must be finite numbers")
    for i, v in enumerate(mission.speed_mps):
        if math.isnan(v):
            continue
        if not 0.0 < v <= MAX_ALLOWED_SPEED_MPS:
            raise MissionError(
                f"{mission.source}: {mission.describe(i)}: speed_mps {v:g} outside (0, {MAX_ALLOWED_SPEED_MPS:g}] m/s"
            )
    steps = np.linalg.norm(np.diff(mission.positions_xyz, axis=0), axis=1)
    for i in range(1, len(steps)):
        if steps[i - 1] < SAME_POINT_M and steps[i] < SAME_POINT_M:
            raise MissionError(
                f"{mission.source}: {mission.describe(i + 1)} repeats the same position three times in a row "
                "(one repeat is a stop-and-turn; merge the turns into one waypoint)"
            )
    if steps[0] < SAME_POINT_M and len(mission) == 2:
        raise MissionError(f"{mission.source}: the mission's two waypoints are the same point; nothing to fly")
