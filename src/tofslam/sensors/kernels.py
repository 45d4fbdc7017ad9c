"""Numba kernels of the zone readings (the hot loops of emulation).

Two reading models (thesis sections 3.4.2-3.4.3 and a physical one, see
:mod:`tofslam.sensors.readings`) over two ray sources: the dense recording's points (through
per-zone candidate index sets computed once per layout, section 3.4.2) and rays cast directly
from each sensor (a fine regular sampling of each zone). Everything here works on plain arrays;
the Python side builds them.

Status codes follow the VL53L1X ULD: 0 valid, 1 sigma fail, 2 signal fail, 4 out of bounds,
7 wraparound. A reading with a non-zero status has NaN range and point, but for status 1: like
the sensor (whose ULD reports a distance with every status), a sigma-fail reading keeps the range
it measured, the blend of the zone's spread returns, and its point on the zone axis (when within
the max distance).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

STATUS_VALID = 0
STATUS_SIGMA_FAIL = 1
STATUS_SIGNAL_FAIL = 2
STATUS_OUT_OF_BOUNDS = 4
STATUS_WRAPAROUND = 7

MODEL_THESIS = 0
MODEL_PHYSICAL = 1

# Columns of the per-zone physical parameter table (float64, (G, N_PARAMS)).
P_AREA = 0  # zone's share of the array
P_S_REACH = 1  # signal of the reference target at the reach
P_S_FAIL = 2  # signal of the reference target at the limit
P_NOISE_C = 3  # sigma = c / sqrt(S * budget)
P_BIAS_B = 4  # beyond-reach bias coefficient
P_SIGMA_LIMIT = 5  # status 1 above this sigma
P_BUDGET_MS = 6
P_LIMIT_M = 7
N_PARAMS = 8


@njit(cache=True, inline="always")
def _mat3(a, b):
    """3x3 product without BLAS (tiny matrices in a hot loop)."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]
    return out


@njit(cache=True, inline="always")
def _cos_normal(ends, vx, vy, vz):
    """|cos| between unit v and the normal (right - left) x (upper - lower) of ``ends`` (4, 3)."""
    ax = ends[1, 0] - ends[0, 0]
    ay = ends[1, 1] - ends[0, 1]
    az = ends[1, 2] - ends[0, 2]
    bx = ends[3, 0] - ends[2, 0]
    by = ends[3, 1] - ends[2, 1]
    bz = ends[3, 2] - ends[2, 2]
    nx = ay * bz - az * by
    ny = az * bx - ax * bz
    nz = ax * by - ay * bx
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nn < 1e-12:
        return 1.0
    return abs((nx * vx + ny * vy + nz * vz) / nn)


@njit(cache=True, inline="always")
def _finish_thesis(sx, sy, sz, wsum, mount, max_range_m, out_pt, out_rng, out_status, r):
    """Mean point (base_link at the reading's time) -> range from the mount, clamp (eq. 3.5-3.10)."""
    if wsum <= 0.0:
        out_pt[r, 0] = np.nan
        out_pt[r, 1] = np.nan
        out_pt[r, 2] = np.nan
        out_rng[r] = np.nan
        out_status[r] = STATUS_SIGNAL_FAIL
        return
    px = sx / wsum
    py = sy / wsum
    pz = sz / wsum
    dx = px - mount[0]
    dy = py - mount[1]
    dz = pz - mount[2]
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    if d > max_range_m:
        # Shorten along the same direction (section 3.4.3), measured from the mount.
        s = max_range_m / d
        px = mount[0] + dx * s
        py = mount[1] + dy * s
        pz = mount[2] + dz * s
        d = max_range_m
    out_pt[r, 0] = px
    out_pt[r, 1] = py
    out_pt[r, 2] = pz
    out_rng[r] = d
    out_status[r] = STATUS_VALID


