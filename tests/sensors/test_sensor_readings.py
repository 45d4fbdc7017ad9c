"""Zone readings against closed-form answers (direct cast into tiny meshes).

Geometry used throughout: a sensor at the origin looking along +x; a wall perpendicular to a
unit normal n at distance d. Over the cone (uniform in solid angle) a ray omega hits at
r = d / (n . omega) with cos(incidence) = n . omega, so

* thesis model: the mean hit point,
* physical model: blend = sum(w r) / sum(w) with w = cos / r^2, i.e.
  d * int (n.omega)^2 dOmega / int (n.omega)^3 dOmega; for a perpendicular wall and a cone of
  half-angle a: 4 d (1 - cos^3 a) / (3 (1 - cos^4 a)).
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy import integrate

from tofslam.sensors.layout import layout_from_dict
from tofslam.sensors.readings import build_zone_table, read_cast
from tofslam.world import RayCaster

SPACING = 0.05  # fine sub-zone sampling: closed-form checks to about a millimetre
LENIENT = {"name": "lenient", "distance_preset": "long", "timing_budget_ms": 140, "zoning": 1, "sigma_limit_m": 1.0}
"""1x1 / 140 ms long with a 1 m sigma limit: blended values without a sigma fail."""


def wall(normal_xyz, distance_m: float, size: float = 40.0) -> trimesh.Trimesh:
    """A thin slab whose near face is the plane n . p = d."""
    n = np.asarray(normal_xyz, dtype=float)
    n /= np.linalg.norm(n)
    slab = trimesh.creation.box(extents=[0.02, size, size])
    slab.apply_translation([distance_m + 0.01, 0.0, 0.0])
    # Rotate the slab's +x normal onto n about the origin (the plane keeps distance d).
    R = trimesh.geometry.align_vectors([1.0, 0.0, 0.0], n)
    slab.apply_transform(R)
    return slab


def read(mesh, mode, model="physical", max_range_m=4.0, zones=None, noise=None, reflectance=0.88, cast_range_m=8.0, mode_dict=None, spacing=SPACING):
    layout = layout_from_dict({"mode": mode_dict or mode, "sensors": [{"name": "s", "position_m": [0, 0, 0]}]}, "test")
    table = build_zone_table(layout, spacing)
    z = np.arange(len(table)) if zones is None else np.asarray(zones)
    n = len(z)
    caster = RayCaster(mesh.vertices, mesh.faces)
    noise = np.zeros(n) if noise is None else noise
    rot = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    pos = np.zeros((n, 3))
    cast_range = 4.0 if model == "thesis" else cast_range_m
    return read_cast(caster, table, z, rot, pos, noise, model, reflectance, max_range_m, cast_range, 4.0), table


def cone_integral(f, axis, half_deg: float) -> float:
    """Integral of f(omega) over the cone around unit ``axis`` (solid angle measure)."""
    axis = np.asarray(axis, float)
    u = np.cross(axis, [0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.cross(axis, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)

    def integrand(phi, theta):
        om = np.cos(theta) * axis + np.sin(theta) * (np.cos(phi) * u + np.sin(phi) * v)
        return f(om) * np.sin(theta)

    val, _ = integrate.dblquad(integrand, 0.0, np.radians(half_deg), 0.0, 2 * np.pi, epsabs=1e-12, epsrel=1e-10)
    return val


def test_perpendicular_wall_1x1() -> None:
    d = 2.0
    out, _ = read(wall([1, 0, 0], d), "1x1-140ms-long", model="thesis")
    assert out.status[0] == 0
    assert out.ranges_m[0] == pytest.approx(d, abs=1e-4)  # mean hit point (d, 0, 0)
    assert out.points_base[0] == pytest.approx([d, 0, 0], abs=1e-4)
    out, _ = read(wall([1, 0, 0], d), "1x1-140ms-long")
    a = np.radians(13.5)
    blend = 4 * d * (1 - np.cos(a) ** 3) / (3 * (1 - np.cos(a) ** 4))
    assert out.status[0] == 0
    assert out.ranges_m[0] == pytest.approx(blend, abs=1e-3)
    assert out.points_base[0] == pytest.approx([blend, 0, 0], abs=1e-3)  # on the zone axis


@pytest.mark.parametrize("angle_deg", [20.0, 45.0])
def test_wall_at_an_angle(angle_deg: float) -> None:
    d = 1.5
    b = np.radians(angle_deg)
    n = np.array([np.cos(b), np.sin(b), 0.0])
    axis = np.array([1.0, 0.0, 0.0])
    omega_cone = cone_integral(lambda om: 1.0, axis, 13.5)
    # Thesis: the solid-angle mean of the hit points d omega / (n . omega).
    mean = np.array([cone_integral(lambda om, k=k: d * om[k] / (n @ om), axis, 13.5) for k in range(3)]) / omega_cone
    out, _ = read(wall(n, d), "1x1-140ms-long", model="thesis")
    assert out.points_base[0] == pytest.approx(mean, abs=2e-3)
    assert out.ranges_m[0] == pytest.approx(np.linalg.norm(mean), abs=2e-3)
    # Physical: d * int (n.om)^2 / int (n.om)^3.
    blend = d * cone_integral(lambda om: (n @ om) ** 2, axis, 13.5) / cone_integral(lambda om: (n @ om) ** 3, axis, 13.5)
    out, _ = read(wall(n, d), None, mode_dict=LENIENT)
    assert out.status[0] == 0
    assert out.ranges_m[0] == pytest.approx(blend, abs=2e-3)
    assert blend > d + 0.1  # the tilt lengthens the reading (not trivially d)


def test_zone_axes_of_a_4x4_sensor_on_a_wall() -> None:
    """Each 4x4 zone's thesis reading is the wall hit near its own axis (zone layout check)."""
    d = 2.0
    out, table = read(wall([1, 0, 0], d), "4x4-33ms-long", model="thesis")
    assert np.all(out.status == 0)
    for g in range(16):
        i, j = g % 4, g // 4
        a, e = np.radians(((i + 0.5) / 4 - 0.5) * 27), np.radians(((j + 0.5) / 4 - 0.5) * 27)
        axis = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        assert table.rot[g][:, 0] == pytest.approx(axis)
        mean = np.array([cone_integral(lambda om, k=k: d * om[k] / om[0], axis, 3.375) for k in range(3)])
        mean /= cone_integral(lambda om: 1.0, axis, 3.375)
        assert out.points_base[g] == pytest.approx(mean, abs=1e-3)


