"""Configuration of a simulated flight (one strict model per component, units in the names).

The defaults reproduce the thesis recording (sections 3.3 and 4.2): a PX4 Iris-like quadcopter
flown at most 5 km/h through the building, IMU at 50 Hz, two dense LIDAR hemispheres at 30 Hz
with 4 m range and no range noise, ground truth at 200 Hz.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator, model_validator

from tofslam.config import StrictModel

#: Highest reference speed a mission may ask for (the issue: configurable up to 3 m/s).
MAX_ALLOWED_SPEED_MPS = 3.0


class VehicleConfig(StrictModel):
    """Rigid body and rotors, PX4 Iris-like (PX4 SITL ``iris.sdf``: 1.5 kg, 10" props).

    Rotors sit on an X frame at ``arm_length_m`` from the centre, at +-45 degrees from the x axis.
    Each rotor's thrust follows its command through a first-order lag (``motor_time_constant_s``)
    and produces a reaction torque about z of ``yaw_moment_per_thrust_m`` times its thrust
    (k_m / k_f, about 0.016 m for 10-inch propellers). Linear drag acts on the body's velocity
    relative to the air, angular drag on its body rates.
    """

    mass_kg: float = Field(1.5, gt=0.0)
    inertia_kg_m2: tuple[float, float, float] = (0.029, 0.029, 0.055)
    arm_length_m: float = Field(0.25, gt=0.0)
    max_thrust_per_rotor_n: float = Field(8.5, gt=0.0)
    yaw_moment_per_thrust_m: float = Field(0.016, gt=0.0)
    motor_time_constant_s: float = Field(0.025, gt=0.0, le=0.2)
    linear_drag_n_s_m: tuple[float, float, float] = (0.2, 0.2, 0.3)
    angular_drag_n_m_s: tuple[float, float, float] = (0.002, 0.002, 0.003)

    @field_validator("inertia_kg_m2", "linear_drag_n_s_m", "angular_drag_n_m_s")
    @classmethod
    def _non_negative(cls, value: tuple[float, float, float]) -> tuple[float, float, float]:
        if any(v < 0.0 for v in value):
            raise ValueError(f"values must be >= 0, got {list(value)}")
        return value

    @model_validator(mode="after")
    def _can_hover(self) -> VehicleConfig:
        weight = self.mass_kg * 9.81
        if 4.0 * self.max_thrust_per_rotor_n < 1.3 * weight:
            raise ValueError(
                f"4 x max_thrust_per_rotor_n = {4 * self.max_thrust_per_rotor_n:.2f} N is below 1.3 x the weight "
                f"({1.3 * weight:.2f} N): the vehicle cannot fly"
            )
        if any(v <= 0.0 for v in self.inertia_kg_m2):
            raise ValueError(f"inertia_kg_m2 must be positive, got {list(self.inertia_kg_m2)}")
        return self


class ControllerConfig(StrictModel):
    """Cascaded multicopter controller as PX4's (mc_pos_control -> mc_att_control -> mc_rate_control).

    Gains are in physical units: position P [1/s] -> velocity setpoint; velocity PID [1/s, 1/s^2, -]
    -> acceleration setpoint; attitude P [1/s] -> body-rate setpoint; rate PID [1/s, 1/s^2, -] ->
    angular acceleration, times the inertia -> torque. The trajectory's acceleration and jerk are
    fed forward (jerk as body rates through differential flatness).
    """

    rate_hz: float = Field(250.0, gt=0.0)
    position_gain_xy: float = Field(1.2, gt=0.0)
    position_gain_z: float = Field(1.5, gt=0.0)
    velocity_p_xy: float = Field(3.0, gt=0.0)
    velocity_i_xy: float = Field(0.8, ge=0.0)
    velocity_d_xy: float = Field(0.05, ge=0.0)
    velocity_p_z: float = Field(5.0, gt=0.0)
    velocity_i_z: float = Field(2.0, ge=0.0)
    velocity_d_z: float = Field(0.0, ge=0.0)
    max_tilt_deg: float = Field(35.0, gt=0.0, lt=80.0)
    attitude_gain_roll_pitch: float = Field(6.5, gt=0.0)
    attitude_gain_yaw: float = Field(2.8, gt=0.0)
    rate_p_xyz: tuple[float, float, float] = (18.0, 18.0, 8.0)
    rate_i_xyz: tuple[float, float, float] = (6.0, 6.0, 2.0)
    rate_d_xyz: tuple[float, float, float] = (0.05, 0.05, 0.0)
    max_rate_roll_pitch_deg_s: float = Field(220.0, gt=0.0)
    max_rate_yaw_deg_s: float = Field(200.0, gt=0.0)
    drag_feedforward: bool = True


class PlannerConfig(StrictModel):
    """Reference path through the waypoints (minimum snap, retimed under the limits).

    Attributes:
        max_speed_mps: speed limit (default 5 km/h as the thesis flight; at most 3 m/s). A
            waypoint's ``speed_mps`` column overrides it for the segment that starts there.
        max_accel_mps2: limit on the reference's acceleration magnitude.
        max_yaw_rate_deg_s: limit on the reference's yaw rate (PX4 MPC_YAWRAUTO_MAX: 45).
        speed_margin: the reference peaks at this share of the speed limit, so tracking error
            and gusts keep the flown speed within the limit.
        clearance_m: every waypoint and the whole smoothed path keep this distance from every
            surface, or the mission is refused.
        path_check_step_m: the smoothed (and the flown) path is checked at most this far apart.
        hold_start_s, hold_end_s: hover at the first / last waypoint.
        flown_clearance_tolerance_m: how much of the clearance tracking error and gusts may use
            before the flight is refused as having (nearly) hit the building.
    """

    max_speed_mps: float = Field(1.389, gt=0.0, le=MAX_ALLOWED_SPEED_MPS)
    max_accel_mps2: float = Field(1.5, gt=0.0, le=8.0)
    max_yaw_rate_deg_s: float = Field(45.0, gt=0.0, le=360.0)
    speed_margin: float = Field(0.95, gt=0.5, le=1.0)
    clearance_m: float = Field(0.3, ge=0.0)
    path_check_step_m: float = Field(0.03, gt=0.0, le=0.2)
    hold_start_s: float = Field(2.0, ge=0.0)
    hold_end_s: float = Field(2.0, ge=0.0)
    flown_clearance_tolerance_m: float = Field(0.1, ge=0.0)


class DisturbanceConfig(StrictModel):
    """Seeded light indoor turbulence and rotor thrust noise (Ornstein-Uhlenbeck processes).

    Wind is a random air velocity seen through the body's linear drag; turbulence torque acts on
    the body directly; every rotor's thrust is multiplied by (1 + n) with n a correlated noise.
    The defaults make a hover wobble by a few tenths of a degree and a few millimetres.
    """

    enabled: bool = True
    wind_std_mps: float = Field(0.15, ge=0.0)
    wind_time_constant_s: float = Field(2.0, gt=0.0)
    torque_std_n_m: float = Field(0.004, ge=0.0)
    torque_time_constant_s: float = Field(0.15, gt=0.0)
    thrust_noise_std: float = Field(0.01, ge=0.0, le=0.2)
    thrust_noise_time_constant_s: float = Field(0.03, gt=0.0)


class ImuConfig(StrictModel):
    """IMU in the body frame (``frame_id``, at base_link): specific force and angular rate.

    Noise model (per axis, continuous-time densities as in Kalibr's imu.yaml), white noise plus
    a bias random walk, on top of a constant turn-on bias residual. Defaults are a typical MEMS
    flight-controller IMU of the ICM-20602 / BMI088 class:

    - gyro noise density 0.005 deg/s/sqrt(Hz) = 8.7e-5 rad/s/sqrt(Hz) (ICM-20602 datasheet:
      0.004 dps/sqrt(Hz); BMI088: 0.014);
    - gyro bias random walk 2e-5 rad/s^2/sqrt(Hz) (bias instability of a few deg/h);
    - accelerometer noise density 150 ug/sqrt(Hz) = 1.47e-3 m/s^2/sqrt(Hz) (ICM-20602: 100,
      BMI088: 175 ug/sqrt(Hz));
    - accelerometer bias random walk 4e-4 m/s^3/sqrt(Hz) (bias instability ~40 ug);
    - residual turn-on bias after calibration: 0.05 deg/s gyro, 10 mg accelerometer.

    Discrete samples at ``rate_hz`` get white noise std = density * sqrt(rate_hz).
    """

    rate_hz: float = Field(50.0, gt=0.0, le=1000.0)
    noise: bool = True
    frame_id: str = "imu"
    gyro_noise_density_rad_s_sqrt_hz: float = Field(8.7e-5, ge=0.0)
    gyro_bias_random_walk_rad_s2_sqrt_hz: float = Field(2.0e-5, ge=0.0)
    gyro_bias_initial_std_rad_s: float = Field(8.7e-4, ge=0.0)
    accel_noise_density_m_s2_sqrt_hz: float = Field(1.47e-3, ge=0.0)
    accel_bias_random_walk_m_s3_sqrt_hz: float = Field(4.0e-4, ge=0.0)
    accel_bias_initial_std_m_s2: float = Field(0.098, ge=0.0)


class LidarConfig(StrictModel):
    """The two dense LIDAR hemispheres (pattern fixed by INTERFACES.md "Dense LIDAR pattern").

    Every ray of a sweep is cast at one instant from the pose at that instant (as Gazebo's ray
    sensor with all rays in one message, thesis section 3.3.2).
    """

    enabled: bool = True
    rate_hz: float = Field(30.0, gt=0.0, le=200.0)
    max_range_m: float = Field(4.0, gt=0.0, le=100.0)
    range_noise_std_m: float = Field(0.0, ge=0.0)
    workers: int = Field(2, ge=1, le=64)
    sweeps_per_batch: int = Field(8, ge=1, le=256)


class SimConfig(StrictModel):
    """Everything that defines a simulated recording; written as config.yaml beside the bag.

    Attributes:
        world: built-in world name or a building YAML / mesh path.
        mission: waypoint CSV path; None flies the world's built-in mission.
        seed: seeds every random process (disturbances, IMU noise, range noise).
        format: bag flavour, ``ros2`` (MCAP) or ``ros1``.
        duration_s: cut the flight short after this many seconds (None = whole mission).
        physics_rate_hz: MuJoCo integration rate; IMU, ground-truth and controller rates must
            divide it.
        ground_truth_rate_hz: rate of /ground_truth/pose (>= 100 Hz).
    """

    world: str = "thesis-a"
    mission: str | None = None
    seed: int = Field(0, ge=0)
    format: Literal["ros2", "ros1"] = "ros2"
    duration_s: float | None = Field(None, gt=0.0)
    physics_rate_hz: float = Field(1000.0, ge=200.0, le=10000.0)
    ground_truth_rate_hz: float = Field(200.0, ge=100.0, le=1000.0)
    vehicle: VehicleConfig = VehicleConfig()
    controller: ControllerConfig = ControllerConfig()
    planner: PlannerConfig = PlannerConfig()
    disturbances: DisturbanceConfig = DisturbanceConfig()
    imu: ImuConfig = ImuConfig()
    lidar: LidarConfig = LidarConfig()

    @model_validator(mode="after")
    def _rates_divide_physics(self) -> SimConfig:
        for key, rate in (
            ("imu.rate_hz", self.imu.rate_hz),
            ("ground_truth_rate_hz", self.ground_truth_rate_hz),
            ("controller.rate_hz", self.controller.rate_hz),
        ):
            steps = self.physics_rate_hz / rate
            if rate > self.physics_rate_hz or abs(steps - round(steps)) > 1e-9:
                raise ValueError(
                    f"{key} = {rate:g} Hz must divide physics_rate_hz = {self.physics_rate_hz:g} Hz "
                    "(samples are taken on physics steps)"
                )
        return self
