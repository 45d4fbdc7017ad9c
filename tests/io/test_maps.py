"""Occupancy maps: map_server PGM/YAML layout, pixel placement of known world points, read back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from tofslam.errors import ConfigError
from tofslam.io.maps import read_occupancy_map, write_occupancy_map


def read_pgm(path: Path) -> np.ndarray:
    data = path.read_bytes()
    magic, dims, maxval, rest = data.split(b"\n", 3)
    assert magic == b"P5" and maxval == b"255"
    w, h = map(int, dims.split())
    return np.frombuffer(rest, dtype=np.uint8).reshape(h, w)


def test_known_world_point_lands_on_the_right_pixel(tmp_path: Path) -> None:
    res, origin = 0.05, (-1.0, 2.0)
    h, w = 40, 60  # y spans 2.0 .. 4.0, x spans -1.0 .. 2.0
    prob = np.full((h, w), 0.1)
    prob[:, :5] = np.nan
    # an occupied cell at world (x, y) = (0.512, 3.73): ix = floor(1.512 / 0.05) = 30, iy = floor(1.73 / 0.05) = 34
    prob[34, 30] = 0.9
    prob[0, 59] = 0.5  # between thresholds: unknown in trinary
    pgm, yml, png = write_occupancy_map(tmp_path / "map", prob, res, origin)
    pixels = read_pgm(pgm)
    assert pixels.shape == (h, w)
    # row 0 of the image is the top (max y): iy = 34 is image row h - 1 - 34 = 5
    assert pixels[5, 30] == 0
    assert np.count_nonzero(pixels == 0) == 1
    assert pixels[h - 1, 59] == 205 and pixels[h - 1, 58] == 254
    assert np.all(pixels[:, :5] == 205)
    assert np.count_nonzero(pixels == 254) == h * w - 1 - 1 - 5 * h
    np.testing.assert_array_equal(np.asarray(Image.open(png)), pixels)

    meta = yaml.safe_load(yml.read_text())
    assert meta == {
        "image": "map.pgm", "mode": "trinary", "resolution": 0.05, "origin": [-1.0, 2.0, 0.0],
        "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196,
    }

    m = read_occupancy_map(yml)
    assert m.resolution_m == res
    np.testing.assert_array_equal(m.origin_xy, origin)
    np.testing.assert_array_equal(m.cell_of([[0.512, 3.73]]), [[34, 30]])
    assert m.probability[34, 30] == 1.0 and m.probability[33, 30] == 0.0
    assert np.isnan(m.probability[0, 59]) and np.all(np.isnan(m.probability[:, :5]))
    assert m.extent_xy == (-1.0, 2.0, 2.0, 4.0)


def test_bad_maps_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"\[0, 1\]"):
        write_occupancy_map(tmp_path / "m", np.array([[1.5]]), 0.05, (0, 0))
    with pytest.raises(ConfigError, match="resolution"):
        write_occupancy_map(tmp_path / "m", np.zeros((2, 2)), 0.0, (0, 0))
    with pytest.raises(ConfigError, match="2D"):
        write_occupancy_map(tmp_path / "m", np.zeros(4), 0.05, (0, 0))
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "bad.yaml").write_text("image: nothere.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(ConfigError, match="key 'image': cannot read"):
        read_occupancy_map(tmp_path / "bad.yaml")
    (tmp_path / "bad2.yaml").write_text("image: x.pgm\norigin: [0, 0, 0]\n")
    with pytest.raises(ConfigError, match="key 'resolution': required key missing"):
        read_occupancy_map(tmp_path / "bad2.yaml")
