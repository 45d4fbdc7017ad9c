"""Output folders appear whole or not at all."""

from pathlib import Path

import pytest

from tofslam.errors import OutputExistsError
from tofslam.io.output import staged_output_dir


def test_success_renames_into_place(tmp_path: Path) -> None:
    out = tmp_path / "run"
    with staged_output_dir(out) as tmp:
        assert tmp != out and tmp.parent == tmp_path
        (tmp / "a.txt").write_text("x")
        assert not out.exists()
    assert (out / "a.txt").read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_failure_leaves_nothing(tmp_path: Path) -> None:
    out = tmp_path / "run"
    with pytest.raises(RuntimeError):
        with staged_output_dir(out) as tmp:
            (tmp / "a.txt").write_text("x")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_existing_refused_unless_force(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "old.txt").write_text("old")
    with pytest.raises(OutputExistsError, match="--force"):
        with staged_output_dir(out):
            pass
    with staged_output_dir(out, force=True) as tmp:
        (tmp / "new.txt").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == ["new.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_outputs_get_plain_permissions(tmp_path: Path) -> None:
    import os
    import stat

    from tofslam.config import atomic_write_text
    from tofslam.io.output import default_mode

    old = os.umask(0o022)
    try:
        assert default_mode(directory=True) == 0o755 and default_mode(directory=False) == 0o644
    finally:
        os.umask(old)
    out = tmp_path / "run"
    with staged_output_dir(out) as tmp:
        atomic_write_text(tmp / "a.txt", "x")
    assert stat.S_IMODE(os.stat(out).st_mode) == default_mode(directory=True)
    assert stat.S_IMODE(os.stat(out / "a.txt").st_mode) == default_mode(directory=False)


def test_suffix_checked(tmp_path: Path) -> None:
    from tofslam.errors import ConfigError
    from tofslam.io.output import check_output_path

    with pytest.raises(ConfigError, match=r"plan\.jpg: expected a \.png file name"):
        check_output_path(tmp_path / "plan.jpg", force=False, suffix=".png")
    check_output_path(tmp_path / "plan.PNG", force=False, suffix=".png")