@njit(cache=True, inline="always")
def _finish_physical(sum_w, sum_wr, sum_wr2, sum_omega, params, noise, max_range_m, mount, axis, out_pt, out_rng, out_status, r):
    """Signal-weighted blend -> ULD-like status, bias and noise; point on the zone axis."""
    status = STATUS_VALID
    rng_val = np.nan
    if sum_w <= 0.0 or sum_omega <= 0.0:
        status = STATUS_SIGNAL_FAIL
    else:
        signal = params[P_AREA] * sum_w / sum_omega
        blend = sum_wr / sum_w
        spread2 = max(sum_wr2 / sum_w - blend * blend, 0.0)
        if signal < params[P_S_FAIL]:
            status = STATUS_SIGNAL_FAIL
        elif blend > params[P_LIMIT_M]:
            status = STATUS_WRAPAROUND
        else:
            sigma_noise = params[P_NOISE_C] / math.sqrt(signal * params[P_BUDGET_MS])
            sigma = math.sqrt(sigma_noise * sigma_noise + spread2)
            bias = 0.0
            if signal < params[P_S_REACH]:
                bias = -params[P_BIAS_B] * (params[P_S_REACH] / signal - 1.0) * blend
            rng_val = blend + bias + sigma_noise * noise
            if sigma > params[P_SIGMA_LIMIT]:
                status = STATUS_SIGMA_FAIL
            elif rng_val > max_range_m or rng_val <= 0.0:
                status = STATUS_OUT_OF_BOUNDS
    if status != STATUS_VALID and not (status == STATUS_SIGMA_FAIL and 0.0 < rng_val <= max_range_m):
        out_pt[r, 0] = np.nan
        out_pt[r, 1] = np.nan
        out_pt[r, 2] = np.nan
        out_rng[r] = np.nan
    else:
        out_pt[r, 0] = mount[0] + axis[0] * rng_val
        out_pt[r, 1] = mount[1] + axis[1] * rng_val
        out_pt[r, 2] = mount[2] + axis[2] * rng_val
        out_rng[r] = rng_val
    out_status[r] = status


# --------------------------------------------------------------------------------------------
# Dense recording source
# --------------------------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def candidate_mask(origins, dirs, ray_lidar, mounts, axes, cos_thr, cos_reject, min_range_m, out_mask):
    """Which dense rays can fall in each zone's cone (the index sets of section 3.4.2).

    A dense point is ``o + s u`` (lidar origin o, ray direction u, range s); seen from the
    mount m its direction runs along the great-circle arc from ``o - m + s_min u`` (s = s_min)
    to ``u`` (s -> inf). The ray is a candidate when that arc comes within the zone's
    (bounding) half-angle plus a margin of the zone axis: exact for every range >= s_min.
    Returns nearer than ``min_range_m`` are tested against every zone per sweep instead.

    Args:
        origins: (R, 3) lidar origin of each ray, base_link.
        dirs: (R, 3) unit ray directions, base_link.
        mounts: (G, 3) mount point of each zone's sensor.
        axes: (G, 3) unit zone axes.
        ray_lidar: (R,) lidar of each ray.
        cos_thr: (G,) cosine of (bounding half-angle + margin).
        cos_reject: (G, L) quick rejection: the whole arc lies within
            asin(|o - m| / s_min) of u, so a ray with a.u below this cosine cannot qualify.
        min_range_m: s_min.
        out_mask: (G, R) bool, filled.
    """
    for g in range(mounts.shape[0]):
        a = axes[g]
        for k in range(dirs.shape[0]):
            u = dirs[k]
            if a[0] * u[0] + a[1] * u[1] + a[2] * u[2] < cos_reject[g, ray_lidar[k]]:
                out_mask[g, k] = False
            else:
                out_mask[g, k] = _arc_near(origins[k], u, mounts[g], a, cos_thr[g], min_range_m)


