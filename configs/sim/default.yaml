# Default simulation settings (tofslam.sim.config.SimConfig): the thesis recording of sections
# 3.3 and 4.2 -- PX4 Iris-like quadcopter, at most 5 km/h (1.389 m/s), IMU at 50 Hz with a
# MEMS flight-controller noise model, two dense LIDAR hemispheres (64 x 128 rays, 4 m, 30 Hz,
# no range noise), ground truth at 200 Hz, light turbulence and rotor noise on.
# Use: tofslam simulate --config configs/sim/default.yaml --out DIR   (options override keys)
# mission: null flies the world's built-in mission; duration_s: null flies all of it.
world: thesis-a
mission: null
seed: 0
format: ros2
duration_s: null
physics_rate_hz: 1000.0
ground_truth_rate_hz: 200.0
vehicle:
  mass_kg: 1.5
  inertia_kg_m2:
  - 0.029
  - 0.029
  - 0.055
  arm_length_m: 0.25
  max_thrust_per_rotor_n: 8.5
  yaw_moment_per_thrust_m: 0.016
  motor_time_constant_s: 0.025
  linear_drag_n_s_m:
  - 0.2
  - 0.2
  - 0.3
  angular_drag_n_m_s:
  - 0.002
  - 0.002
  - 0.003
controller:
  rate_hz: 250.0
  position_gain_xy: 1.2
  position_gain_z: 1.5
  velocity_p_xy: 3.0
  velocity_i_xy: 0.8
  velocity_d_xy: 0.05
  velocity_p_z: 5.0
  velocity_i_z: 2.0
  velocity_d_z: 0.0
  max_tilt_deg: 35.0
  attitude_gain_roll_pitch: 6.5
  attitude_gain_yaw: 2.8
  rate_p_xyz:
  - 18.0
  - 18.0
  - 8.0
  rate_i_xyz:
  - 6.0
  - 6.0
  - 2.0
  rate_d_xyz:
  - 0.05
  - 0.05
  - 0.0
  max_rate_roll_pitch_deg_s: 220.0
  max_rate_yaw_deg_s: 200.0
  drag_feedforward: true
planner:
  max_speed_mps: 1.389
  max_accel_mps2: 1.5
  max_yaw_rate_deg_s: 45.0
  speed_margin: 0.95
  clearance_m: 0.3
  path_check_step_m: 0.03
  hold_start_s: 2.0
  hold_end_s: 2.0
  flown_clearance_tolerance_m: 0.1
disturbances:
  enabled: true
  wind_std_mps: 0.15
  wind_time_constant_s: 2.0
  torque_std_n_m: 0.004
  torque_time_constant_s: 0.15
  thrust_noise_std: 0.01
  thrust_noise_time_constant_s: 0.03
imu:
  rate_hz: 50.0
  noise: true
  frame_id: imu
  gyro_noise_density_rad_s_sqrt_hz: 8.7e-05
  gyro_bias_random_walk_rad_s2_sqrt_hz: 2.0e-05
  gyro_bias_initial_std_rad_s: 0.00087
  accel_noise_density_m_s2_sqrt_hz: 0.00147
  accel_bias_random_walk_m_s3_sqrt_hz: 0.0004
  accel_bias_initial_std_m_s2: 0.098
lidar:
  enabled: true
  rate_hz: 30.0
  max_range_m: 4.0
  range_noise_std_m: 0.0
  workers: 2
  sweeps_per_batch: 8
