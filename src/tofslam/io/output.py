"""Output folders that appear whole or not at all.

Every stage writes its results into a temporary sibling folder and renames it into place at the
end, so an interrupted or failed run never leaves a half-written recording or run folder.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from tofslam.errors import OutputExistsError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def default_mode(directory: bool) -> int:
    """Permission bits a plainly created file or folder would get (mkstemp/mkdtemp use 0600/0700)."""
    return (0o777 if directory else 0o666) & ~_umask()


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary file name beside ``path`` (same suffix); rename it to ``path`` on success.

    For writers that want a file name (matplotlib's savefig, trimesh's export). On an exception
    the temporary file is removed and ``path`` is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix or ".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, default_mode(directory=False))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write bytes under a temporary name and rename them into place."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def save_figure(fig, path: Path, **savefig_kwargs) -> Path:
    """Write a matplotlib figure as a PNG atomically; close it if pyplot manages it.

    A bare ``matplotlib.figure.Figure`` (safe off the main thread) needs no closing, and pyplot
    is not imported for it.
    """
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", **savefig_kwargs)
    finally:
        if getattr(fig.canvas, "manager", None) is not None:
            import matplotlib.pyplot as plt

            plt.close(fig)
    return Path(path)


def check_output_path(out: Path, force: bool, suffix: str | None = None) -> None:
    """Refuse an existing output path unless ``force``, and one without the expected ``suffix``.

    Raises:
        OutputExistsError: ``out`` exists and not ``force``.
        ConfigError: ``suffix`` given (e.g. ".png") and ``out`` does not end with it.
    """
    out = Path(out)
    if suffix is not None and out.suffix.lower() != suffix:
        from tofslam.errors import ConfigError

        raise ConfigError(f"{out}: expected a {suffix} file name (this command writes {suffix[1:].upper()} only)")
    if out.exists() and not force:
        raise OutputExistsError(f"{out}: output path exists (use --force to replace it)")


@contextlib.contextmanager
def staged_output_dir(out: Path, force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder beside ``out``; on success it replaces ``out`` atomically.

    On any exception the temporary folder is removed and ``out`` is left untouched.

    Raises:
        OutputExistsError: ``out`` exists and ``force`` is False.
    """
    out = Path(out)
    check_output_path(out, force)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    os.chmod(tmp, default_mode(directory=True))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if out.exists():
        old = out.with_name(f".{out.name}.old-{tmp.name.rsplit('.', 2)[-2]}")
        out.rename(old)
        tmp.rename(out)
        if old.is_dir():
            shutil.rmtree(old, ignore_errors=True)
        else:
            old.unlink(missing_ok=True)
    else:
        tmp.rename(out)
