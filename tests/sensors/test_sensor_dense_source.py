"""The dense-recording ray source: candidate index sets are exact, motion compensation, agreement with casting."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from dense_fixtures import box_room, dense_directions, hover_trajectory, write_dense_recording
from scipy.spatial.transform import Rotation

from tofslam.io.bag import open_recording
from tofslam.sensors.layout import load_layout
from tofslam.sensors.readings import build_zone_table, candidate_sets, dense_pattern, read_cast, read_dense_sweep
from tofslam.world import RayCaster

LIDAR_OFFSETS = (np.array([0.0, 0.0, 0.06]), np.array([0.0, 0.0, -0.10]))


def sweep_in_box(position=(0.3, -0.4, 0.2), yaw_deg=10.0):
    """One dense sweep (points in each lidar frame) cast in the box room from a pose."""
    mesh = box_room()
    caster = RayCaster(mesh.vertices, mesh.faces)
    R = Rotation.from_euler("z", yaw_deg, degrees=True).as_matrix()
    p = np.asarray(position)
    pts, rngs = [], []
    for sign, off in zip((1.0, -1.0), LIDAR_OFFSETS):
        d = dense_directions(sign).reshape(-1, 3)
        r = caster.cast(R @ off + p, d @ R.T, 4.0)
        pts.append((d * np.where(np.isfinite(r), r, 4.0)[:, None]).astype(np.float32))
        rngs.append(r.astype(np.float32))
    T = [np.eye(4), np.eye(4)]
    T[0][:3, 3], T[1][:3, 3] = LIDAR_OFFSETS
    return mesh, caster, (R, p), np.stack(pts), np.stack(rngs), T


def brute_force_thesis(points, T, table, rel_R, rel_t, max_range):
    """Section 3.4.2-3.4.3 over every dense point (no index sets), for comparison."""
    P = np.concatenate([points[k] @ T[k][:3, :3].T + T[k][:3, 3] for k in range(len(points))])
    out = []
    for g in range(len(table)):
        m = rel_R @ table.mount[g] + rel_t
        Z = rel_R @ table.rot[g]
        v = (P - m) @ Z
        inside = (v[:, 0] > 0) & ((v[:, 1] / table.tan[g, 0]) ** 2 + (v[:, 2] / table.tan[g, 1]) ** 2 < v[:, 0] ** 2)
        if not inside.any():
            out.append(np.full(3, np.nan))
            continue
        mean = P[inside].mean(axis=0)
        d = np.linalg.norm(mean - m)
        if d > max_range:
            mean = m + (mean - m) * max_range / d
        out.append(rel_R.T @ (mean - rel_t))
    return np.array(out)


@pytest.mark.parametrize("layout_spec", ["ring:13", "sphere-43"])
@pytest.mark.parametrize("near_m", [0.0, 0.3, 1.5])
def test_index_sets_give_exactly_the_brute_force_readings(layout_spec: str, near_m: float) -> None:
    """Exact with or without the near pass (returns nearer than near_m tested against every zone)."""
    _, _, _, pts, rngs, T = sweep_in_box()
    layout = load_layout(layout_spec, "4x4-33ms-long")
    table = build_zone_table(layout)
    pattern = dense_pattern([p.reshape(64, 128, 3) for p in pts], T)
    n = len(table)
    ident = np.broadcast_to(np.eye(3), (n, 3, 3))
    cand = candidate_sets(pattern, table, 0.01, near_m)
    # The index sets hold far fewer rays than the sweep (the point of section 3.4.2); without a
    # near distance, zones looking through a lidar's origin (the up/down sensors) keep whole hemispheres.
    counts = np.diff(cand[0])
    assert np.median(counts) < 0.005 * pattern.dirs.shape[0]
    if near_m > 0:
        assert counts.max() < 0.02 * pattern.dirs.shape[0]
    out = read_dense_sweep(pts, rngs, pattern, cand, table, np.arange(n), np.eye(3), np.zeros(3), ident, np.zeros((n, 3)), np.zeros(n), "thesis", 0.88, 2.75, near_m)
    ref = brute_force_thesis(pts, T, table, np.eye(3), np.zeros(3), 2.75)
    empty = np.isnan(ref[:, 0])
    assert np.array_equal(out.status != 0, empty)
    assert np.allclose(out.points_base[~empty], ref[~empty], atol=1e-5)


def test_motion_compensation_places_the_sensor_at_its_read_out_pose() -> None:
    """A zone read 15 ms after the sweep while the drone moves and turns: same as brute force
    with the sensor moved by the relative pose; the point comes back in the body frame at t."""
    _, _, (Rs, ps), pts, rngs, T = sweep_in_box()
    layout = load_layout("ring:13", "3x3-33ms-long")
    table = build_zone_table(layout)
    pattern = dense_pattern([p.reshape(64, 128, 3) for p in pts], T)
    Rt = Rotation.from_euler("z", 10.0 + 0.6, degrees=True).as_matrix()  # 40 deg/s for 15 ms
    pt = ps + np.array([0.02, 0.0, 0.0])  # 1.3 m/s
    rel_R, rel_t = Rs.T @ Rt, Rs.T @ (pt - ps)
    n = len(table)
    cand = candidate_sets(pattern, table, 0.6 + np.degrees(np.arcsin(0.02 / 0.25)) + 0.5)
    out = read_dense_sweep(pts, rngs, pattern, cand, table, np.arange(n), Rs, ps, np.broadcast_to(Rt, (n, 3, 3)), np.broadcast_to(pt, (n, 3)), np.zeros(n), "thesis", 0.88, 4.0)
    ref = brute_force_thesis(pts, T, table, rel_R, rel_t, 4.0)
    ok = ~np.isnan(ref[:, 0])
    assert ok.sum() > 0.9 * n
    assert np.allclose(out.points_base[ok], ref[ok], atol=1e-5)
    # Not the uncompensated answer: the motion is visible.
    still = brute_force_thesis(pts, T, table, np.eye(3), np.zeros(3), 4.0)
    assert np.nanmax(np.abs(still - ref)) > 0.01


def test_dense_and_cast_sources_agree_on_a_box() -> None:
    """Physical model, 1x1 zones facing the walls: the dense rays (1.4 x 2.8 deg) and the cast
    grid see the same walls; they differ by the dense pattern's coarseness only."""
    mesh, caster, (R, p), pts, rngs, T = sweep_in_box()
    layout = load_layout("ring:8", "1x1-140ms-long")
    table = build_zone_table(layout, 0.25)
    pattern = dense_pattern([q.reshape(64, 128, 3) for q in pts], T)
    n = len(table)
    cand = candidate_sets(pattern, table, 0.01)
    dense = read_dense_sweep(pts, rngs, pattern, cand, table, np.arange(n), np.eye(3), np.zeros(3), np.broadcast_to(np.eye(3), (n, 3, 3)), np.zeros((n, 3)), np.zeros(n), "physical", 0.88, 4.0)
    cast = read_cast(caster, table, np.arange(n), np.broadcast_to(R, (n, 3, 3)), np.broadcast_to(p, (n, 3)), np.zeros(n), "physical", 0.88, 4.0, 8.0, 4.0)
    both = (dense.status == 0) & (cast.status == 0)
    assert both.sum() >= 4
    assert np.max(np.abs(dense.ranges_m[both] - cast.ranges_m[both])) < 0.05


