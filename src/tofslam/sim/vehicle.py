"""The quadrotor as a MuJoCo model: a free rigid body with four lagged rotor actuators.

The MJCF is built in code from :class:`~tofslam.sim.config.VehicleConfig`. Each rotor is a MuJoCo
``general`` actuator on a site at the rotor hub with ``dyntype="filter"`` (first-order motor lag,
integrated by MuJoCo), a control range of [0, max thrust] and a gear of ``(0, 0, 1, 0, 0, +-k)``:
the actuator force is the rotor thrust along the body z axis plus the reaction torque about z of
the rotor's drag. Drag and disturbances enter as ``xfrc_applied`` on the body; MuJoCo integrates.
Contacts are disabled (the body is a free flyer; clearance is checked geometrically instead).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import Field

from tofslam.config import StrictModel, read_yaml, validate_model
from tofslam.sim.config import VehicleConfig

GRAVITY_MPS2 = 9.81

#: PX4 quad-X rotor order: front-right (CCW), rear-left (CCW), front-left (CW), rear-right (CW).
#: (x sign, y sign, spin) with spin +1 = counter-clockwise seen from above.
_ROTORS = ((1.0, -1.0, 1.0), (-1.0, 1.0, 1.0), (1.0, 1.0, -1.0), (-1.0, -1.0, -1.0))


@dataclass(frozen=True)
class RotorGeometry:
    """Where the rotors are and how thrusts map to body wrench.

    Attributes:
        positions_base: (4, 3) rotor hub positions in base_link, metres.
        yaw_sign: (4,) +1 where the rotor's reaction torque is +z (clockwise rotor).
        allocation: (4, 4) maps rotor thrusts [N] to [collective N, tau_x, tau_y, tau_z N m].
        mixer: (4, 4) inverse of ``allocation``.
    """

    positions_base: np.ndarray
    yaw_sign: np.ndarray
    allocation: np.ndarray
    mixer: np.ndarray


def rotor_geometry(vehicle: VehicleConfig) -> RotorGeometry:
    """Rotor positions and the allocation / mixer matrices of the X frame."""
    a = vehicle.arm_length_m / np.sqrt(2.0)
    pos = np.array([[sx * a, sy * a, 0.0] for sx, sy, _ in _ROTORS])
    # A counter-clockwise rotor's drag torque reacts on the body clockwise (-z), and vice versa.
    yaw_sign = np.array([-spin for _, _, spin in _ROTORS])
    alloc = np.vstack(
        [
            np.ones(4),
            pos[:, 1],  # tau_x = sum(y_i f_i)
            -pos[:, 0],  # tau_y = -sum(x_i f_i)
            yaw_sign * vehicle.yaw_moment_per_thrust_m,
        ]
    )
    return RotorGeometry(pos, yaw_sign, alloc, np.linalg.inv(alloc))


def build_mjcf(vehicle: VehicleConfig, physics_rate_hz: float) -> str:
    """MJCF text of the quadrotor (body ``base`` with a free joint, 4 rotor actuators).

    Args:
        vehicle: mass, inertia, rotor and motor parameters.
        physics_rate_hz: integration rate; the timestep is its inverse.
    """
    geo = rotor_geometry(vehicle)
    ixx, iyy, izz = vehicle.inertia_kg_m2
    sites = "\n".join(
        f'      <site name="rotor{i}" pos="{p[0]:.12g} {p[1]:.12g} {p[2]:.12g}" size="0.01"/>'
        for i, p in enumerate(geo.positions_base)
    )
    k = vehicle.yaw_moment_per_thrust_m
    actuators = "\n".join(
        f'    <general name="motor{i}" site="rotor{i}" gear="0 0 1 0 0 {s * k:.12g}" dyntype="filter" '
        f'dynprm="{vehicle.motor_time_constant_s:.12g}" ctrllimited="true" '
        f'ctrlrange="0 {vehicle.max_thrust_per_rotor_n:.12g}"/>'
        for i, s in enumerate(geo.yaw_sign)
    )
    return f"""<mujoco model="quadrotor">
  <option timestep="{1.0 / physics_rate_hz:.9f}" integrator="Euler" gravity="0 0 {-GRAVITY_MPS2}">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="base" pos="0 0 1">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="{vehicle.mass_kg:.12g}" diaginertia="{ixx:.12g} {iyy:.12g} {izz:.12g}"/>
      <site name="imu" size="0.01"/>
{sites}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
  <sensor>
    <accelerometer name="accel" site="imu"/>
    <gyro name="gyro" site="imu"/>
  </sensor>
</mujoco>
"""


def build_model(vehicle: VehicleConfig, physics_rate_hz: float):
    """Compiled ``mujoco.MjModel`` of the quadrotor (see :func:`build_mjcf`)."""
    import mujoco

    return mujoco.MjModel.from_xml_string(build_mjcf(vehicle, physics_rate_hz))


def hover_thrust_per_rotor_n(vehicle: VehicleConfig) -> float:
    """Thrust each rotor gives in a level hover, newtons."""
    return vehicle.mass_kg * GRAVITY_MPS2 / 4.0


class VehicleFile(StrictModel):
    """``vehicle.yaml``: what a recording tells the SLAM about the vehicle that flew it.

    Attributes:
        rotor_drag_per_s: horizontal linear drag over mass, 1/s (mean of body x and y): the
            horizontal body specific force is minus this times the body airspeed.
        mass_kg, linear_drag_n_s_m: the simulated vehicle's values it comes from (absent when
            the coefficient was calibrated from a flight, ``tofslam calibrate drag``).
    """

    rotor_drag_per_s: float = Field(gt=0.0)
    mass_kg: float | None = Field(None, gt=0.0)
    linear_drag_n_s_m: tuple[float, float, float] | None = None


def vehicle_yaml(vehicle: VehicleConfig) -> str:
    """The text of ``vehicle.yaml`` for a simulated vehicle (written beside its recording)."""
    mu = 0.5 * (vehicle.linear_drag_n_s_m[0] + vehicle.linear_drag_n_s_m[1]) / vehicle.mass_kg
    d = ", ".join(f"{v:g}" for v in vehicle.linear_drag_n_s_m)
    return (
        "# The simulated vehicle, for the SLAM's rotor-drag aided navigator (imu.rotor_drag): its\n"
        "# horizontal body specific force is -rotor_drag_per_s x body airspeed (linear drag / mass).\n"
        f"rotor_drag_per_s: {mu:.6g}\nmass_kg: {vehicle.mass_kg:g}\nlinear_drag_n_s_m: [{d}]\n"
    )


def read_rotor_drag(path: Path) -> float:
    """The drag coefficient of a ``vehicle.yaml`` (1/s).

    Raises:
        ConfigError: unreadable file, missing or invalid key (named, with its line).
    """
    data, lines = read_yaml(path)
    return validate_model(VehicleFile, data, str(path), lines).rotor_drag_per_s
