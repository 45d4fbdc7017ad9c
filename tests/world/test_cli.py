"""``tofslam world list|export|show`` through the CLI entry point."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from tofslam.cli import main


def test_world_show_writes_png(tmp_path: Path) -> None:
    out = tmp_path / "plan.png"
    assert main(["world", "show", "thesis-a", "--out", str(out), "--height-m", "1.3"]) == 0
    with Image.open(out) as img:
        assert img.format == "PNG" and img.width > 1000
        pixels = np.asarray(img.convert("RGB"))
    # both floors drawn: dark wall pixels in the left and the right half
    dark = pixels.sum(axis=2) < 200
    half = pixels.shape[1] // 2
    assert dark[:, :half].mean() > 0.01 and dark[:, half:].mean() > 0.01
    assert main(["world", "show", "thesis-a", "--out", str(out)]) == 2  # exists, no --force


def test_world_show_of_a_mesh_file(tmp_path: Path) -> None:
    mesh = tmp_path / "b.stl"
    assert main(["world", "export", "thesis-b", "--out", str(mesh)]) == 0
    out = tmp_path / "b.png"
    assert main(["world", "show", str(mesh), "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000


def test_world_export_and_refuse_existing(tmp_path: Path) -> None:
    out = tmp_path / "a.obj"
    assert main(["world", "export", "thesis-a", "--out", str(out)]) == 0
    assert out.read_text().count("\nf ") > 1000
    assert main(["world", "export", "thesis-a", "--out", str(out)]) == 2
    assert main(["world", "export", "thesis-a", "--out", str(out), "--force"]) == 0


def test_world_list_and_unknown_name(capsys) -> None:
    assert main(["world", "list"]) == 0
    listed = capsys.readouterr().out
    assert "thesis-a" in listed and "thesis-b" in listed
    assert main(["world", "show", "nowhere"]) == 2
    assert "unknown world 'nowhere'" in capsys.readouterr().err
