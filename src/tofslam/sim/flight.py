"""Fly the quadrotor along a reference: MuJoCo integrates, the numba controller closes the loop.

The loop is the only per-step Python in the simulator, so it does nothing but copy MuJoCo's
state into preallocated arrays: the reference and every disturbance are tabulated beforehand,
and the controller (plus the drag/disturbance wrench) is one numba call per control tick.
The true state is recorded at every physics step, with MuJoCo's own acceleration ``qacc`` of
that state (read after ``mj_step``, which computes it from the state before integrating), so the
IMU is sampled from the true motion rather than from finite differences.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tofslam.geometry import Trajectory
from tofslam.sim.config import ControllerConfig, DisturbanceConfig, VehicleConfig
from tofslam.sim.control import N_STATE, controller_tick, pack_params
from tofslam.sim.disturbance import disturbance_table
from tofslam.sim.planner import ReferenceTrajectory
from tofslam.sim.vehicle import build_model, hover_thrust_per_rotor_n

ProgressFn = Callable[[int, int], None]


@dataclass(frozen=True)
class FlightLog:
    """True state at every physics step, and what the controller was asked at every tick.

    Attributes:
        physics_rate_hz: sample rate of the state arrays.
        stamps_ns: (N,) int64, time of each sample (0 = start of the reference).
        positions_xyz: (N, 3) map frame, m.
        quats_wxyz: (N, 4) map <- base.
        velocities_xyz: (N, 3) map frame, m/s.
        angular_velocity_base: (N, 3) body rates, rad/s.
        accelerations_xyz: (N, 3) true linear acceleration, map frame, m/s^2.
        angular_acceleration_base: (N, 3) rad/s^2.
        control_stamps_ns: (K,) int64 control tick times.
        reference: (K, 14) reference rows at the ticks (control.N_REF layout).
        motor_commands_n: (K, 4) rotor thrust commands, N.
        disturbances: (K, 10) the disturbance table used.
    """

    physics_rate_hz: float
    stamps_ns: np.ndarray
    positions_xyz: np.ndarray
    quats_wxyz: np.ndarray
    velocities_xyz: np.ndarray
    angular_velocity_base: np.ndarray
    accelerations_xyz: np.ndarray
    angular_acceleration_base: np.ndarray
    control_stamps_ns: np.ndarray
    reference: np.ndarray
    motor_commands_n: np.ndarray
    disturbances: np.ndarray

    def __len__(self) -> int:
        return len(self.stamps_ns)

    def trajectory(self, step: int = 1) -> Trajectory:
        """Ground-truth poses, every ``step``-th physics sample."""
        sl = slice(None, None, step)
        return Trajectory(self.stamps_ns[sl], self.positions_xyz[sl], self.quats_wxyz[sl])


def stamps_for(n: int, rate_hz: float, step: int = 1) -> np.ndarray:
    """(n,) int64 nanosecond stamps of every ``step``-th sample at ``rate_hz``.

    Integer rates use integer arithmetic (floor), so 1 kHz or 200 Hz stamps are exact.
    """
    idx = np.arange(n, dtype=np.int64) * step
    if float(rate_hz).is_integer():
        return (idx * 1_000_000_000) // int(rate_hz)
    return np.round(idx * (1e9 / rate_hz)).astype(np.int64)


def fly(
    reference: ReferenceTrajectory,
    vehicle: VehicleConfig,
    controller: ControllerConfig,
    disturbances: DisturbanceConfig,
    physics_rate_hz: float,
    rng: np.random.Generator,
    duration_s: float | None = None,
    progress: ProgressFn | None = None,
) -> FlightLog:
    """Simulate the flight from a hover at the reference's start.

    Args:
        reference: what to follow; the flight lasts its duration unless ``duration_s`` is shorter.
        vehicle, controller, disturbances: models and their settings.
        physics_rate_hz: MuJoCo step rate (the controller rate must divide it).
        rng: generator for the disturbance processes.
        duration_s: cut the flight short (seconds), None = the whole reference.
        progress: called as ``progress(done_steps, total_steps)`` now and then.

    Returns:
        The flight log (state at every physics step).
    """
    import mujoco

    model = build_model(vehicle, physics_rate_hz)
    data = mujoco.MjData(model)
    sub = int(round(physics_rate_hz / controller.rate_hz))
    dt_ctrl = sub / physics_rate_hz
    total_s = reference.duration_s if duration_s is None else min(duration_s, reference.duration_s)
    n_steps = int(round(total_s * physics_rate_hz))
    n_ticks = n_steps // sub + 1
    n = n_ticks * sub  # samples recorded (covers [0, total_s] and a little more)
    tick_stamps = stamps_for(n_ticks, physics_rate_hz, sub)
    ref = np.ascontiguousarray(reference.sample(tick_stamps * 1e-9).packed())
    dist = np.ascontiguousarray(disturbance_table(disturbances, n_ticks, dt_ctrl, rng))
    params = pack_params(vehicle, controller)
    mem = np.zeros(N_STATE)

    # Start in a steady hover at the first reference pose.
    yaw0 = float(ref[0, 12])
    data.qpos[0:3] = ref[0, 0:3]
    data.qpos[3:7] = (np.cos(yaw0 / 2), 0.0, 0.0, np.sin(yaw0 / 2))
    data.qvel[:] = 0.0
    data.act[:] = hover_thrust_per_rotor_n(vehicle)
    mujoco.mj_forward(model, data)

    qpos_log = np.empty((n, 7))
    qvel_log = np.empty((n, 6))
    qacc_log = np.empty((n, 6))
    cmd_log = np.empty((n_ticks, 4))
    qpos, qvel, qacc = data.qpos, data.qvel, data.qacc
    ctrl = np.zeros(4)
    xfrc = np.zeros(6)
    xfrc_body = data.xfrc_applied[1]
    step = mujoco.mj_step
    report_every = max(1, n_ticks // 50)
    i = 0
    for k in range(n_ticks):
        controller_tick(qpos, qvel, ref[k], dist[k], params, mem, dt_ctrl, ctrl, xfrc)
        data.ctrl[:] = ctrl
        xfrc_body[:] = xfrc
        cmd_log[k] = ctrl
        for _ in range(sub):
            qpos_log[i] = qpos
            qvel_log[i] = qvel
            step(model, data)
            qacc_log[i] = qacc  # acceleration of the state recorded just above
            i += 1
        if progress is not None and k % report_every == 0:
            progress(k * sub, n)
    if progress is not None:
        progress(n, n)
    n_keep = n_steps + 1
    return FlightLog(
        physics_rate_hz=physics_rate_hz,
        stamps_ns=stamps_for(n_keep, physics_rate_hz),
        positions_xyz=qpos_log[:n_keep, 0:3].copy(),
        quats_wxyz=qpos_log[:n_keep, 3:7] / np.linalg.norm(qpos_log[:n_keep, 3:7], axis=1, keepdims=True),
        velocities_xyz=qvel_log[:n_keep, 0:3].copy(),
        angular_velocity_base=qvel_log[:n_keep, 3:6].copy(),
        accelerations_xyz=qacc_log[:n_keep, 0:3].copy(),
        angular_acceleration_base=qacc_log[:n_keep, 3:6].copy(),
        control_stamps_ns=tick_stamps,
        reference=ref,
        motor_commands_n=cmd_log,
        disturbances=dist,
    )