@njit(cache=True, inline="always")
def _arc_near(o, u, m, a, cos_thr, s_min):
    bx = o[0] - m[0] + s_min * u[0]
    by = o[1] - m[1] + s_min * u[1]
    bz = o[2] - m[2] + s_min * u[2]
    bn = math.sqrt(bx * bx + by * by + bz * bz)
    c1 = a[0] * u[0] + a[1] * u[1] + a[2] * u[2]
    if c1 > cos_thr:
        return True
    if bn < 1e-12:
        return False
    bx /= bn
    by /= bn
    bz /= bn
    c0 = a[0] * bx + a[1] * by + a[2] * bz
    if c0 > cos_thr:
        return True
    # Normal of the plane holding the arc b0 -> u.
    nx = by * u[2] - bz * u[1]
    ny = bz * u[0] - bx * u[2]
    nz = bx * u[1] - by * u[0]
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nn < 1e-12:
        return False  # b0 = +-u: the arc is its two end points (checked above)
    nx /= nn
    ny /= nn
    nz /= nn
    an = a[0] * nx + a[1] * ny + a[2] * nz
    cx = a[0] - an * nx
    cy = a[1] - an * ny
    cz = a[2] - an * nz
    cn = math.sqrt(cx * cx + cy * cy + cz * cz)
    if cn < 1e-12:
        return False
    cx /= cn
    cy /= cn
    cz /= cn
    # c inside the arc: (b0 x c) . n >= 0 and (c x u) . n >= 0.
    s0 = (by * cz - bz * cy) * nx + (bz * cx - bx * cz) * ny + (bx * cy - by * cx) * nz
    s1 = (cy * u[2] - cz * u[1]) * nx + (cz * u[0] - cx * u[2]) * ny + (cx * u[1] - cy * u[0]) * nz
    if s0 >= 0.0 and s1 >= 0.0:
        return cn > cos_thr  # a . c_hat = |c|
    return False


