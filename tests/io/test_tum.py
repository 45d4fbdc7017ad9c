"""TUM trajectory files: exact round trip, evo interoperability, and one-line errors naming file and line."""

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tofslam.errors import TrajectoryError
from tofslam.geometry import Trajectory, quat_wxyz_from_rotation
from tofslam.io.tum import format_stamp_s, read_tum, write_tum


def _traj(n: int = 50) -> Trajectory:
    rng = np.random.default_rng(4)
    # Epoch-sized stamps with odd nanoseconds: a float64 round trip would lose the last digits.
    stamps = 1_700_000_000_123_456_789 + np.cumsum(rng.integers(1, 50_000_000, n)).astype(np.int64)
    pos = rng.normal(0.0, 3.0, (n, 3))
    quat = quat_wxyz_from_rotation(Rotation.from_rotvec(rng.normal(0.0, 1.0, (n, 3))))
    return Trajectory(stamps, pos, quat)


def test_round_trip_exact_nanoseconds(tmp_path: Path) -> None:
    traj = _traj()
    path = tmp_path / "t.tum"
    write_tum(path, traj)
    back = read_tum(path)
    np.testing.assert_array_equal(back.stamps_ns, traj.stamps_ns)
    np.testing.assert_allclose(back.positions_xyz, traj.positions_xyz, atol=1e-9)
    np.testing.assert_allclose(back.quats_wxyz, traj.quats_wxyz, atol=1e-11)
    # written under a temporary name and renamed: nothing else left in the folder
    assert [p.name for p in tmp_path.iterdir()] == ["t.tum"]


def test_stamp_formatting() -> None:
    assert format_stamp_s(1_700_000_000_000_000_001) == "1700000000.000000001"
    assert format_stamp_s(0) == "0.000000000"
    assert format_stamp_s(-1_500_000_000) == "-1.500000000"


def test_file_layout_is_tum_xyzw(tmp_path: Path) -> None:
    q = quat_wxyz_from_rotation(Rotation.from_euler("z", 90, degrees=True))
    write_tum(tmp_path / "t.tum", Trajectory(np.array([2_500_000_000]), np.array([[1.0, 2.0, 3.0]]), q[None]))
    line = [ln for ln in (tmp_path / "t.tum").read_text().splitlines() if not ln.startswith("#")][0]
    values = [float(v) for v in line.split()]
    assert line.split()[0] == "2.500000000"
    np.testing.assert_allclose(values[1:], [1, 2, 3, 0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)


def test_evo_reads_our_files(tmp_path: Path) -> None:
    from evo.tools import file_interface

    traj = _traj()
    write_tum(tmp_path / "t.tum", traj)
    evo_traj = file_interface.read_tum_trajectory_file(str(tmp_path / "t.tum"))
    np.testing.assert_allclose(evo_traj.positions_xyz, traj.positions_xyz, atol=1e-9)
    np.testing.assert_allclose(np.abs(np.sum(evo_traj.orientations_quat_wxyz * traj.quats_wxyz, axis=1)), 1.0, atol=1e-9)


def test_comments_and_blank_lines(tmp_path: Path) -> None:
    path = tmp_path / "c.tum"
    path.write_text("# t x y z qx qy qz qw\n\n1.0 0 0 0 0 0 0 1\n  # midway comment\n2.0 1 2 3 0 0 0 1\n")
    traj = read_tum(path)
    np.testing.assert_array_equal(traj.stamps_ns, [1_000_000_000, 2_000_000_000])
    np.testing.assert_allclose(traj.positions_xyz[1], [1, 2, 3])
    np.testing.assert_allclose(traj.quats_wxyz, [[1, 0, 0, 0], [1, 0, 0, 0]])


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n", "line 2: 7 columns, expected 8"),
        ("1.0 0 0 0 0 0 0 1 9\n", "line 1: 9 columns, expected 8"),
        ("1.0 0 0 0 0 0 0 1\n2.0 0 abc 0 0 0 0 1\n", "line 2: y 'abc' is not a number"),
        ("x1.0 0 0 0 0 0 0 1\n", "line 1: timestamp 'x1.0' is not a number"),
        ("1.0 0 0 nan 0 0 0 1\n", "line 1: z 'nan' is not finite"),
        ("1.0 0 0 0 0 0 0 1\n# c\n1.0 1 0 0 0 0 0 1\n", "line 3: timestamp 1.0 s not after 1.000000000 s (line 1)"),
        ("2.0 0 0 0 0 0 0 1\n1.0 1 0 0 0 0 0 1\n", "line 2: timestamp 1.0 s not after 2.000000000 s"),
        ("1.0 0 0 0 0 0 0 0\n", "line 1: zero quaternion"),
        ("", "no poses"),
        ("# only a comment\n\n", "no poses"),
    ],
)
def test_bad_files_one_line_errors(tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / "bad.tum"
    path.write_text(text)
    with pytest.raises(TrajectoryError) as exc:
        read_tum(path)
    msg = str(exc.value)
    assert expected in msg
    assert msg.startswith(str(path))
    assert "\n" not in msg


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(TrajectoryError, match="cannot read trajectory file"):
        read_tum(tmp_path / "none.tum")