def step_walls(d_near: float, d_far: float) -> trimesh.Trimesh:
    """A near wall at x = d_near for y > 0 and a far wall at x = d_far for y < 0."""
    near = trimesh.creation.box(extents=[0.02, 20.0, 40.0])
    near.apply_translation([d_near + 0.01, 10.0, 0.0])
    far = trimesh.creation.box(extents=[0.02, 20.0, 40.0])
    far.apply_translation([d_far + 0.01, -10.0, 0.0])
    return trimesh.util.concatenate([near, far])


def test_zone_straddling_a_near_and_a_far_wall() -> None:
    d1, d2 = 1.0, 1.6
    a = np.radians(13.5)
    # Thesis: mean point x = (d1 + d2) / 2; y = (d1 - d2) / 2 * 2 (ln(sec a + tan a) - sin a) / (pi (1 - cos a)).
    k = 2 * (np.log(1 / np.cos(a) + np.tan(a)) - np.sin(a)) / (np.pi * (1 - np.cos(a)))
    mean = np.array([(d1 + d2) / 2, (d1 - d2) / 2 * k, 0.0])
    out, _ = read(step_walls(d1, d2), "1x1-140ms-long", model="thesis")
    assert out.points_base[0] == pytest.approx(mean, abs=2e-3)
    assert out.ranges_m[0] == pytest.approx(np.linalg.norm(mean), abs=2e-3)
    # Physical: each half contributes W = pi (1 - cos^4 a) / (4 d^2), M = pi (1 - cos^3 a) / (3 d).
    W = [(1 - np.cos(a) ** 4) / (4 * d**2) for d in (d1, d2)]
    M = [(1 - np.cos(a) ** 3) / (3 * d) for d in (d1, d2)]
    blend = sum(M) / sum(W)
    assert d1 < blend < (d1 + d2) / 2  # in between, pulled toward the brighter near wall
    out, _ = read(step_walls(d1, d2), None, mode_dict=LENIENT)
    assert out.status[0] == 0
    assert out.ranges_m[0] == pytest.approx(blend, abs=2e-3)
    # With the ULD's default 90 mm sigma limit the spread of the two targets fails the reading; like
    # the sensor, the reading still reports its range (the blend, with the mode's noise) on the axis.
    out, _ = read(step_walls(d1, d2), "1x1-140ms-long")
    assert out.status[0] == 1
    assert out.ranges_m[0] == pytest.approx(blend, abs=2e-3)
    assert out.points_base[0] == pytest.approx([out.ranges_m[0], 0.0, 0.0], abs=1e-5)


