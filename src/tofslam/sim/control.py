"""Cascaded multicopter controller as PX4's, plus the body wrench of drag and disturbances.

The cascade (PX4 mc_pos_control, mc_att_control, mc_rate_control, control allocation):

1. position P -> velocity setpoint (+ reference velocity);
2. velocity PID -> acceleration setpoint (+ reference acceleration, + known drag);
3. acceleration -> thrust vector; its direction and the reference yaw give the attitude
   setpoint, its projection on the current body z the collective thrust (tilt limited);
4. attitude P on the quaternion error with PX4's reduced-attitude / yaw-weight split
   (Brescianini et al. 2013, "Nonlinear quadrocopter attitude control") -> body-rate setpoint,
   plus the reference yaw rate and the body rates that the reference jerk needs
   (differential flatness, Mellinger & Kumar 2011);
5. body-rate PID -> angular acceleration -> torque (times inertia, + gyroscopic term);
6. mixer with saturation: roll/pitch first, then collective thrust, yaw gets what is left.

Roll and pitch therefore follow from the commanded horizontal acceleration as on a real
multicopter. Everything runs in numba (one call per control tick) because the loop is run
tens of thousands of times per flight.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from tofslam.sim.config import ControllerConfig, VehicleConfig
from tofslam.sim.vehicle import GRAVITY_MPS2, rotor_geometry

# Layout of the packed parameter vector (numba functions take one float64 array).
P_MASS = 0
P_J = 1  # 3: inertia diagonal
P_KPOS = 4  # 3
P_KVP = 7  # 3
P_KVI = 10  # 3
P_KVD = 13  # 3
P_TILT = 16
P_KATT_RP = 17
P_KATT_Y = 18
P_KRP = 19  # 3
P_KRI = 22  # 3
P_KRD = 25  # 3
P_MAXRATE_RP = 28
P_MAXRATE_Y = 29
P_FMAX = 30
P_DRAG = 31  # 3: linear drag, body axes
P_ADRAG = 34  # 3: angular drag, body axes
P_DRAG_FF = 37
P_MIXER = 38  # 16: row-major 4x4 mixer
N_PARAMS = 54

# Integrator / memory state layout.
S_VEL_INT = 0  # 3
S_RATE_INT = 3  # 3
S_PREV_VERR = 6  # 3
S_PREV_OMEGA = 9  # 3
S_INIT = 12  # 0 until the first tick has stored the "previous" values
N_STATE = 13

#: Reference sample layout: position 3, velocity 3, acceleration 3, jerk 3, yaw, yaw rate.
N_REF = 14

_INT_LIMIT_VEL = 2.0  # m/s of accumulated velocity error (anti-windup clamp)
_INT_LIMIT_RATE = 1.0  # rad of accumulated rate error


def pack_params(vehicle: VehicleConfig, ctrl: ControllerConfig) -> np.ndarray:
    """Pack vehicle and controller settings into the float64 vector the numba code reads."""
    p = np.zeros(N_PARAMS)
    p[P_MASS] = vehicle.mass_kg
    p[P_J : P_J + 3] = vehicle.inertia_kg_m2
    p[P_KPOS : P_KPOS + 3] = (ctrl.position_gain_xy, ctrl.position_gain_xy, ctrl.position_gain_z)
    p[P_KVP : P_KVP + 3] = (ctrl.velocity_p_xy, ctrl.velocity_p_xy, ctrl.velocity_p_z)
    p[P_KVI : P_KVI + 3] = (ctrl.velocity_i_xy, ctrl.velocity_i_xy, ctrl.velocity_i_z)
    p[P_KVD : P_KVD + 3] = (ctrl.velocity_d_xy, ctrl.velocity_d_xy, ctrl.velocity_d_z)
    p[P_TILT] = math.radians(ctrl.max_tilt_deg)
    p[P_KATT_RP] = ctrl.attitude_gain_roll_pitch
    p[P_KATT_Y] = ctrl.attitude_gain_yaw
    p[P_KRP : P_KRP + 3] = ctrl.rate_p_xyz
    p[P_KRI : P_KRI + 3] = ctrl.rate_i_xyz
    p[P_KRD : P_KRD + 3] = ctrl.rate_d_xyz
    p[P_MAXRATE_RP] = math.radians(ctrl.max_rate_roll_pitch_deg_s)
    p[P_MAXRATE_Y] = math.radians(ctrl.max_rate_yaw_deg_s)
    p[P_FMAX] = vehicle.max_thrust_per_rotor_n
    p[P_DRAG : P_DRAG + 3] = vehicle.linear_drag_n_s_m
    p[P_ADRAG : P_ADRAG + 3] = vehicle.angular_drag_n_m_s
    p[P_DRAG_FF] = 1.0 if ctrl.drag_feedforward else 0.0
    p[P_MIXER : P_MIXER + 16] = rotor_geometry(vehicle).mixer.ravel()
    return p


# --- small quaternion helpers (wxyz, Hamilton product) -------------------------------------


@njit(cache=True)
def _qmul(a, b):
    return np.array(
        [
            a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
        ]
    )


@njit(cache=True)
def _qconj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


@njit(cache=True)
def _rotmat(q):
    w, x, y, z = q[0], q[1], q[2], q[3]
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@njit(cache=True)
def _quat_from_rotmat(R):
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    q = np.empty(4)
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q[0] = 0.25 * s
        q[1] = (R[2, 1] - R[1, 2]) / s
        q[2] = (R[0, 2] - R[2, 0]) / s
        q[3] = (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2.0
        q[0] = (R[2, 1] - R[1, 2]) / s
        q[1] = 0.25 * s
        q[2] = (R[0, 1] + R[1, 0]) / s
        q[3] = (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2.0
        q[0] = (R[0, 2] - R[2, 0]) / s
        q[1] = (R[0, 1] + R[1, 0]) / s
        q[2] = 0.25 * s
        q[3] = (R[1, 2] + R[2, 1]) / s
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2.0
        q[0] = (R[1, 0] - R[0, 1]) / s
        q[1] = (R[0, 2] + R[2, 0]) / s
        q[2] = (R[1, 2] + R[2, 1]) / s
        q[3] = 0.25 * s
    return q / math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)


@njit(cache=True)
def _quat_between(u, v):
    """Shortest-arc rotation taking unit vector u to unit vector v (PX4 Quaternion(src, dst))."""
    c = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    cx = u[1] * v[2] - u[2] * v[1]
    cy = u[2] * v[0] - u[0] * v[2]
    cz = u[0] * v[1] - u[1] * v[0]
    q = np.array([1.0 + c, cx, cy, cz])
    n = math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    if n < 1e-9:  # opposite vectors: any perpendicular axis
        return np.array([0.0, 1.0, 0.0, 0.0])
    return q / n


@njit(cache=True)
def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@njit(cache=True)
def controller_tick(qpos, qvel, ref, dist, p, mem, dt, out_ctrl, out_xfrc):
    """One control tick: state -> rotor thrust commands and the body wrench of drag/disturbance.

    Args:
        qpos: (7,) MuJoCo free-joint position: position (map, m), quaternion wxyz map <- base.
        qvel: (6,) linear velocity (map, m/s), angular velocity (base, rad/s).
        ref: (14,) reference position, velocity, acceleration, jerk (map), yaw (rad), yaw rate.
        dist: (10,) wind velocity (map, m/s), disturbance torque (base, N m), rotor thrust
            noise factors (4,) (commanded thrust is multiplied by 1 + factor).
        p: packed parameters (:func:`pack_params`).
        mem: (13,) integrator and memory state, updated in place.
        dt: control period, s.
        out_ctrl: (4,) rotor thrust commands, N (written).
        out_xfrc: (6,) force (map, N) and torque (map, N m) applied at the body (written).
    """
    m = p[P_MASS]
    q = qpos[3:7]
    R = _rotmat(q)
    vel = qvel[0:3]
    omega = qvel[3:6]
    xb = R[:, 0]
    yb = R[:, 1]
    zb = R[:, 2]
    if mem[S_INIT] == 0.0:
        for k in range(3):
            mem[S_PREV_OMEGA + k] = omega[k]
    # 1-2: position P, velocity PID -> acceleration setpoint.
    acc_sp = np.empty(3)
    vel_ref = ref[3:6]
    for k in range(3):
        v_sp = ref[3 + k] + p[P_KPOS + k] * (ref[k] - qpos[k])
        e = v_sp - vel[k]
        ii = mem[S_VEL_INT + k] + e * dt
        mem[S_VEL_INT + k] = _clip(ii, -_INT_LIMIT_VEL, _INT_LIMIT_VEL)
        de = 0.0 if mem[S_INIT] == 0.0 else (e - mem[S_PREV_VERR + k]) / dt
        mem[S_PREV_VERR + k] = e
        acc_sp[k] = ref[6 + k] + p[P_KVP + k] * e + p[P_KVI + k] * mem[S_VEL_INT + k] + p[P_KVD + k] * de
    if p[P_DRAG_FF] != 0.0:
        # Known linear drag at the reference velocity (body axes), fed forward as acceleration.
        vb = R.T @ vel_ref
        for k in range(3):
            vb[k] *= p[P_DRAG + k] / m
        acc_sp += R @ vb
    # 3: thrust vector with tilt limit (keep the vertical component, shorten the horizontal).
    f = m * acc_sp
    f[2] += m * GRAVITY_MPS2
    f[2] = max(f[2], 0.1 * m * GRAVITY_MPS2)
    fh = math.sqrt(f[0] * f[0] + f[1] * f[1])
    fh_max = f[2] * math.tan(p[P_TILT])
    if fh > fh_max:
        f[0] *= fh_max / fh
        f[1] *= fh_max / fh
    fn = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    zd = f / fn
    yaw = ref[12]
    xc = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    yd = np.cross(zd, xc)
    yd /= math.sqrt(yd[0] ** 2 + yd[1] ** 2 + yd[2] ** 2)
    xd = np.cross(yd, zd)
    Rd = np.empty((3, 3))
    Rd[:, 0] = xd
    Rd[:, 1] = yd
    Rd[:, 2] = zd
    qd = _quat_from_rotmat(Rd)
    thrust = _clip(f[0] * zb[0] + f[1] * zb[1] + f[2] * zb[2], 0.0, 4.0 * p[P_FMAX])
    # 4: PX4 attitude control: reduced attitude (tilt) first, yaw with a lower weight.
    qd_red = _qmul(_quat_between(zb, zd), q)
    if abs(qd_red[1]) > 1.0 - 1e-5 or abs(qd_red[2]) > 1.0 - 1e-5:
        qd_red = qd.copy()
    q_mix = _qmul(_qconj(qd_red), qd)
    if q_mix[0] < 0.0:
        q_mix = -q_mix
    yaw_w = _clip(p[P_KATT_Y] / p[P_KATT_RP], 0.0, 1.0)
    mw = _clip(q_mix[0], -1.0, 1.0)
    mz = _clip(q_mix[3], -1.0, 1.0)
    qd_final = _qmul(qd_red, np.array([math.cos(yaw_w * math.acos(mw)), 0.0, 0.0, math.sin(yaw_w * math.asin(mz))]))
    qe = _qmul(_qconj(q), qd_final)
    if qe[0] < 0.0:
        qe = -qe
    rate_sp = np.empty(3)
    rate_sp[0] = 2.0 * qe[1] * p[P_KATT_RP]
    rate_sp[1] = 2.0 * qe[2] * p[P_KATT_RP]
    rate_sp[2] = 2.0 * qe[3] * p[P_KATT_RP]
    # Feed-forward: reference yaw rate about world z, seen in the body frame ...
    for k in range(3):
        rate_sp[k] += R[2, k] * ref[13]
    # ... and the roll/pitch rates the reference jerk needs (differential flatness).
    if thrust > 0.1 * m * GRAVITY_MPS2:
        j = ref[9:12]
        jz = j[0] * zb[0] + j[1] * zb[1] + j[2] * zb[2]
        h = (m / thrust) * (j - jz * zb)
        rate_sp[0] += -(h[0] * yb[0] + h[1] * yb[1] + h[2] * yb[2])
        rate_sp[1] += h[0] * xb[0] + h[1] * xb[1] + h[2] * xb[2]
    rate_sp[0] = _clip(rate_sp[0], -p[P_MAXRATE_RP], p[P_MAXRATE_RP])
    rate_sp[1] = _clip(rate_sp[1], -p[P_MAXRATE_RP], p[P_MAXRATE_RP])
    rate_sp[2] = _clip(rate_sp[2], -p[P_MAXRATE_Y], p[P_MAXRATE_Y])
    # 5: body-rate PID (derivative on the measurement) -> torque.
    alpha = np.empty(3)
    for k in range(3):
        e = rate_sp[k] - omega[k]
        ii = mem[S_RATE_INT + k] + e * dt
        mem[S_RATE_INT + k] = _clip(ii, -_INT_LIMIT_RATE, _INT_LIMIT_RATE)
        domega = (omega[k] - mem[S_PREV_OMEGA + k]) / dt
        mem[S_PREV_OMEGA + k] = omega[k]
        alpha[k] = p[P_KRP + k] * e + p[P_KRI + k] * mem[S_RATE_INT + k] - p[P_KRD + k] * domega
    J = p[P_J : P_J + 3]
    Jw = J * omega
    tau = J * alpha + np.cross(omega, Jw)
    mem[S_INIT] = 1.0
    # 6: mixer with saturation: roll/pitch, then collective, then yaw with what is left.
    fmax = p[P_FMAX]
    d_rp = np.empty(4)
    d_y = np.empty(4)
    for i in range(4):
        d_rp[i] = p[P_MIXER + 4 * i + 1] * tau[0] + p[P_MIXER + 4 * i + 2] * tau[1]
        d_y[i] = p[P_MIXER + 4 * i + 3] * tau[2]
    span = d_rp.max() - d_rp.min()
    if span > fmax:
        d_rp *= fmax / span
    c = _clip(p[P_MIXER + 0] * thrust, -d_rp.min(), fmax - d_rp.max())
    kyaw = 1.0
    for i in range(4):
        base = c + d_rp[i]
        if d_y[i] > 1e-12:
            kyaw = min(kyaw, (fmax - base) / d_y[i])
        elif d_y[i] < -1e-12:
            kyaw = min(kyaw, base / -d_y[i])
    kyaw = max(kyaw, 0.0)
    for i in range(4):
        out_ctrl[i] = _clip((c + d_rp[i] + kyaw * d_y[i]) * (1.0 + dist[6 + i]), 0.0, fmax)
    # Body wrench: linear drag on the air-relative velocity, angular drag, disturbance torque.
    vrel_b = R.T @ (vel - dist[0:3])
    tau_b = np.empty(3)
    for k in range(3):
        vrel_b[k] *= -p[P_DRAG + k]
        tau_b[k] = -p[P_ADRAG + k] * omega[k] + dist[3 + k]
    fw = R @ vrel_b
    tw = R @ tau_b
    for k in range(3):
        out_xfrc[k] = fw[k]
        out_xfrc[3 + k] = tw[k]