@njit(cache=True, nogil=True)
def dense_readings(
    points,
    ranges,
    lidar_rot,
    lidar_trans,
    ray_lidar,
    ray_index,
    ray_omega,
    ray_nbr,
    cand_ptr,
    cand_idx,
    near_idx,
    is_near,
    reading_zone,
    sweep_rot,
    sweep_pos,
    reading_rot,
    reading_pos,
    zone_mount,
    zone_rot,
    zone_tan,
    params,
    noise,
    model,
    reflectance,
    max_range_m,
    out_pt,
    out_rng,
    out_status,
):
    """Zone readings from one dense sweep.

    Args:
        points: (L, P, 3) float32 sweep points in each lidar's frame (P = H * W rays).
        ranges: (L, P) float32 lidar ranges (+inf = no return).
        lidar_rot, lidar_trans: (L, 3, 3), (L, 3) static T_base_lidar.
        ray_lidar, ray_index: (R,) which lidar and which of its rays a global ray id is.
        ray_omega: (R,) solid angle per ray (sr).
        ray_nbr: (R, 4) global ids of the left/right/lower/upper grid neighbours (-1 none).
        cand_ptr, cand_idx: CSR of candidate global ray ids per zone (exact for points at
            least the candidate sets' near distance from the sensor).
        near_idx: global ids of this sweep's rays that return nearer than that; they are
            tested against every zone (usually none). is_near: (R,) bool of the same rays.
        reading_zone: (N,) zone id of each reading to compute from this sweep.
        sweep_rot, sweep_pos: (3, 3), (3,) T_map_base at the sweep's time.
        reading_rot, reading_pos: (N, 3, 3), (N, 3) T_map_base at each reading's time; the
            sensor is placed at its pose at that time relative to the sweep (motion
            compensation: T_sweep_t = T_map_sweep^-1 T_map_t).
        zone_mount: (G, 3) mount point per zone (base_link).
        zone_rot: (G, 3, 3) R_base_zone.
        zone_tan: (G, 2) tangents of the half-angles (along zone y, z).
        params: (G, N_PARAMS) physical parameters per zone.
        noise: (N,) standard normal draws per reading.
        model: MODEL_THESIS or MODEL_PHYSICAL.
        reflectance: target reflectance for the physical model.
        max_range_m: maximum distance.
        out_pt, out_rng, out_status: (N, 3), (N,), (N,) outputs, base_link at the reading's time.
    """
    n = reading_zone.shape[0]
    for r in range(n):
        g = reading_zone[r]
        rr = np.empty((3, 3))
        rt = np.empty(3)
        for i in range(3):
            for j in range(3):
                rr[i, j] = sweep_rot[0, i] * reading_rot[r, 0, j] + sweep_rot[1, i] * reading_rot[r, 1, j] + sweep_rot[2, i] * reading_rot[r, 2, j]
        for i in range(3):
            rt[i] = (
                sweep_rot[0, i] * (reading_pos[r, 0] - sweep_pos[0])
                + sweep_rot[1, i] * (reading_pos[r, 1] - sweep_pos[1])
                + sweep_rot[2, i] * (reading_pos[r, 2] - sweep_pos[2])
            )
        m0 = zone_mount[g]
        # Mount and zone frame at the reading's time, in the sweep's body frame.
        mx = rr[0, 0] * m0[0] + rr[0, 1] * m0[1] + rr[0, 2] * m0[2] + rt[0]
        my = rr[1, 0] * m0[0] + rr[1, 1] * m0[1] + rr[1, 2] * m0[2] + rt[1]
        mz = rr[2, 0] * m0[0] + rr[2, 1] * m0[1] + rr[2, 2] * m0[2] + rt[2]
        zr = _mat3(rr, zone_rot[g])
        th = zone_tan[g, 0]
        tv = zone_tan[g, 1]
        sx = 0.0
        sy = 0.0
        sz = 0.0
        wsum = 0.0
        sum_w = 0.0
        sum_wr = 0.0
        sum_wr2 = 0.0
        sum_om = 0.0
        ends = np.empty((4, 3))
        n_cand = cand_ptr[g + 1] - cand_ptr[g]
        for c in range(n_cand + near_idx.shape[0]):
            if c < n_cand:
                k = cand_idx[cand_ptr[g] + c]
                if is_near[k]:
                    continue  # tested in the near pass
            else:
                k = near_idx[c - n_cand]
            li = ray_lidar[k]
            pi = ray_index[k]
            q0 = points[li, pi, 0]
            q1 = points[li, pi, 1]
            q2 = points[li, pi, 2]
            px = lidar_rot[li, 0, 0] * q0 + lidar_rot[li, 0, 1] * q1 + lidar_rot[li, 0, 2] * q2 + lidar_trans[li, 0]
            py = lidar_rot[li, 1, 0] * q0 + lidar_rot[li, 1, 1] * q1 + lidar_rot[li, 1, 2] * q2 + lidar_trans[li, 1]
            pz = lidar_rot[li, 2, 0] * q0 + lidar_rot[li, 2, 1] * q1 + lidar_rot[li, 2, 2] * q2 + lidar_trans[li, 2]
            vx = px - mx
            vy = py - my
            vz = pz - mz
            # Into the zone frame (columns of zr are the zone axes).
            zx = zr[0, 0] * vx + zr[1, 0] * vy + zr[2, 0] * vz
            if zx <= 0.0:
                continue
            zy = zr[0, 1] * vx + zr[1, 1] * vy + zr[2, 1] * vz
            zz = zr[0, 2] * vx + zr[1, 2] * vy + zr[2, 2] * vz
            qy = zy / th
            qz = zz / tv
            if qy * qy + qz * qz >= zx * zx:
                continue
            if model == MODEL_THESIS:
                sx += px
                sy += py
                sz += pz
                wsum += 1.0
            else:
                om = ray_omega[k]
                sum_om += om
                if not math.isfinite(ranges[li, pi]):
                    continue
                d2 = vx * vx + vy * vy + vz * vz
                d = math.sqrt(d2)
                # Viewing direction into the lidar frame (v_l = R^T v) for the grid normal.
                ux = (lidar_rot[li, 0, 0] * vx + lidar_rot[li, 1, 0] * vy + lidar_rot[li, 2, 0] * vz) / d
                uy = (lidar_rot[li, 0, 1] * vx + lidar_rot[li, 1, 1] * vy + lidar_rot[li, 2, 1] * vz) / d
                uz = (lidar_rot[li, 0, 2] * vx + lidar_rot[li, 1, 2] * vy + lidar_rot[li, 2, 2] * vz) / d
                # Surface normal from the organized grid: cross product of the azimuth and
                # elevation differences of the neighbouring hits (central where both returned,
                # one-sided otherwise; cos 1 when it cannot be formed). Inlined with scalar
                # indexing: helper calls and array views cost ~10x here.
                for side in range(4):
                    nb = ray_nbr[k, side]
                    pe = pi
                    if nb >= 0 and math.isfinite(ranges[li, ray_index[nb]]):
                        pe = ray_index[nb]
                    ends[side, 0] = points[li, pe, 0]
                    ends[side, 1] = points[li, pe, 1]
                    ends[side, 2] = points[li, pe, 2]
                cosi = _cos_normal(ends, ux, uy, uz)
                w = reflectance * cosi * om / d2
                sum_w += w
                sum_wr += w * d
                sum_wr2 += w * d2
        if model == MODEL_THESIS:
            _finish_thesis(sx, sy, sz, wsum, np.array([mx, my, mz]), max_range_m, out_pt, out_rng, out_status, r)
        else:
            axis = np.array([zr[0, 0], zr[1, 0], zr[2, 0]])
            _finish_physical(
                sum_w, sum_wr, sum_wr2, sum_om, params[g], noise[r], max_range_m, np.array([mx, my, mz]), axis,
                out_pt, out_rng, out_status, r,
            )
        if out_status[r] == STATUS_VALID:
            # Sweep body frame -> body frame at the reading's time: p_t = R^T (p - t).
            ax = out_pt[r, 0] - rt[0]
            ay = out_pt[r, 1] - rt[1]
            az = out_pt[r, 2] - rt[2]
            out_pt[r, 0] = rr[0, 0] * ax + rr[1, 0] * ay + rr[2, 0] * az
            out_pt[r, 1] = rr[0, 1] * ax + rr[1, 1] * ay + rr[2, 1] * az
            out_pt[r, 2] = rr[0, 2] * ax + rr[1, 2] * ay + rr[2, 2] * az


