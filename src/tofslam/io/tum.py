"""TUM trajectory files (``t x y z qx qy qz qw``), the format evo and most SLAM tools read.

One pose per line, whitespace-separated: time in seconds, position in metres, orientation as a
unit quaternion in ``x y z w`` order (the TUM RGB-D convention; the code uses ``wxyz`` and
converts here, at the file boundary). Lines starting with ``#`` and blank lines are ignored.

Timestamps are parsed as decimals, not floats, so a stamp written with nanosecond precision
reads back to the same integer nanosecond (a float64 holds only ~16 digits, and epoch seconds
with nine decimals need 19).
"""

from __future__ import annotations

from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from tofslam.config import atomic_write_text
from tofslam.errors import TrajectoryError
from tofslam.geometry import Trajectory, wxyz_to_xyzw, xyzw_to_wxyz

TUM_COLUMNS = ("t", "x", "y", "z", "qx", "qy", "qz", "qw")

_NS_PER_S = Decimal(1_000_000_000)


def parse_stamp_ns(token: str, path: Path, line_no: int) -> int:
    """Seconds as text -> integer nanoseconds, exactly (rounded half-even below 1 ns)."""
    try:
        value = Decimal(token)
    except InvalidOperation:
        raise TrajectoryError(f"{path}: line {line_no}: timestamp '{token}' is not a number") from None
    if not value.is_finite():
        raise TrajectoryError(f"{path}: line {line_no}: timestamp '{token}' is not finite")
    return int((value * _NS_PER_S).to_integral_value())


def read_tum(path: Path) -> Trajectory:
    """Read a TUM trajectory file.

    Args:
        path: text file, one pose per line ``t x y z qx qy qz qw`` (t in seconds).

    Returns:
        Trajectory with int64 nanosecond stamps, (N, 3) positions, (N, 4) wxyz quaternions.

    Raises:
        TrajectoryError: unreadable file, a line without 8 columns, a non-numeric or non-finite
            value, timestamps not strictly increasing, a zero quaternion, or no poses at all;
            the message names the file and the line.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise TrajectoryError(f"{path}: cannot read trajectory file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise TrajectoryError(f"{path}: not a text file (expected TUM lines 't x y z qx qy qz qw')") from None

    stamps: list[int] = []
    values: list[list[float]] = []
    line_nos: list[int] = []
    for line_no, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        tokens = line.split()
        if len(tokens) != len(TUM_COLUMNS):
            raise TrajectoryError(
                f"{path}: line {line_no}: {len(tokens)} columns, expected 8 ('t x y z qx qy qz qw')"
            )
        stamp = parse_stamp_ns(tokens[0], path, line_no)
        row = []
        for name, token in zip(TUM_COLUMNS[1:], tokens[1:]):
            try:
                v = float(token)
            except ValueError:
                raise TrajectoryError(f"{path}: line {line_no}: {name} '{token}' is not a number") from None
            if not np.isfinite(v):
                raise TrajectoryError(f"{path}: line {line_no}: {name} '{token}' is not finite")
            row.append(v)
        if stamps and stamp <= stamps[-1]:
            raise TrajectoryError(
                f"{path}: line {line_no}: timestamp {tokens[0]} s not after {format_stamp_s(stamps[-1])} s "
                f"(line {line_nos[-1]}); timestamps must increase"
            )
        quat = row[3:]
        if np.linalg.norm(quat) < 1e-9:
            raise TrajectoryError(f"{path}: line {line_no}: zero quaternion (qx qy qz qw all 0)")
        stamps.append(stamp)
        values.append(row)
        line_nos.append(line_no)

    if not stamps:
        raise TrajectoryError(f"{path}: no poses (empty file or only comments); expected lines 't x y z qx qy qz qw'")
    arr = np.asarray(values, dtype=np.float64)
    return Trajectory(np.asarray(stamps, dtype=np.int64), arr[:, :3], xyzw_to_wxyz(arr[:, 3:]))


def format_stamp_s(stamp_ns: int) -> str:
    """Integer nanoseconds -> seconds with exactly nine decimals, no float rounding."""
    stamp_ns = int(stamp_ns)
    sign = "-" if stamp_ns < 0 else ""
    seconds, nanos = divmod(abs(stamp_ns), 1_000_000_000)
    return f"{sign}{seconds}.{nanos:09d}"


def write_tum(path: Path, traj: Trajectory) -> None:
    """Write a trajectory as a TUM file, atomically (temporary name, then rename).

    Args:
        path: output file.
        traj: the poses; stamps are written in seconds with nanosecond precision, positions
            to 1e-9 m, quaternions as ``qx qy qz qw``.
    """
    quats_xyzw = wxyz_to_xyzw(traj.quats_wxyz)
    lines = ["# t x y z qx qy qz qw"]
    for stamp, p, q in zip(traj.stamps_ns, traj.positions_xyz, quats_xyzw):
        lines.append(
            f"{format_stamp_s(stamp)} {p[0]:.9f} {p[1]:.9f} {p[2]:.9f} {q[0]:.12f} {q[1]:.12f} {q[2]:.12f} {q[3]:.12f}"
        )
    atomic_write_text(Path(path), "\n".join(lines) + "\n")


__all__ = ["TUM_COLUMNS", "format_stamp_s", "read_tum", "write_tum"]