def test_status_codes() -> None:
    # Beyond the long preset's 4 m limit: signal fail (2), no valid range.
    out, _ = read(wall([1, 0, 0], 5.0), "1x1-140ms-long", max_range_m=8.0)
    assert out.status[0] == 2 and np.isnan(out.ranges_m[0]) and np.all(np.isnan(out.points_base[0]))
    # Too little signal: a dark target (5 %) at 2 m with a 4x4 zone.
    out, _ = read(wall([1, 0, 0], 2.0), "4x4-33ms-long", zones=[5], reflectance=0.05)
    assert out.status[0] == 2
    out, _ = read(wall([1, 0, 0], 2.0), "4x4-33ms-long", zones=[5], reflectance=0.88)
    assert out.status[0] == 0
    # Valid target, but beyond the max distance: out of bounds (4), not clamped.
    out, _ = read(wall([1, 0, 0], 3.0), "1x1-140ms-long", max_range_m=2.75)
    assert out.status[0] == 4 and np.isnan(out.ranges_m[0])
    # A bright target just past the limit still has signal: wraparound (7).
    out, _ = read(wall([1, 0, 0], 4.05), "1x1-140ms-long", max_range_m=8.0, reflectance=1.0)
    assert out.status[0] == 7
    # Short preset: hard cut at 2 m (thesis 4.1.3: 0 reported beyond).
    out, _ = read(wall([1, 0, 0], 1.9), "1x1-18.5ms-short")
    assert out.status[0] == 0
    out, _ = read(wall([1, 0, 0], 2.1), "1x1-18.5ms-short")
    assert out.status[0] == 2
    # No surface in the cone at all.
    out, _ = read(wall([-1, 0, 0], 2.0), "1x1-140ms-long")
    assert out.status[0] == 2


def test_thesis_model_clamps_beyond_max_distance() -> None:
    out, _ = read(wall([1, 0, 0], 3.0), "1x1-140ms-long", model="thesis", max_range_m=2.75)
    assert out.status[0] == 0
    assert out.ranges_m[0] == pytest.approx(2.75)
    assert out.points_base[0] == pytest.approx([2.75, 0, 0], abs=1e-4)


def test_noise_grows_with_distance_and_smaller_rois() -> None:
    n = 2000
    noise = np.random.default_rng(1).standard_normal(n)

    def spread(dist, mode, zone):
        out, _ = read(wall([1, 0, 0], dist), mode, zones=np.full(n, zone), noise=noise, spacing=0.5)
        assert np.all(out.status == 0)
        return out.ranges_m.std(), out.ranges_m.mean()

    # sigma = c / sqrt(S * budget), S = 0.88 * int cos^3 dOmega / (d^2 * Omega) for a
    # perpendicular wall; c makes it 9 mm for a reference target at 4 m (section 4.1.2).
    from tofslam.sensors.modes import noise_fit

    a = np.radians(13.5)
    for d in (3.9, 2.0):
        signal = 0.88 / d**2 * ((1 - np.cos(a) ** 4) / 4) / (1 - np.cos(a))
        std, _ = spread(d, "1x1-140ms-long", 0)
        assert std == pytest.approx(noise_fit("long") / np.sqrt(signal * 140.0) * noise.std(), rel=0.03)
    std_4m, _ = spread(3.9, "1x1-140ms-long", 0)
    assert std_4m == pytest.approx(0.009 * 3.9 / 4.0, rel=0.05)
    std_2m, _ = spread(2.0, "1x1-140ms-long", 0)
    assert std_2m < 0.6 * std_4m
    std_small, mean_small = spread(2.0, "4x4-140ms-long", 5)
    assert std_small > 3 * std_2m  # a 4 x 4 SPAD zone collects 1/16 of the light


def test_beyond_reach_bias_reproduces_the_thesis() -> None:
    """4x4 / 33 ms long reports about 2.75 m at a true 3 m (sections 4.1.2, 4.2.4)."""
    out, _ = read(wall([1, 0, 0], 3.0), "4x4-33ms-long", zones=[5, 6, 9, 10])  # the four central zones
    assert np.all(out.status == 0)
    assert out.ranges_m.mean() == pytest.approx(2.75, abs=0.04)
    out, _ = read(wall([1, 0, 0], 2.0), "4x4-33ms-long", zones=[5, 6, 9, 10])
    true = 2.0 / np.cos(np.radians(3.375 * np.sqrt(2)))
    assert out.ranges_m.mean() == pytest.approx(true, abs=0.01)  # within the reach: unbiased