# --------------------------------------------------------------------------------------------
# Direct cast source
# --------------------------------------------------------------------------------------------


@njit(cache=True)
def cast_rays(reading_zone, reading_rot, reading_pos, zone_mount, zone_rot, zone_shape, shape_ptr, shape_dirs, ray_ptr, out_origins, out_dirs):
    """Origins and directions (map frame) of every sub-zone ray of a batch of readings.

    Args:
        reading_zone: (N,) zone id per reading.
        reading_rot, reading_pos: (N, 3, 3), (N, 3) T_map_base at each reading's time.
        zone_mount, zone_rot: (G, 3), (G, 3, 3) mount and R_base_zone per zone.
        zone_shape: (G,) which sample pattern a zone uses.
        shape_ptr, shape_dirs: CSR of unit directions (zone frame) per pattern.
        ray_ptr: (N + 1,) where each reading's rays start in the outputs.
        out_origins, out_dirs: (K, 3) float32 outputs (what Embree takes).
    """
    n = reading_zone.shape[0]
    for r in range(n):
        g = reading_zone[r]
        R = reading_rot[r]
        m = zone_mount[g]
        ox = R[0, 0] * m[0] + R[0, 1] * m[1] + R[0, 2] * m[2] + reading_pos[r, 0]
        oy = R[1, 0] * m[0] + R[1, 1] * m[1] + R[1, 2] * m[2] + reading_pos[r, 1]
        oz = R[2, 0] * m[0] + R[2, 1] * m[1] + R[2, 2] * m[2] + reading_pos[r, 2]
        M = _mat3(R, zone_rot[g])
        s = zone_shape[g]
        base = ray_ptr[r]
        s0 = shape_ptr[s]
        for j in range(shape_ptr[s + 1] - s0):
            d0 = shape_dirs[s0 + j, 0]
            d1 = shape_dirs[s0 + j, 1]
            d2 = shape_dirs[s0 + j, 2]
            out_origins[base + j, 0] = ox
            out_origins[base + j, 1] = oy
            out_origins[base + j, 2] = oz
            out_dirs[base + j, 0] = M[0, 0] * d0 + M[0, 1] * d1 + M[0, 2] * d2
            out_dirs[base + j, 1] = M[1, 0] * d0 + M[1, 1] * d1 + M[1, 2] * d2
            out_dirs[base + j, 2] = M[2, 0] * d0 + M[2, 1] * d1 + M[2, 2] * d2