def test_pattern_solid_angles_cover_the_sphere(tmp_path: Path) -> None:
    rec_dir = write_dense_recording(tmp_path / "d", box_room(), hover_trajectory(0.1), with_world=False)
    rec = open_recording(rec_dir)
    tf = rec.tf_static()
    clouds = [c for _, c in zip(range(2), (c for _, c in rec.iter_dense_clouds()))]
    pattern = dense_pattern([c.points_xyz for c in clouds], [tf[c.frame_id].matrix() for c in clouds])
    assert pattern.omega.sum() == pytest.approx(4 * np.pi, rel=0.01)
    assert np.allclose(np.linalg.norm(pattern.dirs, axis=1), 1.0, atol=1e-6)
    assert pattern.shapes == ((64, 128), (64, 128))
    # azimuth wraps: column 0's left neighbour is column 127 of the same ring
    assert pattern.nbr[0, 0] == 127 and pattern.nbr[127, 1] == 0
    assert pattern.nbr[0, 2] == -1  # no ring below the first


def test_returns_near_the_sensor_stay_exact_under_motion() -> None:
    """A wall 0.3 m ahead: nearer than the candidate sets' margin covers, so those rays go
    through the per-sweep near pass; the readings still equal brute force."""
    _, _, (Rs, ps), pts, rngs, T = sweep_in_box(position=(1.7, 0.0, 0.2), yaw_deg=0.0)
    layout = load_layout("ring:13", "4x4-33ms-long")
    table = build_zone_table(layout)
    pattern = dense_pattern([p.reshape(64, 128, 3) for p in pts], T)
    Rt = Rotation.from_euler("z", 0.6, degrees=True).as_matrix()
    pt = ps + np.array([0.0, 0.02, 0.0])
    n = len(table)
    near_m, shift = 0.5, 0.02
    near_range = near_m + np.linalg.norm(table.mount[:, None] - pattern.lidar_trans[None], axis=-1).max() + shift
    cand = candidate_sets(pattern, table, 0.6 + np.degrees(np.arcsin(shift / near_m)) + 0.1, near_range)
    assert np.count_nonzero(rngs < near_range) > 100  # the near pass has work to do
    args = (pts, rngs, pattern, cand, table, np.arange(n), Rs, ps, np.broadcast_to(Rt, (n, 3, 3)), np.broadcast_to(pt, (n, 3)), np.zeros(n), "thesis", 0.88, 4.0)
    out = read_dense_sweep(*args, near_range_m=near_range)
    ref = brute_force_thesis(pts, T, table, Rs.T @ Rt, Rs.T @ (pt - ps), 4.0)
    ok = ~np.isnan(ref[:, 0])
    assert np.array_equal(out.status == 0, ok)
    assert np.allclose(out.points_base[ok], ref[ok], atol=1e-5)
    # Without the near pass the index sets (which skip near returns) miss near points.
    tight = read_dense_sweep(*args, near_range_m=0.0)
    assert not np.allclose(np.nan_to_num(tight.points_base), np.nan_to_num(out.points_base), atol=1e-5)