@njit(cache=True)
def cast_readings(
    hit_ranges,
    ray_ptr,
    reading_zone,
    zone_mount,
    zone_rot,
    zone_shape,
    shape_ptr,
    shape_dirs,
    shape_omega,
    shape_nbr,
    params,
    noise,
    model,
    reflectance,
    no_return_m,
    max_range_m,
    out_pt,
    out_rng,
    out_status,
):
    """Zone readings from the cast ranges of each reading's sub-zone rays.

    Args:
        hit_ranges: (K,) float32 cast ranges (+inf = no hit within the cast range).
        ray_ptr: (N + 1,) rays of reading r are ``hit_ranges[ray_ptr[r]:ray_ptr[r+1]]``.
        shape_omega: solid angle per pattern direction; shape_nbr: (K_s, 4) grid neighbours
            (local indices, -1 none) per pattern direction.
        no_return_m: thesis model: a ray without a hit counts as a point this far along it
            (the dense recording's max range, as in the thesis's Gazebo data).
        Others as in :func:`dense_readings`; points come out in base_link at the reading's time.
    """
    n = reading_zone.shape[0]
    for r in range(n):
        g = reading_zone[r]
        s = zone_shape[g]
        s0 = shape_ptr[s]
        ns = shape_ptr[s + 1] - s0
        base = ray_ptr[r]
        Z = zone_rot[g]
        m = zone_mount[g]
        if model == MODEL_THESIS:
            sx = 0.0
            sy = 0.0
            sz = 0.0
            wsum = 0.0
            for j in range(ns):
                rng = hit_ranges[base + j]
                if not math.isfinite(rng):
                    rng = no_return_m
                om = shape_omega[s0 + j]
                sx += om * rng * shape_dirs[s0 + j, 0]
                sy += om * rng * shape_dirs[s0 + j, 1]
                sz += om * rng * shape_dirs[s0 + j, 2]
                wsum += om
            if wsum > 0.0:
                # Zone-frame mean -> base_link.
                mx = sx / wsum
                my = sy / wsum
                mz = sz / wsum
                sx = (Z[0, 0] * mx + Z[0, 1] * my + Z[0, 2] * mz + m[0]) * wsum
                sy = (Z[1, 0] * mx + Z[1, 1] * my + Z[1, 2] * mz + m[1]) * wsum
                sz = (Z[2, 0] * mx + Z[2, 1] * my + Z[2, 2] * mz + m[2]) * wsum
            _finish_thesis(sx, sy, sz, wsum, m, max_range_m, out_pt, out_rng, out_status, r)
        else:
            sum_w = 0.0
            sum_wr = 0.0
            sum_wr2 = 0.0
            sum_om = 0.0
            ends = np.empty((4, 3))
            for j in range(ns):
                om = shape_omega[s0 + j]
                sum_om += om
                rng = hit_ranges[base + j]
                if not math.isfinite(rng) or rng <= 0.0:
                    continue
                # Normal from the neighbouring hits on the sampling grid (as for the dense grid).
                for side in range(4):
                    nb = shape_nbr[s0 + j, side]
                    kk = s0 + j
                    use = rng
                    if nb >= 0:
                        rn = hit_ranges[base + nb]
                        if math.isfinite(rn):
                            kk = s0 + nb
                            use = rn
                    ends[side, 0] = use * shape_dirs[kk, 0]
                    ends[side, 1] = use * shape_dirs[kk, 1]
                    ends[side, 2] = use * shape_dirs[kk, 2]
                cosi = _cos_normal(ends, shape_dirs[s0 + j, 0], shape_dirs[s0 + j, 1], shape_dirs[s0 + j, 2])
                w = reflectance * cosi * om / (rng * rng)
                sum_w += w
                sum_wr += w * rng
                sum_wr2 += w * rng * rng
            axis = np.array([Z[0, 0], Z[1, 0], Z[2, 0]])
            _finish_physical(sum_w, sum_wr, sum_wr2, sum_om, params[g], noise[r], max_range_m, m, axis, out_pt, out_rng, out_status, r)
